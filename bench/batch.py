"""Batch benchmark: slots per second of the batch loop in one worker, and the wall time of the
default isac-reproduce (all figures) on this machine's cores."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from bench.common import Row, print_table


def run() -> None:
    from isac_sim.loop import run_closed_loop
    from isac_sim.world import load_scenario

    # The planner's solvers, and the radar's waveform model (issue 26: at least 200 slots/s a worker).
    settings = {
        'exact': {'planner.solver': 'exact'},
        'ipopt': {'planner.solver': 'ipopt'},
        'exact, radar.model waveform': {'planner.solver': 'exact', 'radar.model': 'waveform'},
    }
    per_slot: dict[str, list] = {name: [] for name in settings}
    for seed in range(3):
        for solver, overrides in settings.items():  # interleaved, so that all see the same load
            scenario = load_scenario(None, {'run.seed': seed, 'run.slots': 300, **overrides})
            stamps = []
            run_closed_loop(scenario, progress=lambda done, total: stamps.append(time.perf_counter()))
            per_slot[solver].append(np.diff(stamps))
    rows = []
    for solver, parts in per_slot.items():
        times = np.concatenate(parts)
        rows.append(
            Row(
                f'batch loop slot (world, sensing, EKF, SCA), one worker, planner.solver {solver}',
                times,
                f'{1.0 / times.mean():.0f} slots/s per worker',
            )
        )
    with tempfile.TemporaryDirectory() as tmp:
        started = time.perf_counter()
        subprocess.run(
            [sys.executable, '-m', 'isac_experiments.reproduce', '--out', tmp],
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        wall = time.perf_counter() - started
    rows.append(
        Row(
            f'isac-reproduce, defaults, {os.cpu_count()} workers',
            np.array([wall]),
            'one run: median = p99 = max = wall time',
        )
    )
    print_table('Batch runner', rows)
