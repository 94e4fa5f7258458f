"""Faults beyond `kill -9`, through the installed entry points: a node stopped (SIGSTOP) for good
or finalized from outside, a forged heartbeat while a node is down, `run` itself killed, and a
second graph started on the same names (a node stopped for seconds: test_faults.py, beside the
kills it is compared with).

Every test here is bounded in time, signals only processes it started (by PID), and leaves none
running (a stopped process is always continued before it is ended)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray

from isac_common import topics
from isac_ros.qos import qos_of
from isac_ros.ros_convert import diagnostics_msg
from procutil import DT, RunProcess, alive, bag_by_slot, child_pids
from rosutil import ros_context
from test_faults import SLOTS, check_flight

pytestmark = pytest.mark.process

STALL_AT = 100


def _forge(msg_type, topic: str, qos, messages, for_s: float, period_s: float, readers=(), then=None) -> int:
    """A second writer on ``topic``: once every reader has matched it, the nodes named in
    ``readers`` among them, ``then()`` (the fault the forgery goes with), and each ``period_s`` the
    messages that ``messages(k)`` gives for step k, for ``for_s``; returns how many it sent. Its
    discovery comes first: on a loaded machine it can take seconds, longer than the fault lasts."""
    from rclpy.node import Node

    sent = 0
    with ros_context() as ctx:
        node = Node('forger', context=ctx)
        pub = node.create_publisher(msg_type, topic, qos)

        def matched() -> bool:
            graph = {info.node_name for info in node.get_subscriptions_info_by_topic(topic)}
            return set(readers) <= graph and 0 < node.count_subscribers(topic) <= pub.get_subscription_count()

        matched_by = time.monotonic() + 30.0
        while time.monotonic() < matched_by and not matched():
            time.sleep(0.05)
        assert matched(), f'the forger on {topic} did not match its readers {sorted(readers)} within 30 s'
        if then is not None:
            then()
        stop_at, step = time.monotonic() + for_s, 0
        while time.monotonic() < stop_at:
            for msg in messages(step):
                pub.publish(msg)
                sent += 1
            step += 1
            time.sleep(period_s)
        node.destroy_node()
    return sent


def _forge_heartbeats(for_s: float, names: list[str], then=None) -> int:
    """OK statuses for ``names`` stamped at slot 10^6, 20 a second, once the simulator hears them."""
    return _forge(
        DiagnosticArray,
        topics.DIAGNOSTICS.name,
        qos_of(topics.DIAGNOSTICS),
        lambda _: [diagnostics_msg(name, 1_000_000, 0.1, {'slot': 1_000_000}) for name in names],
        for_s,
        0.05,
        readers=[topics.SIM],
        then=then,
    )


@pytest.mark.slow
def test_a_forged_heartbeat_does_not_bring_a_dead_tracker_back(tmp_path):
    """The tracker is killed and restarted 4 s later; meanwhile someone sends OK statuses in its
    name (and the others') stamped far ahead. Lockstep must resume only once the real tracker is
    back: the run stays degraded for about the respawn delay, and the forgeries are counted."""
    # 3000 slots: lockstep flies a few hundred a second, and the forger's discovery comes before
    # the kill (seconds, on a loaded machine).
    run = RunProcess(tmp_path, '--slots', '3000', '--lockstep-timeout-s', '1', '--respawn-delay-s', '4')
    run.wait_for(f'sim: slot {STALL_AT}/')
    sent = _forge_heartbeats(3.0, list(topics.ONBOARD), then=lambda: run.kill_child('tracker_node'))
    assert run.finish() == 0, run.output
    summary = json.loads((run.run_dir / 'summary.json').read_text())
    counters = summary['late_or_dropped']
    assert sent > 0 and counters['sim_node.implausible_statuses'] > 0, counters
    # 4 s of respawn delay at 10 slots a second, less the lockstep timeout: no early "back".
    assert counters['sim_node.degraded_slots'] >= 25, counters
    [restart] = summary['restarts']
    assert restart['node'] == 'tracker_node' and restart['back_at_slot'] is not None


@pytest.mark.slow
def test_run_killed_by_sigkill_takes_its_children_with_it(tmp_path):
    """`kill -9` of run: every child notices its supervisor is gone and stops cleanly (the recorder
    closes its bag), and the children's logs go on to their end."""
    run = RunProcess(tmp_path, '--slots', '40000')
    run.wait_for('sim: slot 50/')
    children = child_pids(run.proc.pid)
    assert set(children) >= {'sim_node', 'record', *topics.ONBOARD}, children
    run.proc.kill()
    run.proc.wait()
    deadline = time.monotonic() + 30.0
    while any(alive(pid) for pid in children.values()) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = {name: pid for name, pid in children.items() if alive(pid)}
    for pid in left.values():  # never leave a process behind, even when the test fails
        os.kill(pid, signal.SIGKILL)
    logs = {name: (run.run_dir / 'logs' / f'{name}.log').read_text() for name in children}
    assert not left, f'still running after their supervisor died: {left}; their logs end:\n{logs}'
    # The recorder closed its bag, unless it was stuck and the kernel ended it: then its log holds
    # the stacks of where it was stuck (and the summary command below restores the bag's metadata).
    assert (run.run_dir / 'bag' / 'metadata.yaml').is_file() or 'Thread 0x' in logs['record'], logs['record']
    assert 'slot 50/' in (run.run_dir / 'logs' / 'sim_node.log').read_text()
    # What run did not get to write, the summary of the bag, comes from one command.
    result = subprocess.run(
        [sys.executable, '-m', 'isac_bringup.summary', str(run.run_dir)], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert json.loads((run.run_dir / 'summary.json').read_text())['slots'] >= 50


STUCK_ORPHAN = """
import sys, threading, time
from isac_ros.ros_params import watch_supervisor
stop = threading.Event()
watch_supervisor(sys.argv[1], stop)
print('stuck', flush=True)
time.sleep(120)  # a main loop that never reads the stop flag again
"""


def test_an_orphan_whose_loop_is_stuck_is_ended_by_the_kernel_and_says_where(tmp_path):
    """The last line behind a child that outlives its supervisor: its main thread never reads the
    stop flag, yet it ends within ORPHAN_EXIT_S, by SIGALRM, its stacks in its log."""
    from isac_ros.ros_params import ORPHAN_EXIT_S

    started = time.monotonic()
    # Its parent (this test) is not the supervisor it is told of: an orphan from its first moment.
    result = subprocess.run(
        [sys.executable, '-c', STUCK_ORPHAN, str(os.getpid() + 10**6)],
        capture_output=True,
        text=True,
        timeout=ORPHAN_EXIT_S + 60,
    )
    took = time.monotonic() - started
    assert result.returncode == -signal.SIGALRM, (result.returncode, result.stderr)
    assert took >= ORPHAN_EXIT_S - 1, took  # it had its time to stop cleanly first
    assert 'is gone: stopping' in result.stderr and 'in <module>' in result.stderr, result.stderr


@pytest.mark.slow
def test_a_second_run_on_the_same_names_is_refused(tmp_path):
    first = RunProcess(tmp_path / 'first', '--slots', '150', '--realtime')  # 15 s
    try:
        first.wait_for('sim: slot 50/')
        second = RunProcess(tmp_path / 'second', '--slots', str(SLOTS))
        assert second.finish() == 2, second.output
        assert 'already run on ROS_DOMAIN_ID' in second.output and '--namespace' in second.output
        # Refused before its start, or at configure when discovery was slow: either way nothing of the
        # other graph's flight is summarised as its own.
        assert not list((tmp_path / 'second').glob('*/summary.json')), second.output
    finally:
        status = first.finish()
    assert status == 0, first.output
    summary = json.loads((first.run_dir / 'summary.json').read_text())
    # Undisturbed by the refused one (in real time a late waypoint is the machine's load, counted apart).
    assert summary['restarts'] == [] and summary['simulator_counted']['conflicting_waypoints'] == 0
    assert summary['simulator_counted']['slots_flown'] == 150


@pytest.mark.slow
def test_a_node_alive_but_silent_is_killed_and_restarted(tmp_path):
    """Two nodes that live on but do nothing, one after the other in one run: the planner finalized
    by a lifecycle shutdown from outside (alive, no waypoint ever again), then sensing stopped for
    good (SIGSTOP, never continued). After --stall-restart-slots of silence sim_node declares each
    stalled, run kills it by PID and starts it again, and the flight goes on."""
    from isac_bringup.lifecycle import LifecycleDriver

    slots = 400
    outsider = LifecycleDriver(name='outsider')  # discovered by slot 0 (sim_node waits for the graph)
    try:
        run = RunProcess(tmp_path, '--slots', str(slots), '--lockstep-timeout-s', '1', '--stall-restart-slots', '30')
        run.wait_for(f'sim: slot {STALL_AT}/')
        outsider.change('planner_node', 'shutdown')  # raises unless it took
    finally:
        outsider.close()
    run.wait_for('run: planner_node configured and active again')
    run.wait_for('sim: slot 250/')
    pid = child_pids(run.proc.pid)['sensing_node']
    os.kill(pid, signal.SIGSTOP)
    try:
        status = run.finish()
    finally:
        if alive(pid):  # the test failed before run ended it: never leave a stopped process
            os.kill(pid, signal.SIGKILL)
    assert status == 0, run.output
    # A finalized node may also exit by itself (status 1), a plain restart then; sensing, stopped, cannot.
    assert 'run: sensing_node stalled (sensing_node has sent no status for 31 slots' in run.output, run.output
    summary = check_flight(run.run_dir, slots, bag_by_slot(run.run_dir / 'bag'))
    # One restart each, in that order; under load a restart slower than --stall-restart-slots to
    # send its first status is declared again and restarted once more (as the rule says).
    restarts = summary['restarts']
    planner = [r for r in restarts if r['node'] == 'planner_node']
    sensing = [r for r in restarts if r['node'] == 'sensing_node']
    assert planner and sensing and len(planner) + len(sensing) == len(restarts), restarts
    assert restarts[0]['node'] == 'planner_node' and restarts.index(sensing[0]) > 0, restarts
    assert sensing[0]['stalled'] and sensing[0]['exit_code'] == -signal.SIGKILL
    assert planner[-1]['back_at_slot'] is not None and sensing[-1]['back_at_slot'] is not None
    # Declared again while its restart came up (run leaves that one be): at least once each.
    assert summary['simulator_counted']['stall_declarations'] >= 1


@pytest.mark.slow
def test_two_runs_started_together_on_the_same_names_do_not_both_fly(tmp_path):
    """Started at once, neither sees the other before it starts its nodes: then the simulators
    see every name twice and neither flies (or one saw the other first and refused). Never do both
    fly, taking each other's inputs."""
    runs = [RunProcess(tmp_path / name, '--slots', str(SLOTS)) for name in ('a', 'b')]
    statuses = [run.finish() for run in runs]
    assert statuses.count(0) <= 1, [run.output for run in runs]
    for run, status in zip(runs, statuses):
        if status != 0:
            assert any(text in run.output for text in ('run twice in namespace /', 'already run on ROS_DOMAIN_ID')), (
                run.output
            )


def _forge_clock(for_s: float) -> int:
    """Ticks from a second writer on /clock, 100 a second: a ramp far ahead in steps of 9 slots
    (each inside the inbox's window), and an old time over and over."""
    from builtin_interfaces.msg import Time
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock

    clock_qos = qos_of(topics.CLOCK)  # as the simulator's, but deep: a forger sends every tick it makes
    deep = QoSProfile(
        history=clock_qos.history, depth=100, reliability=clock_qos.reliability, durability=clock_qos.durability
    )

    def ticks(step: int) -> list:
        return [Clock(clock=Time(sec=slot // 10, nanosec=(slot % 10) * 100_000_000)) for slot in (10_009 + 9 * step, 5)]

    return _forge(Clock, topics.CLOCK.name, deep, ticks, for_s, 0.01)


@pytest.mark.slow
def test_forged_clock_ticks_hold_no_node(tmp_path):
    """While someone sends forged ticks on /clock (a ramp from far ahead, and an old time again and
    again), every slot is still flown, the flight ends, and each forged tick is counted; no node's
    clock is held after the forger stops."""
    # 1200 slots: the 2 s of forgery from slot 100 end by slot 700 even at 300 slots/s, and at the
    # 60 slots/s of a loaded machine the flight still goes on long after them.
    slots = 1200
    run = RunProcess(tmp_path, '--slots', str(slots))
    run.wait_for(f'sim: slot {STALL_AT}/')
    sent = _forge_clock(2.0)
    assert run.finish() == 0, run.output
    summary = check_flight(run.run_dir, slots, bag_by_slot(run.run_dir / 'bag'))
    counters = summary['late_or_dropped']
    assert sent > 100
    # Counted where they came: in two of three tries on this machine sensing_node heard none of them
    # (why is not known yet), the tracker and the planner over a hundred each.
    assert sum(counters[f'{node}.stale_clock'] + counters[f'{node}.clock_unwitnessed'] for node in topics.ONBOARD) > 0
    assert summary['slots_without_waypoint'] == 0, counters  # every slot planned, through the forgery


# The topics every slot of this flight has a message on (the contract's, in the paper's mode).
EVERY_SLOT = [t.resolved() for t in topics.EVERY_SLOT if t not in topics.unused_under('measurement')]


def _stop_the_recorder_over_the_end(tmp_path, after_done_s: float) -> tuple[RunProcess, int]:
    """SIGSTOP the recorder at slot 200 of 300 (lockstep does not wait for it: the flight ends while
    it is stopped), SIGCONT it ``after_done_s`` after the simulator's last slot, at least 3 s after
    the stop; returns the run and its status."""
    run = RunProcess(tmp_path, '--slots', str(SLOTS))
    run.wait_for('sim: slot 200/')
    pid = child_pids(run.proc.pid)['record']
    os.kill(pid, signal.SIGSTOP)
    stopped = time.monotonic()
    try:
        run.wait_for('sim: done:')
        time.sleep(max(after_done_s, stopped + 3.0 - time.monotonic()))
    finally:
        os.kill(pid, signal.SIGCONT)
    return run, run.finish()


@pytest.mark.slow
def test_a_recorder_stopped_over_the_end_of_a_run_loses_nothing_it_could_get_back(tmp_path):
    """The nodes stop 0.5 s after the last slot and wait for the recorder's acknowledgements; it
    comes back 2.5 s after the last slot, seconds behind. It must get every slot of every per-slot
    topic: only /clock (depth 1: each tick overwrites the last) may lose messages, counted. With a
    2 s wait for acknowledgements the bag lacked the last ~90 slots of every topic, uncounted."""
    run, status = _stop_the_recorder_over_the_end(tmp_path, 2.5)
    assert status == 0, run.output
    by_slot = bag_by_slot(run.run_dir / 'bag')
    present = [t for t in EVERY_SLOT if t in by_slot]
    assert {'/isac/uav/pose', '/isac/bob/state', '/isac/uav/waypoint'} <= set(present), sorted(by_slot)
    first = {t: min(by_slot[t]) for t in present}
    missing = {t: [n for n in range(first[t], SLOTS) if n not in by_slot[t]] for t in present}
    summary = json.loads((run.run_dir / 'summary.json').read_text())
    assert set(summary['recording_lost']) <= {'/clock'}, summary['recording_lost']
    # Every topic the recorder acknowledged in time is whole. One it did not (on a loaded machine the
    # recorder takes its 100 slots of backlog back more slowly than the nodes' 6 s wait: seen
    # 2026-12-22 with a mutation run and three test workers on the two cores, and once beside a
    # mutation run alone) lost its end, and that loss is named by the writer and counted in the
    # summary slot by slot, never silent (the sibling test below holds those counts to rosbags').
    unacknowledged = {t for t in summary['unacknowledged_at_exit'] if t != '/clock'}
    whole = [t for t in present if t not in unacknowledged]
    assert {'/isac/uav/pose', '/isac/uav/waypoint'} & set(whole), (unacknowledged, sorted(by_slot))
    assert not any(missing[t] for t in whole), {t: (len(missing[t]), missing[t][:5]) for t in whole if missing[t]}
    for topic in present:
        if missing[topic]:
            assert summary['missing_from_bag'][topic]['slots'] == len(missing[topic]), (
                topic,
                summary['missing_from_bag'],
            )
    assert set(summary['missing_from_bag']) <= unacknowledged, (summary['missing_from_bag'], unacknowledged)


@pytest.mark.slow
def test_a_recorder_stopped_past_the_acknowledgement_wait_is_said(tmp_path):
    """Stopped until every node has given up waiting for it (ACK_WAIT_S): what the bag then lacks
    is not lost without a word. The run warns, naming the nodes and topics, and summary.json holds them."""
    from isac_ros.ros_params import ACK_WAIT_S

    run, status = _stop_the_recorder_over_the_end(tmp_path, 0.5 + ACK_WAIT_S + 2.0)
    assert status == 0, run.output
    summary = json.loads((run.run_dir / 'summary.json').read_text())
    unacknowledged = summary['unacknowledged_at_exit']
    assert 'sim_node' in unacknowledged.get('/isac/uav/pose', []), run.output
    assert 'tracker_node' in unacknowledged.get('/isac/bob/state', []), run.output
    assert 'stopped before every reader acknowledged what they sent on' in run.output
    # What it says is so: the bag lacks the end of the flight.
    assert max(bag_by_slot(run.run_dir / 'bag')['/isac/uav/pose']) < SLOTS - 1
    # And it is counted, slot by slot: what rosbags (a reader of its own) finds missing of each
    # topic of every slot is what summary.json and run's warning say the bag lacks.
    from rosbags.highlevel import AnyReader

    held: dict[str, set[int]] = {}
    with AnyReader([run.run_dir / 'bag']) as reader:
        for conn, _, raw in reader.messages([c for c in reader.connections if c.topic in EVERY_SLOT]):
            stamp = reader.deserialize(raw, conn.msgtype).header.stamp
            held.setdefault(conn.topic, set()).add(round((stamp.sec + stamp.nanosec * 1e-9) / DT))
    lacking = {t: [n for n in range(min(slots), SLOTS) if n not in slots] for t, slots in held.items()}
    for topic in ('/isac/uav/pose', '/isac/bob/state'):
        assert lacking[topic], (topic, sorted(held[topic])[-5:])
    found = summary['missing_from_bag']
    assert {t for t, slots in lacking.items() if slots} == {t for t in found if not t.startswith('/diagnostics')}
    for topic, slots in lacking.items():
        if slots:
            assert found[topic]['slots'] == len(slots), (topic, found[topic], slots[:5])
            assert [n for a, b in found[topic]['spans'] for n in range(a, b + 1)] == slots, topic
    assert 'warning: the bag lacks ' in run.output
    assert f'/isac/uav/pose: {len(lacking["/isac/uav/pose"])} slots (' in run.output, run.output[-2000:]
