"""Gathering one slot's inputs before acting on them, whatever order they arrive in.

DDS delivers the messages of one slot in no fixed order. A node that acted on each message as
it came would give results that depend on that order; instead it puts each input into a
:class:`SlotInbox` under its slot index and acts on a slot only once the slot is complete, or once
it is certain that the missing inputs will never come. Core code: no rclpy.

When is an incomplete slot given up?

* An input kind whose stream has already delivered a later slot will not deliver this one: each
  publisher's messages (and its transient-local history) arrive in order. This is exact, so it
  holds in every mode, and it is what lets a restarted node replay its inputs' history slot by slot.
* Without a simulator clock (a node on wall time): as soon as a later slot is complete, so that a
  lost message delays by at most one slot and never stalls the node.
* With the simulator's clock (a node on sim time): once the clock has moved past the slot's data.
  In lockstep the clock cannot pass a slot that an onboard node still needs, so this never fires on
  the happy path and results stay independent of delivery order; it fires when the simulator
  advanced without the loop (a node down, real time running on). It is enabled only once the node
  is synchronised (:meth:`enable_give_up`): a restarted node must first receive the history it is
  about to catch up from.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np


# The onboard slot nodes and how far ahead of the simulator's slot each stamps its /diagnostics
# once it has done its part of that slot (the planner's is the slot it plans for): what sim_node
# reads as the loop's heartbeat, and what the run summary counts missed slots by.
DIAGNOSTICS_LEAD = {'sensing_node': 0, 'tracker_node': 0, 'planner_node': 1}


def slot_of(stamp_s: float, slot_s: float) -> int:
    """The slot index n of a stamp t_n = n * dt (rounded: stamps carry float error)."""
    return int(round(stamp_s / slot_s))


def stamp_ns_of(slot: int, slot_s: float) -> int:
    """t_n in integer nanoseconds, the form ROS stamps carry."""
    return int(round(slot * slot_s * 1e9))


@dataclass
class SlotInbox:
    """Holds inputs per slot; releases slots in slot order (see the module docstring for when).

    ``required(slot)`` names the inputs slot ``slot`` needs before it may run. An input for a slot
    at or before the last one released is stale (a stamp that went backwards, or a message that
    came after its slot was given up on): it is dropped and counted.

    ``lead`` is how far a node's slot index runs ahead of the simulator slot whose data it holds
    (the planner plans slot n + 1 from the pose of slot n: lead 1); a slot is past once
    ``slot - lead`` is older than the clock.

    Inputs come from outside and may claim any slot, so what is held is bounded: an input more than
    ``window`` slots ahead of the current slot (:meth:`reference`) is refused, as is a new slot
    ``max_pending`` slots are held (room for the history a restarted node replays, plus the
    window): a new slot then evicts the oldest one, the least use to anyone, or is refused if it
    is older still; slots that fall out of the window are dropped; a clock that
    jumps ahead by more than the window is ignored. A second input of a kind for a slot never
    replaces the first; one that differs from it is counted as conflicting (a slot pre-filled by
    someone else shows up there).
    """

    required: Callable[[int], set[str]]
    lead: int = 0
    follows_clock: bool = False
    pending: dict[int, dict[str, Any]] = field(default_factory=dict)
    newest: dict[str, int] = field(default_factory=dict)
    clock_slot: int | None = None
    now_slot: int | None = None  # on wall time: the slot the wall clock is in (set by the node)
    window: int = 50
    max_pending: int = 200
    give_up_enabled: bool = False
    last_released: int | None = None
    stale_dropped: int = 0
    duplicates: int = 0
    conflicting: int = 0
    future_dropped: int = 0
    overflow_dropped: int = 0

    def reference(self) -> int | None:
        """The slot the window is counted from, in this node's slot index: the simulator clock's (None
        before the first clock), or on wall time the wall clock's; else the newest slot done, else
        the oldest one waiting."""
        if self.clock_slot is not None:
            return self.clock_slot + self.lead
        if self.follows_clock:
            # Not yet told the time: a restarted node is being handed its inputs' history, which
            # spans far more than the window. Nothing is "ahead" yet (max_pending still bounds it).
            return None
        if self.now_slot is not None:
            return self.now_slot + self.lead
        if self.last_released is not None:
            return self.last_released
        return min(self.pending) if self.pending else None

    def put(self, slot: int, kind: str, value: Any) -> str | None:
        """Takes an input; returns None, or why it was refused: 'future', 'stale', 'duplicate',
        'conflicting' (a duplicate that differs from the first), 'overflow' (older than all a full
        inbox holds)."""
        reference = self.reference()
        if reference is not None and slot > reference + self.window:
            self.future_dropped += 1
            return 'future'
        # Even a stale input shows how far its stream has come (a failsafe that stopped waiting for
        # a prediction must see the predictions come back).
        if slot > self.newest.get(kind, slot - 1):
            self.newest[kind] = slot
        if self.last_released is not None and slot <= self.last_released:
            self.stale_dropped += 1
            return 'stale'
        if slot not in self.pending and len(self.pending) >= self.max_pending:
            oldest = min(self.pending)
            self.overflow_dropped += 1
            if slot < oldest:
                return 'overflow'
            del self.pending[oldest]
        inputs = self.pending.setdefault(slot, {})
        if kind in inputs:
            self.duplicates += 1  # the first one stands: a repeat must not change the result
            if not same_value(inputs[kind], value):
                self.conflicting += 1
                return 'conflicting'
            return 'duplicate'
        inputs[kind] = value
        return None

    def newest_of(self, kind: str) -> int | None:
        """The newest slot a kind's stream has delivered, if it is a plausible one (within the window)."""
        newest, reference = self.newest.get(kind), self.reference()
        if newest is not None and reference is not None and newest > reference + self.window:
            return None  # a claim from far ahead (the first input of a run, before any reference)
        return newest

    def set_clock(self, slot: int) -> bool:
        """The simulator's newest slot; it never goes back, nor jumps ahead by more than the window."""
        if self.clock_slot is not None and slot > self.clock_slot + self.window:
            self.future_dropped += 1
            return False
        if self.clock_slot is None or slot > self.clock_slot:
            self.clock_slot = slot
        return True

    def _prune(self) -> None:
        reference = self.reference()
        if reference is None:
            return
        for slot in [s for s in self.pending if s > reference + self.window]:
            del self.pending[slot]
            self.future_dropped += 1

    def enable_give_up(self) -> None:
        self.give_up_enabled = True

    def is_past(self, slot: int) -> bool:
        """The clock has moved beyond the simulator slot this slot's data belongs to."""
        return self.clock_slot is not None and slot - self.lead < self.clock_slot

    def missing(self, slot: int) -> set[str]:
        return self.required(slot) - set(self.pending.get(slot, {}))

    def is_complete(self, slot: int) -> bool:
        return not self.missing(slot)

    def _never_coming(self, slot: int) -> bool:
        def delivered_beyond(kind: str) -> bool:
            newest = self.newest_of(kind)
            return newest is not None and newest > slot
        return all(delivered_beyond(kind) for kind in self.missing(slot))

    def pop_ready(self) -> list[tuple[int, dict[str, Any]]]:
        """The slots that may run now, oldest first; a slot that must still wait holds back every later one."""
        if self.follows_clock and self.clock_slot is None:
            return []  # not yet told which slot is current: act on nothing
        self._prune()
        order = sorted(self.pending)
        newest_complete = None
        if not self.follows_clock:
            complete = [s for s in order if self.is_complete(s)]
            newest_complete = complete[-1] if complete else None
        released = []
        for slot in order:
            ready = (self.is_complete(slot) or self._never_coming(slot)
                     or (newest_complete is not None and slot <= newest_complete)
                     or (self.give_up_enabled and self.is_past(slot)))
            if not ready:
                break
            released.append((slot, self.pending.pop(slot)))
            self.last_released = slot
        return released


def same_value(a: Any, b: Any) -> bool:
    """Equal inputs (numpy arrays and dataclasses of them compared by value, NaN equal to NaN)."""
    if a is None or b is None:
        return a is b
    if isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and (a.dtype.names or b.dtype.names):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()  # echo rows
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        try:
            return bool(np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True))
        except TypeError:
            return False
    if dataclasses.is_dataclass(a) and type(a) is type(b):
        return all(same_value(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b))
    try:
        return bool(a == b) or (a != a and b != b)  # NaN == NaN here
    except Exception:
        return False
