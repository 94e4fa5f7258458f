"""Drives managed nodes through their lifecycle services, as ``ros2 lifecycle set`` or launch's
``LifecycleNode(autostart=True)`` do: what ``run`` uses to configure and activate each onboard node
it starts, and again each time it restarts one."""

from __future__ import annotations

import threading
import time

import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

SERVICE_WAIT_S = 30.0  # a node's process start (imports, the planner's NLP) comes first
CALL_WAIT_S = 60.0  # configure builds the planner's NLP


class LifecycleError(RuntimeError):
    """A transition that failed or did not answer; the message names the node and the transition."""


class LifecycleDriver:
    """A node of its own, spun in a thread, whose service clients change other nodes' states."""

    def __init__(self, name: str = 'lifecycle_driver') -> None:
        self.context = Context()
        rclpy.init(context=self.context, args=[])
        self.node = rclpy.create_node(name, context=self.context, start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # the context went down under us: the driver is closing
                if not self.context.ok():
                    return
                raise

    def _call(self, srv_type, service: str, request, deadline: float):
        with self._lock:  # creating entities while the executor spins is not thread safe
            client = self.node.create_client(srv_type, service)
        try:
            while not client.service_is_ready():
                if time.monotonic() > deadline:
                    raise LifecycleError(f'{service} did not appear within {SERVICE_WAIT_S:g} s')
                time.sleep(0.05)
            future = client.call_async(request)
            done = threading.Event()
            future.add_done_callback(lambda _: done.set())
            if not done.wait(max(deadline - time.monotonic(), 0.1) + CALL_WAIT_S):
                raise LifecycleError(f'{service} did not answer within {CALL_WAIT_S:g} s')
            return future.result()
        finally:
            with self._lock:
                self.node.destroy_client(client)

    def state(self, node: str) -> str:
        """The label of a node's current state ('unconfigured', 'inactive', 'active', ...)."""
        deadline = time.monotonic() + SERVICE_WAIT_S
        return self._call(GetState, f'{node}/get_state', GetState.Request(), deadline).current_state.label

    def change(self, node: str, transition: str) -> None:
        """One transition by label ('configure', 'activate', ...) of the node with this fully
        qualified name; raises :class:`LifecycleError` if it fails."""
        request = ChangeState.Request()
        request.transition = Transition(label=transition)
        deadline = time.monotonic() + SERVICE_WAIT_S
        if not self._call(ChangeState, f'{node}/change_state', request, deadline).success:
            raise LifecycleError(f'{node}: {transition} failed')

    def bring_up(self, node: str) -> None:
        """unconfigured -> inactive -> active."""
        self.change(node, 'configure')
        self.change(node, 'activate')

    def close(self) -> None:
        self.context.try_shutdown()
        self._thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
