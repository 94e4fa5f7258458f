"""Faults of the graph's own processes, through the installed entry points: `run` supervises,
restarts and stops; the onboard nodes catch up; the simulator does not stall while a node is down.

Every test here is bounded in time, kills only processes it started (by PID), and leaves none."""

from __future__ import annotations

import json
import os
import re
import signal
import sys
import subprocess
import time

import numpy as np
import pytest

from isac_common.params import SystemParams
from isac_common import topics
from procutil import RunProcess, bag_by_slot, child_pids, last_rmse, xy

pytestmark = pytest.mark.process

SYSTEM = SystemParams()
SLOTS = 300
KILL_AT = 100
# A kill -9 test flies longer and kills earlier: in lockstep, the slots after the kill are the
# time the restarted node has to come back, a slot per 0.1 s of wall time while it is down. A
# restart measured 3.2 s from respawn to active on a quiet machine, 6.1 s with four processes
# spinning, and more than 16 s under a CI run (CI7: a planner killed at slot 100 of 300 was not back).
KILL_RUN_SLOTS = 400
KILL_9_AT = 50
SETTLE_SLOTS = 30  # after a node is back, time for the track to settle before it is held to the reference
ONBOARD = ['sensing_node', 'tracker_node', 'planner_node']


@pytest.fixture(scope='module')
def reference(tmp_path_factory):
    """The same seed without a fault: what the faulty runs are held against (as long as the
    longest of them; a shorter run's slots are the same slots of it)."""
    out = tmp_path_factory.mktemp('reference')
    run = RunProcess(out, '--slots', str(KILL_RUN_SLOTS))
    assert run.finish() == 0, run.output
    return out / 'latest' / 'bag'


@pytest.fixture(scope='module')
def reference_by_slot(reference):
    return bag_by_slot(reference)


def check_flight(run_dir, slots: int, by_slot: dict) -> dict:
    """What every survived fault must leave: a closed bag with every slot's UAV pose, and only
    finite, feasible waypoints, each slot's at most once (no node acted twice on one slot). A
    restarted tracker sends the prediction of its last caught-up slot again (tracker_node.catch_up):
    at most one such repeat per tracker restart, equal to the first."""
    assert (run_dir / 'bag' / 'metadata.yaml').is_file()
    summary = json.loads((run_dir / 'summary.json').read_text())
    assert summary['slots'] == slots
    poses = by_slot['/isac/uav/pose']
    assert sorted(poses) == list(range(slots)) and all(len(v) == 1 for v in poses.values())
    tracker_restarts = sum(1 for r in summary['restarts'] if r['node'] == 'tracker_node')
    for topic in ('/isac/uav/waypoint', '/isac/bob/predicted', '/isac/bob/range'):
        repeats = {n: len(v) for n, v in by_slot.get(topic, {}).items() if len(v) > 1}
        if topic == '/isac/bob/predicted' and len(repeats) <= tracker_restarts and set(repeats.values()) <= {2}:
            for n in repeats:
                assert xy(by_slot[topic][n][0]).tolist() == xy(by_slot[topic][n][1]).tolist(), n
            continue
        assert not repeats, f'{topic} published more than once for slots {repeats}'
    for n, msgs in by_slot['/isac/uav/waypoint'].items():
        waypoint = xy(msgs[0])
        assert np.all(np.isfinite(waypoint))
        assert np.linalg.norm(waypoint - xy(poses[n - 1][0])) <= SYSTEM.step_m + 1e-6
        assert 0.0 <= waypoint[0] <= SYSTEM.area_x_m and 0.0 <= waypoint[1] <= SYSTEM.area_y_m
    return summary


MODES = {
    # The restart comes well after the lockstep timeout: the run goes degraded and must come back.
    'lockstep': ['--lockstep-timeout-s', '1', '--respawn-delay-s', '3'],
    'realtime': ['--realtime', '--respawn-delay-s', '0.5'],
}


# Each onboard node killed in lockstep, where its catch-up is its own; in real time once, the
# tracker (the one whose loss also sends the planner to its failsafe): there a kill is slots gone
# by while a node is down, and run's restart and the simulator's late slots are the same code for
# whichever node it is (the three real-time kills took 3 minutes of the suite's workers).
KILL_CASES = [(victim, 'lockstep') for victim in ONBOARD] + [('tracker_node', 'realtime')]


@pytest.mark.slow
@pytest.mark.parametrize('victim, mode', KILL_CASES)
def test_kill_9_of_an_onboard_node_is_survived(tmp_path, reference, mode, victim):
    # 200 slots after the kill the simulator declares the silent node stalled; run leaves a
    # restarted process that came up less than 200 slots of dt before be (CI9 of 2026-12-18: it
    # killed it as it came up, two restarts for one kill).
    slots, kill_at = KILL_RUN_SLOTS, KILL_9_AT
    run = RunProcess(tmp_path, '--slots', str(slots), *MODES[mode])
    run.wait_for(f'sim: slot {kill_at}/')
    run.kill_child(victim)
    assert run.finish() == 0, run.output
    by_slot = bag_by_slot(run.run_dir / 'bag')
    summary = check_flight(run.run_dir, slots, by_slot)
    [restart] = summary['restarts']
    assert restart['node'] == victim and restart['exit_code'] == -signal.SIGKILL, (summary['restarts'], run.output)
    assert kill_at <= restart['slot'] < kill_at + 50 and restart['back_at_slot'] is not None, (restart, run.output)
    counters = summary['late_or_dropped']
    if mode == 'lockstep':
        # The kill's own timeout, once, within the slots after it; a loaded machine may add one
        # at start-up, slot 1 waiting on the first solve longer than the 1 s (CI of 2026-12-18).
        timed_out = [int(n) for n in re.findall(r'no waypoint for slot (\d+) within', run.output)]
        after_kill = [n for n in timed_out if n > kill_at]
        assert len(after_kill) == 1 and after_kill[0] < kill_at + 50, (timed_out, run.output)
        assert counters['sim_node.lockstep_timeouts'] == len(timed_out) and counters['sim_node.degraded_slots'] > 0
    else:
        assert counters['sim_node.late_slots'] > 0
    if victim == 'tracker_node':
        assert summary['planner_failsafe_slots'] > 0  # the planner held while Bob's prediction was gone
    # Tracking is back to normal once the node is back, over 40 slots at least.
    settled = restart['back_at_slot'] + SETTLE_SLOTS
    assert settled <= slots - 40, (restart, run.output)
    window = slots - settled
    assert last_rmse(run.run_dir / 'bag', slots, window) <= 2.0 * last_rmse(reference, slots, window)


