"""Batch Monte-Carlo runs of the closed loop, no DDS: many seeds and parameter values on an
:class:`~isac_experiments.engine.Engine` (this process, a Dask LocalCluster, or a Dask cluster), with a
progress line, each finished run saved as it lands. Each run is
:func:`isac_sim.loop.run_closed_loop`, the same loop the graph's equivalence test compares with.
Core code: no rclpy.
"""

from __future__ import annotations

import functools
import hashlib
import json
import pathlib
import sys
import time
import zipfile
import zlib
from dataclasses import dataclass, field
from typing import Callable, TextIO

import numpy as np

from .engine import Engine, run_tasks
from isac_sim.loop import RECORD_FIELDS, RunRecord, run_closed_loop
from isac_sim.world import load_scenario


@dataclass(frozen=True)
class Job:
    """One run: a scenario file plus dotted overrides (``{'planner.alpha': 0.2, 'run.seed': 3}``)."""

    key: tuple
    scenario_path: str | None
    overrides: dict = field(default_factory=dict)


def report_stop(runs_dir: pathlib.Path, error: Exception | None = None) -> int:
    """What a batch command says and returns when it was stopped (Ctrl-C: 130) or its engine
    failed (1): the finished runs are kept, and the same command resumes."""
    kept = f'the finished runs are kept in {runs_dir}; the same command resumes'
    if error is None:
        print(f'\ninterrupted: {kept}', file=sys.stderr)
        return 130
    print(f'error: {error}; {kept}', file=sys.stderr)
    return 1


def slot_arrays(record: RunRecord) -> dict[str, np.ndarray]:
    """What the figures keep of a run: every per-slot array."""
    arrays = {name: getattr(record, name) for name in RECORD_FIELDS}
    arrays['tracking_error_m'] = record.tracking_error_m
    return arrays


def run_job(job: Job, keep: Callable[[RunRecord], dict] = slot_arrays) -> tuple[dict, float]:
    """Worker body: run one job, return what ``keep`` takes of it (a mapping of arrays or numbers)
    and its wall time."""
    started = time.perf_counter()
    record = run_closed_loop(load_scenario(job.scenario_path, job.overrides))
    return keep(record), time.perf_counter() - started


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
        line = (
            f'{self.label}: [{"#" * filled}{"." * (width - filled)}] {self.done}/{self.total} runs, '
            f'{elapsed:.0f} s, ~{left:.0f} s left'
        )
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
    import isac_sim
    import isac_tracker

    digest = hashlib.sha256()
    for package in (isac_common, isac_sensing, isac_tracker, isac_planner, isac_sim, sys.modules[__package__]):
        for path in sorted(pathlib.Path(package.__file__).parent.glob('*.py')):
            digest.update(path.name.encode() + path.read_bytes())
    return digest.hexdigest()


def _cache_file(cache_dir: pathlib.Path, job: Job) -> pathlib.Path:
    """One file per job, named by a digest of everything that defines the run, code included."""
    scenario_text = pathlib.Path(job.scenario_path).read_text() if job.scenario_path else ''
    spec = json.dumps(
        [repr(job.key), scenario_text, sorted((k, repr(v)) for k, v in job.overrides.items()), code_fingerprint()]
    )
    return cache_dir / f'{hashlib.sha256(spec.encode()).hexdigest()[:20]}.npz'


def load_saved_run(path: pathlib.Path) -> dict[str, np.ndarray] | str:
    """A saved run's arrays, or why it does not load (emptied, truncated, not an archive, a member
    that is not a plain array): a sweep resumes past such a file by computing that run again.
    Never unpickles (``allow_pickle=False``): the file is data, not code."""
    try:
        # The file opened here, not by np.load: an archive that fails to parse inside np.load
        # would leave its file open.
        with open(path, 'rb') as fid:
            saved = np.load(fid, allow_pickle=False)
            if not isinstance(saved, np.lib.npyio.NpzFile):
                return 'not an .npz archive'
            with saved:
                return {name: np.asarray(saved[name]) for name in saved.files}
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error) as exc:
        return f'{type(exc).__name__}: {exc}'[:200]


def run_batch(
    jobs: list[Job],
    workers: int,
    label: str = 'runs',
    progress: bool = True,
    cache_dir: pathlib.Path | None = None,
    engine: Engine | None = None,
    task: Callable[[Job], tuple[dict, float]] = run_job,
) -> tuple[dict[tuple, dict], list[float]]:
    """All jobs on ``engine`` (default: a LocalCluster of ``workers`` processes; 1: this process).
    Returns results by key and the run times of the runs computed here.

    With ``cache_dir``, each finished run is saved as it lands and a job already saved there is
    loaded instead of run: a batch that was stopped or crashed loses only its runs in flight, and
    the same command resumes it. ``task`` is a module-level function of a job (workers import it).
    """
    engine = engine or Engine(workers=workers)
    results: dict[tuple, dict] = {}
    times: list[float] = []
    pending = jobs
    if cache_dir is not None:
        cache_dir.mkdir(parents=True, exist_ok=True)
        pending = []
        unreadable = 0
        for job in jobs:
            path = _cache_file(cache_dir, job)
            saved = load_saved_run(path) if path.is_file() else None
            if isinstance(saved, str):
                unreadable += 1
                print(f'{label}: {path} does not load ({saved}): its run is computed again', file=sys.stderr)
            if isinstance(saved, dict):
                results[job.key] = saved
            else:
                pending.append(job)
        if len(pending) < len(jobs):
            print(f'{label}: {len(jobs) - len(pending)} of {len(jobs)} runs loaded from {cache_dir}', file=sys.stderr)
        if unreadable:
            print(f'{label}: {unreadable} saved runs did not load and are computed again', file=sys.stderr)
    bar = Progress(len(pending), label) if progress and pending else None

    def finished(job: Job, outcome: tuple[dict, float]) -> None:
        kept, seconds = outcome
        results[job.key] = kept
        times.append(seconds)
        if cache_dir is not None:
            path = _cache_file(cache_dir, job)
            tmp = path.with_name(path.stem + '.partial.npz')
            np.savez(tmp, **kept)
            tmp.replace(path)  # atomic: a stop mid-write leaves no half file under the real name
        if bar:
            bar.step()

    run_tasks(task, pending, engine, finished)
    return results, times
