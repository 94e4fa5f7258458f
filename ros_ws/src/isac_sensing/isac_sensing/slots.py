"""Gathering one slot's inputs before acting on them, whatever order they arrive in.

DDS delivers the messages of one slot in no fixed order. A node that acted on each message as
it came would give results that depend on that order; instead it puts each input into a
:class:`SlotInbox` under its slot index and acts on a slot only once the slot is complete (or once
a later slot is, so a lost message delays by at most one slot and never stalls the node).
Core code: no rclpy.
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
    """Holds inputs per slot; releases complete slots in slot order.

    ``required(slot)`` names the inputs slot ``slot`` needs before it may run. An input for a slot
    at or before the last one released is stale (a stamp that went backwards, or a message that
    came after its slot was given up on): it is dropped and counted.
    """

    required: Callable[[int], set[str]]
    pending: dict[int, dict[str, Any]] = field(default_factory=dict)
    last_released: int | None = None
    stale_dropped: int = 0
    duplicates: int = 0

    def put(self, slot: int, kind: str, value: Any) -> bool:
        if self.last_released is not None and slot <= self.last_released:
            self.stale_dropped += 1
            return False
        inputs = self.pending.setdefault(slot, {})
        if kind in inputs:
            self.duplicates += 1  # the first one stands: a repeat must not change the result
            return False
        inputs[kind] = value
        return True

    def is_complete(self, slot: int) -> bool:
        return self.required(slot) <= set(self.pending.get(slot, {}))

    def pop_ready(self) -> list[tuple[int, dict[str, Any]]]:
        """Complete slots, in order, each preceded by the incomplete slots older than it."""
        complete = [s for s in self.pending if self.is_complete(s)]
        if not complete:
            return []
        newest = max(complete)
        released = [(s, self.pending.pop(s)) for s in sorted(self.pending) if s <= newest]
        self.last_released = newest
        return released
