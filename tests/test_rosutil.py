"""The test helpers' own promise: a test that fails inside ros_context leaves no node behind whose
writers a later test in the same process (the same DDS domain) would hear."""

from __future__ import annotations

import pytest
from geometry_msgs.msg import PoseStamped

from isac_ros.qos import SLOT_QOS
from rosutil import Probe, make_executor, ros_context, spin_until

pytestmark = pytest.mark.ros

TOPIC = '/isac/test/leftover'


class _Failed(Exception):
    pass


def test_a_failed_test_leaves_no_writer_behind():
    with pytest.raises(_Failed):
        with ros_context() as ctx:
            leaver = Probe(ctx)
            pub = leaver.publisher(TOPIC, PoseStamped, SLOT_QOS)  # transient local: its history stays
            for _ in range(5):
                pub.publish(PoseStamped())
            raise _Failed  # the test fails with leaver still referenced by its traceback
    with ros_context() as ctx:
        listener = Probe(ctx, {TOPIC: PoseStamped}, SLOT_QOS)
        executor = make_executor(ctx, listener)
        with pytest.raises(AssertionError, match='not met'):  # nothing comes: no writer is left
            spin_until(executor, lambda: listener.received[TOPIC], timeout_s=3.0)
        executor.shutdown()
        listener.destroy_node()
