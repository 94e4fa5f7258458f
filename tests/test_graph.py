"""The whole graph in one process over rmw_fastrtps: the same answers as the plain loop."""

from __future__ import annotations

import numpy as np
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


def short_scenario(tmp_path, slots, **run):
    data = yaml.safe_load(default_scenario_path().read_text())
    data['run'].update(slots=slots, **run)
    path = tmp_path / 'scenario.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def test_four_nodes_in_lockstep_equal_the_plain_loop(tmp_path):
    slots = 100
    path = short_scenario(tmp_path, slots, clutter_echoes=3)
    expected = run_closed_loop(load_scenario(path))
    with ros_context() as ctx:
        sim = SimNode(context=ctx, parameter_overrides=[Parameter('scenario_file', value=str(path)),
                                                        Parameter('start_delay_s', value=0.0),
                                                        Parameter('lockstep_timeout_s', value=60.0)])
        nodes = [sim, SensingNode(context=ctx), TrackerNode(context=ctx), PlannerNode(context=ctx)]
        probe = Probe(ctx, {'/isac/uav/waypoint': PoseStamped, '/isac/bob/predicted': PoseStamped,
                            '/isac/uav/pose': PoseStamped})
        executor = MultiThreadedExecutor(num_threads=4, context=ctx)
        for node in nodes + [probe]:
            executor.add_node(node)
        spin_until(executor, lambda: sim.finished, timeout_s=300.0)
        spin_until(executor, lambda: len(probe.received['/isac/uav/waypoint']) >= slots)
        received = {k: list(v) for k, v in probe.received.items()}
        assert sim.timeouts == 0
        executor.shutdown()
        for node in nodes + [probe]:
            node.destroy_node()

    def xy(msgs):
        ordered = sorted(msgs, key=lambda m: (m.header.stamp.sec, m.header.stamp.nanosec))
        return np.array([[m.pose.position.x, m.pose.position.y] for m in ordered])

    waypoints, predictions, poses = (xy(received[t]) for t in ('/isac/uav/waypoint', '/isac/bob/predicted',
                                                              '/isac/uav/pose'))
    assert len(poses) == slots
    np.testing.assert_allclose(poses, expected.uav_xy, rtol=0, atol=1e-9)
    np.testing.assert_allclose(predictions[:slots], expected.predicted_next_xy, rtol=0, atol=1e-9)
    np.testing.assert_allclose(waypoints[:slots], expected.waypoint_xy, rtol=0, atol=1e-9)
    # The rates follow from the same positions: equal too.
    from isac_sensing.model import link_rates_bps
    rb, rw, rs = link_rates_bps(expected.scenario.system, poses, expected.bob_xy, expected.eve_xy)
    np.testing.assert_allclose(rs, expected.secrecy_bps, rtol=0, atol=1e-9)
