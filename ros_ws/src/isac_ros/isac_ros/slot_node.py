"""The shell that sensing_node, tracker_node and planner_node share: inputs gathered per slot in a
:class:`~isac_common.slots.SlotInbox`, bad input logged (rate-limited) and counted, and the
simulator's clock followed so that a node that restarts catches up without acting on the past.

A node on sim time (``use_sim_time``, as under ``run`` and the launch file) reads the current slot
from ``/clock``. It acts on nothing before the first clock; a slot whose time has passed is caught
up silently (:meth:`SlotNode.catch_up`: the tracker re-runs its filter, the others skip it) and
counted, never published as if it were current. A node on wall time behaves as without a clock.
"""

from __future__ import annotations

import math
import os
import time
from typing import Any

import numpy as np
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.serialization import deserialize_message

from isac_common import counters, topics
from isac_common.cdr import clock_stamp
from .fast_log import log_warning
from isac_common.params import InboxParams, LifecycleParams, ParameterError
from .qos import SLOT_QOS, qos_of, subscription
from .ros_convert import diagnostics_cdr, pose_slot_xy, slot_of_stamp
from .ros_params import declare_params, on_dynamic_change
from isac_common.slots import DIAGNOSTICS_LEAD, SlotInbox, slot_of

WARN_THROTTLE_S = 2.0  # one log line per kind of bad input at most this often; every one is counted
# The inbox's own /clock reader keeps this many ticks (the writer's history is still the newest
# tick alone): a flood of ticks from a second writer must not push the simulator's out unread.
CLOCK_READER_DEPTH = 100
# The input kind that vouches for the clock: the UAV pose, which the simulator publishes every slot
# right after its tick and which every onboard node reads (isac_common.slots).
CLOCK_WITNESS = 'pose'
# A node that has done no slot for more than this many of the simulator's ticks (its inputs are
# missing: an upstream node is down) still says it is alive, once a tick, with a STALE status:
# sim_node then tells the node that stopped (silent) from the nodes waiting on it (stale).
HEARTBEAT_AFTER_SLOTS = 2
STALE_LEVEL = b'\x03'  # diagnostic_msgs/DiagnosticStatus.STALE


