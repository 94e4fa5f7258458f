"""Tracker benchmark: one EKF predict+update step, and one whole slot through tracker_node in-process."""

from __future__ import annotations

import numpy as np

from bench.common import Row, print_table, timed


def run() -> None:
    from isac_common import model
    from isac_common.params import SystemParams, TrackerParams
    from isac_tracker.ekf import BobTracker, MatrixFormTracker
    from isac_tracker.initiator import FeedbackReport

    system, params = SystemParams(), TrackerParams()
    rng = np.random.default_rng(0)
    steps = 20000
    # The UAV on a random walk at up to V_max, so that its velocity from two poses is a UAV's.
    walk = rng.uniform(-1.0, 1.0, size=(steps, 2)) * system.step_m / np.sqrt(2.0)
    uavs = np.clip(np.array([300.0, 300.0]) + np.cumsum(walk, axis=0), 0.0, 1000.0)
    bob = np.array([500.0, 500.0])
    ranges = model.slant_range_m(uavs, bob, system.altitude_m) + rng.normal(0, 2, steps)
    uav_velocity = np.vstack([np.zeros(2), np.diff(uavs, axis=0) / system.slot_s])
    rates = model.range_rate_mps(uavs, uav_velocity, bob, np.zeros(2), system.altitude_m) + rng.normal(0, 0.125, steps)
    report = FeedbackReport(bob, np.zeros(2), None)
    trackers = {
        'BobTracker.step, range-only (float path, default)': BobTracker(system, params),
        'BobTracker.step, range-only (numpy matrix form, before)': MatrixFormTracker(system, params),
        'BobTracker.step, range + Doppler (measurement: range_doppler)': BobTracker(
            system, TrackerParams(measurement='range_doppler')
        ),
    }
    for tracker in trackers.values():
        tracker.step(0, uavs[0], float(ranges[0]), 4.0, report, float(rates[0]))
    samples = {name: np.empty(steps - 1) for name in trackers}
    # Interleaved, slot by slot, so that both see the same machine load; one feedback per 10 slots
    # as in the paper (a restart instead of the update there).
    import time

    for i in range(1, steps):
        feedback = report if i % params.tracking_period_slots == 0 else None
        for name, tracker in trackers.items():
            start = time.perf_counter()
            tracker.step(i, uavs[i], float(ranges[i]), 4.0, feedback, float(rates[i]))
            samples[name][i - 1] = time.perf_counter() - start
    rows = [Row(name, samples[name], 'one slot: feedback or range update, then the prediction') for name in trackers]
    rows += association_rows(system) + eve_rows(system)
    rows.append(
        Row(
            'tracker_node slot: range in -> prediction out',
            node_slot_latencies(500),
            'in-process, SingleThreadedExecutor, rmw_fastrtps',
        )
    )
    print_table('Tracker', rows)


CLUTTER = (0, 5, 20)


def association_rows(system) -> list:
    """Sensing's gate over a slot of 1 + k echoes, and BobTracker's PDA slot with all of them as
    candidates (the worst case: a 25 m gate holds about one of 20 clutter echoes spread over the
    area's 1365 m of ranges), on range and range rate."""
    from isac_common import model
    from isac_common.params import TrackerParams
    from isac_common.params import SensingParams
    from isac_sensing.sensing import pick_bob_echo
    from isac_tracker.ekf import BobTracker
    from isac_tracker.initiator import FeedbackReport

    rng = np.random.default_rng(1)
    slots = 3000
    rows = []
    uav, bob = np.array([400.0, 420.0]), np.array([450.0, 470.0])
    true_range = float(model.slant_range_m(uav, bob, system.altitude_m))
    for clutter in CLUTTER:
        ranges = np.concatenate([[true_range], rng.uniform(system.altitude_m, system.max_range_m, clutter)])
        delays = model.delay_from_range_s(ranges)
        snrs = np.concatenate([[20.0], rng.uniform(0.0, 20.0, clutter)])
        rows.append(
            Row(
                f'sensing gate, 1 + {clutter} clutter echoes',
                timed(lambda i: pick_bob_echo(delays, snrs, true_range + 1.0, SensingParams()), slots),
                'pick_bob_echo',
            )
        )
        tracker = BobTracker(system, TrackerParams(measurement='range_doppler', association='pda'))
        report = FeedbackReport(bob, np.array([10.0, 0.0]), None)
        candidates = np.column_stack([true_range + rng.normal(0, 2.0, 1 + clutter), rng.normal(0, 3.0, 1 + clutter)])
        tracker.step(0, uav, true_range, 4.0, report, 0.0, candidates)
        samples = timed(
            lambda i: tracker.step(
                i + 1,
                uav + [0.1 * i, 0.0],
                float(candidates[0, 0]),
                4.0,
                report if (i + 1) % 10 == 0 else None,
                float(candidates[0, 1]),
                candidates,
            ),
            slots,
        )
        rows.append(
            Row(
                f'BobTracker.step, PDA on range + Doppler, {1 + clutter} candidates',
                samples,
                'every echo inside the gate',
            )
        )
    return rows


