"""ROS side of the parameter specs: declare a parameter dataclass's fields on a node.

This is node-shell code (it imports rclpy); the specs themselves live in :mod:`isac_common.params`.
"""

from __future__ import annotations

import dataclasses
import faulthandler
import os
import signal
import sys
import threading
import time
from typing import Any, Callable, TypeVar

import rclpy
import rclpy.executors
import rclpy.task
from rclpy.experimental import EventsExecutor
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from isac_common import stop_signal
from isac_common.params import ParameterError, ParamSpec, specs_of

T = TypeVar('T')


def descriptor_for(spec: ParamSpec) -> ParameterDescriptor:
    """A ParameterDescriptor that carries the spec's description and allowed range.

    ROS ranges are closed intervals, so open bounds (H > 0) are left to :meth:`ParamSpec.check`,
    which runs on every value anyway and gives the project's own error message.
    """
    unit = f' [{spec.unit}]' if spec.unit else ''
    desc = ParameterDescriptor(
        description=f'{spec.description}{unit}',
        additional_constraints=f'allowed {spec.range_text()}',
        read_only=not spec.dynamic,
        # Static typing: a floating-point parameter stays a double, whatever is set or refused
        # (with dynamic typing rclpy retypes the descriptor to each value tried, before any check,
        # so that a refused `alpha 2` left `ros2 param describe` saying integer). The integer that
        # `ros2 param set /planner_node alpha 1` sends is made a double first (_integers_as_doubles).
        dynamic_typing=False,
    )
    if spec.low is not None and spec.high is not None and spec.choices is None:
        if spec.kind is int:
            desc.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
        else:
            desc.floating_point_range = [FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high))]
    return desc


def declare_params(node: Node, cls: type[T], prefix: str = '') -> T:
    """Declare one ROS parameter per field of ``cls`` (named ``prefix`` + field) and build a
    validated instance from them.

    Raises :class:`ParameterError` naming the parameter, the value and the allowed range. A
    parameter already declared (a managed node configured again after a cleanup) is read as it
    stands now, and checked again.
    """
    values: dict[str, Any] = {}
    for spec in specs_of(cls, prefix):
        field_name = spec.name[len(prefix) :]
        if node.has_parameter(spec.name):
            values[field_name] = spec.check(node.get_parameter(spec.name).value)
            continue
        if spec.kind is float:
            _integers_as_doubles(node).add(spec.name)
            override = node._parameter_overrides.get(spec.name)  # no public accessor in Jazzy
            if override is not None and override.type_ == Parameter.Type.INTEGER:
                node._parameter_overrides[spec.name] = Parameter(spec.name, value=float(override.value))
        try:
            param = node.declare_parameter(spec.name, spec.default, descriptor_for(spec))
        except ParameterException as exc:
            # rclpy refused the override (outside the descriptor's range, or a wrong type): say it
            # in the project's words, which name the parameter, the value and the range.
            override = node._parameter_overrides.get(spec.name)  # no public accessor in Jazzy
            if override is not None:
                spec.check(override.value)
            raise ParameterError(f"parameter '{spec.name}': {exc}; allowed {spec.range_text()}") from exc
        values[field_name] = param.value
    return cls(**values)


def _integers_as_doubles(node: Node) -> set[str]:
    """The node's floating-point parameters, whose integer values (`-p alpha:=1`, `ros2 param set
    ... alpha 1`) are made doubles before rclpy checks their type; registered once per node."""
    names = getattr(node, '_isac_double_params', None)
    if names is None:
        names = node._isac_double_params = set()

        def as_doubles(parameters: list) -> list:
            return [
                Parameter(p.name, value=float(p.value)) if p.name in names and p.type_ == Parameter.Type.INTEGER else p
                for p in parameters
            ]

        node.add_pre_set_parameters_callback(as_doubles)
    return names


def on_dynamic_change(node: Node, current: Callable[[], T], apply: Callable[[T], None]):
    """Accept changes to the dynamic fields of the dataclass that ``current()`` returns.

    A change is validated against its spec before it is accepted; a refused change leaves the
    running value untouched and tells the caller why. Returns the handle to remove the callback with.
    """

    def callback(parameters: list) -> SetParametersResult:
        params_now = current()
        fields = {s.name: s for s in specs_of(params_now)}
        updates: dict[str, Any] = {}
        for p in parameters:
            spec = fields.get(p.name)
            if spec is None:
                continue  # a parameter of another group; its own callback decides
            if not spec.dynamic:
                return SetParametersResult(successful=False, reason=f"parameter '{p.name}' is read-only")
            try:
                updates[p.name] = spec.check(p.value)
            except ParameterError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        if updates:
            try:  # the rules between fields (Validated._check_relations) are checked on the whole
                changed = dataclasses.replace(params_now, **updates)
            except ParameterError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            apply(changed)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(callback)
    return callback  # what remove_on_set_parameters_callback takes


