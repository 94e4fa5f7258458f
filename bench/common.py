"""Timing helpers shared by the benchmarks: medians and tail percentiles, printed as one table."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

# DDS stays on this machine, in a domain of the benchmark's own.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', '88')


@dataclass
class Row:
    name: str
    samples_s: np.ndarray
    note: str = ''

    def cells(self) -> list[str]:
        us = np.asarray(self.samples_s) * 1e6
        return [
            self.name,
            str(len(us)),
            f'{np.median(us):.1f}',
            f'{np.percentile(us, 99):.1f}',
            f'{us.max():.1f}',
            self.note,
        ]


def timed(fn, repeats: int) -> np.ndarray:
    out = np.empty(repeats)
    for i in range(repeats):
        start = time.perf_counter()
        fn(i)
        out[i] = time.perf_counter() - start
    return out


def print_table(title: str, rows: list[Row]) -> None:
    header = ['what', 'n', 'median [us]', 'p99 [us]', 'max [us]', 'note']
    table = [header] + [r.cells() for r in rows]
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    print(f'\n{title}')
    for k, r in enumerate(table):
        print('  '.join(c.ljust(w) if i in (0, 5) else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))))
        if k == 0:
            print('  '.join('-' * w for w in widths))
