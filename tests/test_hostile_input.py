"""Hostile input to the onboard nodes: arbitrary message layouts and contents, as anyone on the DDS
domain could publish them. No exception may escape a conversion or a callback, and nothing
non-finite may reach a publisher (a Range of +inf is the contract's "no detection")."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry, Path
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from sensor_msgs.msg import PointCloud2, PointField, Range

from isac_planner.planner_node import PlannerNode
from isac_ros.echo_cloud import MalformedCloud, read_echoes
from isac_sensing.sensing_node import SensingNode
from isac_tracker.tracker_node import TrackerNode
from rosutil import Probe, ros_context, spin_until

pytestmark = pytest.mark.ros

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
plausible = st.floats(-100.0, 1100.0)  # mostly inside the area, so that the nodes act on them
coordinate = st.one_of(plausible, floats)
slots = st.integers(0, 3)  # offsets from each example's own base slot: the inputs of one slot meet


def stamp(slot: int | None, draw_time) -> Time:
    if slot is not None:
        return Time(sec=slot // 10, nanosec=(slot % 10) * 100_000_000)
    return Time(sec=draw_time[0], nanosec=draw_time[1])


times = st.tuples(st.integers(-(2**31), 2**31 - 1), st.integers(0, 999_999_999))
stamps = st.one_of(slots.map(lambda s: (s, None)), times.map(lambda t: (None, t)))


def stamped(draw, msg):
    """``msg`` with a drawn stamp: a small slot, or any time at all."""
    slot, t = draw(stamps)
    msg.header.stamp = stamp(slot, t)
    return msg


@st.composite
def clouds(draw) -> PointCloud2:
    msg = stamped(draw, PointCloud2())
    names = draw(st.lists(st.sampled_from(['delay', 'doppler', 'snr', 'x', '']), max_size=5))
    msg.fields = [
        PointField(
            name=n, offset=draw(st.integers(0, 2000)), datatype=draw(st.integers(0, 9)), count=draw(st.integers(0, 3))
        )
        for n in names
    ]
    if draw(st.booleans()):  # half of them the contract's layout, with arbitrary values
        msg.fields = [
            PointField(name='delay', offset=0, datatype=8, count=1),
            PointField(name='doppler', offset=8, datatype=8, count=1),
            PointField(name='snr', offset=16, datatype=7, count=1),
        ]
        rows = draw(st.integers(0, 30))
        values = np.array(draw(st.lists(floats, min_size=3 * rows, max_size=3 * rows)), dtype=float).reshape(rows, 3)
        data = np.zeros(rows, dtype=[('delay', '<f8'), ('doppler', '<f8'), ('snr', '<f4')])
        with np.errstate(over='ignore'):
            data['delay'], data['doppler'], data['snr'] = values[:, 0], values[:, 1], values[:, 2].astype(np.float32)
        msg.data = data.tobytes()
        msg.point_step, msg.width, msg.height, msg.row_step = 20, rows, 1, 20 * rows
    else:
        msg.point_step = draw(st.integers(0, 64))
        msg.width, msg.height = draw(st.integers(0, 200)), draw(st.integers(0, 3))
        msg.row_step = draw(st.one_of(st.just(msg.point_step * msg.width), st.integers(0, 5000)))
        msg.data = draw(st.binary(max_size=2048))
    msg.is_bigendian = draw(st.booleans()) and draw(st.booleans())
    return msg


@st.composite
def poses(draw) -> PoseStamped:
    msg = stamped(draw, PoseStamped())
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = draw(coordinate), draw(coordinate), draw(floats)
    return msg


@st.composite
def ranges(draw) -> Range:
    msg = stamped(draw, Range())
    with np.errstate(over='ignore'):
        msg.range = float(np.float32(draw(st.one_of(st.floats(40.0, 1500.0), floats))))
        msg.variance = float(np.float32(draw(st.one_of(st.just(4.0), floats))))
    return msg


@st.composite
def odometries(draw) -> Odometry:
    msg = stamped(draw, Odometry())
    msg.pose.pose.position.x, msg.pose.pose.position.y = draw(coordinate), draw(coordinate)
    msg.twist.twist.linear.x, msg.twist.twist.linear.y = draw(coordinate), draw(coordinate)
    if draw(st.booleans()):
        msg.pose.covariance = draw(st.lists(floats, min_size=36, max_size=36))
        msg.twist.covariance = draw(st.lists(floats, min_size=36, max_size=36))
    return msg


@st.composite
def paths(draw) -> Path:
    msg = Path()
    msg.poses = draw(st.lists(poses(), max_size=20))
    return msg


@settings(max_examples=500, deadline=None, derandomize=True)
@given(clouds())
@pytest.mark.unit
def test_reading_an_echo_cloud_never_raises_anything_but_malformed(msg):
    try:
        echoes = read_echoes(msg)
    except MalformedCloud:
        return
    assert echoes.shape == (msg.width * msg.height,)


def finite_outputs(received: dict) -> list[str]:
    """What a node published that is not finite (a Range of +inf, "no detection", is allowed)."""
    bad = []
    for topic, msgs in received.items():
        for m in msgs:
            if isinstance(m, Range):
                values = [m.range] if m.range != math.inf else []
                values.append(m.variance)
            elif isinstance(m, PoseStamped):
                values = [m.pose.position.x, m.pose.position.y, m.pose.position.z]
            elif isinstance(m, Odometry):
                values = [
                    m.pose.pose.position.x,
                    m.pose.pose.position.y,
                    m.twist.twist.linear.x,
                    m.twist.twist.linear.y,
                    *m.pose.covariance,
                    *m.twist.covariance,
                ]
            else:
                continue
            if not all(math.isfinite(v) for v in values):
                bad.append(f'{topic}: {values}')
    return bad


# Callbacks of subscriptions taken raw (the node reads the fields it needs from the bytes): they get
# the serialized message, whole, cut short or replaced by arbitrary bytes.
RAW_CALLBACKS = {'on_pose', 'on_predicted', 'on_range'}


def damaged(data: bytes):
    return st.one_of(
        st.just(data), st.integers(0, max(len(data) - 1, 0)).map(lambda cut: data[:cut]), st.binary(max_size=96)
    )


TRACKER_MODES = {
    'doppler': [Parameter('measurement', value='range_doppler')],
    'pda': [Parameter('measurement', value='range_doppler'), Parameter('association', value='pda')],
    'eve': [
        Parameter('measurement', value='range_doppler'),
        Parameter('eve_source', value='tracked'),
        Parameter('eve_particles', value=200),
    ],
}
EVE_TRACKED = [Parameter('eve_source', value='tracked')]
FIND_EVE = EVE_TRACKED + [Parameter('sensing', value='eve')]


@st.composite
def stamped_eve_clouds(draw) -> PointCloud2:
    """Eve's clouds of any layout and contents (tests/test_eve_cloud.py), stamped like the rest."""
    from test_eve_cloud import clouds as eve_clouds

    return stamped(draw, draw(eve_clouds()))


