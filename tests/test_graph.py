"""The whole graph in one process over rmw_fastrtps: the same answers as the plain loop."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from rclpy.executors import MultiThreadedExecutor
from rclpy.parameter import Parameter

from isac_planner.planner_node import PlannerNode
from isac_sensing.sensing_node import SensingNode
from isac_sim.loop import run_closed_loop
from isac_sim.sim_node import SimNode
from isac_sim.world import default_scenario_path, load_scenario
from isac_tracker.tracker_node import TrackerNode
from rosutil import Probe, ros_context, spin_until

pytestmark = pytest.mark.ros


def short_scenario(tmp_path, slots, **run):
    data = yaml.safe_load(default_scenario_path().read_text())
    data['run'].update(slots=slots, **run)
    path = tmp_path / 'scenario.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


# The paper's system; a receding horizon with the expected rate and a worst-case Eve (which reads
# Bob's predicted state off isac/bob/predicted_state, and Eve's path 5 slots ahead); the
# Doppler-aided tracker (which reads Bob's echo off isac/bob/echo), with PDA over the echoes in
# sensing's gate (the scenario has clutter). (planner, tracker) parameters.
MODES = {
    'paper': ({}, {}, {}),
    'horizon': (
        {'horizon_slots': 5, 'objective': 'expected', 'eve_position_std_m': 10.0, 'eve_model': 'worst_case'},
        {},
        {},
    ),
    'doppler': ({}, {'measurement': 'range_doppler'}, {}),
    'doppler-pda': ({}, {'measurement': 'range_doppler', 'association': 'pda'}, {}),
    # Eve tracked from her echoes (tracker and planner both take the eve_ group), with a
    # horizon planner that carries her predicted state forward.
    'eve-tracked': (
        {'horizon_slots': 3},
        {'measurement': 'range_doppler'},
        {
            'source': 'tracked',
            'prior_x_m': 650.0,
            'prior_y_m': 300.0,
            'prior_std_m': 30.0,
            'particles': 500,
            'path_fallback': 0,
        },
    ),
    'eve-tracked-range-pda': ({}, {'association': 'pda'}, {'source': 'tracked', 'particles': 500, 'path_fallback': 0}),
    # With the ones above, every combination of the sensing switches (measurement x association
    # x Eve's source) runs on the graph; these three on fewer slots (SHORT_MODES).
    'range-pda': ({}, {'association': 'pda'}, {}),
    'eve-tracked-range': ({}, {}, {'source': 'tracked', 'particles': 500, 'path_fallback': 0}),
    'eve-tracked-doppler-pda': (
        {},
        {'measurement': 'range_doppler', 'association': 'pda'},
        {'source': 'tracked', 'particles': 500, 'path_fallback': 0},
    ),
    # radar.model: waveform (a fourth group, the scenario's radar section): the simulator sends the
    # frame, sensing_node's front end finds the echoes in it, each range with its own variance.
    'waveform': ({}, {}, {}, {'model': 'waveform'}),
    # planner.sensing: bob at alpha = 0, where the paper's plan flies out of the radar's reach of
    # Bob: the planner reads the radar's group and Bob's predicted covariance off the graph, and
    # with the Doppler the tracker's group too (the range rate's information, keep_sensing).
    'waveform-keep-sensing': (
        {'sensing': 'bob', 'max_bob_position_std_m': 2.5, 'alpha': 0.0},
        {'measurement': 'range_doppler'},
        {},
        {'model': 'waveform'},
    ),
    # planner.sensing: both, Eve tracked without a prior: the planner searches for her from her
    # cloud on isac/eve/cloud (isac_planner.find_eve) while keeping Bob's restriction.
    'find-eve-range': ({'sensing': 'eve'}, {}, {'source': 'tracked', 'particles': 500, 'path_fallback': 0}),
    'find-eve-both-doppler': (
        {'sensing': 'both'},
        {'measurement': 'range_doppler'},
        {'source': 'tracked', 'particles': 500, 'path_fallback': 0},
    ),
    'waveform-doppler-pda-eve-tracked': (
        {},
        {'measurement': 'range_doppler', 'association': 'pda'},
        {'source': 'tracked', 'particles': 500, 'path_fallback': 0},
        {'model': 'waveform'},
    ),
}
SHORT_MODES = {
    'range-pda',
    'eve-tracked-range',
    'eve-tracked-doppler-pda',
    'find-eve-range',
    'waveform-doppler-pda-eve-tracked',
}


@pytest.mark.parametrize('mode', MODES)
def test_four_nodes_in_lockstep_equal_the_plain_loop(tmp_path, mode):
    slots = 40 if mode in SHORT_MODES else 100
    planner, tracker, eve, *more = MODES[mode]
    radar = more[0] if more else {}
    path = short_scenario(tmp_path, slots, clutter_echoes=3, eve_path_error_std_m=10.0 if planner else 0.0)
    data = yaml.safe_load(path.read_text())
    data['eve'] = eve  # the scenario's eve section: with source tracked the simulator gives Eve an echo
    data['radar'] = radar
    path.write_text(yaml.safe_dump(data))
    expected = run_closed_loop(
        load_scenario(
            path, {**{f'planner.{k}': v for k, v in planner.items()}, **{f'tracker.{k}': v for k, v in tracker.items()}}
        )
    )
    eve_params = [Parameter(f'eve_{k}', value=v) for k, v in eve.items()]
    with ros_context() as ctx:
        sim = SimNode(
            context=ctx,
            parameter_overrides=[
                Parameter('scenario_file', value=str(path)),
                Parameter('start_delay_s', value=0.0),
                Parameter('lockstep_timeout_s', value=60.0),
            ],
        )
        # On sim time, as run starts them: a lockstep graph is no real time, and only the simulator's
        # clock says how far the loop has come (a slot of this in-process graph may take 0.5 s).
        on_sim_time = [Parameter('use_sim_time', value=True)]
        nodes = [
            sim,
            SensingNode(
                context=ctx,
                autostart=True,
                parameter_overrides=on_sim_time + [Parameter(f'radar_{k}', value=v) for k, v in radar.items()],
            ),
            TrackerNode(
                context=ctx,
                autostart=True,
                parameter_overrides=on_sim_time + eve_params + [Parameter(k, value=v) for k, v in tracker.items()],
            ),
        ]
        nodes.append(
            PlannerNode(
                context=ctx,
                autostart=True,
                parameter_overrides=on_sim_time
                + eve_params
                + [Parameter(k, value=v) for k, v in planner.items()]
                + [Parameter(f'radar_{k}', value=v) for k, v in radar.items()]
                + [Parameter(f'tracker_{k}', value=v) for k, v in tracker.items()],
            )
        )
        probe = Probe(
            ctx, {'/isac/uav/waypoint': PoseStamped, '/isac/bob/predicted': PoseStamped, '/isac/uav/pose': PoseStamped}
        )
        executor = MultiThreadedExecutor(num_threads=4, context=ctx)
        for node in nodes + [probe]:
            executor.add_node(node)
        spin_until(executor, lambda: sim.finished)
        spin_until(executor, lambda: len(probe.received['/isac/uav/waypoint']) >= slots)
        received = {k: list(v) for k, v in probe.received.items()}
        assert sim.timeouts == 0
        executor.shutdown()
        for node in nodes + [probe]:
            node.destroy_node()

    def xy(msgs):
        ordered = sorted(msgs, key=lambda m: (m.header.stamp.sec, m.header.stamp.nanosec))
        return np.array([[m.pose.position.x, m.pose.position.y] for m in ordered])

    waypoints, predictions, poses = (
        xy(received[t]) for t in ('/isac/uav/waypoint', '/isac/bob/predicted', '/isac/uav/pose')
    )
    assert len(poses) == slots
    np.testing.assert_allclose(poses, expected.uav_xy, rtol=0, atol=1e-9)
    np.testing.assert_allclose(predictions[:slots], expected.predicted_next_xy, rtol=0, atol=1e-9)
    np.testing.assert_allclose(waypoints[:slots], expected.waypoint_xy, rtol=0, atol=1e-9)
    # The rates follow from the same positions: equal too.
    from isac_common.model import link_rates_bps

    rb, rw, rs = link_rates_bps(expected.scenario.system, poses, expected.bob_xy, expected.eve_xy)
    np.testing.assert_allclose(rs, expected.secrecy_bps, rtol=0, atol=1e-9)
    if planner:  # the world put Eve off her path
        assert np.max(np.hypot(*(expected.eve_xy - [expected.scenario.eve_xy(n) for n in range(slots)]).T)) > 1.0
    if eve.get('prior_std_m'):  # the planner flew against the track, which was usable for most of the run
        assert np.nanmean(expected.eve_track_usable) > 0.5
        np.testing.assert_allclose(
            expected.eve_planned_xy[expected.eve_track_usable == 1],
            expected.eve_estimate_xy[expected.eve_track_usable == 1],
            atol=2.0,
        )
    if eve:  # Eve's track ran in the loop the graph equals
        assert np.all(np.isfinite(expected.eve_estimate_xy)) and not np.any(np.isnan(expected.eve_track_usable))
    if planner.get('sensing') in ('eve', 'both'):  # the search flew, from the cloud the graph carried
        assert 0 < np.sum(expected.eve_searching) < slots
    if planner.get('sensing') == 'bob':  # the restriction was in play: the waypoints differ from the paper's on it
        free = run_closed_loop(load_scenario(path, {'planner.alpha': planner['alpha']}))
        assert np.max(np.hypot(*(free.waypoint_xy - expected.waypoint_xy).T)) > 1.0
    if (planner or tracker or radar) and mode not in SHORT_MODES:  # and the mode flew otherwise than the paper's system
        paper = run_closed_loop(load_scenario(path, {'radar.model': 'measurement'}))
        assert np.max(np.hypot(*(paper.waypoint_xy - expected.waypoint_xy).T)) > 0.01  # the graph matched to 1e-9


def test_planner_failsafe_holds_and_reports_while_the_tracker_is_gone(tmp_path):
    """The in-process graph on sim time: the tracker leaves, the simulator goes degraded instead of
    stalling, the planner holds and says ERROR; a new tracker comes, catches up, and all is OK again."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from isac_common.slots import slot_of

    # While degraded the simulator moves on every dt of wall time, so the slots the tracker's
    # return takes depend on this machine's speed (12 s, 116 slots, in one loaded CI run): enough
    # slots that at least 20 are left after a return of up to 21 s.
    slots = 260
    path = short_scenario(tmp_path, slots)
    on_sim_time = [Parameter('use_sim_time', value=True)]
    with ros_context() as ctx:
        sim = SimNode(
            context=ctx,
            parameter_overrides=[
                Parameter('scenario_file', value=str(path)),
                Parameter('start_delay_s', value=0.0),
                Parameter('lockstep_timeout_s', value=30.0),
            ],
        )
        tracker = TrackerNode(context=ctx, autostart=True, parameter_overrides=on_sim_time)
        nodes = [
            sim,
            SensingNode(context=ctx, autostart=True, parameter_overrides=on_sim_time),
            tracker,
            PlannerNode(context=ctx, autostart=True, parameter_overrides=on_sim_time),
        ]
        probe = Probe(
            ctx, {'/isac/uav/waypoint': PoseStamped, '/isac/uav/pose': PoseStamped, '/diagnostics': DiagnosticArray}
        )
        executor = MultiThreadedExecutor(num_threads=4, context=ctx)
        for node in nodes + [probe]:
            executor.add_node(node)

        def planner_levels():
            return [
                (slot_of(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, 0.1), s.level)
                for m in probe.received['/diagnostics']
                for s in m.status
                if s.name == 'planner_node'
            ]

        spin_until(executor, lambda: sim.world.slot >= 30)
        executor.remove_node(tracker)
        tracker.destroy_node()
        spin_until(
            executor,
            lambda: sum(level == DiagnosticStatus.ERROR for _, level in planner_levels()) >= 10,
        )
        # No timeout could have fired (30 s): the simulator saw the tracker leave the graph.
        assert sim.timeouts == 0 and 'tracker_node left the ROS graph' in sim.degraded_reason
        tracker = TrackerNode(context=ctx, autostart=True, parameter_overrides=on_sim_time)
        executor.add_node(tracker)
        nodes[2] = tracker
        spin_until(executor, lambda: sim.finished)
        degraded, catch_up = sim.degraded_slots, tracker.catch_up_counts['catch_up_slots']
        received = {k: list(v) for k, v in probe.received.items()}
        levels = planner_levels()
        executor.shutdown()
        for node in nodes + [probe]:
            node.destroy_node()

    def by_slot(msgs):
        return {slot_of(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, 0.1): m for m in msgs}

    waypoints, poses = by_slot(received['/isac/uav/waypoint']), by_slot(received['/isac/uav/pose'])
    errors = [slot for slot, level in levels if level == DiagnosticStatus.ERROR]
    assert len(errors) >= 10 and degraded >= 10 and catch_up > 0
    for slot in errors:  # the failsafe's waypoint is the pose it planned from: it holds
        hold = waypoints[slot].pose.position
        pose = poses[slot - 1].pose.position
        assert (hold.x, hold.y) == (pose.x, pose.y)
    after = [level for slot, level in levels if slot > max(errors)]
    assert len(after) >= 20 and all(level != DiagnosticStatus.ERROR for level in after)
    assert sorted(poses) == list(range(slots))
