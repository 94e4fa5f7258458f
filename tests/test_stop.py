"""What a stopping node does before it goes (isac_ros.ros_params.run_node's teardown): it waits
for its readers to acknowledge what it published, and a recorder takes what is already queued for
it. Real rclpy over rmw_fastrtps, in-process."""

from __future__ import annotations

import pytest

import time

import rclpy.task
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from isac_ros.qos import SLOT_QOS
from isac_ros.ros_params import take_what_is_queued, wait_for_acknowledgements
from rosutil import ros_context

pytestmark = pytest.mark.ros

TOPIC = '/test_stop/pose'
SENT = 150


class Taker(Node):
    """Counts what it takes, as the recorder does."""

    def __init__(self, context) -> None:
        super().__init__('test_taker', context=context)
        self.messages_taken = 0
        self.create_subscription(PoseStamped, TOPIC, self.on_message, SLOT_QOS)

    def on_message(self, _msg) -> None:
        self.messages_taken += 1


def test_a_late_reader_gets_the_whole_history_before_the_writer_and_the_reader_stop():
    with ros_context() as context:
        talker = Node('test_talker', context=context)
        publisher = talker.create_publisher(PoseStamped, TOPIC, SLOT_QOS)
        for n in range(SENT):
            msg = PoseStamped()
            msg.header.stamp.sec = n
            publisher.publish(msg)
        taker = Taker(context)  # joins after everything was sent: the history is all it gets
        while talker.count_subscribers(TOPIC) < 1 or taker.count_publishers(TOPIC) < 1:
            time.sleep(0.01)  # until the two have matched (the test's time limit bounds it)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(taker)
        wait_for_acknowledgements(talker)  # bounded: returns whatever the readers do
        assert taker.messages_taken == 0  # nothing spun yet: all of it is queued
        take_what_is_queued(executor, taker, rclpy.task.Future())
        assert taker.messages_taken == SENT
        idle = Node('test_idle', context=context)  # no messages_taken: nothing to drain, returns at once
        take_what_is_queued(executor, idle, rclpy.task.Future())
        executor.shutdown()


@pytest.mark.process
def test_a_restarted_recorder_names_a_topic_that_never_came_again(tmp_path):
    """record --append waits to hear again every topic of the bag's earlier files
    (record.HISTORY_TEXT); with no writer left it logs no such mark and names the topic at its close."""
    import signal

    from rclpy.serialization import serialize_message

    from isac_bringup.bag import BagWriter
    from isac_ros.ros_convert import pose_msg
    from procutil import exe, stop_with

    bag = tmp_path / 'bag'
    writer = BagWriter(bag)
    writer.add_topic('/isac/uav/pose', 'geometry_msgs/msg/PoseStamped')
    writer.write('/isac/uav/pose', serialize_message(pose_msg([1.0, 2.0], 50.0, 0, 0.1)), 1)
    writer.close()
    status, out = stop_with([exe('isac_bringup', 'record'), '--out', str(bag), '--append'], signal.SIGINT, 'recorder')
    assert status == 0, out
    assert 'received the history of every topic' not in out
    assert 'no message came again on /isac/uav/pose' in out, out


def test_the_recorder_logs_receive_times_on_the_node_clock(tmp_path):
    """On wall time the system clock (read without an rclpy Time); on sim time the simulated one,
    which is 0 until a /clock has come."""
    from rclpy.parameter import Parameter
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    from isac_bringup.bag import BagWriter, read_messages
    from isac_bringup.record import Recorder

    data = serialize_message(Clock())
    for sim_time in (False, True):
        bag = tmp_path / f'sim_time_{sim_time}'
        writer = BagWriter(bag)
        with ros_context() as context:
            recorder = Recorder(
                writer, context=context, parameter_overrides=[Parameter('use_sim_time', value=sim_time)]
            )
            before = time.time_ns()
            recorder.on_message('/clock', data)
            after = time.time_ns()
            recorder.destroy_node()
        writer.close()
        [log_ns] = [log for _, _, log, _, _ in read_messages(bag)]
        if sim_time:
            assert log_ns == 0
        else:
            assert before <= log_ns <= after
