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

CALL_WAIT_S = 60.0  # a node's process start (imports) and configure (the planner's NLP) come first
RETRY_S = 3.0  # an unanswered call is sent again after this long
TARGET_STATE = {
    'configure': 'inactive',
    'activate': 'active',
    'deactivate': 'inactive',
    'cleanup': 'unconfigured',
    'shutdown': 'finalized',
}


class LifecycleError(RuntimeError):
    """A transition that failed or did not answer; the message names the node and the transition."""


class LifecycleDriver:
    """A node of its own, spun in a thread, whose service clients change other nodes' states."""

    def __init__(self, namespace: str = '/', name: str = 'lifecycle_driver') -> None:
        self.context = Context()
        rclpy.init(context=self.context, args=[])
        # In the graph's namespace, so that it names the nodes it drives as they name themselves.
        self.node = rclpy.create_node(name, namespace=namespace, context=self.context, start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._lock = threading.Lock()
        self.seen_twice: set[str] = set()
        self._clients: dict[str, object] = {}  # kept: one per service, as the SROS2 policy lists them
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

    def _client(self, srv_type, service: str):
        with self._lock:  # creating entities while the executor spins is not thread safe
            if service not in self._clients:
                self._clients[service] = self.node.create_client(srv_type, service)
            return self._clients[service]

    def _call(self, srv_type, service: str, request, deadline: float):
        """Call until answered. A node that was killed stays in the DDS graph for its lease (about
        20 s), with its services: a request can reach only that ghost while the restarted node's
        service is still being matched, so an unanswered call is sent again."""
        client = self._client(srv_type, service)
        while time.monotonic() < deadline:
            if not client.service_is_ready():
                time.sleep(0.05)
                continue
            future = client.call_async(request)
            # Polled, not a done-callback: rclpy runs a callback added to a future that is already
            # done only through an executor the future does not have, so a fast answer would be missed.
            answer_by = time.monotonic() + RETRY_S
            while not future.done() and time.monotonic() < answer_by:
                time.sleep(0.01)
            if future.done():
                return future.result()
            client.remove_pending_request(future)
        raise LifecycleError(f'{service} did not answer within {CALL_WAIT_S:g} s')

    def state(self, node: str) -> str:
        """The label of a node's current state ('unconfigured', 'inactive', 'active', ...); ``node``
        is its name, relative to the driver's namespace."""
        deadline = time.monotonic() + CALL_WAIT_S
        return self._call(GetState, f'{node}/get_state', GetState.Request(), deadline).current_state.label

    def change(self, node: str, transition: str) -> None:
        """One transition by label ('configure', 'activate', ...) of the node of this name (in the
        driver's namespace); raises :class:`LifecycleError` if it fails. A transition refused
        because a repeat of the request already made it counts as done."""
        request = ChangeState.Request()
        request.transition = Transition(label=transition)
        deadline = time.monotonic() + CALL_WAIT_S
        if self._call(ChangeState, f'{node}/change_state', request, deadline).success:
            return
        if self.state(node) != TARGET_STATE.get(transition):
            raise LifecycleError(f'{node}: {transition} failed')

    def bring_up(self, node: str) -> None:
        """unconfigured -> inactive -> active."""
        self.change(node, 'configure')
        self.change(node, 'activate')

    def nodes_already_running(self, names: set[str], wait_s: float) -> list[str]:
        """Which of ``names`` the ROS graph already shows in the driver's namespace, watched for up
        to ``wait_s`` (discovery of the processes already there takes a moment)."""
        namespace = self.node.get_namespace()
        deadline = time.monotonic() + wait_s
        while True:
            with self._lock:
                found = sorted(
                    {
                        name
                        for name, ns in self.node.get_node_names_and_namespaces()
                        if ns == namespace and name in names
                    }
                )
            if found or time.monotonic() >= deadline:
                return found
            time.sleep(0.05)

    def nodes_twice(self, wait_s: float = 1.0) -> list[str]:
        """Node names the graph shows more than once in the driver's namespace (watched for up to
        ``wait_s``), or has shown at any earlier look (:meth:`look_for_twins`): a second graph of
        the same names, whose services answer for ours. It may be gone again by the time a
        transition it answered has failed."""
        deadline = time.monotonic() + wait_s
        while True:
            twice = self.look_for_twins()
            if twice or time.monotonic() >= deadline:
                return sorted(twice | self.seen_twice)
            time.sleep(0.05)

    def look_for_twins(self) -> set[str]:
        """The names shown more than once right now; each is remembered in ``seen_twice``."""
        namespace = self.node.get_namespace()
        with self._lock:
            names = [name for name, ns in self.node.get_node_names_and_namespaces() if ns == namespace]
        twice = {name for name in names if names.count(name) > 1}
        self.seen_twice |= twice
        return twice

    def close(self) -> None:
        self.context.try_shutdown()
        self._thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
