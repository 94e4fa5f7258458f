"""In-process rclpy helpers for the integration tests: real rclpy over rmw_fastrtps, no mocks."""

from __future__ import annotations

import contextlib
import time
from typing import Callable, Iterator

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from isac_ros.qos import SLOT_QOS

# A wait has no deadline of its own: each test's time limit (pytest-timeout, by tier, conftest.py)
# bounds it, and the failure shows where it waited. Only a wait that is itself the test (nothing
# comes within so long) names a time.


@contextlib.contextmanager
def ros_context() -> Iterator[Context]:
    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    except BaseException:
        # A failed test's traceback keeps its nodes alive, and with them their DDS writers and
        # transient-local histories: a later test in this process (this worker's domain) would
        # hear them. Every node still made in this context is destroyed before the failure goes on.
        _destroy_nodes_of(context)
        raise
    finally:
        context.try_shutdown()


def _destroy_nodes_of(context: Context) -> None:
    import gc

    for obj in gc.get_objects():
        if isinstance(obj, Node) and obj.context is context:
            try:
                obj.destroy_node()
            except Exception:  # already destroyed, or its handle gone with the context
                pass


def wait_for_node(name: str, proc) -> None:
    """Until a node called ``name`` is on the ROS graph (its process is up and has made its node),
    or ``proc`` has ended: a readiness wait in place of a fixed sleep."""
    with ros_context() as context:
        probe = rclpy.create_node('readiness_probe', context=context, start_parameter_services=False)
        try:
            while name not in probe.get_node_names() and proc.poll() is None:
                time.sleep(0.05)
        finally:
            probe.destroy_node()


class Probe(Node):
    """A test node that publishes inputs and records what comes out on the given topics."""

    def __init__(self, context: Context, subscriptions: dict[str, type] | None = None, qos=SLOT_QOS) -> None:
        super().__init__('test_probe', context=context)
        self.received: dict[str, list] = {}
        self._probe_publishers: dict[str, object] = {}
        for topic, msg_type in (subscriptions or {}).items():
            self.received[topic] = []
            self.create_subscription(msg_type, topic, lambda m, t=topic: self.received[t].append(m), qos)

    def publisher(self, topic: str, msg_type: type, qos=SLOT_QOS):
        if topic not in self._probe_publishers:
            self._probe_publishers[topic] = self.create_publisher(msg_type, topic, qos)
        return self._probe_publishers[topic]

    def wait_for_subscribers(self, executor, topics: list[str]) -> None:
        spin_until(executor, lambda: all(self._probe_publishers[t].get_subscription_count() > 0 for t in topics))


def spin_until(executor, predicate: Callable[[], bool], timeout_s: float | None = None) -> None:
    """Spin until ``predicate()`` holds; with ``timeout_s``, fail if it has not within so long."""
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    while not predicate():
        if deadline is not None and time.monotonic() > deadline:
            raise AssertionError(f'condition not met within {timeout_s} s')
        executor.spin_once(timeout_sec=0.01)


def make_executor(context: Context, *nodes: Node) -> SingleThreadedExecutor:
    executor = SingleThreadedExecutor(context=context)
    for node in nodes:
        executor.add_node(node)
    return executor
