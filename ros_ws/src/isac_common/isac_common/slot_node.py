"""The shell that sensing_node, tracker_node and planner_node share: inputs gathered per slot in a
:class:`~isac_common.slots.SlotInbox`, bad input logged (rate-limited) and counted, and the
simulator's clock followed so that a node that restarts catches up without acting on the past.

A node on sim time (``use_sim_time``, as under ``run`` and the launch file) reads the current slot
from ``/clock``. It acts on nothing before the first clock; a slot whose time has passed is caught
up silently (:meth:`SlotNode.catch_up`: the tracker re-runs its filter, the others skip it) and
counted, never published as if it were current. A node on wall time behaves as without a clock.
"""

from __future__ import annotations

import time
from typing import Any, Callable

from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from .params import InboxParams
from . import topics
from .qos import SLOT_QOS, publisher, qos_of, subscription
from .ros_params import declare_params
from .slots import SlotInbox, slot_of


class SlotNode(Node):
    """A node that acts on whole slots. Subclasses implement ``process(slot, inputs)``.

    ``lead``: the node's slot index minus the simulator slot of its data (the planner plans slot
    n + 1 from q[n]: 1). A slot is acted on while its data is the simulator's current slot: the
    output of an older one has no use left (a waypoint for a slot already flown).
    """

    def __init__(self, name: str, required: Callable[[int], set[str]], counters: list[str], *,
                 lead: int = 0, **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.follows_clock = bool(self.get_parameter('use_sim_time').value)
        self.inbox_params = declare_params(self, InboxParams)
        window = self.inbox_params.max_future_slots
        # Room for what a restarted node is handed again (the topics' history) and the window.
        self.inbox = SlotInbox(required, lead=lead, follows_clock=self.follows_clock, window=window,
                               max_pending=SLOT_QOS.depth + 4 * window)
        self._first_slot: int | None = None
        self._first_arrival: float | None = None
        self._arrived_at: dict[str, float] = {}
        self.bad_input: dict[str, int] = {c: 0 for c in counters + ['stale_input', 'future_input',
                                                                      'conflicting_input', 'inbox_overflow']}
        self.catch_up_counts = {'catch_up_slots': 0, 'catch_up_input': 0}
        self._inputs: list = []
        self._matched_at_clock: int | None = None
        if self.follows_clock:
            self.create_subscription(Clock, topics.CLOCK.name, self.on_clock, qos_of(topics.CLOCK))
        # This node's name on the global /diagnostics: namespaced, so that UAVs are told apart.
        self.diagnostics_key = topics.node_key(self.get_namespace(), name)

    def subscribe(self, topic: topics.Topic, callback):
        """An input subscription: the node is synchronised once every input has had a publisher."""
        sub = subscription(self, topic, callback)
        self._inputs.append(sub)
        return sub

    def publisher(self, topic: topics.Topic):
        return publisher(self, topic)

    @property
    def slot_s(self) -> float:
        return self.system.slot_s  # every subclass declares its SystemParams as self.system

    def on_clock(self, msg: Clock) -> None:
        slot = slot_of(msg.clock.sec + msg.clock.nanosec * 1e-9, self.slot_s)
        if not self.inbox.set_clock(slot):
            self._warn('future_input', f'/clock jumped to slot {slot} from {self.inbox.clock_slot}: ignored')
            return
        if not self.inbox.give_up_enabled:
            # Give up nothing until the history of every input has had a chance to arrive: every
            # input matched a publisher (its history follows the match), then one clock tick later.
            if self._matched_at_clock is None:
                if all(sub.get_publisher_count() > 0 for sub in self._inputs):
                    self._matched_at_clock = slot
            elif slot > self._matched_at_clock:
                self.inbox.enable_give_up()
        self._release()

    def inbox_figures(self) -> dict[str, int]:
        """What every slot node reports on /diagnostics about its inputs besides the bad ones."""
        return {'pending_slots': len(self.inbox.pending), **self.catch_up_counts}

    def is_current(self, slot: int) -> bool:
        return not self.inbox.is_past(slot)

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
        self.get_logger().warning(f'{text} ({counter}: {self.bad_input[counter]} so far)', throttle_duration_sec=2.0)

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
                self._warn('stale_input', f'{kind} for slot {slot} is not newer than slot '
                                          f'{self.inbox.last_released}, already done: dropped')
        elif refused == 'future':
            self._warn('future_input', f'{kind} for slot {slot} is more than {self.inbox.window} slots ahead of '
                                       f'slot {self.inbox.reference()} (or the inbox is full): refused')
        elif refused == 'conflicting':
            self._warn('conflicting_input', f'a second {kind} for slot {slot} differs from the first: the first '
                                            'stands (someone else publishes on this topic?)')
        if refused is None:
            self._release()

    def _release(self) -> None:
        pruned = self.inbox.future_dropped
        released = self.inbox.pop_ready()
        if self.inbox.future_dropped > pruned:
            self.bad_input['future_input'] += self.inbox.future_dropped - pruned
        for ready_slot, inputs in released:
            if self.is_current(ready_slot):
                self.process(ready_slot, inputs)
            else:
                self.catch_up_counts['catch_up_slots'] += 1
                self.catch_up(ready_slot, inputs)

    def process(self, slot: int, inputs: dict[str, Any]) -> None:
        raise NotImplementedError

    def catch_up(self, slot: int, inputs: dict[str, Any]) -> None:
        """A slot whose time has passed: by default nothing (a stateless node skips it)."""
