"""tracker_node spun in-process over rmw_fastrtps: same answers as the core, bad input survived."""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from sensor_msgs.msg import PointCloud2, Range
from std_msgs.msg import Header

from isac_common import model
from isac_ros.echo_cloud import echo_cloud
from isac_common.params import ParameterError, SystemParams, TrackerParams
from isac_ros.ros_convert import odometry_msg, pose_msg, slot_stamp
from isac_tracker.ekf import BobTracker
from isac_tracker.initiator import FeedbackReport
from isac_tracker.tracker_node import TrackerNode
from rosutil import Probe, make_executor, ros_context, spin_until

pytestmark = pytest.mark.ros

SYSTEM = SystemParams()
P0 = np.diag([1.0, 0.25, 1.0, 0.25])
OUT = {'/isac/bob/predicted': PoseStamped, '/isac/bob/state': Odometry, '/diagnostics': DiagnosticArray}


def range_msg(slot, value, variance=4.0):
    msg = Range()
    msg.header.stamp = slot_stamp(slot, SYSTEM.slot_s)
    msg.header.frame_id = 'uav'
    msg.radiation_type = Range.ULTRASOUND  # nearest of the two types; the field is informational
    msg.range = float(value)
    msg.variance = float(variance)
    return msg


def feedback_msg(slot, report: FeedbackReport):
    return odometry_msg(report.position_xy, report.velocity_xy, report.cov, slot, SYSTEM.slot_s)


def scenario(slots=25, seed=4):
    """Inputs of each slot: (uav_xy, range, feedback or None), with Bob moving at [10, 10] m/s."""
    rng = np.random.default_rng(seed)
    inputs = []
    for n in range(slots):
        bob = np.array([350.0 + n, 470.0 + n])
        uav = np.array([420.0 + 2 * n, 300.0])
        report = FeedbackReport(bob + rng.normal(0, 1, 2), np.array([10.0, 10.0]), P0) if n % 10 == 0 else None
        d = float(model.slant_range_m(uav, bob, SYSTEM.altitude_m)) + rng.normal(0, 2)
        inputs.append((uav, d, report))
    return inputs


def publish_slot(probe, slot, uav, d, report, order):
    items = {
        'pose': lambda: probe.publisher('/isac/uav/pose', PoseStamped).publish(
            pose_msg(uav, SYSTEM.altitude_m, slot, SYSTEM.slot_s)
        ),
        'range': lambda: probe.publisher('/isac/bob/range', Range).publish(range_msg(slot, d)),
        'feedback': lambda: (
            report is not None and probe.publisher('/isac/bob/feedback', Odometry).publish(feedback_msg(slot, report))
        ),
    }
    for kind in order:
        items[kind]()


INPUT_TOPICS = {
    'pose': ('/isac/uav/pose', PoseStamped),
    'range': ('/isac/bob/range', Range),
    'feedback': ('/isac/bob/feedback', Odometry),
}


@contextlib.contextmanager
def tracker_graph(overrides=(), topics=INPUT_TOPICS):
    """A tracker_node and a test probe, matched and spinning on one executor."""
    with ros_context() as ctx:
        node = TrackerNode(context=ctx, autostart=True, parameter_overrides=list(overrides))
        probe = Probe(ctx, OUT)
        for topic, msg_type in topics.values():
            probe.publisher(topic, msg_type)
        executor = make_executor(ctx, node, probe)
        try:
            probe.wait_for_subscribers(executor, [topic for topic, _ in topics.values()])
            spin_until(executor, lambda: probe.count_publishers('/isac/bob/predicted') > 0)
            yield node, probe, executor
        finally:
            executor.shutdown()
            node.destroy_node()
            probe.destroy_node()


