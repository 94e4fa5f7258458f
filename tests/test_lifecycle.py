"""The onboard nodes as managed (lifecycle) nodes, driven through every transition by their
lifecycle services as `ros2 lifecycle set` or launch would, with what they publish in each state."""

from __future__ import annotations

import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import Log
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from sensor_msgs.msg import PointCloud2, Range
from std_msgs.msg import Header

from isac_common import model
from isac_ros.echo_cloud import echo_cloud
from isac_common.params import SystemParams
from isac_ros.qos import LATCHED_QOS
from isac_ros.ros_convert import pose_msg, slot_stamp
from isac_planner.planner_node import PlannerNode
from isac_sensing.sensing_node import SensingNode
from isac_tracker.initiator import FeedbackReport
from isac_tracker.tracker_node import TrackerNode
from rosutil import Probe, make_executor, ros_context, spin_until
from test_planner_node import eve_path_msg
from test_tracker_node import P0, feedback_msg, range_msg

pytestmark = pytest.mark.ros

SYSTEM = SystemParams()
DT = SYSTEM.slot_s
UAV = np.array([500.0, 500.0])
BOB = np.array([520.0, 480.0])


def cloud(slot):
    d = float(model.slant_range_m(UAV, BOB, SYSTEM.altitude_m))
    return echo_cloud(model.delay_from_range_s([d]), [0.0], [20.0], Header(stamp=slot_stamp(slot, DT), frame_id='uav'))


def sensing_inputs(probe, slot):
    probe.publisher('/isac/uav/pose', PoseStamped).publish(pose_msg(UAV, SYSTEM.altitude_m, slot, DT))
    probe.publisher('/isac/echoes', PointCloud2).publish(cloud(slot))
    probe.publisher('/isac/bob/predicted', PoseStamped).publish(pose_msg(BOB, 0.0, slot, DT))


def tracker_inputs(probe, slot):
    d = float(model.slant_range_m(UAV, BOB, SYSTEM.altitude_m))
    probe.publisher('/isac/uav/pose', PoseStamped).publish(pose_msg(UAV, SYSTEM.altitude_m, slot, DT))
    probe.publisher('/isac/bob/range', Range).publish(range_msg(slot, d))
    if slot % 10 == 0:
        report = FeedbackReport(BOB, np.array([1.0, 0.0]), P0)
        probe.publisher('/isac/bob/feedback', Odometry).publish(feedback_msg(slot, report))


def planner_inputs(probe, slot):
    probe.publisher('/isac/eve/path', Path, LATCHED_QOS).publish(eve_path_msg())
    probe.publisher('/isac/uav/pose', PoseStamped).publish(pose_msg(UAV, SYSTEM.altitude_m, slot - 1, DT))
    probe.publisher('/isac/bob/predicted', PoseStamped).publish(pose_msg(BOB, 0.0, slot, DT))


# node class, its inputs for one slot, the output topic, its input topics, a bad parameter
NODES = {
    'sensing_node': (
        SensingNode,
        sensing_inputs,
        ('/isac/bob/range', Range),
        ['/isac/echoes', '/isac/uav/pose', '/isac/bob/predicted'],
        Parameter('gate_m', value=-1.0),
    ),
    'tracker_node': (
        TrackerNode,
        tracker_inputs,
        ('/isac/bob/predicted', PoseStamped),
        ['/isac/bob/range', '/isac/uav/pose', '/isac/bob/feedback'],
        Parameter('tracking_period_slots', value=0),
    ),
    'planner_node': (
        PlannerNode,
        planner_inputs,
        ('/isac/uav/waypoint', PoseStamped),
        ['/isac/bob/predicted', '/isac/uav/pose', '/isac/eve/path'],
        Parameter('alpha', value=2.0),
    ),
}


