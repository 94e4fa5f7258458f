"""Fault benchmark: `kill -9` of one process mid-run, or a stop of it (SIGSTOP, SIGCONT 3 s later:
a stalled onboard computer), through `run` as a user starts it, against the same seed without a
fault. Per fault and mode: the slots without a waypoint (the UAV held for
want of a plan), the slots the planner held in its failsafe, and the recovery: slots from the kill
until the tracking RMSE over every following tracking period is within 2x the fault-free run's.

    scripts/isac-env python -m bench faults     (ISAC_BENCH_FAULT_REPEATS=3 runs per fault;
        ISAC_BENCH_FAULT_VICTIMS=record,tracker_node for some only; ISAC_BENCH_FAULTS=stop for the
        stops only; also in make bench)

Lockstep uses `run`'s defaults (lockstep timeout 5 s, respawn delay 1 s): a node restarted before
the timeout catches up with nothing lost; `lockstep, late restart` restarts after a 1 s timeout
(the degraded path). Real time keeps the slot clock running throughout."""

from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

import bench.common  # noqa: F401  (DDS on this machine, a domain of its own)

SLOTS, KILL_AT, PERIOD, DT = 300, 100, 10, 0.1
VICTIMS = ['sensing_node', 'tracker_node', 'planner_node', 'record']
FAULTS = {'kill -9': signal.SIGKILL, 'stop 3 s': signal.SIGSTOP}
STOP_S = 3.0
MODES = {
    'lockstep': [],
    'lockstep, late restart': ['--lockstep-timeout-s', '1', '--respawn-delay-s', '3'],
    'real time': ['--realtime'],
}


def _child_pid(parent: int, name: str) -> int:
    for tid in os.listdir(f'/proc/{parent}/task'):
        with open(f'/proc/{parent}/task/{tid}/children') as f:
            for kid in f.read().split():
                with open(f'/proc/{kid}/cmdline') as c:
                    if any(pathlib.Path(a).name == name for a in c.read().split('\0')[:3]):
                        return int(kid)
    raise LookupError(f'{name} is not a child of {parent}')


def _run(out: pathlib.Path, args: list[str], victim: str | None, signum: int = signal.SIGKILL) -> pathlib.Path:
    """One `run`; sends ``signum`` to ``victim`` (by PID, a child of this run) when slot KILL_AT is
    announced; a stopped victim is continued STOP_S later."""
    proc = subprocess.Popen(
        [sys.executable, '-m', 'isac_bringup.run', '--out', str(out), '--slots', str(SLOTS)] + args,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    deadline = time.monotonic() + 600
    stopped = None
    for line in proc.stdout:
        if victim and f'sim: slot {KILL_AT}/' in line:
            pid = _child_pid(proc.pid, victim)
            os.kill(pid, signum)
            if signum == signal.SIGSTOP:
                stopped = threading.Timer(STOP_S, os.kill, (pid, signal.SIGCONT))
                stopped.start()
        if time.monotonic() > deadline:
            proc.kill()
            break
    if stopped is not None:
        stopped.join()
    if proc.wait() != 0:
        raise RuntimeError(f'run {args} with {victim} signalled ({signum}) exited with {proc.returncode}')
    return out / 'latest'


def measure(repeats: int) -> list[list[str]]:
    from isac_bringup.summary import recovery_slot, tracking_errors

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        normal = tracking_errors(_run(tmp / 'reference', [], None) / 'bag', DT)
        chosen = os.environ.get('ISAC_BENCH_FAULT_VICTIMS')
        victims = chosen.split(',') if chosen else VICTIMS
        unknown = sorted(set(victims) - set(VICTIMS))
        if unknown:
            raise SystemExit(f'error: ISAC_BENCH_FAULT_VICTIMS names {unknown}; known: {VICTIMS}')
        chosen_faults = os.environ.get('ISAC_BENCH_FAULTS')
        faults = {k: v for k, v in FAULTS.items() if not chosen_faults or k.split()[0] in chosen_faults.split(',')}
        for fault, signum in faults.items():
            for mode, args in MODES.items():
                for victim in victims:
                    if victim == 'record' and (mode != 'lockstep' or signum == signal.SIGSTOP):
                        continue
                    if signum == signal.SIGSTOP and mode == 'lockstep, late restart':
                        continue  # nothing is restarted: the 1 s timeout is the plain lockstep case
                    lost, held, recovery, gaps = [], [], [], []
                    for k in range(repeats):
                        name = f'{fault}-{mode}-{victim}-{k}'.replace(' ', '_').replace(',', '')
                        run_dir = _run(tmp / name, args, victim, signum)
                        summary = json.loads((run_dir / 'summary.json').read_text())
                        lost.append(summary['slots_without_waypoint'])
                        held.append(summary['planner_failsafe_slots'])
                        gaps.append(SLOTS - summary['messages_per_topic'].get('/isac/uav/pose', 0))
                        start = summary['restarts'][0]['slot'] if summary['restarts'] else KILL_AT
                        back = recovery_slot(tracking_errors(run_dir / 'bag', DT), normal, start, SLOTS - 1, PERIOD)
                        recovery.append(np.inf if back is None else back - start)
                    rows.append(
                        [
                            f'{fault} {victim}',
                            mode,
                            str(repeats),
                            _stat(lost),
                            _stat(held),
                            _stat(recovery),
                            _stat(gaps),
                        ]
                    )
    return rows


def _stat(values) -> str:
    v = np.asarray(values, dtype=float)
    return f'{np.median(v):g} / {np.percentile(v, 99):g}'


def run() -> None:
    repeats = int(os.environ.get('ISAC_BENCH_FAULT_REPEATS', '3'))
    rows = measure(repeats)
    header = [
        'fault',
        'mode',
        'n',
        'slots without waypoint',
        'failsafe holds',
        'recovery slots',
        'poses missing in bag',
    ]
    table = [header] + rows
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    print(
        f'\nFaults: {SLOTS}-slot runs, kill or stop at slot {KILL_AT}; cells are median / p99 over n runs; '
        f'recovery: slots until the tracking RMSE of every later {PERIOD}-slot period is within 2x the '
        'fault-free run (inf: not within the run)'
    )
    for k, r in enumerate(table):
        print('  '.join(c.ljust(w) for c, w in zip(r, widths)))
        if k == 0:
            print('  '.join('-' * w for w in widths))