STOP_SIGNALS = stop_signal.STOP_SIGNALS
# Set to a folder, every node's spin loop runs under cProfile and leaves <node>-<pid>.prof there on
# its way out (docs/benchmarks.md, "Where a slot's time goes").
PROFILE_ENV = 'ISAC_PROFILE_DIR'
SHUTDOWN_WAIT_S = 2.0  # for callbacks in flight when a node stops
STACK_DUMP_SIGNAL = signal.SIGUSR1
# A stopping node first lets its matched readers acknowledge what it published (its history
# included, which a recorder restarted late is still being sent), for at most this long: a reader
# killed without a goodbye stays matched until its lease runs out and never acknowledges. Two of
# Fast DDS's 3 s heartbeat periods, so that a reader that fell behind and missed samples can ask
# for them again before they go with their writer: with 2 s, a recorder stopped (SIGSTOP) for 3 s
# near a run's end lost its last 90 slots of every topic, without a word
# (tests/test_unnamed_faults.py). What is still not acknowledged then is said (UNACKED_TEXT).
ACK_WAIT_S = 6.0
UNACKED_TEXT = 'stopped before every reader acknowledged what it published on: '
# A stopping node that counts what it takes (the recorder's messages_taken) first takes what is
# already queued for it, until a spin of DRAIN_STEP_S takes nothing, for at most DRAIN_S.
DRAIN_S = 2.0
DRAIN_STEP_S = 0.2
# Set by run for its children: the supervisor's PID. A child whose parent is no longer it stops,
# cleanly (the kernel's parent-death signal that run also asks for is the first line; this one
# holds where a signal was lost).
SUPERVISOR_ENV = 'ISAC_SUPERVISOR_PID'
# A teardown still going after this long dumps its threads' stacks: past the drain, the wait for
# acknowledgements and the executor's shutdown together (run kills at its STOP_WAIT_S, 14 s).
SHUTDOWN_TRACE_S = 11.0
# An orphan (its supervisor gone) has this long to stop cleanly; then the kernel ends it (SIGALRM,
# default action), with no Python code needed: once in CI a recorder and a sensing node outlived a
# killed run by 30 s and more, neither logging its stop, so nothing in them ran any more.
ORPHAN_EXIT_S = 15
# Said by a stopping node once its work is done (its inputs taken, its readers' acknowledgements
# waited for, its executor shut down), before it releases its DDS entities: run can then tell a
# release that hangs (CI found sensing_node stuck for good in slot_node.destroy_node, in the
# lifecycle state machine's teardown down in rcl and Fast DDS) from a node that hung at its work.
# Such a release loses nothing; run ends it, and counts and names it (summary: release_hung).
RELEASING_TEXT = 'work done, releasing its DDS entities'
# The release is bounded from C, not from Python: in CI a hung release (rclpy's destroy_node in
# rcl_node_fini) held the GIL, so that no Python thread ran again (the orphan watch never woke).
# faulthandler's own thread dumps every stack and ends the process (status 1) after this long.
RELEASE_LIMIT_S = 4.0
ORPHAN_WATCH_S = 0.5


def watch_supervisor(supervisor_pid: str, stop: threading.Event) -> threading.Thread:
    """A thread that, once the parent is no longer ``supervisor_pid``, sets the stop flag and arms
    the kernel's alarm (ORPHAN_EXIT_S) and a C-level stack dump two seconds before it, so that an
    orphan whose main loop is stuck still ends and its log says where it was stuck."""

    def watch() -> None:
        while str(os.getppid()) == supervisor_pid:
            time.sleep(ORPHAN_WATCH_S)
        print(
            f'the supervisor (pid {supervisor_pid}) is gone: stopping, by force in {ORPHAN_EXIT_S} s if need be',
            file=sys.stderr,
            flush=True,
        )
        faulthandler.dump_traceback_later(ORPHAN_EXIT_S - 2, exit=False)
        signal.alarm(ORPHAN_EXIT_S)
        stop.set()

    thread = threading.Thread(target=watch, name='supervisor-watch', daemon=True)
    thread.start()
    return thread


def take_what_is_queued(executor, node: Node, never: rclpy.task.Future) -> None:
    """Spin on until a step takes nothing (bounded by DRAIN_S), for a node with messages_taken.

    What a stopping recorder has been sent but not yet taken would otherwise be lost with it: the
    nodes it records have waited for its acknowledgement, which it gives on receipt, not on write."""
    if not hasattr(node, 'messages_taken'):
        return
    deadline = time.monotonic() + DRAIN_S
    while node.context.ok() and time.monotonic() < deadline:
        before = node.messages_taken
        executor.spin_until_future_complete(never, timeout_sec=DRAIN_STEP_S)
        if node.messages_taken == before:
            return


