"""sim_node's pacing, against real rclpy nodes that stand in for the onboard graph by name."""

from __future__ import annotations

import contextlib
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.parameter import Parameter

from isac_common.params import ParameterError
from isac_common import topics
from isac_ros.qos import publisher, qos_of, subscription
from isac_ros.ros_convert import diagnostics_msg, pose_msg
from isac_sim.sim_node import SimNode
from rosutil import make_executor, ros_context, spin_until
from test_graph import short_scenario

pytestmark = pytest.mark.ros


def silent_graph(ctx):
    """sensing_node, tracker_node and planner_node with the contract's endpoints (but /clock and
    /diagnostics), publishing nothing: sim_node sees its graph complete, and no waypoint ever comes
    unless the test sends one."""
    nodes = {name: Node(name, context=ctx) for name in topics.ONBOARD}
    poses = {name: [] for name in nodes}
    writers = {}
    for name, node in nodes.items():
        published, subscribed = topics.endpoints(name)
        for topic in subscribed:
            if topic not in (topics.CLOCK, topics.DIAGNOSTICS):
                subscription(node, topic, poses[name].append if topic is topics.UAV_POSE else (lambda m: None))
        for topic in published:
            if topic is not topics.DIAGNOSTICS:
                writers[topic.name] = publisher(node, topic)
    return nodes, poses['planner_node'], writers[topics.WAYPOINT.name]


