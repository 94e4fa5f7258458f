"""planner_node in-process over rmw_fastrtps, and its installed entry point as a process."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.parameter import Parameter

from conftest import INSTALL
from isac_planner.planner_node import PlannerNode
from isac_planner.sca import ScaPlanner
from isac_common.params import PlannerParams, SystemParams
from isac_ros.qos import LATCHED_QOS
from isac_ros.ros_convert import odometry_msg, pose_msg
from rosutil import Probe, make_executor, ros_context, spin_until

pytestmark = pytest.mark.ros

SYSTEM = SystemParams()
DT = SYSTEM.slot_s


def eve_path_msg(slots=200, start=(700.0, 300.0), velocity=(-5.0, 2.0)):
    msg = Path()
    msg.header.frame_id = 'map'
    for n in range(slots):
        msg.poses.append(pose_msg(np.array(start) + n * DT * np.array(velocity), 0.0, n, DT))
    return msg


def eve_at(slot, start=(700.0, 300.0), velocity=(-5.0, 2.0)):
    return np.array(start) + slot * DT * np.array(velocity)


class Harness:
    def __init__(self, ctx, overrides=(), with_eve=True):
        self.node = PlannerNode(context=ctx, autostart=True, parameter_overrides=list(overrides))
        self.probe = Probe(ctx, {'/isac/uav/waypoint': PoseStamped, '/diagnostics': DiagnosticArray})
        self.probe.publisher('/isac/bob/predicted', PoseStamped)
        self.probe.publisher('/isac/uav/pose', PoseStamped)
        self.eve_pub = self.probe.publisher('/isac/eve/path', Path, LATCHED_QOS)
        self.executor = make_executor(ctx, self.node, self.probe)
        self.probe.wait_for_subscribers(self.executor, ['/isac/bob/predicted', '/isac/uav/pose'])
        spin_until(self.executor, lambda: self.probe.count_publishers('/isac/uav/waypoint') > 0)
        if with_eve:
            self.eve_pub.publish(eve_path_msg())
            spin_until(self.executor, lambda: self.node.eve_path is not None)

    def slot(self, n, uav_xy, bob_xy):
        """Sends q[n] and b[n+1|n]; returns the waypoint q[n+1]."""
        before = len(self.probe.received['/isac/uav/waypoint'])
        self.probe.publisher('/isac/bob/predicted', PoseStamped).publish(pose_msg(bob_xy, 0.0, n + 1, DT))
        self.probe.publisher('/isac/uav/pose', PoseStamped).publish(pose_msg(uav_xy, SYSTEM.altitude_m, n, DT))
        spin_until(self.executor, lambda: len(self.probe.received['/isac/uav/waypoint']) > before)
        msg = self.probe.received['/isac/uav/waypoint'][-1]
        assert msg.header.stamp.sec * 10 + round(msg.header.stamp.nanosec / 1e8) == n + 1
        assert msg.pose.position.z == SYSTEM.altitude_m and msg.header.frame_id == 'map'
        return np.array([msg.pose.position.x, msg.pose.position.y])

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.probe.destroy_node()


def test_waypoints_equal_the_core_and_alpha_changes_take_effect_next_slot():
    core = ScaPlanner(SYSTEM, PlannerParams())
    with ros_context() as ctx:
        h = Harness(ctx)
        uav = np.array([500.0, 420.0])
        for n in range(5):
            bob = np.array([380.0 + n, 500.0 + n])
            got = h.slot(n, uav, bob)
            want = core.plan(uav, bob, eve_at(n + 1), alpha=0.5).uav_xy
            np.testing.assert_array_equal(got, want)
            uav = got
        result = h.node.set_parameters([Parameter('alpha', value=1.0)])
        assert result[0].successful
        got = h.slot(5, uav, np.array([900.0, 900.0]))
        np.testing.assert_allclose(
            got, uav + 5.0 * (np.array([900.0, 900.0]) - uav) / np.linalg.norm([900.0, 900.0] - uav), atol=1e-6
        )
        refused = h.node.set_parameters([Parameter('alpha', value=1.5)])
        assert not refused[0].successful and 'alpha' in refused[0].reason and '1.5' in refused[0].reason
        assert h.node.params.alpha == 1.0
        diag = h.probe.received['/diagnostics'][-1].status[0]
        keys = {kv.key for kv in diag.values}
        assert {
            'solve_time_s',
            'iterations',
            'status',
            'predicted_rate_bob_bps',
            'predicted_rate_eve_bps',
            'predicted_secrecy_bps',
        } <= keys
        h.close()


def test_nan_prediction_holds_position_and_is_counted():
    with ros_context() as ctx:
        h = Harness(ctx)
        got = h.slot(0, np.array([500.0, 500.0]), np.array([math.nan, 10.0]))
        np.testing.assert_array_equal(got, [500.0, 500.0])
        assert h.node.bad_input['prediction_not_finite'] == 1
        h.close()


def test_prediction_outside_the_area_is_clipped_and_counted():
    with ros_context() as ctx:
        h = Harness(ctx, overrides=[Parameter('alpha', value=1.0)])
        got = h.slot(0, np.array([998.0, 500.0]), np.array([1300.0, 500.0]))
        # Bob clipped onto the border at (1000, 500): the objective is flat there, and the interior
        # point method stops a fraction of a millimetre inside the bound.
        np.testing.assert_allclose(got, [1000.0, 500.0], atol=1e-3)
        assert h.node.bad_input['prediction_outside_area'] == 1
        h.close()


def test_missing_eve_path_holds_position_and_is_counted():
    with ros_context() as ctx:
        h = Harness(ctx, with_eve=False)
        got = h.slot(0, np.array([1010.0, 500.0]), np.array([300.0, 300.0]))
        np.testing.assert_array_equal(got, [1000.0, 500.0])  # held, and inside the area
        assert h.node.bad_input['eve_path_missing'] == 1
        h.close()


def test_stale_eve_path_uses_her_last_position_and_is_counted():
    with ros_context() as ctx:
        h = Harness(ctx)
        got = h.slot(400, np.array([500.0, 500.0]), np.array([520.0, 500.0]))
        assert h.node.bad_input['eve_path_stale'] == 1
        want = (
            ScaPlanner(SYSTEM, PlannerParams())
            .plan(np.array([500.0, 500.0]), np.array([520.0, 500.0]), eve_at(199))
            .uav_xy
        )
        np.testing.assert_array_equal(got, want)
        h.close()


def test_nan_uav_pose_holds_the_last_known_pose_and_is_counted():
    with ros_context() as ctx:
        h = Harness(ctx)
        h.slot(0, np.array([500.0, 500.0]), np.array([300.0, 300.0]))
        got = h.slot(1, np.array([math.nan, 500.0]), np.array([300.0, 300.0]))
        assert h.node.bad_input['pose_not_finite'] == 1
        assert np.all(np.isfinite(got)) and np.linalg.norm(got - [500.0, 500.0]) <= SYSTEM.step_m + 1e-9
        h.close()


def test_eve_path_without_a_finite_position_is_refused_and_counted():
    with ros_context() as ctx:
        h = Harness(ctx, with_eve=False)
        bad = eve_path_msg(slots=3)
        for pose in bad.poses:
            pose.pose.position.x = math.nan
        h.eve_pub.publish(bad)
        spin_until(h.executor, lambda: h.node.bad_input['eve_path_invalid'] == 1)
        got = h.slot(0, np.array([500.0, 500.0]), np.array([300.0, 300.0]))
        np.testing.assert_array_equal(got, [500.0, 500.0])  # still no Eve path: it holds
        h.close()


def test_pose_jump_is_counted_and_waypoint_stays_feasible():
    with ros_context() as ctx:
        h = Harness(ctx)
        h.slot(0, np.array([500.0, 500.0]), np.array([300.0, 300.0]))
        got = h.slot(1, np.array([560.0, 500.0]), np.array([300.0, 300.0]))
        assert h.node.bad_input['pose_jump'] == 1
        assert np.linalg.norm(got - [560.0, 500.0]) <= SYSTEM.step_m + 1e-9
        h.close()


@pytest.mark.process
def test_invalid_parameter_stops_the_installed_entry_point_with_its_name():
    exe = INSTALL / 'isac_planner' / 'lib' / 'isac_planner' / 'planner_node'
    result = subprocess.run(
        [str(exe), '--ros-args', '-p', 'autostart:=1', '-p', 'v_max_mps:=-3.0'],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert "parameter 'v_max_mps' = -3" in result.stderr


@pytest.mark.process
def test_installed_entry_point_plans_and_exits_cleanly_on_sigint():
    exe = INSTALL / 'isac_planner' / 'lib' / 'isac_planner' / 'planner_node'
    proc = subprocess.Popen(
        [str(exe), '--ros-args', '-p', 'autostart:=1'],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=os.environ,
    )
    try:
        with ros_context() as ctx:
            probe = Probe(ctx, {'/isac/uav/waypoint': PoseStamped})
            pred = probe.publisher('/isac/bob/predicted', PoseStamped)
            pose = probe.publisher('/isac/uav/pose', PoseStamped)
            eve = probe.publisher('/isac/eve/path', Path, LATCHED_QOS)
            executor = make_executor(ctx, probe)
            eve.publish(eve_path_msg())
            probe.wait_for_subscribers(executor, ['/isac/bob/predicted', '/isac/uav/pose', '/isac/eve/path'])
            spin_until(executor, lambda: probe.count_publishers('/isac/uav/waypoint') > 0)

            # The latched path may reach the node a moment after the subscription matched: resend until planned.
            def planned():
                if not probe.received['/isac/uav/waypoint']:
                    pred.publish(pose_msg([520.0, 500.0], 0.0, 1, DT))
                    pose.publish(pose_msg([500.0, 500.0], SYSTEM.altitude_m, 0, DT))
                    executor.spin_once(timeout_sec=0.2)
                return bool(probe.received['/isac/uav/waypoint'])

            spin_until(executor, planned)
            wp = probe.received['/isac/uav/waypoint'][0]
            assert np.hypot(wp.pose.position.x - 500.0, wp.pose.position.y - 500.0) <= SYSTEM.step_m + 1e-9
            # SIGUSR1 (what run sends a node that does not stop in time, before it kills it): every
            # thread's stack on stderr, and the node goes on.
            proc.send_signal(signal.SIGUSR1)
            time.sleep(1.0)
            assert proc.poll() is None
            executor.shutdown()
            probe.destroy_node()
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert 'Traceback' not in err
    assert 'most recent call first' in err and 'ros_params.py' in err  # faulthandler's dump of the spin loop


def test_an_integer_for_a_floating_point_parameter_is_taken_as_ros2_param_set_sends_it():
    with ros_context() as ctx:
        h = Harness(ctx, overrides=[Parameter('alpha', value=1)])  # -p alpha:=1 at start
        assert h.node.params.alpha == 1.0 and isinstance(h.node.params.alpha, float)
        result = h.node.set_parameters([Parameter('alpha', value=0)])  # ros2 param set /planner_node alpha 0
        assert result[0].successful and h.node.params.alpha == 0.0
        for bad, text in (
            (Parameter('alpha', value=2), 'alpha out of range Min: 0.0, Max: 1.0, value: 2.0'),
            (Parameter('alpha', value='high'), 'STRING'),
            (Parameter('alpha', value=True), 'BOOL'),
        ):
            refused = h.node.set_parameters([bad])[0]
            assert not refused.successful and text in refused.reason, refused.reason
            # A refusal leaves the parameter a double (ros2 param describe said integer after one).
            assert h.node.describe_parameter('alpha').type == Parameter.Type.DOUBLE.value
        assert h.node.params.alpha == 0.0
        assert h.node.set_parameters([Parameter('alpha', value=1)])[0].successful
        stored = h.node.get_parameter('alpha')  # what ros2 param get reads back: a double
        assert stored.type_ == Parameter.Type.DOUBLE and stored.value == 1.0 and h.node.params.alpha == 1.0
        h.close()


def test_an_eve_path_from_outside_is_checked_before_it_is_believed():
    with ros_context() as ctx:
        h = Harness(ctx)  # the harness's path is in use
        in_use = h.node.eve_path
        h.slot(0, np.array([500.0, 500.0]), np.array([300.0, 300.0]))  # slot 1 planned: it is flown
        long_path = eve_path_msg(slots=h.node.params.max_eve_path_poses + 1)
        backwards = eve_path_msg(slots=5)
        backwards.poses = backwards.poses[::-1]
        outside = eve_path_msg(slots=5, start=(2000.0, 300.0))
        moved = eve_path_msg(slots=200, start=(100.0, 100.0))  # Eve somewhere else on slots already flown
        for msg, counter, count in (
            (long_path, 'eve_path_invalid', 1),
            (backwards, 'eve_path_invalid', 2),
            (outside, 'eve_path_invalid', 3),
            (moved, 'eve_path_conflict', 1),
        ):
            h.eve_pub.publish(msg)
            spin_until(h.executor, lambda: h.node.bad_input[counter] == count)
            assert h.node.eve_path is in_use
        later = eve_path_msg(slots=400)  # the same path, longer: agrees on what was flown, accepted
        h.eve_pub.publish(later)
        spin_until(h.executor, lambda: h.node.eve_path is not in_use)
        assert len(h.node.eve_path.times_s) == 400
        h.close()


def test_the_global_check_publishes_its_gap_once_switched_on_at_run_time():
    core = ScaPlanner(SYSTEM, PlannerParams(certificate_max_boxes=2000))
    with ros_context() as ctx:
        h = Harness(ctx)
        diagnostics = h.probe.received['/diagnostics']

        def slot_status(n, uav_xy, bob_xy):
            before = len(diagnostics)
            got = h.slot(n, uav_xy, bob_xy)
            spin_until(h.executor, lambda: len(diagnostics) > before)  # published right after the waypoint
            return got, {kv.key: kv.value for kv in diagnostics[-1].status[0].values}

        uav, bob = np.array([500.0, 420.0]), np.array([503.0, 424.0])
        _, values = slot_status(0, uav, bob)
        assert 'optimality_gap_bps' not in values  # off by default: the paper's planner
        assert h.node.set_parameters([Parameter('certificate_max_boxes', value=2000)])[0].successful
        got, values = slot_status(1, uav, bob)
        want = core.plan(uav, bob, eve_at(2), alpha=0.5)
        np.testing.assert_array_equal(got, want.uav_xy)
        assert float(values['optimality_gap_bps']) == pytest.approx(want.optimality_gap_bps, rel=1e-8, abs=1e-3)
        assert 0.0 <= float(values['optimality_gap_bps']) <= 1000.0 and values['certified'] == 'True'
        assert float(values['upper_bound_bps']) >= want.objective_bps
        h.close()


def test_a_horizon_switched_on_at_run_time_plans_from_the_predicted_state_and_refuses_a_bad_one():
    from nav_msgs.msg import Odometry

    from isac_ros.ros_convert import odometry_msg
    from isac_planner.horizon import HorizonPlanner, plan_next

    horizon = PlannerParams(horizon_slots=5)
    core, greedy = HorizonPlanner(SYSTEM, horizon), ScaPlanner(SYSTEM, PlannerParams())
    with ros_context() as ctx:
        h = Harness(ctx)
        state_pub = h.probe.publisher('/isac/bob/predicted_state', Odometry)
        h.probe.wait_for_subscribers(h.executor, ['/isac/bob/predicted_state'])
        diagnostics = h.probe.received['/diagnostics']
        assert h.node.set_parameters([Parameter('horizon_slots', value=5)])[0].successful
        # The NLP is built on a thread of its own; the node takes it up at its next slot.
        spin_until(h.executor, lambda: h.node._rebuilt is not None)
        uav, bob, velocity = np.array([500.0, 420.0]), np.array([450.0, 470.0]), np.array([10.0, 10.0])
        cov = np.array([[4.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 9.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
        state_pub.publish(odometry_msg(bob, velocity, cov, 1, DT))
        got = h.slot(0, uav, bob)
        spin_until(h.executor, lambda: diagnostics and diagnostics[-1].header.stamp.nanosec == 100_000_000)
        want = plan_next(core, uav, bob, (bob, velocity, cov), eve_at, 1, DT, alpha=0.5)
        np.testing.assert_allclose(got, want.uav_xy, rtol=0, atol=1e-6)
        assert isinstance(h.node.planner, HorizonPlanner)
        values = {kv.key: kv.value for kv in diagnostics[-1].status[0].values}
        assert values['horizon_slots'] == '5'
        # A covariance that is no covariance: refused, counted, and the slot planned by the paper's planner.
        bad = cov.copy()
        bad[0, 0] = -4.0
        state_pub.publish(odometry_msg(bob, velocity, bad, 2, DT))
        got = h.slot(1, want.uav_xy, bob)
        np.testing.assert_array_equal(got, greedy.plan(want.uav_xy, bob, eve_at(2), alpha=0.5).uav_xy)
        spin_until(h.executor, lambda: diagnostics[-1].header.stamp.nanosec == 200_000_000)
        values = {kv.key: kv.value for kv in diagnostics[-1].status[0].values}
        assert values['predicted_state_invalid'] == '1' and values['predicted_state_missing'] == '1'
        assert values['horizon_slots'] == '1'
        h.close()


def test_keeping_sensing_switched_on_at_run_time_plans_from_the_covariance_and_falls_back_without_it():
    """planner.sensing: bob set on a running node (as ros2 param set does): its slot is the core's
    restricted plan from Bob's predicted covariance, with the restriction on /diagnostics; without
    a predicted state the slot is the paper's, counted; a mode it cannot run with is refused."""
    from isac_common.params import RadarParams, SensingParams
    from isac_sensing.information import RangeInformation

    information = RangeInformation(SYSTEM, RadarParams(model='waveform'), SensingParams())
    core = ScaPlanner(SYSTEM, PlannerParams(sensing='bob', max_bob_position_std_m=2.0), information=information)
    paper = ScaPlanner(SYSTEM, PlannerParams())
    with ros_context() as ctx:
        h = Harness(ctx, [Parameter('radar_model', value='waveform')])
        state_pub = h.probe.publisher('/isac/bob/predicted_state', Odometry)
        h.probe.wait_for_subscribers(h.executor, ['/isac/bob/predicted_state'])
        diagnostics = h.probe.received['/diagnostics']
        assert h.node.set_parameters([Parameter('sensing', value='bob')])[0].successful
        assert h.node.set_parameters([Parameter('max_bob_position_std_m', value=2.0)])[0].successful
        refused = h.node.set_parameters([Parameter('horizon_slots', value=3)])[0]
        assert not refused.successful and 'horizon_slots = 3 (needs 1)' in refused.reason
        # Bob 200 m off at alpha 0.5 with a 3 m track: the paper flies its own way, this one closes in.
        uav, bob, velocity = np.array([500.0, 420.0]), np.array([640.0, 560.0]), np.array([1.0, 0.0])
        cov = np.diag([9.0, 1.0, 9.0, 1.0])
        state_pub.publish(odometry_msg(bob, velocity, cov, 1, DT))
        got = h.slot(0, uav, bob)
        spin_until(h.executor, lambda: diagnostics and diagnostics[-1].header.stamp.nanosec == 100_000_000)
        want = core.plan(uav, bob, eve_at(1), 0.5, np.diag([9.0, 9.0]))
        np.testing.assert_allclose(got, want.uav_xy, rtol=0, atol=1e-9)
        assert np.linalg.norm(got - paper.plan(uav, bob, eve_at(1), 0.5).uav_xy) > 1.0
        values = {kv.key: kv.value for kv in diagnostics[-1].status[0].values}
        assert float(values['sensing_rho_max_m']) == pytest.approx(want.sensing.rho_max_m)
        assert values['sensing_closing_in'] == str(want.sensing.closing_in)
        # The tracker here measures ranges alone (its group's default): no second plan counted the range rate.
        assert values['sensing_counted_range_rate'] == 'False'
        # No usable predicted state for slot 2 (a covariance that is none): planned as the paper's, and counted.
        bad = cov.copy()
        bad[2, 2] = math.nan
        state_pub.publish(odometry_msg(bob, velocity, bad, 2, DT))
        got = h.slot(1, want.uav_xy, bob)
        spin_until(h.executor, lambda: diagnostics[-1].header.stamp.nanosec == 200_000_000)
        np.testing.assert_array_equal(got, paper.plan(want.uav_xy, bob, eve_at(2), 0.5).uav_xy)
        values = {kv.key: kv.value for kv in diagnostics[-1].status[0].values}
        assert values['predicted_state_invalid'] == '1' and values['predicted_state_missing'] == '1'
        assert 'sensing_rho_max_m' not in values
        h.close()