NODES = {
    'sensing': (
        SensingNode,
        {'on_echoes': clouds(), 'on_pose': poses(), 'on_predicted': poses()},
        {'/isac/bob/range': Range},
    ),
    'tracker': (
        TrackerNode,
        {'on_range': ranges(), 'on_pose': poses(), 'on_feedback': odometries()},
        {'/isac/bob/predicted': PoseStamped, '/isac/bob/state': Odometry},
    ),
    # With the Doppler in its update, or PDA over Bob's candidate echoes, the tracker waits for
    # isac/bob/echo as well.
    **{
        f'tracker_{mode}': (
            lambda mode=mode, **kw: TrackerNode(
                **dict(kw, parameter_overrides=kw['parameter_overrides'] + TRACKER_MODES[mode])
            ),
            {
                'on_range': ranges(),
                'on_pose': poses(),
                'on_feedback': odometries(),
                'on_echo': clouds(),
                'on_others': clouds(),
            },
            {
                '/isac/bob/predicted': PoseStamped,
                '/isac/bob/state': Odometry,
                '/isac/eve/predicted': Odometry,
                '/isac/eve/state': Odometry,
            },
        )
        for mode in TRACKER_MODES
    },
    # Eve from her track: the planner waits for isac/eve/predicted, whatever it holds.
    'planner_eve': (
        lambda **kw: PlannerNode(**dict(kw, parameter_overrides=kw['parameter_overrides'] + EVE_TRACKED)),
        {'on_predicted': poses(), 'on_pose': poses(), 'on_eve_path': paths(), 'on_eve_predicted': odometries()},
        {'/isac/uav/waypoint': PoseStamped},
    ),
    'planner': (
        PlannerNode,
        {'on_predicted': poses(), 'on_pose': poses(), 'on_eve_path': paths()},
        {'/isac/uav/waypoint': PoseStamped},
    ),
    # Searching for Eve (planner.sensing: eve): her cloud is an input of every slot as well.
    'planner_find_eve': (
        lambda **kw: PlannerNode(**dict(kw, parameter_overrides=kw['parameter_overrides'] + FIND_EVE)),
        {
            'on_predicted': poses(),
            'on_pose': poses(),
            'on_eve_path': paths(),
            'on_eve_predicted': odometries(),
            'on_eve_cloud': stamped_eve_clouds(),
        },
        {'/isac/uav/waypoint': PoseStamped},
    ),
}