def sim(ctx, path, **params):
    overrides = [Parameter('scenario_file', value=str(path)), Parameter('start_delay_s', value=0.0)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return SimNode(context=ctx, parameter_overrides=overrides)


@contextlib.contextmanager
def sim_in_silent_graph(path, **params):
    """(sim_node, the poses the planner stand-in hears, a waypoint publisher, the executor)."""
    with ros_context() as ctx:
        node = sim(ctx, path, **params)
        nodes, poses, waypoint = silent_graph(ctx)
        executor = make_executor(ctx, node, *nodes.values())
        try:
            yield node, poses, waypoint, executor
        finally:
            executor.shutdown()
            for n in [node, *nodes.values()]:
                n.destroy_node()


def test_real_time_counts_late_slots_and_holds_the_uav_on_its_last_waypoint(tmp_path):
    with sim_in_silent_graph(short_scenario(tmp_path, 6), lockstep=0, start_delay_s=1.0) as (
        node,
        poses,
        waypoint,
        executor,
    ):
        start = node.world.uav_xy.copy()  # where the scenario puts the UAV for slot 0
        # The waypoint for slot 1 (the only one that comes) is sent before slot 0 begins, not after
        # pose 0 arrives: then it would have to come back within slot 0's 0.1 s of wall time, which a
        # loaded machine does not give (CI10). The simulator keeps a waypoint for a slot ahead. The
        # wait on the writer's match needs no spinning, so the simulator cannot have started.
        deadline = time.monotonic() + 30.0
        while waypoint.get_subscription_count() < 1:
            assert time.monotonic() < deadline, 'the simulator never matched the waypoint writer'
            time.sleep(0.01)
        assert not node.started
        waypoint.publish(pose_msg(start + [3.0, 4.0], 50.0, 1, 0.1))
        spin_until(executor, lambda: node.finished and len(poses) >= 6)
        xy = np.array([[p.pose.position.x, p.pose.position.y] for p in poses])
        late = node.late_slots
    np.testing.assert_allclose(xy[1], start + [3.0, 4.0])
    np.testing.assert_array_equal(xy[2:], np.repeat(xy[1:2], 4, axis=0))  # no waypoint: it stays
    assert late == 4  # slots 2 to 5 had no waypoint in time; none is counted past the last slot


def test_lockstep_goes_degraded_after_one_timeout_instead_of_waiting_on_every_slot(tmp_path):
    with sim_in_silent_graph(short_scenario(tmp_path, 3), lockstep_timeout_s=0.2) as (node, _, _, executor):
        spin_until(executor, lambda: node.finished)
        timeouts, degraded = node.timeouts, node.degraded_slots
    assert timeouts == 1  # once, for slot 1; then a slot every dt, no waypoint awaited
    assert degraded == 3  # slots 1 and 2 and the end of slot 2, each held


def diagnostics(name, slot, level=DiagnosticStatus.OK):
    return diagnostics_msg(name, slot, 0.1, {'slot': slot}, level)


@contextlib.contextmanager
def degraded_sim(path):
    """sim_node gone degraded in a silent graph (its first waypoint never came), and ``answer``:
    the onboard nodes' statuses for the current slot (the planner's a slot ahead) stamped by
    ``stamp(slot, lead)`` at ``planner_level``, and the planner's waypoint; it returns the slot."""
    with ros_context() as ctx:
        node = sim(ctx, path, lockstep_timeout_s=1.0)
        nodes, poses, waypoint = silent_graph(ctx)
        diag = nodes['planner_node'].create_publisher(DiagnosticArray, '/diagnostics', qos_of(topics.DIAGNOSTICS))
        executor = make_executor(ctx, node, *nodes.values())

        def answer(stamp=lambda n, lead: n + lead, planner_level=DiagnosticStatus.OK) -> int:
            n = node.world.slot
            for name, lead in (('sensing_node', 0), ('tracker_node', 0), ('planner_node', 1)):
                diag.publish(
                    diagnostics(name, stamp(n, lead), planner_level if name == 'planner_node' else DiagnosticStatus.OK)
                )
            xy = np.array([poses[-1].pose.position.x, poses[-1].pose.position.y])
            waypoint.publish(pose_msg(xy, 50.0, n + 1, 0.1))
            return n

        try:
            spin_until(executor, lambda: node.degraded_reason is not None)
            yield node, answer, executor
        finally:
            executor.shutdown()
            for n in [node, *nodes.values()]:
                n.destroy_node()


def test_degraded_lockstep_resumes_once_every_node_reports_without_error(tmp_path):
    with degraded_sim(short_scenario(tmp_path, 400)) as (node, answer, executor):
        assert 'no waypoint for slot 1' in node.degraded_reason
        # A planner in ERROR (its failsafe holding) is not back: the run stays degraded.
        for _ in range(5):
            n = answer(planner_level=DiagnosticStatus.ERROR)
            spin_until(executor, lambda: node.world.slot > n)
        assert node.degraded_reason is not None
        degraded = node.degraded_slots
        # Degraded slots go on every 0.1 s of wall time: under load one may come before the answer
        # to it is taken (a 4-worker suite, 2026-12-18), and the answer is then for a slot gone by.
        # Each such miss is one degraded slot; the answer that is in time ends it, uncounted.
        missed = 0
        while True:
            n = answer()
            spin_until(executor, lambda: node.world.slot > n)
            if node.degraded_reason is None or missed == 20:
                break
            missed += 1
        assert node.degraded_reason is None and node.degraded_slots == degraded + missed
        for _ in range(5):  # lockstep again: each waypoint moves the simulator on at once
            n = answer()
            spin_until(executor, lambda: node.world.slot > n)
        assert node.degraded_reason is None and node.timeouts == 1


def test_bad_scenario_file_is_refused_by_name(tmp_path):
    with ros_context() as ctx:
        with pytest.raises(ParameterError, match='does not exist'):
            sim(ctx, tmp_path / 'missing.yaml')
        bad = tmp_path / 'bad.yaml'
        bad.write_text('run: {slots: -1}\n')
        with pytest.raises(ParameterError, match="'slots' = -1"):
            sim(ctx, bad)
        long = tmp_path / 'long.yaml'
        long.write_text('run: {slots: 10000000}\n')  # a batch run may be this long; the graph may not
        with pytest.raises(ParameterError, match='run.slots = 10000000: a run of the node graph flies at most 49999'):
            sim(ctx, long)


def test_malformed_diagnostics_are_counted_and_the_loop_goes_on(tmp_path):
    from rclpy.serialization import serialize_message

    whole = serialize_message(diagnostics('planner_node', 1))
    with sim_in_silent_graph(short_scenario(tmp_path, 3), lockstep_timeout_s=0.2) as (node, _, _, executor):
        hostile = Node('hostile', context=node.context)
        diag = hostile.create_publisher(DiagnosticArray, '/diagnostics', qos_of(topics.DIAGNOSTICS))
        spin_until(executor, lambda: diag.get_subscription_count() > 0)
        # Raw CDR from outside: cut short, the encapsulation header only, and a frame_id whose
        # length (the 4 bytes after the stamp) runs far beyond the message.
        for data in (whole[: len(whole) // 2], whole[:4], whole[:12] + b'\xff\xff\xff\x7f' + whole[16:]):
            diag.publish(data)
        spin_until(executor, lambda: node.malformed_diagnostics >= 3 and node.finished)
        assert node.malformed_diagnostics == 3
        hostile.destroy_node()


def test_malformed_waypoints_are_counted_and_a_whole_one_is_still_flown(tmp_path):
    """Waypoints are read raw (isac_common.cdr.pose_stamped_xy): bytes that are no PoseStamped are
    counted and dropped; the lockstep loop then goes on with the next whole waypoint."""
    from rclpy.serialization import serialize_message

    with sim_in_silent_graph(short_scenario(tmp_path, 3), lockstep_timeout_s=30.0) as (node, poses, _, executor):
        hostile = Node('hostile', context=node.context)
        writer = hostile.create_publisher(PoseStamped, topics.WAYPOINT.name, qos_of(topics.WAYPOINT))
        spin_until(executor, lambda: writer.get_subscription_count() > 0 and node.started)
        whole = serialize_message(pose_msg([510.0, 480.0], 100.0, 1, 0.1))
        for data in (whole[: len(whole) - 1], whole[:4], whole[:12] + b'\xff\xff\xff\x7f' + whole[16:]):
            writer.publish(data)
        spin_until(executor, lambda: node.malformed_waypoints >= 3)
        assert node.world.slot == 0  # none of them advanced the loop
        writer.publish(whole)
        spin_until(executor, lambda: node.world.slot == 1)
        assert node.malformed_waypoints == 3
        hostile.destroy_node()


def test_a_status_stamped_ahead_of_the_simulator_is_no_heartbeat(tmp_path):
    """A forged OK status for every onboard node, stamped far ahead, does not end a degraded run;
    it is counted. Statuses for the slot being flown do."""
    with degraded_sim(short_scenario(tmp_path, 400)) as (node, answer, executor):
        for _ in range(3):
            n = answer(stamp=lambda n, lead: 1_000_000)
            spin_until(executor, lambda: node.world.slot > n)
        assert node.degraded_reason is not None and node.implausible_statuses >= 3 * 3
        # One slot further than the node can have done is refused as well.
        n = answer(stamp=lambda n, lead: n + lead + 1)
        spin_until(executor, lambda: node.world.slot > n)
        assert node.degraded_reason is not None
        n = answer()
        spin_until(executor, lambda: node.world.slot > n)
        assert node.degraded_reason is None


def test_an_array_of_too_many_statuses_is_refused_unread(tmp_path):
    many = DiagnosticArray()
    many.status = [DiagnosticStatus(name='tracker_node', level=DiagnosticStatus.OK) for _ in range(9)]
    with sim_in_silent_graph(short_scenario(tmp_path, 3), lockstep_timeout_s=0.2) as (node, _, _, executor):
        hostile = Node('hostile', context=node.context)
        diag = hostile.create_publisher(DiagnosticArray, '/diagnostics', qos_of(topics.DIAGNOSTICS))
        spin_until(executor, lambda: diag.get_subscription_count() > 0)
        diag.publish(many)
        spin_until(executor, lambda: node.malformed_diagnostics >= 1 and node.finished)
        assert node.malformed_diagnostics == 1 and 'tracker_node' not in node.reported
        hostile.destroy_node()


def test_a_second_waypoint_for_a_slot_does_not_replace_the_first(tmp_path):
    with sim_in_silent_graph(short_scenario(tmp_path, 3), lockstep_timeout_s=30.0) as (node, poses, _, executor):
        hostile = Node('hostile', context=node.context)
        writer = hostile.create_publisher(PoseStamped, topics.WAYPOINT.name, qos_of(topics.WAYPOINT))
        spin_until(executor, lambda: writer.get_subscription_count() > 0 and node.started)
        # Slot 2 is ahead of the slot the loop waits for (1): held, not flown yet.
        writer.publish(pose_msg([510.0, 480.0], 50.0, 2, 0.1))
        writer.publish(pose_msg([510.0, 480.0], 50.0, 2, 0.1))  # a repeat: no conflict
        writer.publish(pose_msg([900.0, 900.0], 50.0, 2, 0.1))
        spin_until(executor, lambda: node.conflicting_waypoints >= 1)
        assert node.world.slot == 0
        assert node.conflicting_waypoints == 1 and node.waypoints[2].tolist() == [510.0, 480.0]
        hostile.destroy_node()


def test_a_second_graph_of_the_same_names_stops_the_simulator_before_slot_0(tmp_path):
    with sim_in_silent_graph(short_scenario(tmp_path, 3), lockstep_timeout_s=30.0) as (node, _, _, executor):
        twin = Node('tracker_node', context=node.context)  # another graph's tracker, same namespace
        try:
            with pytest.raises(ParameterError, match=r'tracker_node run twice in namespace / .*--namespace'):
                spin_until(executor, lambda: node.started)
            assert not node.started
        finally:
            twin.destroy_node()


def test_the_simulator_counts_under_the_names_the_summary_reports(tmp_path):
    from isac_common import counters

    with ros_context() as ctx:
        node = sim(ctx, short_scenario(tmp_path, 3))
        try:
            names = set(node.counters())
        finally:
            node.destroy_node()
    assert names - {'slots_flown'} == set(counters.SIM)


def test_slot_0_waits_for_the_recorders_ok_and_no_other_status_starts_it(tmp_path):
    """With recorder_wait_s the flight starts only once the recorder says it has matched every
    writer (its OK status, as record sends it): a node killed early then cannot take messages the
    bag never had with it. A WARN from the recorder, or an OK from another UAV's recorder, is not it."""
    from isac_bringup.record import MATCHED_TEXT

    with sim_in_silent_graph(short_scenario(tmp_path, 3), recorder_wait_s=120.0, lockstep_timeout_s=0.2) as (
        node,
        poses,
        _,
        executor,
    ):
        status = publisher(node, topics.DIAGNOSTICS)
        not_it = [('recorder', DiagnosticStatus.WARN), ('uav2/recorder', DiagnosticStatus.OK)]
        for name, level in not_it:
            status.publish(diagnostics_msg(name, 0, 0.1, {}, level, MATCHED_TEXT))
        spin_until(executor, lambda: node.ready_since is not None)  # the graph is ready (however slowly)
        end = time.monotonic() + 2.0  # and past its 0.5 s settling: only the recorder is awaited
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        assert not node.started and not poses
        status.publish(diagnostics_msg('recorder', 0, 0.1, {}, DiagnosticStatus.OK, MATCHED_TEXT))
        spin_until(executor, lambda: node.finished)
    assert node.recorder_matched
