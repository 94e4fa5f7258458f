"""Batch Monte-Carlo runs of the closed loop, no DDS: many seeds and parameter values in parallel
worker processes, with a progress line. Each run is :func:`isac_sim.loop.run_closed_loop`, the
same loop the graph's equivalence test compares with. Core code: no rclpy.
"""

from __future__ import annotations

import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import TextIO

import numpy as np

from .loop import RECORD_FIELDS, run_closed_loop
from .world import load_scenario


@dataclass(frozen=True)
class Job:
    """One run: a scenario file plus dotted overrides (``{'planner.alpha': 0.2, 'run.seed': 3}``)."""

    key: tuple
    scenario_path: str | None
    overrides: dict = field(default_factory=dict)


def run_job(job: Job) -> tuple[tuple, dict[str, np.ndarray], float]:
    """Worker body: run one job, return its per-slot arrays and its wall time."""
    started = time.perf_counter()
    record = run_closed_loop(load_scenario(job.scenario_path, job.overrides))
    arrays = {name: getattr(record, name) for name in RECORD_FIELDS}
    arrays['tracking_error_m'] = record.tracking_error_m
    return job.key, arrays, time.perf_counter() - started


class Progress:
    """A one-line progress bar on a terminal (a line every 10 % elsewhere, so logs stay short)."""

    def __init__(self, total: int, label: str, stream: TextIO = sys.stderr) -> None:
        self.total, self.label, self.stream = total, label, stream
        self.done, self.started = 0, time.monotonic()
        self.tty = hasattr(stream, 'isatty') and stream.isatty()
        self.last_decile = -1

    def step(self) -> None:
        self.done += 1
        elapsed = time.monotonic() - self.started
        left = elapsed / self.done * (self.total - self.done)
        width = 30
        filled = int(width * self.done / self.total)
        line = (f'{self.label}: [{"#" * filled}{"." * (width - filled)}] {self.done}/{self.total} runs, '
                f'{elapsed:.0f} s, ~{left:.0f} s left')
        if self.tty:
            self.stream.write('\r' + line + ('\n' if self.done == self.total else ''))
        elif self.done * 10 // self.total != self.last_decile or self.done == self.total:
            self.last_decile = self.done * 10 // self.total
            self.stream.write(line + '\n')
        self.stream.flush()


def run_batch(jobs: list[Job], workers: int, label: str = 'runs', progress: bool = True
              ) -> tuple[dict[tuple, dict[str, np.ndarray]], list[float]]:
    """All jobs, ``workers`` at a time (1: in this process). Returns results by key and run times."""
    results: dict[tuple, dict[str, np.ndarray]] = {}
    times: list[float] = []
    bar = Progress(len(jobs), label) if progress and jobs else None
    if workers <= 1:
        for job in jobs:
            key, arrays, seconds = run_job(job)
            results[key] = arrays
            times.append(seconds)
            if bar:
                bar.step()
        return results, times
    # spawn, not fork: a fresh interpreter per worker shares no locks or solver state with this one.
    context = multiprocessing.get_context('spawn')
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        futures = [pool.submit(run_job, job) for job in jobs]
        for future in as_completed(futures):
            key, arrays, seconds = future.result()
            results[key] = arrays
            times.append(seconds)
            if bar:
                bar.step()
    return results, times