STALL_S = 3.0  # 30 slots of real time: three times the inbox's window


@pytest.mark.slow
@pytest.mark.parametrize(
    'mode, victim, starved', [('lockstep', 'tracker_node', False), ('realtime', 'planner_node', True)]
)
def test_a_node_stopped_for_seconds_catches_up_without_a_restart(tmp_path, reference, mode, victim, starved):
    """SIGSTOP for 3 s, then SIGCONT: the node hears a clock 30 or more slots past its own and its
    inputs' history. It must take the new clock, catch up and act again; nobody restarts it. In
    real time the cores are also kept busy by two other processes throughout: every slot is still
    flown, and each late one counted by the simulator as its statuses say."""
    spin = [sys.executable, '-c', 'import time\nend = time.monotonic() + 120\nwhile time.monotonic() < end: pass']
    spinners = [subprocess.Popen(spin) for _ in range(2 if starved else 0)]
    try:
        run = RunProcess(tmp_path, '--slots', str(SLOTS), *MODES[mode])
        run.wait_for(f'sim: slot {KILL_AT}/')
        pid = child_pids(run.proc.pid)[victim]
        os.kill(pid, signal.SIGSTOP)
        try:
            time.sleep(STALL_S)
        finally:
            os.kill(pid, signal.SIGCONT)
        status = run.finish()
    finally:
        for spinner in spinners:
            spinner.kill()
            spinner.wait()
    assert status == 0, run.output
    by_slot = bag_by_slot(run.run_dir / 'bag')
    summary = check_flight(run.run_dir, SLOTS, by_slot)
    assert summary['restarts'] == []
    counters = summary['late_or_dropped']
    if mode == 'lockstep':
        # The simulator flew on without it. How many slots it flew degraded depends on when its 1 s
        # timeout fires on this machine's load, not on the node: in one loaded CI run the timeout came
        # after most of the 3 s stop and one slot was flown degraded (2026-12-21), so the count is held
        # to its existence, and the catching up below to every slot.
        assert counters['sim_node.degraded_slots'] >= 1, counters
        assert 'lockstep again' in run.output
    else:
        assert counters['sim_node.late_slots'] >= 10, counters
    for key, value in summary['simulator_counted'].items():  # the simulator's own record agrees
        if f'sim_node.{key}' in counters:
            assert counters[f'sim_node.{key}'] == value, (key, summary['simulator_counted'], counters)
    assert summary['simulator_counted']['slots_flown'] == SLOTS
    # It acts again, and tracking is as good as without the fault. In lockstep: its output for every
    # slot after the simulator saw every node back (how soon that is depends on the machine's load:
    # the degraded slots meanwhile pass in wall time). In real time: for nearly every one of the last
    # 100 slots.
    output = (topics.WAYPOINT if victim == 'planner_node' else topics.BOB_STATE).resolved('/')
    if mode == 'lockstep':
        back = int(re.search(r'every onboard node is back at slot (\d+)', run.output).group(1))
        missing = [n for n in range(back + 1, SLOTS) if n not in by_slot[output]]
        assert back < SLOTS - 1 and not missing, (back, missing[:20])
    else:
        assert sum(1 for n in range(SLOTS - 100, SLOTS) if n in by_slot[output]) >= 95, sorted(by_slot[output])[-20:]
    assert last_rmse(run.run_dir / 'bag', SLOTS, 80) <= 2.0 * last_rmse(reference, SLOTS, 80)


@pytest.mark.slow
def test_a_restarted_tracker_catches_up_exactly(tmp_path, reference_by_slot):
    """The simulator waits (long lockstep timeout): the new tracker re-runs its inputs' history
    from a feedback slot and reaches the very state it had, so the flight equals the fault-free one."""
    run = RunProcess(
        tmp_path, '--slots', str(SLOTS), '--lockstep-timeout-s', '120', '--no-graph-check', '--respawn-delay-s', '0.5'
    )
    run.wait_for(f'sim: slot {KILL_AT}/')
    run.kill_child('tracker_node')
    assert run.finish() == 0, run.output
    by_slot = bag_by_slot(run.run_dir / 'bag')
    summary = check_flight(run.run_dir, SLOTS, by_slot)
    assert summary['late_or_dropped']['sim_node.degraded_slots'] == 0, run.output
    assert summary['late_or_dropped']['tracker_node.catch_up_slots'] >= KILL_AT - 10
    assert summary['late_or_dropped']['tracker_node.stale_input'] == 0
    for topic in ('/isac/bob/predicted', '/isac/uav/waypoint', '/isac/uav/pose'):
        got = {n: xy(m[0]).tolist() for n, m in by_slot[topic].items()}
        want = {n: xy(m[0]).tolist() for n, m in reference_by_slot[topic].items() if n < SLOTS or n in got}
        assert got == want, topic
