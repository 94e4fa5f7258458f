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

from dataclasses import dataclass, field
from typing import Any, Callable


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
    """

    required: Callable[[int], set[str]]
    lead: int = 0
    follows_clock: bool = False
    pending: dict[int, dict[str, Any]] = field(default_factory=dict)
    newest: dict[str, int] = field(default_factory=dict)
    clock_slot: int | None = None
    give_up_enabled: bool = False
    last_released: int | None = None
    stale_dropped: int = 0
    duplicates: int = 0

    def put(self, slot: int, kind: str, value: Any) -> bool:
        # Even a stale input shows how far its stream has come (a failsafe that stopped waiting for
        # a prediction must see the predictions come back).
        if slot > self.newest.get(kind, slot - 1):
            self.newest[kind] = slot
        if self.last_released is not None and slot <= self.last_released:
            self.stale_dropped += 1
            return False
        inputs = self.pending.setdefault(slot, {})
        if kind in inputs:
            self.duplicates += 1  # the first one stands: a repeat must not change the result
            return False
        inputs[kind] = value
        return True

    def set_clock(self, slot: int) -> None:
        """The simulator's newest slot; it never goes back."""
        if self.clock_slot is None or slot > self.clock_slot:
            self.clock_slot = slot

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
        return all(self.newest.get(kind, slot) > slot for kind in self.missing(slot))

    def pop_ready(self) -> list[tuple[int, dict[str, Any]]]:
        """The slots that may run now, oldest first; a slot that must still wait holds back every later one."""
        if self.follows_clock and self.clock_slot is None:
            return []  # not yet told which slot is current: act on nothing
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
