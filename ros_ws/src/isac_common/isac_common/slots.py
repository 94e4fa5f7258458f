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

Which clock ticks are believed? Anyone on the domain can publish on /clock, and the middleware does
not say who sent a message (rclpy's message info holds timestamps and sequence numbers, no
writer), so a tick is believed only as far as the simulator's own per-slot stream (the ``witness``,
the UAV pose, which the simulator publishes right after each tick) shows it has come: a tick t is
taken once the witness has delivered slot t - 1, the witness itself counting only up to the newest
tick heard (a forged pose from far ahead vouches for nothing, and a forged tick alone is never
witnessed). A tick ahead of that is held as a *claim* until the witness reaches it, and dropped,
counted, after ``claim_ttl_s`` if it never does. A tick behind the clock never moves it and is
counted. A slot is *behind* (caught up, not published) once the witness has delivered a later one,
too: the simulator sends slot n + 1's pose only after slot n + 1's tick.

A node that missed many ticks (stopped for seconds, starved of CPU, its ticks lost) is handed its
inputs' history, which may run far past its clock: an input counts as "ahead" only beyond the window
plus the slots of wall time since the clock last moved (:meth:`SlotInbox.ahead_limit`). When the
new tick comes, beyond the next one, the node gives up no slot until the tick is witnessed or
dropped (and one tick after that), as a restarted node before it is synchronised, and so catches up
slot by slot, exactly. A forged tick costs only that pause of give-ups: no slot waits for it.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Literal

import numpy as np


