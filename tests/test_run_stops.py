"""Stops of the graph's processes, through the installed entry points: a signal to run, a recorder
killed, a node past its restarts or with respawn off, and each entry point signalled while it runs
and while it starts (apart from tests/test_faults.py so that the two share the suite's workers).

Every test here is bounded in time, kills only processes it started (by PID), and leaves none."""

from __future__ import annotations

import json
import pathlib
import signal
import time

import pytest
import yaml

from isac_bringup.bag import read_messages
from procutil import RunProcess, alive, bag_by_slot, child_pids, exe, stop_with, unclean_exits
from test_faults import KILL_AT, ONBOARD, SLOTS

pytestmark = pytest.mark.process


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
