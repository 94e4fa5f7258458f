"""Faults of the graph's own processes, through the installed entry points: `run` supervises,
restarts and stops; the onboard nodes catch up; the simulator does not stall while a node is down.

Every test here is bounded in time, kills only processes it started (by PID), and leaves none."""

from __future__ import annotations

import json
import os
import pathlib
import re
import signal
import sys
import subprocess
import time

import numpy as np
import pytest
import yaml

from isac_bringup.bag import read_messages
from isac_common.params import SystemParams
from isac_common import topics
from procutil import RunProcess, alive, bag_by_slot, child_pids, exe, last_rmse, stop_with, unclean_exits, xy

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


@pytest.mark.slow
@pytest.mark.parametrize('mode', list(MODES))
@pytest.mark.parametrize('victim', ONBOARD)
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
        assert counters['sim_node.degraded_slots'] >= 10, counters  # the simulator flew on without it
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


@pytest.mark.slow
@pytest.mark.parametrize('signum, status', [(signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_a_signal_stops_the_run_cleanly(tmp_path, signum, status):
    run = RunProcess(tmp_path, '--slots', '5000')
    run.wait_for('sim: slot 50/')
    children = child_pids(run.proc.pid)
    assert set(children) == {'record', 'sim_node', *ONBOARD}
    run.proc.send_signal(signum)
    assert run.finish() == status, run.output
    assert not [name for name, pid in children.items() if alive(pid)]
    summary = json.loads((run.run_dir / 'summary.json').read_text())
    assert 50 <= summary['slots'] < 5000
    assert set(summary['process_exit_codes']) == set(children) and unclean_exits(summary) == {}
    assert (run.run_dir / 'bag' / 'metadata.yaml').is_file()
    assert sum(1 for _ in read_messages(run.run_dir / 'bag', ['/isac/uav/pose'])) == summary['slots']


@pytest.mark.slow
def test_a_killed_recorder_continues_the_bag_in_a_second_file(tmp_path):
    run = RunProcess(tmp_path, '--slots', str(SLOTS))
    run.wait_for(f'sim: slot {KILL_AT}/')
    run.kill_child('record')
    assert run.finish() == 0, run.output
    bag = run.run_dir / 'bag'
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['relative_file_paths'] == ['bag_0.mcap', 'bag_1.mcap']
    assert [f['path'] for f in meta['files']] == ['bag_0.mcap', 'bag_1.mcap']
    poses = bag_by_slot(bag)['/isac/uav/pose']
    # What the restarted recorder said, for a failure to show: it matched, and how much it wrote.
    said = run.output + ''.join(
        p.read_text(errors='replace') for p in sorted((run.run_dir / 'logs').glob('record*.log'))
    )
    assert all(len(v) == 1 for v in poses.values()), said  # the second file does not repeat the first
    assert min(poses) == 0 and max(poses) == SLOTS - 1, said  # a gap, not an end
    assert meta['message_count'] == sum(1 for _ in read_messages(bag))
    summary = json.loads((run.run_dir / 'summary.json').read_text())
    assert [r['node'] for r in summary['restarts']] == ['record']
    # Waited for it, not for a guess: the match, and a message again on every topic recorded before.
    assert "the restarted recorder matched every writer and received every topic's history" in run.output


@pytest.mark.slow
def test_a_node_past_its_restarts_stops_the_run_naming_it(tmp_path):
    run = RunProcess(
        tmp_path,
        '--slots',
        '3000',
        '--max-restarts',
        '1',
        '--respawn-delay-s',
        '0.2',
        '--lockstep-timeout-s',
        '1',
    )
    run.wait_for('sim: slot 50/')
    first = run.kill_child('planner_node')
    run.wait_for('lockstep again')  # the restarted planner is back in the loop
    second = run.kill_child('planner_node')
    assert second != first
    children = child_pids(run.proc.pid)
    assert run.finish() == 1, run.output
    assert 'planner_node exited with signal SIGKILL and has used all 1 restarts' in run.output
    assert not [name for name, pid in children.items() if alive(pid)]
    summary = json.loads((run.run_dir / 'summary.json').read_text())
    assert summary['exit_status'] == 1 and [r['node'] for r in summary['restarts']] == ['planner_node']


@pytest.mark.slow
def test_no_respawn_stops_at_the_first_death(tmp_path):
    run = RunProcess(tmp_path, '--slots', '3000', '--no-respawn')
    run.wait_for('sim: slot 50/')
    run.kill_child('sensing_node')
    assert run.finish() == 1, run.output
    assert 'sensing_node exited with signal SIGKILL and respawn is off' in run.output


@pytest.mark.parametrize(
    'package, name',
    [
        ('isac_sensing', 'sensing_node'),
        ('isac_tracker', 'tracker_node'),
        ('isac_planner', 'planner_node'),
        ('isac_sim', 'sim_node'),
    ],
)
@pytest.mark.parametrize('signum', [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_each_entry_point_exits_cleanly_on_a_stop_signal(package, name, signum):
    status, out = stop_with([exe(package, name), '--ros-args', '-p', 'autostart:=1'], signum, name)  # an active node
    assert status == 0, out
    assert 'Traceback' not in out and 'RuntimeError' not in out, out


def _catches(pid: int, signum: int) -> bool:
    """The process has a handler of its own for ``signum`` (its SigCgt mask in /proc)."""
    try:
        with open(f'/proc/{pid}/status') as f:
            mask = next(int(line.split()[1], 16) for line in f if line.startswith('SigCgt:'))
    except (FileNotFoundError, StopIteration):
        return False
    return bool(mask >> (signum - 1) & 1)


@pytest.mark.parametrize(
    'package, name, signum',
    [
        ('isac_tracker', 'tracker_node', signal.SIGTERM),
        ('isac_sim', 'sim_node', signal.SIGHUP),
        ('isac_bringup', 'record', signal.SIGINT),
        ('isac_planner', 'planner_node', signal.SIGINT),
    ],
)
def test_an_entry_point_signalled_while_it_starts_exits_cleanly(tmp_path, package, name, signum):
    """The signal comes the moment the process takes it, while it is still importing numpy, scipy
    and rclpy (seconds on a loaded machine): it must exit with status 0 and no traceback, not by
    the signal's default action."""
    args = ['--out', str(tmp_path / 'bag')] if name == 'record' else ['--ros-args', '-p', 'autostart:=1']

    seen = {}

    def taken(proc) -> None:
        """Until the process takes the signal; then whether rclpy was loaded by then (None: it ended)."""
        deadline = time.monotonic() + 30.0
        # SIGTERM: Python itself takes SIGINT from its first moment (KeyboardInterrupt); the entry
        # point takes all three stop signals at once.
        while not _catches(proc.pid, signal.SIGTERM) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.001)
        seen['imported'] = (
            'rclpy' in pathlib.Path(f'/proc/{proc.pid}/maps').read_text() if proc.poll() is None else None
        )

    status, out = stop_with([exe(package, name), *args], signum, ready=taken)
    imported = seen['imported']
    assert status == 0, out
    assert 'Traceback' not in out, out
    assert imported is False, 'the signal came only after the imports: the test did not test start-up'


@pytest.mark.parametrize('signum', [signal.SIGTERM, signal.SIGHUP])
def test_the_recorder_closes_its_bag_on_a_stop_signal(tmp_path, signum):
    status, out = stop_with([exe('isac_bringup', 'record'), '--out', str(tmp_path / 'bag')], signum, 'recorder')
    assert status == 0 and 'Traceback' not in out, out
    assert (tmp_path / 'bag' / 'metadata.yaml').is_file()