def spin_tracker(inputs, orders):
    with tracker_graph() as (node, probe, executor):
        for n, (uav, d, report) in enumerate(inputs):
            publish_slot(probe, n, uav, d, report, orders[n])
            # One slot at a time, as the lockstep graph does: the next slot's inputs follow the waypoint.
            spin_until(executor, lambda: len(probe.received['/isac/bob/predicted']) > n)
        spin_until(executor, lambda: len(probe.received['/diagnostics']) >= len(inputs))
        return {k: list(v) for k, v in probe.received.items()}, dict(node.bad_input)


def core_predictions(inputs):
    # sensor_msgs/Range carries float32: the core sees the range as the wire delivers it.
    tracker = BobTracker(SYSTEM, TrackerParams())
    return [
        tracker.step(n, uav, float(np.float32(d)), 4.0, report).predicted.position_xy
        for n, (uav, d, report) in enumerate(inputs)
    ]


@pytest.mark.parametrize('seed', [0, 1])
def test_node_predictions_equal_the_core_in_any_arrival_order(seed):
    inputs = scenario()
    rng = np.random.default_rng(seed)
    orders = [list(rng.permutation(['pose', 'range', 'feedback'])) for _ in inputs]
    received, counters = spin_tracker(inputs, orders)
    predicted = received['/isac/bob/predicted']
    assert len(predicted) == len(inputs)
    for n, (msg, want) in enumerate(zip(predicted, core_predictions(inputs))):
        assert msg.header.stamp == slot_stamp(n + 1, SYSTEM.slot_s)  # b[n+1|n] is stamped t_{n+1}
        assert (msg.pose.position.x, msg.pose.position.y) == (want[0], want[1])
    assert all(v == 0 for v in counters.values()), counters
    state = received['/isac/bob/state'][-1]
    assert state.pose.covariance[0] > 0 and state.twist.covariance[0] > 0


def _run_with_bad(slot, kind, bad):
    """Runs the scenario with one input of slot ``slot`` replaced by ``bad`` (a message builder)."""
    inputs = scenario(slots=12)
    with tracker_graph() as (node, probe, executor):
        for n, (uav, d, report) in enumerate(inputs):
            order = ['pose', 'range', 'feedback']
            if n == slot:
                order.remove(kind)
                extra = bad(n, uav, d, report)
                if extra is not None:
                    probe.publisher(*INPUT_TOPICS[kind]).publish(extra)
            publish_slot(probe, n, uav, d, report, order)
            if n != slot:  # the damaged slot may wait for the next one to complete it
                spin_until(executor, lambda: node.inbox.last_released is not None and node.inbox.last_released >= n)
        spin_until(executor, lambda: len(probe.received['/isac/bob/predicted']) >= len(inputs))
        received = {k: list(v) for k, v in probe.received.items()}
        counters = dict(node.bad_input)
    for msg in received['/isac/bob/predicted']:
        assert math.isfinite(msg.pose.position.x) and math.isfinite(msg.pose.position.y)
    for msg in received['/isac/bob/state']:
        assert all(math.isfinite(v) for v in msg.pose.covariance)
    return counters, received


@pytest.mark.parametrize(
    'value, why, counter',
    [
        (math.nan, 'nan', 'range_not_usable'),
        (-math.inf, '-inf', 'range_not_usable'),
        (math.inf, '+inf: REP 117 no detection', 'no_detection'),
        (-3.0, 'negative', 'range_not_usable'),
        (20.0, 'below H', 'range_not_usable'),
        (1e5, 'beyond the area', 'range_not_usable'),
    ],
)
def test_bad_range_is_counted_and_output_stays_finite(value, why, counter):
    counters, received = _run_with_bad(5, 'range', lambda n, uav, d, r: range_msg(n, value))
    assert counters[counter] == 1, why
    assert len(received['/isac/bob/predicted']) == 12


def test_nan_uav_pose_is_counted():
    counters, received = _run_with_bad(
        5, 'pose', lambda n, uav, d, r: pose_msg([math.nan, uav[1]], SYSTEM.altitude_m, n, SYSTEM.slot_s)
    )
    assert counters['pose_not_finite'] == 1
    assert len(received['/isac/bob/predicted']) == 12


