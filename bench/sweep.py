"""Sweep benchmark: a 1000-run sweep (10 alphas x 10 powers x 10 seeds, 100-slot runs) as the bare
loop in this process, and on a Dask LocalCluster of this machine's cores, with the default
batches and with one run a task. Per run: the run's own time (measured where it ran); per engine:
the wall time, runs/s, and the engine's overhead per run = (wall x workers - sum of run times) /
runs. Also what the results of a run weigh, in memory and in the table, for the README's 100 000-run
estimate."""

from __future__ import annotations

import os
import pathlib
import sys
import tempfile
import time

import numpy as np

from bench.common import Row, print_table

SLOTS = 100


def run() -> None:
    from isac_experiments.batch import run_batch
    from isac_experiments.engine import Engine, batch_size
    from isac_experiments.sweep import Sweep, run_metrics, tidy_rows, write_table
    from isac_sim.world import default_scenario_path

    sweep = Sweep(
        str(default_scenario_path()),
        SLOTS,
        tuple(range(1, 11)),
        {
            'planner.alpha': tuple(round(0.1 * k, 10) for k in range(10)),
            'system.tx_power_dbm': tuple(float(p) for p in range(12, 32, 2)),
        },
        (
            'mean_rate_bob_mbps',
            'mean_rate_eve_mbps',
            'mean_secrecy_mbps',
            'fraction_positive_secrecy',
            'tracking_rmse_m',
        ),
    )
    jobs = sweep.jobs()
    workers = os.cpu_count() or 1
    engines = {
        'bare loop, this process': Engine(in_process=True),
        f'Dask LocalCluster, {workers} workers, batches of {batch_size(len(jobs), workers)} (default)': Engine(
            workers=workers
        ),
        f'Dask LocalCluster, {workers} workers, one run a task': Engine(workers=workers, batch_runs=1),
    }
    rows, tables, saved = [], {}, {}
    for name, engine in engines.items():
        with tempfile.TemporaryDirectory() as cache:  # as isac-sweep runs: every run saved as it lands
            started = time.perf_counter()
            results, times = run_batch(
                jobs,
                engine.workers,
                label=name,
                progress=False,
                engine=engine,
                task=run_metrics,
                cache_dir=pathlib.Path(cache),
            )
            wall = time.perf_counter() - started
            saved[name] = sum(p.stat().st_size for p in pathlib.Path(cache).iterdir()) / len(jobs)
        used = 1 if engine.local else engine.workers
        overhead = (wall * used - sum(times)) / len(jobs)
        rows.append(
            Row(
                f'{len(jobs)}-run sweep, {name}: one run',
                np.array(times),
                f'wall {wall:.1f} s (cluster start-up included), {len(jobs) / wall:.1f} runs/s, '
                f'engine overhead {overhead * 1e3:.1f} ms a run',
            )
        )
        tables[name] = tidy_rows(sweep, results)
    same = all(t == next(iter(tables.values())) for t in tables.values())
    first = next(iter(tables.values()))
    with tempfile.TemporaryDirectory() as tmp:
        sizes = {fmt: write_table(pathlib.Path(tmp), first, fmt).stat().st_size for fmt in ('parquet', 'csv')}
    in_memory = (_deep_size(results) + _deep_size(first)) / len(first)  # the results by key, and the table's rows
    print_table(
        f'Sweep: {len(jobs)} runs of {SLOTS} slots on {workers} cores (every engine gave the same table: '
        f"{same}); a run's results: {in_memory:.0f} B in memory, {sizes['parquet'] / len(first):.0f} B in "
        f'Parquet, {sizes["csv"] / len(first):.0f} B in CSV, {np.mean(list(saved.values())):.0f} B saved '
        f'under runs/',
        rows,
    )


def _deep_size(obj, seen=None) -> int:
    """Bytes of an object and everything it holds (dicts, lists, tuples, numpy arrays)."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    size = sys.getsizeof(obj)
    if isinstance(obj, dict):
        size += sum(_deep_size(k, seen) + _deep_size(v, seen) for k, v in obj.items())
    elif isinstance(obj, (list, tuple)):
        size += sum(_deep_size(v, seen) for v in obj)
    return size