def test_a_tracked_eve_is_planned_against_while_usable_and_her_path_taken_while_not():
    """eve_source: tracked: the planner waits for isac/eve/predicted each slot and plans against it
    while its covariance says the track is usable; then her known path (eve_path_fallback 1)."""
    core = ScaPlanner(SYSTEM, PlannerParams())
    eve_xy = np.array([600.0, 350.0])
    with ros_context() as ctx:
        h = Harness(ctx, overrides=[Parameter('eve_source', value='tracked')])
        eve_pub = h.probe.publisher('/isac/eve/predicted', Odometry)
        h.probe.wait_for_subscribers(h.executor, ['/isac/eve/predicted'])
        uav, bob = np.array([500.0, 420.0]), np.array([380.0, 500.0])
        eve_pub.publish(odometry_msg(eve_xy, [0.0, 0.0], np.diag([4.0, 0.01, 4.0, 0.01]), 1, DT))
        got = h.slot(0, uav, bob)
        np.testing.assert_array_equal(got, core.plan(uav, bob, eve_xy, alpha=0.5).uav_xy)
        assert diagnostics(h, 1)['eve_source'] == 'track'
        eve_pub.publish(odometry_msg(eve_xy, [0.0, 0.0], np.diag([2500.0, 0.01, 2500.0, 0.01]), 2, DT))  # 50 m
        again = h.slot(1, got, bob)
        np.testing.assert_array_equal(again, core.plan(got, bob, eve_at(2), alpha=0.5).uav_xy)
        assert diagnostics(h, 2)['eve_source'] == 'path: track not usable'
        assert h.node.bad_input['eve_track_unusable'] == 1
        h.close()