class Lifecycle:
    """The node under test, a probe, and the probe's clients of the node's lifecycle services."""

    def __init__(self, ctx, name, overrides=()):
        cls, self.feed, (self.out_topic, out_type), self.inputs, _ = NODES[name]
        self.node = cls(context=ctx, parameter_overrides=list(overrides))
        self.probe = Probe(ctx, {self.out_topic: out_type})
        self.logs: list[str] = []
        self.probe.create_subscription(Log, '/rosout', lambda m: self.logs.append(m.msg), QoSProfile(depth=100))
        self.change_client = self.probe.create_client(ChangeState, f'/{name}/change_state')
        self.state_client = self.probe.create_client(GetState, f'/{name}/get_state')
        self.executor = make_executor(ctx, self.node, self.probe)
        for topic in self.inputs:
            self.probe.publisher(
                topic,
                PoseStamped
                if 'pose' in topic or 'predicted' in topic
                else {
                    '/isac/echoes': PointCloud2,
                    '/isac/bob/range': Range,
                    '/isac/bob/feedback': Odometry,
                    '/isac/eve/path': Path,
                }[topic],
                *([LATCHED_QOS] if topic == '/isac/eve/path' else []),
            )

    def _call(self, client, request):
        spin_until(self.executor, client.service_is_ready)
        future = client.call_async(request)
        spin_until(self.executor, future.done)
        return future.result()

    def change(self, label) -> bool:
        return self._call(self.change_client, ChangeState.Request(transition=Transition(label=label))).success

    def state(self) -> str:
        return self._call(self.state_client, GetState.Request()).current_state.label

    def output_publishers(self) -> int:
        return self.probe.count_publishers(self.out_topic)

    def input_subscriptions(self) -> int:
        return sum(self.probe.count_subscribers(t) for t in self.inputs)

    def slot_outputs(self, slot, settle_s=1.0) -> int:
        """Feed one slot and count what comes out on the output topic meanwhile."""
        before = len(self.probe.received[self.out_topic])
        self.feed(self.probe, slot)
        end = time.monotonic() + settle_s
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
        return len(self.probe.received[self.out_topic]) - before

    def wait_output(self, slot, feed=True):
        """Feed ``slot`` (unless its inputs were published already) until its output, stamped
        with the slot it is for, comes."""
        stamp = slot_stamp(slot + (1 if self.out_topic == '/isac/bob/predicted' else 0), DT)

        fed = [0.0]

        def came():
            # Now and then, not at every spin: a burst of repeats would starve the other inputs.
            if feed and time.monotonic() - fed[0] > 1.0:
                self.feed(self.probe, slot)
                fed[0] = time.monotonic()
            return any(m.header.stamp == stamp for m in self.probe.received[self.out_topic])

        spin_until(self.executor, came)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.probe.destroy_node()


@pytest.mark.parametrize('name', list(NODES))
def test_every_transition_by_service_and_what_each_state_publishes(name):
    with ros_context() as ctx:
        lc = Lifecycle(ctx, name)
        # unconfigured: no endpoint of the contract at all
        assert lc.state() == 'unconfigured'
        assert lc.output_publishers() == 0 and lc.input_subscriptions() == 0
        # configure: parameters checked, core and publishers made; deaf and mute until activated
        assert lc.change('configure') and lc.state() == 'inactive'
        spin_until(lc.executor, lambda: lc.output_publishers() == 1)
        assert lc.input_subscriptions() == 0
        first = 1 if name == 'planner_node' else 0  # the planner's slot 1 is planned from q[0]
        assert lc.slot_outputs(first, settle_s=0.5) == 0
        # activate: subscribes (the inputs' history comes with it) and publishes
        assert lc.change('activate') and lc.state() == 'active'
        spin_until(lc.executor, lambda: lc.input_subscriptions() == len(lc.inputs))
        lc.wait_output(first, feed=False)
        lc.wait_output(first + 1)
        # deactivate: unsubscribed, nothing more goes out (the planner sends no waypoint)
        assert lc.change('deactivate') and lc.state() == 'inactive'
        spin_until(lc.executor, lambda: lc.input_subscriptions() == 0)
        assert lc.slot_outputs(first + 2) == 0
        # activate again: what came meanwhile is handed over and acted on, then new slots
        assert lc.change('activate') and lc.state() == 'active'
        spin_until(lc.executor, lambda: lc.input_subscriptions() == len(lc.inputs))
        lc.wait_output(first + 2, feed=False)
        lc.wait_output(first + 3)
        # deactivate, cleanup: every endpoint released
        assert lc.change('deactivate') and lc.change('cleanup') and lc.state() == 'unconfigured'
        spin_until(lc.executor, lambda: lc.output_publishers() == 0 and lc.input_subscriptions() == 0)
        # configure again (parameters re-read), then shutdown from inactive
        assert lc.change('configure') and lc.state() == 'inactive'
        spin_until(lc.executor, lambda: lc.output_publishers() == 1)
        assert lc.change('shutdown') and lc.state() == 'finalized'
        spin_until(lc.executor, lambda: lc.output_publishers() == 0)
        lc.close()


@pytest.mark.parametrize('name', list(NODES))
def test_an_invalid_parameter_fails_configure_with_its_name(name):
    bad = NODES[name][4]
    with ros_context() as ctx:
        lc = Lifecycle(ctx, name, [bad])
        assert not lc.change('configure')
        assert lc.state() == 'unconfigured'  # still there, nothing built, ready for a corrected try
        assert f"'{bad.name}'" in lc.node.configure_error
        spin_until(lc.executor, lambda: any('configure failed' in m and f"'{bad.name}'" in m for m in lc.logs))
        assert lc.output_publishers() == 0
        lc.close()


def test_autostart_configures_and_activates_without_a_manager():
    with ros_context() as ctx:
        node = PlannerNode(context=ctx, parameter_overrides=[Parameter('autostart', value=1)])
        assert node.active and node.planner is not None
        node.destroy_node()
