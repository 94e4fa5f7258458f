"""Where batch runs execute: in this process, on a Dask ``LocalCluster`` of worker processes on
this machine (the default, nothing to set up), or on an existing Dask cluster
(``scheduler='tcp://HOST:8786'``: a ``dask scheduler`` and ``dask worker`` processes the user
started). The same jobs give the same results, bit for bit, on each: a run depends on its
scenario and seed only, never on where or in which order it runs.

Runs go to Dask in batches (:func:`batch_size`), so that the engine's per-task cost (about a
millisecond of scheduler time, a round trip, pickling) stays small against the runs' own, while
there are enough batches to keep every worker busy to the end and to lose little when a worker
dies (Dask gives the batches it held to another worker). Results come back as each batch lands.
Core code: no rclpy.
"""

from __future__ import annotations

import logging
import os
import re
import sys
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Sequence

# Connecting to a scheduler that is not there fails after this long, its address in the message.
CONNECT_TIMEOUT_S = 5.0
# At most this many runs a batch, and at least this many batches a worker (see batch_size).
MAX_BATCH_RUNS = 20
BATCHES_PER_WORKER = 8
_ADDRESS = re.compile(r'^(tcp|tls)://[A-Za-z0-9.\-\[\]:]+:\d{1,5}$')


class EngineError(RuntimeError):
    """The engine could not run the jobs (scheduler unreachable, a run failed on every retry)."""


@dataclass(frozen=True)
class Engine:
    """``workers``: worker processes of the LocalCluster (1 and no scheduler: in this process).
    ``scheduler``: an existing cluster's address instead. ``in_process`` forces this process."""

    workers: int = os.cpu_count() or 1
    scheduler: str | None = None
    in_process: bool = False
    batch_runs: int | None = None  # runs per batch; None: batch_size()

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise ValueError(f'workers = {self.workers} must be at least 1')
        if self.scheduler is not None and not _ADDRESS.match(self.scheduler):
            raise ValueError(f"scheduler = {self.scheduler!r} is not an address like 'tcp://HOST:8786'")
        if self.batch_runs is not None and self.batch_runs < 1:
            raise ValueError(f'batch_runs = {self.batch_runs} must be at least 1')

    @property
    def local(self) -> bool:
        return self.in_process or (self.scheduler is None and self.workers <= 1)

    def describe(self) -> str:
        if self.local:
            return 'this process'
        if self.scheduler:
            return f'the Dask cluster at {self.scheduler}'
        return f'a Dask LocalCluster of {self.workers} worker process(es)'


def batch_size(jobs: int, workers: int) -> int:
    """Runs per batch: at least BATCHES_PER_WORKER batches a worker, at most MAX_BATCH_RUNS runs
    a batch. 1000 one-second runs on 2 workers: batches of 20, 50 of them; 40 runs: batches of 2."""
    return max(1, min(MAX_BATCH_RUNS, jobs // (BATCHES_PER_WORKER * max(1, workers))))


def _run_batch(task: Callable[[Any], Any], jobs: Sequence[Any]) -> list[tuple[Any, Any]]:
    """Worker body: one batch, in order."""
    return [(job, task(job)) for job in jobs]


def _chunks(items: Sequence[Any], size: int) -> Iterable[Sequence[Any]]:
    for start in range(0, len(items), size):
        yield items[start : start + size]


def connect(engine: Engine):
    """A Dask client and the LocalCluster it owns (None on an existing cluster): to the scheduler
    named, or to a new LocalCluster on loopback only."""
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - installed by make setup
        raise EngineError(f'Dask is not installed ({exc}); run make setup, or use one worker') from exc
    if engine.scheduler:
        try:
            return Client(engine.scheduler, timeout=CONNECT_TIMEOUT_S), None
        except (OSError, TimeoutError) as exc:
            raise EngineError(
                f'cannot reach the Dask scheduler at {engine.scheduler} within {CONNECT_TIMEOUT_S:g} s: {exc}'
            ) from None
    # One thread a worker: a run is pure Python and holds the GIL. Loopback only, no dashboard
    # (it would need bokeh, and a port), and Dask's own logging kept to errors.
    cluster = LocalCluster(
        n_workers=engine.workers,
        threads_per_worker=1,
        processes=True,
        host='127.0.0.1',
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    return Client(cluster), cluster


def run_tasks(
    task: Callable[[Any], Any], jobs: Sequence[Any], engine: Engine, on_result: Callable[[Any, Any], None]
) -> None:
    """``task(job)`` for every job on ``engine``; ``on_result(job, result)`` in this process as
    each lands, in any order. ``task`` must be a module-level function (workers import it)."""
    if not jobs:
        return
    if engine.local:
        for job in jobs:
            on_result(job, task(job))
        return
    from distributed import as_completed

    client, cluster = connect(engine)
    try:
        workers = engine.workers
        if engine.scheduler is not None:
            workers = len(client.scheduler_info()['workers'])
            if not workers:
                print(f'{engine.describe()} has no workers yet: the runs wait for the first to join', file=sys.stderr)
            workers = max(1, workers)
        size = engine.batch_runs or batch_size(len(jobs), workers)
        # pure=False: a batch is never taken for another with the same arguments from a cache.
        futures = [client.submit(_run_batch, task, list(batch), pure=False) for batch in _chunks(jobs, size)]
        try:
            for future in as_completed(futures):
                try:
                    done = future.result()
                except Exception as exc:  # a run raised, or killed its worker on every retry
                    raise EngineError(f'a batch failed on {engine.describe()}: {type(exc).__name__}: {exc}') from exc
                for job, result in done:
                    on_result(job, result)
        finally:
            client.cancel(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
