"""isac-sweep on Dask: the spec checked before anything runs, the grid, the tables and plots, the
same numbers bit for bit in one process, on a LocalCluster and on a scheduler with two worker
processes on 127.0.0.1 (one of them killed mid-sweep), resuming, and isac-reproduce there too."""

from __future__ import annotations

import contextlib
import json
import math
import os
import pathlib
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from conftest import INSTALL, TOP
from isac_common.params import ParameterError
from isac_experiments.engine import Engine, batch_size
from isac_experiments.sweep import DEFAULT_METRICS, mean_ci95, load_sweep, point_rows, tidy_rows

pytestmark = pytest.mark.process

EXE = INSTALL / 'isac_experiments' / 'lib' / 'isac_experiments' / 'isac-sweep'
REPRODUCE = INSTALL / 'isac_experiments' / 'lib' / 'isac_experiments' / 'isac-reproduce'
DASK = pathlib.Path(sys.executable).parent / 'dask'
SMALL = {
    'scenario': 'paper_default',
    'slots': 30,
    'seeds': [1, 2],
    'axes': {'planner.alpha': [0.2, 0.8], 'system.tx_power_dbm': [15, 20]},
}


def write_spec(tmp_path, spec, name='spec.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def sweep(spec_path, out, *args, timeout=600):
    return subprocess.run(
        [str(EXE), str(spec_path), '--out', str(out), '--table', 'csv', *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.mark.parametrize(
    'change, text',
    [
        ({'axes': {'planner.alhpa': [0.1]}}, 'unknown parameter(s) alhpa'),
        ({'axes': {'plannr.alpha': [0.1]}}, 'unknown field(s) plannr'),
        ({'axes': {'planner.alpha': [0.5, 1.5]}}, "sweep axis 'planner.alpha': value 1.5"),
        ({'axes': {'planner.alpha': []}}, "sweep axis 'planner.alpha': the list of values is empty"),
        ({'axes': {'planner.alpha': {'linspace': [0, 1, 0]}}}, 'linspace count = 0'),
        ({'axes': {'planner.alpha': {'range': [0, 1]}}}, 'must be {linspace: [start, stop, count]}'),
        ({'axes': {'run.seed': [1, 2]}}, "set by the sweep's 'seeds' field"),
        ({'axes': {}}, 'sweep axes = {}'),
        ({'seeds': []}, 'sweep seeds = []'),
        ({'seeds': [1, 1]}, 'repeat a seed'),
        ({'slots': 0}, 'sweep slots = 0'),
        ({'metrics': ['secrecy']}, "sweep metrics = ['secrecy']"),
        ({'scenario': 'no_such_scenario'}, "sweep scenario = 'no_such_scenario' is not a shipped scenario"),
        ({'axis': {'planner.alpha': [0.1]}}, 'unknown field(s) axis'),
    ],
)
def test_a_bad_spec_is_refused_before_anything_runs_with_the_field_named(tmp_path, change, text):
    spec = write_spec(tmp_path, {**SMALL, **change})
    with pytest.raises(ParameterError) as exc:
        load_sweep(spec)
    assert text in str(exc.value)
    result = sweep(spec, tmp_path / 'out')
    assert result.returncode == 2 and text in result.stderr, result.stderr
    assert not (tmp_path / 'out').exists()  # refused before anything ran


@pytest.mark.unit
def test_the_grid_expands_in_the_spec_order_with_linspace_values(tmp_path):
    spec = write_spec(
        tmp_path, {**SMALL, 'axes': {'system.tx_power_dbm': [10, 30], 'planner.alpha': {'linspace': [0, 1, 11]}}}
    )
    loaded = load_sweep(spec)
    assert loaded.axes['planner.alpha'] == tuple(round(0.1 * k, 10) for k in range(11))  # 0.3, not 0.30000000000000004
    assert len(loaded.points) == 22 and loaded.points[0] == {'system.tx_power_dbm': 10, 'planner.alpha': 0.0}
    assert loaded.points[11] == {'system.tx_power_dbm': 30, 'planner.alpha': 0.0}
    jobs = loaded.jobs()
    assert len(jobs) == 44 and jobs[1].overrides == {
        'system.tx_power_dbm': 10,
        'planner.alpha': 0.0,
        'run.seed': 2,
        'run.slots': 30,
    }
    assert loaded.metrics == DEFAULT_METRICS


@pytest.mark.unit
def test_points_carry_the_mean_and_a_student_t_interval(tmp_path):
    loaded = load_sweep(
        write_spec(
            tmp_path, {**SMALL, 'seeds': [1, 2, 3], 'axes': {'planner.alpha': [0.5]}, 'metrics': ['mean_secrecy_mbps']}
        )
    )
    results = {job.key: {'mean_secrecy_mbps': float(v)} for job, v in zip(loaded.jobs(), (1.0, 2.0, 3.0))}
    rows = tidy_rows(loaded, results)
    assert [r['seed'] for r in rows] == [1, 2, 3]
    point = point_rows(loaded, rows)[0]
    half = 4.302652729749464 / math.sqrt(3)  # t(0.975, 2 dof) * s / sqrt(n), s = 1
    assert point['runs'] == 3 and point['mean_secrecy_mbps_mean'] == 2.0
    assert point['mean_secrecy_mbps_ci95_low'] == pytest.approx(2.0 - half, rel=1e-12)
    assert point['mean_secrecy_mbps_ci95_high'] == pytest.approx(2.0 + half, rel=1e-12)
    mean, low, high = mean_ci95(np.array([4.0]))
    assert mean == 4.0 and math.isnan(low) and math.isnan(high)  # one seed: no interval, not a zero one


@pytest.mark.unit
def test_batches_keep_every_worker_busy_and_stay_small():
    assert batch_size(1000, 2) == 20 and batch_size(40, 2) == 2 and batch_size(3, 2) == 1
    assert batch_size(100_000, 64) == 20
    with pytest.raises(ValueError, match="scheduler = 'localhost:8786'"):
        Engine(scheduler='localhost:8786')
    with pytest.raises(ValueError, match='workers = 0'):
        Engine(workers=0)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_fails_with_its_address(tmp_path):
    address = f'tcp://127.0.0.1:{free_port()}'
    result = sweep(write_spec(tmp_path, SMALL), tmp_path / 'out', '--scheduler', address, timeout=120)
    assert result.returncode == 1 and f'cannot reach the Dask scheduler at {address}' in result.stderr, result.stderr


@contextlib.contextmanager
def dask_cluster(tmp_path, workers: int):
    """A `dask scheduler` and `dask worker` processes on 127.0.0.1, as a user starts them; every
    one ended by its PID afterwards."""
    procs = []
    logs = []  # each process's stderr file, closed with it

    def log(name: str):
        logs.append(open(tmp_path / name, 'w'))
        return logs[-1]

    scheduler_file = tmp_path / 'scheduler.json'
    try:
        procs.append(
            subprocess.Popen(
                [
                    str(DASK),
                    'scheduler',
                    '--host',
                    '127.0.0.1',
                    '--port',
                    '0',
                    '--no-dashboard',
                    '--scheduler-file',
                    str(scheduler_file),
                ],
                stdout=subprocess.DEVNULL,
                stderr=log('scheduler.log'),
            )
        )
        deadline = time.monotonic() + 120
        while not scheduler_file.exists() or not scheduler_file.read_text().strip():
            assert procs[0].poll() is None and time.monotonic() < deadline, (tmp_path / 'scheduler.log').read_text()
            time.sleep(0.2)
        time.sleep(0.2)  # the file is written whole, but give it the moment
        address = json.loads(scheduler_file.read_text())['address']
        for k in range(workers):
            # --no-nanny: the worker is the process itself, so that killing its PID kills the worker.
            procs.append(
                subprocess.Popen(
                    [
                        str(DASK),
                        'worker',
                        address,
                        '--nthreads',
                        '1',
                        '--no-nanny',
                        '--host',
                        '127.0.0.1',
                        '--no-dashboard',
                        '--name',
                        f'w{k}',
                    ],
                    stdout=subprocess.DEVNULL,
                    stderr=log(f'worker{k}.log'),
                )
            )
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(workers, timeout=120)
        yield address, procs[1:]
    finally:
        for proc in reversed(procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in procs:
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=30)
        for file in logs:
            file.close()


def test_one_process_a_local_cluster_and_a_two_worker_cluster_with_a_worker_killed_agree_bit_for_bit(tmp_path):
    spec = write_spec(
        tmp_path,
        {
            **SMALL,
            'slots': 120,  # 300 took 60-90 s of the suite for the same three paths through the engine
            'seeds': [1, 2, 3],
            'axes': {'planner.alpha': [0.0, 0.5, 1.0], 'system.tx_power_dbm': [15, 20]},
        },
    )
    total = 18
    in_process = sweep(spec, tmp_path / 'one', '--in-process')
    assert in_process.returncode == 0, in_process.stderr
    local = sweep(spec, tmp_path / 'local', '--workers', '2')
    assert local.returncode == 0, local.stderr
    assert 'LocalCluster of 2 worker' in local.stderr
    with dask_cluster(tmp_path, workers=2) as (address, workers):
        proc = subprocess.Popen(
            [
                str(EXE),
                str(spec),
                '--out',
                str(tmp_path / 'cluster'),
                '--table',
                'csv',
                '--scheduler',
                address,
                '--batch-runs',
                '1',
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        runs_dir = tmp_path / 'cluster' / 'runs'
        deadline = time.monotonic() + 300
        while len([p for p in runs_dir.glob('*.npz') if not p.name.endswith('.partial.npz')]) < 3:
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.05)
        saved_at_kill = len(list(runs_dir.glob('*.npz')))
        workers[0].send_signal(signal.SIGKILL)
        workers[0].wait(timeout=30)
        out, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err
    assert saved_at_kill < total  # the kill came mid-sweep
    meta = json.loads((tmp_path / 'cluster' / 'sweep.json').read_text())
    assert meta['runs_computed'] == total and meta['engine'] == f'the Dask cluster at {address}'
    one = (tmp_path / 'one' / 'runs.csv').read_text()
    assert len(one.splitlines()) == total + 1
    assert (tmp_path / 'local' / 'runs.csv').read_text() == one
    assert (tmp_path / 'cluster' / 'runs.csv').read_text() == one
    assert (tmp_path / 'cluster' / 'points.csv').read_text() == (tmp_path / 'one' / 'points.csv').read_text()


def test_isac_reproduce_runs_on_a_dask_cluster_with_the_same_numbers(tmp_path):
    args = ['--quick', '--runs', '1', '--slots', '30']
    here = subprocess.run(
        [str(REPRODUCE), '--out', str(tmp_path / 'here'), '--workers', '1', *args],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert here.returncode == 0, here.stderr
    with dask_cluster(tmp_path, workers=2) as (address, _):
        there = subprocess.run(
            [str(REPRODUCE), '--out', str(tmp_path / 'there'), '--scheduler', address, *args],
            capture_output=True,
            text=True,
            timeout=600,
        )
    assert there.returncode == 0, there.stderr
    assert f'on the Dask cluster at {address}' in there.stderr
    a, b = (json.loads((tmp_path / d / 'results.json').read_text()) for d in ('here', 'there'))
    for key in ('per_alpha', 'per_noise_ratio', 'rmse_per_slot_m', 'claims'):
        assert a[key] == b[key]


def test_a_killed_sweep_resumes_from_its_saved_runs_to_the_same_table(tmp_path):
    spec = write_spec(tmp_path, {**SMALL, 'slots': 200, 'seeds': [1, 2, 3, 4]})
    out = tmp_path / 'out'
    proc = subprocess.Popen(
        [str(EXE), str(spec), '--out', str(out), '--in-process'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )

    def saved_runs():
        # A run being written goes to NAME.partial.npz first (renamed when whole): not saved yet.
        return [p for p in (out / 'runs').glob('*.npz') if not p.name.endswith('.partial.npz')]

    deadline = time.monotonic() + 300
    while len(saved_runs()) < 2 and proc.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    saved = len(saved_runs())
    assert 2 <= saved < 16  # killed mid-sweep
    resumed = subprocess.run(
        [str(EXE), str(spec), '--out', str(out), '--in-process'], capture_output=True, text=True, timeout=600
    )
    assert resumed.returncode == 0, resumed.stderr
    meta = json.loads((out / 'sweep.json').read_text())
    assert meta['runs_computed'] == 16 - saved and meta['runs_total'] == 16
    fresh = sweep(spec, tmp_path / 'fresh', '--in-process', '--table', 'parquet')
    assert fresh.returncode == 0, fresh.stderr
    import pyarrow.parquet as pq

    assert (
        pq.read_table(out / 'runs.parquet').to_pylist()
        == pq.read_table(tmp_path / 'fresh' / 'runs.parquet').to_pylist()
    )
    rows = pq.read_table(out / 'runs.parquet').to_pylist()
    assert len(rows) == 16 and set(rows[0]) == {'planner.alpha', 'system.tx_power_dbm', 'seed', *DEFAULT_METRICS}
    assert all(0 < r['mean_secrecy_mbps'] <= r['mean_rate_bob_mbps'] for r in rows)
    for name in meta['plots']:
        assert (out / name).stat().st_size > 10_000


@pytest.mark.unit
def test_the_shipped_example_sweep_is_valid():
    loaded = load_sweep(TOP / 'sweeps' / 'power_alpha.yaml')
    assert list(loaded.axes) == ['system.tx_power_dbm', 'planner.alpha'] and len(loaded.jobs()) == 99
    assert os.path.basename(loaded.scenario_path) == 'paper_default.yaml'


def test_an_axis_of_names_sweeps_and_plots_on_categorical_positions(tmp_path):
    # planner.solver takes names: the exact subproblem and IPOPT's give the same runs to round-off.
    spec = write_spec(
        tmp_path, {**SMALL, 'slots': 20, 'axes': {'planner.solver': ['exact', 'ipopt'], 'planner.alpha': [0.3, 0.7]}}
    )
    result = sweep(spec, tmp_path / 'out', '--in-process')
    assert result.returncode == 0, result.stderr
    meta = json.loads((tmp_path / 'out' / 'sweep.json').read_text())
    assert 'plots/mean_secrecy_mbps_vs_planner.solver.png' in meta['plots']
    for name in meta['plots']:
        assert (tmp_path / 'out' / name).stat().st_size > 10_000
    import csv

    with open(tmp_path / 'out' / 'runs.csv') as f:
        rows = list(csv.DictReader(f))
    by_solver = {}
    for row in rows:
        by_solver.setdefault(row['planner.solver'], []).append(float(row['mean_secrecy_mbps']))
    np.testing.assert_allclose(by_solver['exact'], by_solver['ipopt'], rtol=1e-6)


@pytest.mark.unit
@pytest.mark.parametrize('name', sorted(p.name for p in (TOP / 'sweeps').glob('*.yaml')))
def test_every_shipped_sweep_loads_with_as_many_runs_as_its_comment_says(name):
    import re

    path = TOP / 'sweeps' / name
    said = re.search(r'= (\d+) runs', path.read_text())
    assert said, f'{name} does not say how many runs it makes'
    assert len(load_sweep(path).jobs()) == int(said.group(1))