def wait_for_acknowledgements(node: Node) -> list[str]:
    """Wait (at most ACK_WAIT_S in all) until every reader the graph shows for a publisher of
    ``node`` is matched to it, and then until every matched reliable reader has acknowledged every
    message of every publisher; return the topics of the publishers for which that did not happen.

    The first wait is for a node that stops soon after it (re)started: a reader already in the
    graph may not have matched its writer yet (discovery goes endpoint by endpoint), and a reader
    matched only after the writer is gone never gets its history."""
    deadline = time.monotonic() + ACK_WAIT_S
    unacknowledged = []
    while time.monotonic() < deadline:
        try:
            if all(pub.get_subscription_count() >= node.count_subscribers(pub.topic_name) for pub in node.publishers):
                break
        except Exception:  # a publisher destroyed meanwhile (InvalidHandle): nothing left to match
            break
        time.sleep(0.05)
    for publisher in node.publishers:
        left = max(deadline - time.monotonic(), 0.0)
        try:
            if not publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                unacknowledged.append(publisher.topic_name)
        except Exception:  # a publisher destroyed meanwhile (InvalidHandle): nothing left to send
            continue
    return sorted(set(unacknowledged))


def run_node(factory: Callable[[], Node], args: list[str] | None = None, done_before_release: bool = True) -> int:
    """Entry-point body in the style of ros2/demos: init, spin, leave quietly on a stop.

    SIGINT (Ctrl-C), SIGTERM (systemd, ``docker stop``, a supervisor) and SIGHUP all end the node
    cleanly with status 0. They only set a flag that the spin loop reads: rclpy's own handler
    raises inside whatever callback is running, and an exception thrown through the events
    executor's C++ frames comes out as a RuntimeError instead of a clean stop.

    A node whose parameters are invalid exits with status 2 and a one-line reason. A node with an
    ``exit_requested`` attribute (the simulator) returns once it turns true. With
    ``done_before_release`` the node says RELEASING_TEXT before it releases its DDS entities (the
    recorder does not: its bag is closed after this returns).
    """
    previous = {sig: signal.getsignal(sig) for sig in STOP_SIGNALS}
    # The entry point took the stop signals before its imports (stop_signal.start): a stop that
    # came meanwhile is still set here, and the node leaves at once, cleanly.
    stop = stop_signal.install()
    # SIGUSR1 dumps every thread's Python stack to stderr at once, even with the main thread stuck
    # in C++: run sends it to a node that does not stop in time, before it kills it.
    faulthandler.register(STACK_DUMP_SIGNAL, all_threads=True)
    supervisor = os.environ.get(SUPERVISOR_ENV)
    if supervisor is not None:
        watch_supervisor(supervisor, stop)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    executor = None
    never = rclpy.task.Future()
    try:
        node = factory()
        # The events executor wakes on each message instead of rebuilding a wait set: several
        # times less overhead per callback than SingleThreadedExecutor (bench/graph.py).
        executor = EventsExecutor()
        executor.add_node(node)
        profile_dir = os.environ.get(PROFILE_ENV)
        profiler = None
        if profile_dir:
            import cProfile

            profiler = cProfile.Profile()
            profiler.enable()
        # Spin in the executor's own (C++) loop for up to 0.1 s at a time, not one event per
        # Python call: about a tenth less CPU per message (bench/graph.py), and the stop flag and
        # exit_requested are still read at least every 0.1 s. The future never completes.
        try:
            while rclpy.ok() and not stop.is_set() and not getattr(node, 'exit_requested', False):
                executor.spin_until_future_complete(never, timeout_sec=0.1)
        finally:
            if profiler is not None:
                profiler.disable()
                os.makedirs(profile_dir, exist_ok=True)
                profiler.dump_stats(os.path.join(profile_dir, f'{node.get_name()}-{os.getpid()}.prof'))
    except ParameterError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        # A stop must end: once (of hundreds of runs) sim_node did not exit within run's 10 s
        # after SIGINT, and its log said nothing more. The executor waits for callbacks in flight
        # for a bounded time only, and a teardown that still hangs dumps every thread's stack to
        # the node's log, so that the next one says where.
        faulthandler.dump_traceback_later(SHUTDOWN_TRACE_S, exit=False)
        try:
            if executor is not None and node is not None:
                take_what_is_queued(executor, node, never)
                unacknowledged = wait_for_acknowledgements(node)
                if unacknowledged:
                    # A reader that never acknowledged: a recorder stalled past ACK_WAIT_S (the bag
                    # then lacks these topics' last messages), or one killed earlier whose lease
                    # has not run out. Said, for run to report it.
                    node.get_logger().warning(UNACKED_TEXT + ', '.join(unacknowledged))
            if executor is not None:
                executor.shutdown(timeout_sec=SHUTDOWN_WAIT_S)
            if node is not None and done_before_release:
                if hasattr(node, 'finish_work'):
                    node.finish_work()  # what it writes at its end (the simulator's counters)
                print(f'[{node.get_name()}] {RELEASING_TEXT}', file=sys.stderr, flush=True)
                faulthandler.dump_traceback_later(RELEASE_LIMIT_S, exit=True)
            if node is not None:
                node.destroy_node()
            if rclpy.ok():
                rclpy.try_shutdown()
        finally:
            faulthandler.cancel_dump_traceback_later()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0