def test_feedback_with_non_positive_definite_covariance_is_counted():
    def bad(n, uav, d, report):
        msg = feedback_msg(n, report)
        cov = list(msg.pose.covariance)
        cov[0] = -1.0
        msg.pose.covariance = cov
        return msg

    counters, received = _run_with_bad(10, 'feedback', bad)
    assert counters['feedback_invalid'] == 1
    assert len(received['/isac/bob/predicted']) == 12


def test_range_without_pose_is_counted():
    counters, received = _run_with_bad(5, 'pose', lambda n, uav, d, r: None)
    assert counters['range_without_pose'] == 1
    assert len(received['/isac/bob/predicted']) == 12


def test_stamp_going_backwards_is_dropped_and_counted():
    counters, _ = _run_with_bad(6, 'range', lambda n, uav, d, r: range_msg(n - 3, d))
    assert counters['stale_input'] == 1


def test_invalid_parameter_is_refused_at_start_with_its_name():
    with ros_context() as ctx:
        with pytest.raises(ParameterError, match=r"'sigma_range_m' = -2"):
            TrackerNode(context=ctx, autostart=True, parameter_overrides=[Parameter('sigma_range_m', value=-2.0)])
        with pytest.raises(ParameterError, match=r"'tracking_period_slots' = 0"):
            TrackerNode(context=ctx, autostart=True, parameter_overrides=[Parameter('tracking_period_slots', value=0)])


def test_health_is_warn_when_predict_only_and_error_after_a_period_without_a_range():
    """The tracker's diagnostics level: OK on an update or a feedback fix, WARN on a predict-only
    slot, ERROR once the radar has given no usable range for more than a tracking period."""
    from diagnostic_msgs.msg import DiagnosticStatus

    inputs = scenario(slots=14)
    blind = range(1, 13)  # no detection (+inf) from slot 1 to 12: 12 predict-only slots in a row
    inputs = [(uav, math.inf if n in blind else d, report) for n, (uav, d, report) in enumerate(inputs)]
    received, _ = spin_tracker(inputs, [('feedback', 'pose', 'range')] * len(inputs))
    levels = {}
    for msg in received['/diagnostics']:
        status = msg.status[0]
        levels[msg.header.stamp.sec * 10 + round(msg.header.stamp.nanosec / 1e8)] = status.level
    assert levels[0] == DiagnosticStatus.OK
    assert [levels[n] for n in range(1, 10)] == [DiagnosticStatus.WARN] * 9
    assert levels[10] == DiagnosticStatus.OK  # the feedback fix of a new period, though no range
    assert levels[11] == levels[12] == DiagnosticStatus.ERROR  # 11 and 12 slots blind > the 10-slot period
    assert levels[13] == DiagnosticStatus.OK  # a range again


def test_a_restarted_tracker_sends_again_the_prediction_for_the_current_slot():
    # A tracker that (re)starts on sim time with the clock at slot 12 is handed the history of
    # slots 0-11. It catches them up silently -- but the prediction of slot 11 is for the current
    # slot 12, which the killed process may not have delivered to sensing: it is sent again, once,
    # equal to the core's x[12|11]; nothing is published for the past slots themselves.
    from rosgraph_msgs.msg import Clock

    from isac_common import topics
    from isac_ros.qos import qos_of

    inputs = scenario(slots=12)
    with ros_context() as ctx:
        probe = Probe(ctx, OUT)
        clock = probe.publisher('/clock', Clock, qos_of(topics.CLOCK))
        for topic, msg_type in INPUT_TOPICS.values():
            probe.publisher(topic, msg_type)
        clock.publish(Clock(clock=slot_stamp(12, SYSTEM.slot_s)))
        for n, (uav, d, report) in enumerate(inputs):
            publish_slot(probe, n, uav, d, report, ['feedback', 'pose', 'range'])
        node = TrackerNode(context=ctx, autostart=True, parameter_overrides=[Parameter('use_sim_time', value=True)])
        executor = make_executor(ctx, node, probe)
        try:
            spin_until(executor, lambda: node.catch_up_counts['catch_up_slots'] >= 12)
            spin_until(executor, lambda: len(probe.received['/isac/bob/predicted']) >= 1)
            for _ in range(20):  # a moment more: a second one, or a past slot's output, would show here
                executor.spin_once(timeout_sec=0.05)
        finally:
            executor.shutdown()
            node.destroy_node()
            probe.destroy_node()
    [sent] = probe.received['/isac/bob/predicted']
    assert (sent.header.stamp.sec, sent.header.stamp.nanosec) == (1, 200_000_000)
    assert [sent.pose.position.x, sent.pose.position.y] == core_predictions(inputs)[-1].tolist()
    assert probe.received['/isac/bob/state'] == []


