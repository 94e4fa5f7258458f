"""sim_node's pacing, against real rclpy nodes that stand in for the onboard graph by name."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import PointCloud2, Range

from isac_sensing.params import ParameterError
from isac_sensing.qos import LATCHED_QOS, SLOT_QOS
from isac_sensing.ros_convert import pose_msg
from isac_sim.sim_node import SimNode
from rosutil import make_executor, ros_context, spin_until
from test_graph import short_scenario


def silent_graph(ctx):
    """sensing_node, tracker_node and planner_node with the contract's endpoints, publishing nothing:
    sim_node sees its graph complete, and no waypoint ever comes unless the test sends one."""
    nodes = {name: Node(name, context=ctx) for name in ('sensing_node', 'tracker_node', 'planner_node')}
    poses = {name: [] for name in nodes}
    for name, node in nodes.items():
        node.create_subscription(PoseStamped, '/isac/uav/pose', poses[name].append, SLOT_QOS)
    nodes['sensing_node'].create_subscription(PointCloud2, '/isac/echoes', lambda m: None, SLOT_QOS)
    nodes['sensing_node'].create_subscription(PoseStamped, '/isac/bob/predicted', lambda m: None, SLOT_QOS)
    nodes['sensing_node'].create_publisher(Range, '/isac/bob/range', SLOT_QOS)
    nodes['tracker_node'].create_subscription(Odometry, '/isac/bob/feedback', lambda m: None, SLOT_QOS)
    nodes['tracker_node'].create_subscription(Range, '/isac/bob/range', lambda m: None, SLOT_QOS)
    nodes['tracker_node'].create_publisher(PoseStamped, '/isac/bob/predicted', SLOT_QOS)
    nodes['planner_node'].create_subscription(PoseStamped, '/isac/bob/predicted', lambda m: None, SLOT_QOS)
    nodes['planner_node'].create_subscription(Path, '/isac/eve/path', lambda m: None, LATCHED_QOS)
    waypoint = nodes['planner_node'].create_publisher(PoseStamped, '/isac/uav/waypoint', SLOT_QOS)
    return nodes, poses['planner_node'], waypoint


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
    with sim_in_silent_graph(short_scenario(tmp_path, 6), lockstep=0) as (node, poses, waypoint, executor):
        spin_until(executor, lambda: len(poses) >= 1)
        start = np.array([poses[0].pose.position.x, poses[0].pose.position.y])
        waypoint.publish(pose_msg(start + [3.0, 4.0], 50.0, 1, 0.1))  # on time for slot 1 only
        spin_until(executor, lambda: node.finished and len(poses) >= 6)
        xy = np.array([[p.pose.position.x, p.pose.position.y] for p in poses])
        late = node.late_slots
    np.testing.assert_allclose(xy[1], start + [3.0, 4.0])
    np.testing.assert_array_equal(xy[2:], np.repeat(xy[1:2], 4, axis=0))  # no waypoint: it stays
    assert late == 4  # slots 2 to 5 had no waypoint in time; none is counted past the last slot


def test_lockstep_advances_after_its_timeout_and_counts_it(tmp_path):
    with sim_in_silent_graph(short_scenario(tmp_path, 3), lockstep_timeout_s=0.2) as (node, _, _, executor):
        spin_until(executor, lambda: node.finished)
        timeouts = node.timeouts
    assert timeouts == 3  # no waypoint for slots 1, 2 and the end of slot 2


def test_bad_scenario_file_is_refused_by_name(tmp_path):
    with ros_context() as ctx:
        with pytest.raises(ParameterError, match='does not exist'):
            sim(ctx, tmp_path / 'missing.yaml')
        bad = tmp_path / 'bad.yaml'
        bad.write_text('run: {slots: -1}\n')
        with pytest.raises(ParameterError, match="'slots' = -1"):
            sim(ctx, bad)