class SlotNode(LifecycleNode):
    """A managed node that acts on whole slots. Subclasses implement ``configure()`` (parameters,
    the core, publishers through :meth:`publisher`), ``subscribe_inputs()`` (through
    :meth:`subscribe`) and ``process(slot, inputs)``.

    The lifecycle (REP 2002 states, driven by ``run``, launch's ``LifecycleNode`` or
    ``ros2 lifecycle set``):

    - unconfigured: nothing declared but ``use_sim_time`` and ``autostart``; no topics.
    - ``configure``: declares and checks the parameters (a bad one fails the transition, its name
      and value in the log, and the node stays unconfigured), builds the core (the planner's NLP)
      and the publishers, and follows the clock.
    - ``activate``: subscribes to the inputs (their transient-local history is handed over again:
      the slots that passed meanwhile are caught up, never acted on) and publishes.
    - ``deactivate``: unsubscribes and publishes nothing more (the planner sends no waypoint: the
      flight controller holds).
    - ``cleanup`` / ``shutdown``: everything above is released.

    ``lead`` (``slots.DIAGNOSTICS_LEAD``, by the node's name): the node's slot index minus the
    simulator slot of its data (the planner plans slot n + 1 from q[n]: 1). A slot is acted on while its data is the simulator's current slot: the
    output of an older one has no use left (a waypoint for a slot already flown).
    """

    def __init__(self, name: str, counter_names: tuple[str, ...], *, autostart: bool | None = None, **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.follows_clock = bool(self.get_parameter('use_sim_time').value)
        # This node's name on the global /diagnostics: namespaced, so that UAVs are told apart.
        self.diagnostics_key = topics.node_key(self.get_namespace(), name)
        self.lead = DIAGNOSTICS_LEAD[name]  # one definition: what sim_node and the summary count by too
        self.counter_names = counter_names  # its own refusals (isac_common.counters), besides the inbox's
        self.active = False
        self.configure_error: str | None = None
        self._inputs: list = []
        self._publishers_made: list = []
        self._clock_sub = None
        self._param_callbacks: list = []
        self._reset_slot_state()
        if autostart is None:
            autostart = bool(declare_params(self, LifecycleParams).autostart)
        if autostart:
            # Without a lifecycle manager: configure and activate now; invalid parameters stop the
            # node as they did before it was managed, with their name.
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                raise ParameterError(self.configure_error or f'{name}: configure failed')
            self.trigger_activate()

    def _reset_slot_state(self) -> None:
        self.inbox: SlotInbox | None = None
        self._first_slot: int | None = None
        self._first_arrival: float | None = None
        self._arrived_at: dict[str, float] = {}
        self.bad_input: dict[str, int] = {c: 0 for c in (*self.counter_names, *counters.SLOT_INBOX)}
        self.catch_up_counts = {'catch_up_slots': 0, 'catch_up_input': 0}
        self._status_slot: int | None = None  # the simulator slot of the last status published
        self._heartbeat_since: int | None = None  # the clock a silence is counted from
        self._matched_at_clock: int | None = None
        self._warned_at: dict[str, float] = {}  # counter -> when its warning was last logged

    # -- lifecycle transitions --------------------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self.inbox_params = declare_params(self, InboxParams)
            self.configure()
        except ParameterError as exc:
            self.configure_error = str(exc)
            self.get_logger().error(f'configure failed: {exc}')
            self._release_all()
            return TransitionCallbackReturn.FAILURE
        self.configure_error = None
        window = self.inbox_params.max_future_slots
        self._reset_slot_state()
        # Room for what a restarted node is handed again (the topics' history) and the window.
        self.inbox = SlotInbox(
            self._required,
            lead=self.lead,
            follows_clock=self.follows_clock,
            window=window,
            max_pending=SLOT_QOS.depth + 4 * window,
            witness=CLOCK_WITNESS,
            slot_s=self.slot_s,
        )
        if self.follows_clock:
            self._clock_sub = subscription(self, topics.CLOCK, self.on_clock, raw=True, min_depth=CLOCK_READER_DEPTH)
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._matched_at_clock = None  # the new subscriptions' history has to arrive first
        if self.inbox is not None and self.follows_clock:
            self.inbox.give_up_enabled = False
        self.subscribe_inputs()
        self.active = True
        return super().on_activate(state)  # enables the lifecycle publishers

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self._unsubscribe()
        if self.inbox is not None:
            self.inbox.give_up_enabled = False  # no input can come: give up no slot meanwhile
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release_all()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self._release_all()
        return TransitionCallbackReturn.SUCCESS

    def _unsubscribe(self) -> None:
        for sub in self._inputs:
            self.destroy_subscription(sub)
        self._inputs = []

    def _release_all(self) -> None:
        self._unsubscribe()
        for pub in self._publishers_made:
            self.destroy_lifecycle_publisher(pub)
        self._publishers_made = []
        if self._clock_sub is not None:
            self.destroy_subscription(self._clock_sub)
            self._clock_sub = None
        for handle in self._param_callbacks:
            self.remove_on_set_parameters_callback(handle)
        self._param_callbacks = []
        self.inbox = None
        self.release()

    def destroy_node(self) -> None:
        super().destroy_node()
        # rclpy's LifecycleNode leaves its state machine alive, and the state machine holds the
        # node: without this a destroyed managed node stays in the ROS graph for as long as the
        # process lives (the simulator would never see a tracker that left).
        self._state_machine.destroy_when_not_in_use()

    # -- what subclasses fill in ----------------------------------------------------------------

    def configure(self) -> None:
        """Declare parameters, build the core and the publishers; raise ParameterError."""
        raise NotImplementedError

    def subscribe_inputs(self) -> None:
        raise NotImplementedError

    def release(self) -> None:
        """Drop what ``configure`` built besides publishers and subscriptions."""

    def _required(self, slot: int) -> set[str]:
        raise NotImplementedError

    # -- endpoints ---------------------------------------------------------------------------------

    def subscribe(self, topic: topics.Topic, callback, raw: bool = False, wanted=None):
        """An input subscription: the node is synchronised once every input has had a publisher.

        ``raw``: the callback gets the serialized bytes. ``wanted``: a test of whether the node's
        mode uses the topic now; while it does not, a message is dropped as bytes, never turned into
        Python objects (the subscription stays, so a mode changed at run time gets its input)."""
        if wanted is not None:

            def take(data: bytes) -> None:
                if wanted() and (msg := self.read_message(data, topic)) is not None:
                    callback(msg)

            sub = subscription(self, topic, take, raw=True)
        else:
            sub = subscription(self, topic, callback, raw=raw)
        self._inputs.append(sub)
        return sub

    def _malformed(self, data: bytes, topic: topics.Topic) -> None:
        self._warn('malformed_input', f'{topic.name}: {len(data)} bytes that are no {topic.type_name}')

    def read_message(self, data: bytes, topic: topics.Topic):
        """A message of the topic's type from its bytes, or None, counted as ``malformed_input``."""
        try:
            return deserialize_message(data, topic.message_class())
        except RuntimeError:  # rclpy's RMWError: the bytes are no such message
            self._malformed(data, topic)
            return None

    def read_pose(self, data: bytes, topic: topics.Topic) -> tuple[int, np.ndarray] | None:
        """(slot of the stamp, x-y) of a PoseStamped taken raw (:func:`isac_common.cdr.pose_stamped_xy`),
        or None, counted as ``malformed_input``, when the bytes are no PoseStamped."""
        pose = pose_slot_xy(data, self.slot_s)
        if pose is None:
            self._malformed(data, topic)
        return pose

    def publisher(self, topic: topics.Topic):
        """A lifecycle publisher: it sends only while the node is active."""
        pub = self.create_lifecycle_publisher(topic.message_class(), topic.name, qos_of(topic))
        self._publishers_made.append(pub)
        return pub

    def watch_dynamic(self, current, apply) -> None:
        """Dynamic parameters (:func:`on_dynamic_change`), for as long as the node is configured."""
        self._param_callbacks.append(on_dynamic_change(self, current, apply))

    @property
    def slot_s(self) -> float:
        return self.system.slot_s  # every subclass declares its SystemParams as self.system

    def on_clock(self, data: bytes) -> None:
        # Raw: the stamp is the message (isac_common.cdr.clock_stamp), read without rclpy's objects.
        stamp = clock_stamp(data)
        if stamp is None:
            self._malformed(data, topics.CLOCK)
            return
        slot = slot_of_stamp(*stamp, self.slot_s)
        if self.inbox.set_clock(slot) == 'behind':
            self._warn(
                'stale_clock',
                f'/clock went back to slot {slot} from {self.inbox.clock_slot}: ignored (a second writer on /clock?)',
            )
            return
        clock = self.inbox.clock_slot  # the tick may be held until the UAV pose vouches for it
        if clock is not None and self.active:
            self._heartbeat(clock)
        if self.active and not self.inbox.give_up_enabled and clock is not None:
            # Give up nothing until the history of every input has had a chance to arrive: every
            # input matched a publisher (its history follows the match), then one clock tick later.
            if self._matched_at_clock is None:
                if all(sub.get_publisher_count() > 0 for sub in self._inputs):
                    self._matched_at_clock = clock
            elif clock > self._matched_at_clock:
                self.inbox.enable_give_up()
        self._release()

    def publish_status(self, slot: int, figures: dict, level: bytes, message: str = '') -> None:
        """The node's status of a slot (in its own slot index) on /diagnostics: what sim_node reads
        as the node having done its part of the slot."""
        self.pub_diag.publish(diagnostics_cdr(self.diagnostics_key, slot, self.slot_s, figures, level, message))
        self._status_slot = slot - self.lead

    def _heartbeat(self, clock: int) -> None:
        since = self._status_slot if self._status_slot is not None else self._heartbeat_since
        if since is None:
            self._heartbeat_since = clock
        elif clock - since > HEARTBEAT_AFTER_SLOTS:
            self.pub_diag.publish(
                diagnostics_cdr(
                    self.diagnostics_key,
                    clock + self.lead,
                    self.slot_s,
                    {**self.bad_input, **self.inbox_figures()},
                    STALE_LEVEL,
                    f'alive, but no slot done since slot {since}: waiting for its inputs',
                )
            )

    def inbox_figures(self) -> dict[str, int]:
        """What every slot node reports on /diagnostics about its inputs besides the bad ones."""
        return {
            # Which process this is: the summary tells a node's lives apart by it, exactly, where
            # the recorder's receive times lag behind the flight (a restart's slot, its return).
            'process_id': os.getpid(),
            'pending_slots': len(self.inbox.pending),
            'clock_unwitnessed': self.inbox.clock_unwitnessed,  # all three named in isac_common.counters
            **self.catch_up_counts,
        }

    def is_current(self, slot: int) -> bool:
        return not self.inbox.is_behind(slot)

    def input_age(self, kind: str, slot: int) -> int:
        """How many slots the newest input of ``kind`` is old, seen from ``slot`` (counted from the
        first input of any kind when none has come yet, so that a start does not look stale).

        On sim time: in slots of the clock, which in lockstep cannot run ahead of the loop. On wall
        time stamps may come in a burst (a bag replayed fast) with one stream a few slots behind for
        a moment: there the age is the wall time since the kind last arrived, in slots."""
        if not self.follows_clock:
            since = self._arrived_at.get(kind, self._first_arrival)
            return 0 if since is None else int((time.monotonic() - since) / self.slot_s)
        newest = self.inbox.newest_of(kind)
        if newest is None:
            newest = (slot if self._first_slot is None else self._first_slot) - 1
        return slot - newest

    def _warn(self, counter: str, text: str) -> None:
        self.bad_input[counter] += 1
        # Throttled here, not by rclpy's throttle_duration_sec, which inspects the caller's stack
        # even when it then drops the line (see fast_log).
        now = time.monotonic()
        if now - self._warned_at.get(counter, -math.inf) >= WARN_THROTTLE_S:
            self._warned_at[counter] = now
            log_warning(self.get_logger(), f'{text} ({counter}: {self.bad_input[counter]} so far)')

    def _put(self, slot: int, kind: str, value: Any) -> None:
        if self._first_slot is None:
            self._first_slot, self._first_arrival = slot, time.monotonic()
        if not self.follows_clock:
            # On wall time the current slot is the wall clock's: inputs from ahead of it are refused,
            # whatever came first (a forged slot 0 must not make every real slot look far ahead).
            self.inbox.now_slot = slot_of(self.get_clock().now().nanoseconds * 1e-9, self.slot_s)
        overflow = self.inbox.overflow_dropped
        refused = self.inbox.put(slot, kind, value)
        if refused not in ('future', 'overflow'):  # a forged far-ahead input is no sign of life
            self._arrived_at[kind] = time.monotonic()
        if self.inbox.overflow_dropped > overflow:
            self._warn('inbox_overflow', f'{self.inbox.max_pending} slots held: the oldest dropped')
        if refused == 'stale':
            if not self.is_current(slot):
                self.catch_up_counts['catch_up_input'] += 1  # history of a slot already past: expected
            else:
                self._warn(
                    'stale_input',
                    f'{kind} for slot {slot} is not newer than slot {self.inbox.last_released}, already done: dropped',
                )
        elif refused == 'future':
            self._warn(
                'future_input',
                f'{kind} for slot {slot} is more than {self.inbox.window} slots ahead of '
                f'slot {self.inbox.reference()} (or the inbox is full): refused',
            )
        elif refused == 'conflicting':
            self._warn(
                'conflicting_input',
                f'a second {kind} for slot {slot} differs from the first: the first '
                'stands (someone else publishes on this topic?)',
            )
        if refused is None:
            self._release()

    def _release(self) -> None:
        pruned = self.inbox.future_dropped
        released = self.inbox.pop_ready()
        if self.inbox.future_dropped > pruned:
            self.bad_input['future_input'] += self.inbox.future_dropped - pruned
        # Inputs come from anyone on the domain: a finite value of 1e308 m is a valid float64, and
        # arithmetic on it overflows to inf, which every check downstream refuses as non-finite
        # (counted). That overflow is the expected end of such an input, not a defect to warn of.
        with np.errstate(over='ignore'):
            for ready_slot, inputs in released:
                if self.is_current(ready_slot) and self.active:
                    self.process(ready_slot, inputs)
                else:
                    self.catch_up_counts['catch_up_slots'] += 1
                    self.catch_up(ready_slot, inputs)

    def process(self, slot: int, inputs: dict[str, Any]) -> None:
        raise NotImplementedError

    def catch_up(self, slot: int, inputs: dict[str, Any]) -> None:
        """A slot whose time has passed: by default nothing (a stateless node skips it)."""