@pytest.mark.parametrize('name', list(NODES))
@pytest.mark.parametrize('sim_time', [False, True], ids=['wall-time', 'sim-time'])
def test_a_node_takes_arbitrary_input_without_raising_or_publishing_non_finite_values(name, sim_time):
    factory, callbacks, outputs = NODES[name]
    with ros_context() as ctx:
        node = factory(context=ctx, autostart=True, parameter_overrides=[Parameter('use_sim_time', value=sim_time)])
        probe = Probe(ctx, {**outputs, '/diagnostics': DiagnosticArray})
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(probe)
        spin_until(executor, lambda: node.pub_diag.get_subscription_count() > 0)

        def tick(slot):
            """The simulator's tick of a slot and its UAV pose right after, which vouches for it."""
            from rosgraph_msgs.msg import Clock
            from isac_ros.ros_convert import pose_msg

            node.on_clock(serialize_message(Clock(clock=Time(sec=slot // 10, nanosec=(slot % 10) * 100_000_000))))
            node.on_pose(serialize_message(pose_msg([500.0, 500.0], 50.0, slot, 0.1)))

        if sim_time:
            tick(20)  # slot 20: the examples' slots are current

        example = {'base': 20}

        @settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
        @given(st.lists(st.tuples(st.sampled_from(sorted(callbacks)), st.data()), min_size=1, max_size=8))
        def feed(calls):
            # Each example in slots of its own, after the last one's (the node keeps its state):
            # a stamp drawn as a small slot is moved there; an arbitrary time stays as drawn.
            example['base'] += 5
            if sim_time:
                tick(example['base'])
            for method, data in calls:
                msg = data.draw(callbacks[method])
                header = getattr(msg, 'header', None)
                if header is not None and header.stamp.sec < 1 and method != 'on_eve_path':
                    slot = example['base'] + header.stamp.nanosec // 100_000_000
                    if method == 'on_feedback':
                        slot -= slot % 10  # feedback belongs to a period's first slot
                    header.stamp = Time(sec=slot // 10, nanosec=(slot % 10) * 100_000_000)
                if method in RAW_CALLBACKS:
                    msg = data.draw(damaged(serialize_message(msg)))
                getattr(node, method)(msg)

        feed()
        # Everything in flight arrives: spin until nothing more has come for half a second.
        count, quiet_since = -1, time.monotonic()
        while time.monotonic() - quiet_since < 0.5:
            executor.spin_once(timeout_sec=0.05)
            now_count = sum(len(v) for v in probe.received.values())
            if now_count != count:
                count, quiet_since = now_count, time.monotonic()
        bad = finite_outputs(probe.received)
        assert probe.received['/diagnostics']  # slots were processed: the outputs were exercised
        assert sum(node.bad_input.values()) > 0  # the hostile inputs were seen, and counted
        executor.shutdown()
        node.destroy_node()
        probe.destroy_node()
    assert not bad, bad[:5]


@pytest.mark.process
def test_a_flood_of_future_ranges_does_not_stop_the_tracker(tmp_path):
    """5000 Ranges in about 2 s, stamped 50 to 5049 slots ahead, then the loop's own inputs: the
    installed tracker_node goes on tracking, refuses and counts the flood, and holds a bounded inbox."""
    import os
    import signal
    import subprocess
    from rclpy.executors import SingleThreadedExecutor as Executor
    from isac_ros.ros_convert import odometry_msg, pose_msg
    from procutil import exe

    proc = subprocess.Popen(
        [exe('isac_tracker', 'tracker_node'), '--ros-args', '-p', 'autostart:=1'],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=os.environ,
        start_new_session=True,
    )
    try:
        with ros_context() as ctx:
            probe = Probe(ctx, {'/isac/bob/predicted': PoseStamped, '/diagnostics': DiagnosticArray})
            rng_pub = probe.publisher('/isac/bob/range', Range)
            pose_pub = probe.publisher('/isac/uav/pose', PoseStamped)
            fb_pub = probe.publisher('/isac/bob/feedback', Odometry)
            executor = Executor(context=ctx)
            executor.add_node(probe)
            probe.wait_for_subscribers(executor, ['/isac/bob/range', '/isac/uav/pose', '/isac/bob/feedback'])
            spin_until(executor, lambda: probe.count_publishers('/isac/bob/predicted') > 0)
            # The node runs on wall time: its current slot is the wall clock's. Stamps as a flight's.
            now = int(time.time() * 10) // 10 * 10  # a slot that starts a tracking period

            def at(slot):
                return Time(sec=slot // 10, nanosec=(slot % 10) * 100_000_000)

            flood = Range()
            flood.range, flood.variance = 100.0, 4.0
            for k in range(5000):  # 50 to 5049 slots ahead
                flood.header.stamp = at(now + 50 + k)
                rng_pub.publish(flood)
                if k % 250 == 0:
                    time.sleep(0.1)
            uav, bob = np.array([500.0, 500.0]), np.array([350.0, 470.0])
            for k in range(12):  # the graph's own slots: feedback at the first and the eleventh
                n = now + k
                if k % 10 == 0:
                    feedback = odometry_msg(bob + [k, k], [10.0, 10.0], np.eye(4), 0, 0.1)
                    feedback.header.stamp = at(n)
                    fb_pub.publish(feedback)
                pose = pose_msg(uav, 50.0, 0, 0.1)
                pose.header.stamp = at(n)
                pose_pub.publish(pose)
                real = Range()
                real.header.stamp = at(n)
                real.range = float(np.hypot(np.linalg.norm(uav - bob - [k, k]), 50.0))
                real.variance = 4.0
                rng_pub.publish(real)
            spin_until(
                executor,
                lambda: (
                    len({(m.header.stamp.sec, m.header.stamp.nanosec) for m in probe.received['/isac/bob/predicted']})
                    >= 12
                ),
            )
            last = probe.received['/diagnostics'][-1].status[0]
            values = {kv.key: kv.value for kv in last.values}
            executor.shutdown()
            probe.destroy_node()
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, out
    # Of the flood, what reached the node (its 200-deep queue drops some when it lags) beyond the
    # window was refused and counted on /diagnostics; the inbox held at most 4 windows of slots.
    assert int(values['future_input']) >= 1000
    assert int(values['pending_slots']) <= 200 + 4 * 10  # history depth + 4 x max_future_slots
    assert int(values['updates']) >= 10  # the real ranges were used: the loop went on


# The raw input subscriptions a mode leaves unread: what comes on them is dropped as bytes.
UNREAD_IN_MODE = {
    'tracker': {'/isac/bob/echo', '/isac/echoes/others'},
    'planner': {'/isac/bob/predicted_state', '/isac/eve/predicted', '/isac/eve/cloud'},
    'planner_eve': {'/isac/bob/predicted_state', '/isac/eve/cloud'},
    'planner_find_eve': {'/isac/bob/predicted_state'},
}


@pytest.mark.parametrize('name', ['sensing', 'tracker', 'tracker_eve', 'planner', 'planner_eve', 'planner_find_eve'])
def test_every_raw_subscription_counts_bytes_that_are_no_message_and_never_raises(name):
    """Through the subscriptions' own callbacks, as DDS delivers: the raw readers (poses, the range,
    the clock) and the inputs a mode reads only when it uses them."""
    factory = NODES[name][0]
    with ros_context() as ctx:
        node = factory(context=ctx, autostart=True, parameter_overrides=[Parameter('use_sim_time', value=True)])
        raw = [sub for sub in node._inputs + [node._clock_sub] if sub.raw]
        assert len(raw) >= 2
        for sub in raw:
            before = node.bad_input['malformed_input']
            for data in (b'', b'\x00\x01\x00\x00', b'\x00\x01\x00\x00' + bytes(3)):  # none is a whole message
                sub.callback(data)
            unread = sub.topic_name in UNREAD_IN_MODE.get(name, set())
            assert node.bad_input['malformed_input'] - before == (0 if unread else 3), sub.topic_name
            for data in (bytes(range(40)), b'\xff' * 64, b'\x00\x00\x00\x00' + b'\x7f' * 60):
                sub.callback(data)  # read or refused, never raised
        node.destroy_node()