WITH_ECHO = {**INPUT_TOPICS, 'echo': ('/isac/bob/echo', PointCloud2)}


def bob_echo(slot, d, doppler_hz):
    return echo_cloud(
        [float(model.delay_from_range_s(d))],
        [doppler_hz],
        [20.0],
        Header(stamp=slot_stamp(slot, SYSTEM.slot_s), frame_id='uav'),
    )


def run_with_echoes(overrides, doppler_of, echo_after_slot):
    """The scenario with Bob's echo on isac/bob/echo each slot (Doppler ``doppler_of(n)``), sent
    with the slot's other inputs or, with ``echo_after_slot``, once the slot is done."""
    inputs = scenario(slots=12)
    with tracker_graph(overrides, WITH_ECHO) as (node, probe, executor):
        for n, (uav, d, report) in enumerate(inputs):
            echo = probe.publisher(*WITH_ECHO['echo'])
            if not echo_after_slot:
                echo.publish(bob_echo(n, d, doppler_of(n)))
            publish_slot(probe, n, uav, d, report, ['pose', 'range', 'feedback'])
            spin_until(executor, lambda: len(probe.received['/isac/bob/predicted']) > n)
            if echo_after_slot:
                echo.publish(bob_echo(n, d, doppler_of(n)))
        spin_until(executor, lambda: len(probe.received['/diagnostics']) >= len(inputs))
        if echo_after_slot:  # the last echoes delivered too
            for _ in range(20):
                executor.spin_once(timeout_sec=0.02)
        return dict(node.bad_input), {kv.key: kv.value for kv in probe.received['/diagnostics'][-1].status[0].values}


def test_with_ranges_alone_bobs_echo_is_no_input_even_when_it_comes_late():
    counters, _ = run_with_echoes([], lambda n: 0.0, echo_after_slot=True)
    assert all(v == 0 for v in counters.values()), counters  # not counted stale: it is not waited for


def test_a_nan_doppler_is_counted_and_the_slot_updates_with_the_range_alone():
    counters, diagnostics = run_with_echoes(
        [Parameter('measurement', value='range_doppler')], lambda n: math.nan if n == 5 else 0.0, echo_after_slot=False
    )
    assert counters['doppler_not_usable'] == 1
    assert diagnostics['bad_doppler'] == '1'
    assert diagnostics['updates'] == '12'  # every slot updated ...
    assert diagnostics['range_only_updates'] == '2'  # ... slot 0 (no UAV velocity yet) and slot 5 with the range alone


def test_a_forged_input_that_prefills_a_slot_ahead_is_counted_when_the_real_one_comes():
    """Anyone may publish a range for a slot ahead: it takes the slot (the first stands), and when
    the real range of that slot comes it differs and is counted as conflicting_input."""
    counters, received = _run_with_bad(5, 'range', lambda n, uav, d, r: range_msg(n + 2, d + 40.0))
    assert counters['conflicting_input'] == 1, counters
    assert len(received['/isac/bob/predicted']) == 12