def eve_rows(system) -> list:
    """Eve's particle filter, one slot (move, weigh, resample when degenerate, estimate, predict)."""
    from isac_common import model
    from isac_common.params import EveParams, TrackerParams
    from isac_tracker.eve import EveTracker

    rng = np.random.default_rng(2)
    slots = 500
    rows = []
    eve_xy = np.array([650.0, 300.0])
    for clutter in CLUTTER:
        tracker = EveTracker(system, TrackerParams(measurement='range_doppler'), EveParams(source='tracked'))
        uavs = np.array([400.0, 420.0]) + np.outer(np.arange(slots), [3.0, 1.0])
        echoes = [
            np.column_stack(
                [
                    np.concatenate(
                        [
                            [float(model.slant_range_m(q, eve_xy, system.altitude_m))],
                            rng.uniform(system.altitude_m, system.max_range_m, clutter),
                        ]
                    ),
                    rng.normal(0.0, 3.0, 1 + clutter),
                ]
            )
            for q in uavs
        ]
        rows.append(
            Row(
                f'EveTracker.step, {tracker.params.particles} particles, 1 + {clutter} other echoes',
                timed(lambda i: tracker.step(i, uavs[i], echoes[i]), slots),
                'range + Doppler',
            )
        )
    return rows


def node_slot_latencies(slots: int) -> np.ndarray:
    import time

    import rclpy
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import Range

    from isac_ros.qos import SLOT_QOS
    from isac_ros.ros_convert import pose_msg, slot_stamp
    from isac_tracker.tracker_node import TrackerNode

    ctx = Context()
    rclpy.init(context=ctx)
    node = TrackerNode(context=ctx, autostart=True)
    probe = rclpy.create_node('bench_probe', context=ctx)
    got = []
    probe.create_subscription(PoseStamped, '/isac/bob/predicted', lambda m: got.append(m), SLOT_QOS)
    pub_pose = probe.create_publisher(PoseStamped, '/isac/uav/pose', SLOT_QOS)
    pub_range = probe.create_publisher(Range, '/isac/bob/range', SLOT_QOS)
    pub_fb = probe.create_publisher(Odometry, '/isac/bob/feedback', SLOT_QOS)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    executor.add_node(probe)
    while (
        min(p.get_subscription_count() for p in (pub_pose, pub_range, pub_fb)) == 0
        or probe.count_publishers('/isac/bob/predicted') == 0
    ):
        executor.spin_once(timeout_sec=0.01)
    out = np.empty(slots)
    dt = node.system.slot_s
    for n in range(slots):
        start = time.perf_counter()
        if n % 10 == 0:
            fb = Odometry()
            fb.header.stamp = slot_stamp(n, dt)
            fb.pose.pose.position.x, fb.pose.pose.position.y = 350.0 + n, 470.0 + n
            fb.twist.twist.linear.x = fb.twist.twist.linear.y = 10.0
            pub_fb.publish(fb)
        pub_pose.publish(pose_msg([500.0, 500.0], 50.0, n, dt))
        r = Range()
        r.header.stamp = slot_stamp(n, dt)
        r.range, r.variance = 200.0, 4.0
        pub_range.publish(r)
        while len(got) <= n:
            executor.spin_once(timeout_sec=0.01)
        out[n] = time.perf_counter() - start
    executor.shutdown()
    node.destroy_node()
    probe.destroy_node()
    ctx.try_shutdown()
    return out
