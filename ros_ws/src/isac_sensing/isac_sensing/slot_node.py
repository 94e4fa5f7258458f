"""The shell that sensing_node, tracker_node and planner_node share: inputs gathered per slot in a
:class:`~isac_sensing.slots.SlotInbox`, and bad input logged (rate-limited) and counted."""

from __future__ import annotations

from typing import Any, Callable

from rclpy.node import Node

from .slots import SlotInbox


class SlotNode(Node):
    """A node that acts on whole slots. Subclasses implement ``process(slot, inputs)``."""

    def __init__(self, name: str, required: Callable[[int], set[str]], counters: list[str], **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.inbox = SlotInbox(required)
        self.bad_input: dict[str, int] = {c: 0 for c in counters + ['stale_input']}

    def _warn(self, counter: str, text: str) -> None:
        self.bad_input[counter] += 1
        self.get_logger().warning(f'{text} ({counter}: {self.bad_input[counter]} so far)', throttle_duration_sec=2.0)

    def _put(self, slot: int, kind: str, value: Any) -> None:
        stale_before = self.inbox.stale_dropped
        if not self.inbox.put(slot, kind, value):
            if self.inbox.stale_dropped > stale_before:
                self._warn('stale_input', f'{kind} for slot {slot} is not newer than slot '
                                          f'{self.inbox.last_released}, already done: dropped')
            return
        for ready_slot, inputs in self.inbox.pop_ready():
            self.process(ready_slot, inputs)

    def process(self, slot: int, inputs: dict[str, Any]) -> None:
        raise NotImplementedError