def diagnostics(h, slot: int) -> dict:
    """The planner's /diagnostics figures of the slot it planned (published after its waypoint)."""

    def of_slot():
        return [
            m
            for m in h.probe.received['/diagnostics']
            if any(kv.key == 'slot' and kv.value == str(slot) for kv in m.status[0].values)
        ]

    spin_until(h.executor, of_slot)
    return {kv.key: kv.value for kv in of_slot()[-1].status[0].values}


def test_searching_for_eve_switched_on_at_run_time_plans_from_her_cloud_and_refuses_a_bad_one():
    """planner.sensing: eve with eve_source: tracked: while her track is not usable the slot is the
    core's search from isac/eve/cloud; a cloud that cannot be weighed is counted and the slot is the
    paper's; once her track is usable the plan is the paper's against it."""
    from isac_common.eve_cloud import EveCloud
    from isac_common.slots import stamp_ns_of
    from isac_ros.echo_cloud import eve_cloud_cdr
    from sensor_msgs.msg import PointCloud2

    core = ScaPlanner(SYSTEM, PlannerParams(sensing='eve'))
    rng = np.random.default_rng(4)
    particles = np.zeros((40, 4))
    particles[:, [0, 2]] = np.repeat([[650.0, 480.0], [650.0, 320.0]], 20, axis=0) + rng.normal(0, 0.5, (40, 2))
    cloud = EveCloud(particles, 4.0, None, 0.9)
    broken = EveCloud(np.where(np.arange(40)[:, None] == 3, np.nan, particles), 4.0, None, 0.9)
    unusable = np.diag([2500.0, 0.01, 2500.0, 0.01])  # 50 m: her track is not usable
    with ros_context() as ctx:
        h = Harness(ctx, overrides=[Parameter('eve_source', value='tracked'), Parameter('eve_path_fallback', value=1)])
        eve_pub = h.probe.publisher('/isac/eve/predicted', Odometry)
        cloud_pub = h.probe.publisher('/isac/eve/cloud', PointCloud2)
        h.probe.wait_for_subscribers(h.executor, ['/isac/eve/predicted', '/isac/eve/cloud'])
        assert h.node.set_parameters([Parameter('sensing', value='eve')])[0].successful
        uav, bob = np.array([500.0, 400.0]), np.array([450.0, 420.0])
        eve_pub.publish(odometry_msg([650.0, 400.0], [0.0, 0.0], unusable, 1, DT))
        cloud_pub.publish(eve_cloud_cdr(cloud, stamp_ns_of(1, DT), 'map'))
        got = h.slot(0, uav, bob)
        want = core.plan(uav, bob, eve_at(1), 0.5, None, cloud)
        assert want.eve_search is not None
        np.testing.assert_allclose(got, want.uav_xy, rtol=0, atol=1e-9)
        values = diagnostics(h, 1)
        assert values['eve_searching'] == 'True'
        assert float(values['eve_pairs_told_apart']) == pytest.approx(want.eve_search.pairs_told_apart)
        # A cloud with a particle not finite: refused, counted, and the slot is the paper's.
        eve_pub.publish(odometry_msg([650.0, 400.0], [0.0, 0.0], unusable, 2, DT))
        cloud_pub.publish(eve_cloud_cdr(broken, stamp_ns_of(2, DT), 'map'))
        again = h.slot(1, got, bob)
        np.testing.assert_array_equal(again, core.plan(got, bob, eve_at(2), 0.5).uav_xy)
        values = diagnostics(h, 2)
        assert values['eve_cloud_invalid'] == '1' and values['eve_cloud_missing'] == '1'
        assert 'eve_searching' not in values
        # Her track usable: planned against it, no search, whatever the cloud.
        eve_xy = np.array([650.0, 320.0])
        eve_pub.publish(odometry_msg(eve_xy, [0.0, 0.0], np.diag([4.0, 0.01, 4.0, 0.01]), 3, DT))
        cloud_pub.publish(eve_cloud_cdr(cloud, stamp_ns_of(3, DT), 'map'))
        third = h.slot(2, again, bob)
        np.testing.assert_array_equal(third, core.plan(again, bob, eve_xy, 0.5).uav_xy)
        values = diagnostics(h, 3)
        assert 'eve_searching' not in values and values['eve_cloud_missing'] == '1'
        h.close()
