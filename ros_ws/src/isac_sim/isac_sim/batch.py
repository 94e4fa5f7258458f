"""Batch Monte-Carlo runs of the closed loop, no DDS: many seeds and parameter values in parallel
worker processes, with a progress line. Each run is :func:`isac_sim.loop.run_closed_loop`, the
same loop the graph's equivalence test compares with. Core code: no rclpy.
"""

from __future__ import annotations

import functools
import hashlib
import json
import multiprocessing
import pathlib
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


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """A digest of the source of every package a run executes: a saved run from other code is not reused."""
    import isac_common
    import isac_planner
    import isac_sensing
    import isac_tracker
    digest = hashlib.sha256()
    for package in (isac_common, isac_sensing, isac_tracker, isac_planner, sys.modules[__package__]):
        for path in sorted(pathlib.Path(package.__file__).parent.glob('*.py')):
            digest.update(path.name.encode() + path.read_bytes())
    return digest.hexdigest()


def _cache_file(cache_dir: pathlib.Path, job: Job) -> pathlib.Path:
    """One file per job, named by a digest of everything that defines the run, code included."""
    scenario_text = pathlib.Path(job.scenario_path).read_text() if job.scenario_path else ''
    spec = json.dumps([repr(job.key), scenario_text, sorted((k, repr(v)) for k, v in job.overrides.items()),
                       code_fingerprint()])
    return cache_dir / f'{hashlib.sha256(spec.encode()).hexdigest()[:20]}.npz'


def run_batch(jobs: list[Job], workers: int, label: str = 'runs', progress: bool = True,
              cache_dir: pathlib.Path | None = None) -> tuple[dict[tuple, dict[str, np.ndarray]], list[float]]:
    """All jobs, ``workers`` at a time (1: in this process). Returns results by key and run times.

    With ``cache_dir``, each finished run is saved as it completes and a job already saved there
    is loaded instead of run: a batch that was stopped loses nothing, and the same command resumes it.
    """
    results: dict[tuple, dict[str, np.ndarray]] = {}
    times: list[float] = []
    if cache_dir is not None:
        cache_dir.mkdir(parents=True, exist_ok=True)
        pending = []
        for job in jobs:
            path = _cache_file(cache_dir, job)
            if path.is_file():
                with np.load(path) as saved:
                    results[job.key] = {name: saved[name] for name in saved.files}
            else:
                pending.append(job)
        if len(pending) < len(jobs):
            print(f'{label}: {len(jobs) - len(pending)} of {len(jobs)} runs loaded from {cache_dir}', file=sys.stderr)
        by_key = {job.key: job for job in jobs}
        jobs = pending

    def finished(key, arrays, seconds) -> None:
        results[key] = arrays
        times.append(seconds)
        if cache_dir is not None:
            path = _cache_file(cache_dir, by_key[key])
            tmp = path.with_name(path.stem + '.partial.npz')
            np.savez(tmp, **arrays)
            tmp.replace(path)  # atomic: a stop mid-write leaves no half file under the real name
        if bar:
            bar.step()

    bar = Progress(len(jobs), label) if progress and jobs else None
    if workers <= 1:
        for job in jobs:
            finished(*run_job(job))
        return results, times
    # spawn, not fork: a fresh interpreter per worker shares no locks or solver state with this one.
    context = multiprocessing.get_context('spawn')
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        futures = [pool.submit(run_job, job) for job in jobs]
        try:
            for future in as_completed(futures):
                finished(*future.result())
        except KeyboardInterrupt:
            for future in futures:
                future.cancel()
            raise
    return results, times