# The onboard slot nodes (a jammer run's jammer_node too) and how far ahead of the simulator's slot
# each stamps its /diagnostics once it has done its part of that slot (the planner's and the jammer's
# is the slot it plans for): what sim_node reads as the heartbeat, what the summary counts misses by.
DIAGNOSTICS_LEAD = {'sensing_node': 0, 'tracker_node': 0, 'planner_node': 1, 'jammer_node': 1}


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

    Inputs come from outside and may claim any slot, so what is held is bounded: an input beyond
    :meth:`ahead_limit` (``window`` slots past the current slot, :meth:`reference`, plus the wall
    time since the clock moved) is refused, and at most ``max_pending`` slots are held (room for the
    history a restarted node replays, plus the window): a new slot then evicts the oldest one, the
    least use to anyone, or is refused if it is older still; slots beyond the limit are dropped;
    clock ticks are taken as the module docstring says. A second input of a kind for a slot never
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
    # The kind whose stream vouches for the clock (see the module docstring); None: every tick within
    # the window is believed (a core without a simulator stream, as in some tests).
    witness: str | None = None
    witness_slot: int | None = None  # the simulator slot the witness's stream has come to (<= a tick heard)
    claims: dict[int, float] = field(default_factory=dict)  # unwitnessed tick -> when it came
    # A resync paused give-ups: 'resync' while it lasts, then the tick they resume after.
    regain_give_up_after: int | Literal['resync'] | None = None
    claim_ttl_s: float = 3.0
    slot_s: float | None = None  # dt, for ahead_limit(); None: no allowance for wall time
    clock_since: float | None = None  # when the clock last moved (monotonic)
    max_claims: int = 8
    monotonic: Callable[[], float] = time.monotonic
    stale_dropped: int = 0
    duplicates: int = 0
    conflicting: int = 0
    future_dropped: int = 0
    overflow_dropped: int = 0
    clock_behind: int = 0  # ticks older than the clock: never taken
    clock_unwitnessed: int = 0  # claims dropped because the witness never reached them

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

    def ahead_limit(self) -> int | None:
        """The newest slot an input may claim: the window past the reference, plus, on the
        simulator's clock, the slots of wall time since the clock last moved (the simulator runs no
        faster than real time while any onboard node is not doing its part, so a node stopped for
        20 s may rightly be handed 200 slots of history before it hears the clock again)."""
        reference = self.reference()
        if reference is None:
            return None
        lag = 0
        if self.slot_s and self.clock_since is not None and self.clock_slot is not None:
            lag = int((self.monotonic() - self.clock_since) / self.slot_s)
        return reference + self.window + lag

    def put(self, slot: int, kind: str, value: Any) -> str | None:
        """Takes an input; returns None, or why it was refused: 'future', 'stale', 'duplicate',
        'conflicting' (a duplicate that differs from the first), 'overflow' (older than all a full
        inbox holds)."""
        limit = self.ahead_limit()
        if limit is not None and slot > limit:
            self.future_dropped += 1
            return 'future'
        # Even a stale input shows how far its stream has come (a failsafe that stopped waiting for
        # a prediction must see the predictions come back).
        if slot > self.newest.get(kind, slot - 1):
            self.newest[kind] = slot
        if kind == self.witness and self.follows_clock:
            self._witness_came(slot - self.lead)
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
        newest, limit = self.newest.get(kind), self.ahead_limit()
        if newest is not None and limit is not None and newest > limit:
            return None  # a claim from far ahead (the first input of a run, before any reference)
        return newest

    def set_clock(self, slot: int) -> str | None:
        """A tick of the simulator's clock: None if taken now, else 'behind' (older than the clock,
        never taken) or 'claimed' (ahead of what the witness shows: taken once it does)."""
        if self.clock_slot is not None and slot <= self.clock_slot:
            if slot < self.clock_slot:
                self.clock_behind += 1
                return 'behind'
            return None  # the same tick again
        if self._witnessed(slot):
            self._take_clock(slot)
            return None
        if self.clock_slot is not None and slot > self.clock_slot + 1 and self.give_up_enabled:
            # Ticks were missed (a stop, a starved CPU, lost ticks), or this one is forged: until it
            # is known which, give nothing up: the history being caught up from is on its way.
            self.give_up_enabled = False
            self.regain_give_up_after = 'resync'
        if slot not in self.claims and len(self.claims) >= self.max_claims:
            del self.claims[min(self.claims, key=self.claims.__getitem__)]  # the oldest claim makes room
            self.clock_unwitnessed += 1
        self.claims.setdefault(slot, self.monotonic())
        if self.witness is not None and self.witness in self.newest:
            # A pose that came before its tick (topics are not ordered among each other) vouches now.
            self._witness_came(min(self.newest[self.witness] - self.lead, slot))
        self._settle_clock()
        return None if self.clock_slot == slot else 'claimed'

    def _witnessed(self, slot: int) -> bool:
        """The simulator's own stream shows it has come as far as tick ``slot`` (it publishes the
        tick of slot n just before the witness of slot n)."""
        if self.witness is None:
            return self.clock_slot is None or slot <= self.clock_slot + self.window
        return self.witness_slot is not None and slot <= self.witness_slot + 1

    def _witness_came(self, sim_slot: int) -> None:
        # The simulator sends slot n's pose after slot n's tick: a pose from beyond every tick heard
        # (the clock and the claims) vouches for nothing, so one forged pose cannot move the clock.
        ticks = [*self.claims, *([] if self.clock_slot is None else [self.clock_slot])]
        if ticks and sim_slot <= max(ticks) and (self.witness_slot is None or sim_slot > self.witness_slot):
            self.witness_slot = sim_slot
            if self.claims:
                self._settle_clock()

    def _take_clock(self, slot: int) -> None:
        self.clock_slot, self.clock_since = slot, self.monotonic()
        for claim in [c for c in self.claims if c <= slot]:
            del self.claims[claim]
        self._end_resync()

    def _end_resync(self) -> None:
        """Give-ups resume one tick after the resync is over: every input's history has come."""
        if self.regain_give_up_after == 'resync':
            if not self.resyncing():
                self.regain_give_up_after = self.clock_slot
        elif (
            isinstance(self.regain_give_up_after, int)
            and self.clock_slot is not None
            and self.clock_slot > self.regain_give_up_after
        ):
            self.give_up_enabled = True
            self.regain_give_up_after = None

    def _settle_clock(self) -> None:
        """Takes the newest witnessed claim; drops, counted, the claims too old to be believed."""
        witnessed = [c for c in self.claims if self._witnessed(c)]
        if witnessed and (self.clock_slot is None or max(witnessed) > self.clock_slot):
            self._take_clock(max(witnessed))
        expired = [c for c, at in self.claims.items() if self.monotonic() - at > self.claim_ttl_s]
        for claim in expired:
            del self.claims[claim]
            self.clock_unwitnessed += 1
        if expired:
            self._end_resync()  # a forgery: give-ups resume at the next tick

    def resyncing(self) -> bool:
        """A tick beyond the next one is claimed and not yet witnessed: the node has fallen behind
        (or someone forged the tick)."""
        return self.clock_slot is not None and any(c > self.clock_slot + 1 for c in self.claims)

    def _prune(self) -> None:
        limit = self.ahead_limit()
        if limit is None:
            return
        for slot in [s for s in self.pending if s > limit]:
            del self.pending[slot]
            self.future_dropped += 1

    def enable_give_up(self) -> None:
        self.give_up_enabled = True
        self.regain_give_up_after = None

    def is_past(self, slot: int) -> bool:
        """The clock has moved beyond the simulator slot this slot's data belongs to."""
        return self.clock_slot is not None and slot - self.lead < self.clock_slot

    def is_behind(self, slot: int) -> bool:
        """Past, or the witness stream has delivered a later slot: the simulator sends slot n + 1's
        pose only after slot n + 1's tick, so a slot whose newer tick is still unwitnessed is not
        taken for current (a stopped node being handed its history). Not a reason to give a slot
        up: its other inputs' history may still be on its way."""
        return self.is_past(slot) or (self.witness_slot is not None and slot - self.lead < self.witness_slot)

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
        if self.claims:
            self._settle_clock()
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
            ready = (
                self.is_complete(slot)
                or self._never_coming(slot)
                or (newest_complete is not None and slot <= newest_complete)
                or (self.give_up_enabled and self.is_past(slot))
            )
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
