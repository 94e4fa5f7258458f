"""What a stopping node does before it goes (isac_common.ros_params.run_node's teardown): it waits
for its readers to acknowledge what it published, and a recorder takes what is already queued for
it. Real rclpy over rmw_fastrtps, in-process."""

from __future__ import annotations

import time

import rclpy.task
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from isac_common.qos import SLOT_QOS
from isac_common.ros_params import take_what_is_queued, wait_for_acknowledgements
from rosutil import WAIT_S, ros_context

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
        deadline = time.monotonic() + WAIT_S
        while talker.count_subscribers(TOPIC) < 1 or taker.count_publishers(TOPIC) < 1:
            assert time.monotonic() < deadline, 'the two never matched'
            time.sleep(0.01)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(taker)
        wait_for_acknowledgements(talker)  # bounded: returns whatever the readers do
        assert taker.messages_taken == 0  # nothing spun yet: all of it is queued
        take_what_is_queued(executor, taker, rclpy.task.Future())
        assert taker.messages_taken == SENT
        idle = Node('test_idle', context=context)  # no messages_taken: nothing to drain, returns at once
        take_what_is_queued(executor, idle, rclpy.task.Future())
        executor.shutdown()
