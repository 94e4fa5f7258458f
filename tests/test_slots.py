"""SlotInbox: when a slot runs, whatever order its inputs come in (core, no rclpy)."""

from __future__ import annotations

import pytest

from hypothesis import given, settings
from hypothesis import strategies as st

from isac_common.slots import SlotInbox

pytestmark = pytest.mark.unit

PERIOD = 10


def tracker_required(slot: int) -> set[str]:
    return {'range', 'pose'} | ({'feedback'} if slot % PERIOD == 0 else set())


def streams(first: int, last: int) -> dict[str, list[int]]:
    """Each publisher's messages of slots first..last, in the order it sent them."""
    return {
        'range': list(range(first, last + 1)),
        'pose': list(range(first, last + 1)),
        'feedback': [s for s in range(first, last + 1) if s % PERIOD == 0],
    }


@st.composite
def interleavings(draw):
    """A restart's history bursts: every stream in order, the streams mixed in any way."""
    first = draw(st.integers(0, 30))
    last = first + draw(st.integers(0, 40))
    pending = {kind: list(slots) for kind, slots in streams(first, last).items() if slots}
    order = []
    while pending:
        kind = draw(st.sampled_from(sorted(pending)))
        order.append((kind, pending[kind].pop(0)))
        if not pending[kind]:
            del pending[kind]
    return first, last, order


@settings(max_examples=300, deadline=None, derandomize=True)
@given(interleavings())
def test_history_replays_slot_by_slot_whatever_the_interleaving(case):
    """On sim time, with give-ups not yet enabled, every slot runs with exactly its own inputs and
    in slot order, for any mix of in-order streams: the exact catch-up of a restarted tracker."""
    first, last, order = case
    inbox = SlotInbox(tracker_required, follows_clock=True)
    inbox.set_clock(last + 1)
    released = []
    for kind, slot in order:
        inbox.put(slot, kind, (kind, slot))
        released += inbox.pop_ready()
    assert [s for s, _ in released] == list(range(first, last + 1))
    for slot, inputs in released:
        assert inputs == {kind: (kind, slot) for kind in tracker_required(slot)}


def test_a_node_on_sim_time_acts_on_nothing_before_the_clock():
    inbox = SlotInbox(lambda s: {'a'}, follows_clock=True)
    inbox.put(3, 'a', 1)
    assert inbox.pop_ready() == []
    inbox.set_clock(3)
    assert inbox.pop_ready() == [(3, {'a': 1})]


def test_a_stream_that_has_moved_on_will_not_deliver_the_missing_slot():
    inbox = SlotInbox(lambda s: {'a', 'b'}, follows_clock=True)
    inbox.set_clock(0)
    inbox.put(1, 'a', 'a1')
    inbox.put(1, 'b', 'b1')
    inbox.put(2, 'a', 'a2')
    assert [s for s, _ in inbox.pop_ready()] == [1]
    inbox.put(3, 'b', 'b3')  # b skipped slot 2: slot 2 runs without it
    assert inbox.pop_ready() == [(2, {'a': 'a2'})]


def test_a_slot_waits_while_any_of_its_missing_inputs_may_still_come():
    inbox = SlotInbox(lambda s: {'a', 'b', 'c'}, follows_clock=True)
    inbox.set_clock(0)
    inbox.put(2, 'a', 'a2')
    inbox.put(3, 'b', 'b3')  # b has moved on past slot 2; c has sent nothing of slot 2 or after
    assert inbox.pop_ready() == []  # c may still come: slot 2 waits
    inbox.put(3, 'c', 'c3')  # now neither can: slot 2 runs with a alone
    assert inbox.pop_ready() == [(2, {'a': 'a2'})]


def test_the_clock_gives_up_a_past_slot_only_once_enabled():
    inbox = SlotInbox(lambda s: {'a', 'b'}, follows_clock=True)
    inbox.put(5, 'a', 'x')
    inbox.set_clock(7)
    assert inbox.pop_ready() == []  # a restarted node may still be receiving b's history
    inbox.enable_give_up()
    assert inbox.pop_ready() == [(5, {'a': 'x'})]


def test_the_planner_lead_puts_its_slot_one_past_its_data():
    from isac_common.slots import DIAGNOSTICS_LEAD

    # The planner node's lead, as the project defines it once (its inbox, sim_node and the summary).
    inbox = SlotInbox(lambda s: {'pose', 'predicted'}, lead=DIAGNOSTICS_LEAD['planner_node'], follows_clock=True)
    inbox.enable_give_up()
    inbox.put(6, 'pose', 'q5')  # planning slot 6 from q[5]
    inbox.set_clock(5)
    assert not inbox.is_past(6) and inbox.pop_ready() == []
    inbox.set_clock(6)  # slot 6 is being flown without this plan
    assert inbox.is_past(6) and inbox.pop_ready() == [(6, {'pose': 'q5'})]


def test_on_wall_time_a_later_complete_slot_releases_an_earlier_one():
    inbox = SlotInbox(lambda s: {'a', 'b'})
    inbox.put(1, 'a', 1)
    inbox.put(2, 'a', 2)
    inbox.put(2, 'b', 2)
    assert [s for s, _ in inbox.pop_ready()] == [1, 2]


def test_a_stale_input_is_dropped_but_shows_its_stream_is_alive():
    inbox = SlotInbox(lambda s: {'a'})
    inbox.put(4, 'a', 1)
    inbox.pop_ready()
    assert inbox.put(4, 'b', 2) == 'stale' and inbox.stale_dropped == 1
    assert inbox.newest['b'] == 4


def test_the_clock_never_goes_back():
    inbox = SlotInbox(lambda s: {'a'}, follows_clock=True)
    inbox.set_clock(9)
    inbox.set_clock(3)
    assert inbox.clock_slot == 9


def test_an_input_far_ahead_is_refused_and_the_inbox_stays_bounded():
    inbox = SlotInbox(lambda s: {'a', 'b'}, follows_clock=True, window=50, max_pending=200)
    inbox.set_clock(10)
    assert inbox.put(60, 'a', 1) is None  # 50 ahead: the edge of the window
    assert inbox.put(61, 'a', 1) == 'future'
    for slot in range(5000):  # a flood of one kind, slots 0..4999
        inbox.put(slot, 'b', slot)
    assert len(inbox.pending) <= inbox.max_pending
    assert inbox.future_dropped == 1 + (5000 - 61)


def test_a_clock_that_jumps_far_ahead_is_held_and_dropped_when_nothing_vouches_for_it():
    now = [0.0]
    inbox = SlotInbox(lambda s: {'a', 'b'}, follows_clock=True, window=50, claim_ttl_s=3.0, monotonic=lambda: now[0])
    inbox.set_clock(10)
    inbox.enable_give_up()
    assert inbox.set_clock(10_000) == 'claimed' and inbox.clock_slot == 10
    assert inbox.resyncing() and not inbox.give_up_enabled  # fallen behind, or a forgery
    inbox.put(11, 'a', 1)
    inbox.put(11, 'b', 1)
    assert inbox.pop_ready() == [(11, {'a': 1, 'b': 1})]  # no slot waits for the claim
    now[0] = 3.1
    inbox.pop_ready()
    assert inbox.clock_unwitnessed == 1 and not inbox.claims and not inbox.resyncing()
    assert inbox.set_clock(11) is None and inbox.clock_slot == 11
    assert inbox.set_clock(12) is None and inbox.give_up_enabled  # give-ups resume a tick later


def test_a_tick_is_taken_only_once_the_witness_stream_vouches_for_it():
    inbox = SlotInbox(lambda s: {'pose'}, follows_clock=True, window=10, witness='pose')
    assert inbox.set_clock(0) == 'claimed' and inbox.clock_slot is None  # tick 0 comes before pose 0
    inbox.put(0, 'pose', 'q0')
    assert inbox.clock_slot == 0 and inbox.pop_ready() == [(0, {'pose': 'q0'})]
    assert inbox.set_clock(1) is None and inbox.clock_slot == 1  # pose 0 vouches for tick 1
    assert inbox.set_clock(5) == 'claimed' and inbox.clock_slot == 1
    for slot in (1, 2, 3):
        inbox.put(slot, 'pose', slot)
    assert inbox.clock_slot == 1
    inbox.put(4, 'pose', 4)
    assert inbox.clock_slot == 5 and not inbox.claims


def test_a_forged_ramp_of_ticks_never_runs_the_clock_ahead_of_the_simulators_stream():
    """Ticks in steps inside the window (+9 each) from a second writer, between real slots."""
    inbox = SlotInbox(lambda s: {'pose'}, follows_clock=True, window=10, witness='pose', max_claims=8)
    forged = 0
    for slot in range(300):
        inbox.set_clock(slot)
        forged += 9
        inbox.set_clock(forged)
        inbox.put(slot, 'pose', slot)
        assert inbox.clock_slot <= slot + 1
        assert [s for s, _ in inbox.pop_ready()] == [slot]  # every real slot runs, in order
    assert len(inbox.claims) <= 8 and inbox.clock_unwitnessed >= 300 - 8 - 10


def test_ticks_from_the_past_never_move_the_clock_and_are_counted():
    inbox = SlotInbox(lambda s: {'pose'}, follows_clock=True, window=10, witness='pose')
    inbox.put(9, 'pose', 9)
    inbox.set_clock(9)
    assert inbox.set_clock(3) == 'behind' and inbox.set_clock(9) is None
    assert inbox.clock_slot == 9 and inbox.clock_behind == 1


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.integers(11, 200), st.integers(0, 10**6), st.data())
def test_a_node_that_missed_hundreds_of_ticks_catches_up_slot_by_slot(missed, seed, data):
    """A tracker stopped (SIGSTOP) or deprived of ticks at slot 20 comes back to the clock of slot
    20 + missed and its inputs' history: the tick may arrive anywhere in the history's burst. Every
    missed slot is released once, in order, with exactly its inputs; once the tick is witnessed every
    older one as past (caught up, not published), and the slot of the new tick as current."""
    wall = [0.0]
    inbox = SlotInbox(
        tracker_required,
        follows_clock=True,
        window=10,
        max_pending=240,
        witness='pose',
        slot_s=0.1,
        monotonic=lambda: wall[0],
    )
    inbox.enable_give_up()
    for slot in range(20):
        wall[0] += 0.1
        inbox.set_clock(slot)
        for kind in tracker_required(slot):
            inbox.put(slot, kind, (kind, slot))
        assert [s for s, _ in inbox.pop_ready()] == [slot]
    now = 20 + missed
    wall[0] += missed * 0.1  # stopped while the simulator went on without it, in real time
    pending = {kind: list(slots) for kind, slots in streams(20, now).items() if slots}
    order = []
    while pending:
        kind = data.draw(st.sampled_from(sorted(pending)))
        order.append((kind, pending[kind].pop(0)))
        if not pending[kind]:
            del pending[kind]
    order.insert(data.draw(st.integers(0, len(order))), ('clock', now))
    released = []
    for kind, slot in order:
        if kind == 'clock':
            inbox.set_clock(slot)
        else:
            assert inbox.put(slot, kind, (kind, slot)) is None  # nothing refused as 'ahead'
        released += [(s, inputs, inbox.is_behind(s), inbox.clock_slot == now) for s, inputs in inbox.pop_ready()]
    assert inbox.clock_slot == now and not inbox.claims
    assert [s for s, *_ in released] == list(range(20, now + 1))
    for slot, inputs, past, clock_taken in released:
        assert inputs == {kind: (kind, slot) for kind in tracker_required(slot)}
        if clock_taken:
            assert past == (slot < now)
    assert released[-1][2] is False  # the new tick's slot runs as current
    inbox.set_clock(now + 1)
    assert inbox.give_up_enabled  # one tick later the node is synchronised again


def test_a_bogus_first_input_from_far_ahead_is_pruned_and_does_not_mark_streams_done():
    inbox = SlotInbox(lambda s: {'range', 'pose'}, follows_clock=True, window=50)
    assert inbox.put(10**9, 'range', 1.0) is None  # nothing to measure it against yet
    inbox.put(5, 'pose', 'q5')
    inbox.set_clock(5)
    # The stream's claim of slot 10^9 is implausible: slot 5 still waits for its own range.
    assert inbox.pop_ready() == [] and 10**9 not in inbox.pending
    assert inbox.future_dropped == 1  # counted once, as it was pruned
    inbox.pop_ready()
    assert inbox.future_dropped == 1
    inbox.put(5, 'range', 2.0)
    assert inbox.pop_ready() == [(5, {'pose': 'q5', 'range': 2.0})]


def test_a_repeat_that_differs_from_the_first_is_counted_as_conflicting():
    import numpy as np

    inbox = SlotInbox(lambda s: {'a', 'b'})
    assert inbox.put(3, 'a', np.array([1.0, np.nan])) is None
    assert inbox.put(3, 'a', np.array([1.0, np.nan])) == 'duplicate'  # DDS history again: the same
    assert inbox.put(3, 'a', np.array([1.0, 2.0])) == 'conflicting'
    assert inbox.conflicting == 1 and inbox.pending[3]['a'][0] == 1.0  # the first stands
    echoes = np.zeros(2, dtype=[('delay', '<f8'), ('snr', '<f4')])
    assert inbox.put(3, 'b', echoes) is None and inbox.put(3, 'b', echoes.copy()) == 'duplicate'


def test_a_full_inbox_gives_up_its_oldest_slot_for_a_newer_one():
    inbox = SlotInbox(lambda s: {'a', 'b'}, window=1000, max_pending=3)
    for slot in (5, 6, 7):
        assert inbox.put(slot, 'a', slot) is None
    assert inbox.put(8, 'a', 8) is None and sorted(inbox.pending) == [6, 7, 8]
    assert inbox.put(2, 'a', 2) == 'overflow' and inbox.overflow_dropped == 2
    assert inbox.put(6, 'b', 6) is None  # a slot it holds still takes its inputs


def test_on_wall_time_the_window_is_counted_from_the_wall_clock_not_from_what_came_first():
    inbox = SlotInbox(lambda s: {'a'}, window=10)
    wall = 17_000_000_000  # slots since 1970 at 0.1 s
    inbox.now_slot = wall
    assert inbox.put(0, 'a', 'forged') is None  # far in the past: harmless, and evicted when full
    assert inbox.put(wall, 'a', 'real') is None  # not "far ahead" of the forged first input
    assert inbox.put(wall + 11, 'a', 'ahead') == 'future'


def test_before_its_first_clock_a_node_on_sim_time_takes_history_from_far_back():
    """A restarted tracker is handed feedback from 100 slots back before poses and the clock."""
    inbox = SlotInbox(tracker_required, follows_clock=True, window=10, max_pending=240)
    for slot in range(0, 101, 10):
        assert inbox.put(slot, 'feedback', slot) is None
    for slot in range(1, 101):
        assert inbox.put(slot, 'pose', slot) is None and inbox.put(slot, 'range', slot) is None
    inbox.set_clock(100)
    assert [s for s, _ in inbox.pop_ready()] == list(range(0, 101))


# Tests written against the mutants that survived make mutate (docs/mutation.md).


def test_an_input_for_a_slot_older_than_the_last_released_is_stale_too():
    inbox = SlotInbox(lambda s: {'a'})
    inbox.put(4, 'a', 1)
    inbox.pop_ready()
    assert inbox.put(2, 'a', 2) == 'stale' and inbox.stale_dropped == 1


def test_the_window_widens_by_the_slots_of_wall_time_since_the_clock_moved():
    now = [100.0]
    inbox = SlotInbox(lambda s: {'a'}, follows_clock=True, window=10, slot_s=0.1, monotonic=lambda: now[0])
    inbox.set_clock(20)
    assert inbox.ahead_limit() == 30
    now[0] += 2.0  # 20 slots of wall time without a tick
    assert inbox.ahead_limit() == 50
    assert inbox.put(50, 'a', 1) is None and inbox.put(51, 'a', 1) == 'future'


def test_at_most_max_claims_unwitnessed_ticks_are_held_each_eviction_counted():
    inbox = SlotInbox(lambda s: {'pose'}, follows_clock=True, window=100, witness='pose')
    inbox.put(0, 'pose', 0)
    inbox.set_clock(0)
    for k in range(1, 12):  # eleven claims beyond what pose 0 vouches for
        assert inbox.set_clock(1 + k) == 'claimed'
    assert len(inbox.claims) == inbox.max_claims == 8
    assert sorted(inbox.claims) == list(range(5, 13))  # the oldest made room
    assert inbox.clock_unwitnessed == 3


def test_claims_past_their_time_are_each_counted_once():
    now = [0.0]
    inbox = SlotInbox(lambda s: {'pose'}, follows_clock=True, window=100, witness='pose', monotonic=lambda: now[0])
    inbox.put(0, 'pose', 0)
    inbox.set_clock(0)
    for slot in (5, 6):
        inbox.set_clock(slot)
    now[0] = inbox.claim_ttl_s + 0.1
    inbox.pop_ready()
    inbox.pop_ready()
    assert inbox.clock_unwitnessed == 2 and not inbox.claims


def test_a_claim_is_believed_for_its_time_to_live_and_not_a_moment_more():
    """A claim made at t = 0 still stands at exactly claim_ttl_s (its time to live is a closed
    interval), and is dropped, counted, just after."""
    now = [0.0]
    inbox = SlotInbox(lambda s: {'pose'}, follows_clock=True, window=100, witness='pose', monotonic=lambda: now[0])
    inbox.put(0, 'pose', 0)
    inbox.set_clock(0)
    inbox.set_clock(5)
    now[0] = inbox.claim_ttl_s
    inbox.pop_ready()
    assert inbox.clock_unwitnessed == 0 and 5 in inbox.claims
    now[0] = inbox.claim_ttl_s + 1e-6
    inbox.pop_ready()
    assert inbox.clock_unwitnessed == 1 and not inbox.claims


def test_on_wall_time_the_newest_complete_slot_releases_every_earlier_one():
    """Feedback is due at slots 0 and 10 and never comes: slot 11 complete releases 0, 1, 10 and
    11; the oldest complete one (1) would release only 0 and 1."""
    inbox = SlotInbox(lambda s: {'a', 'feedback'} if s % 10 == 0 else {'a'})
    for slot in (0, 1, 10, 11):
        inbox.put(slot, 'a', slot)
    assert [s for s, _ in inbox.pop_ready()] == [0, 1, 10, 11]


def test_same_value_compares_what_the_inputs_are():
    """The conflicting count rests on it: what is the same input again, and what differs."""
    import dataclasses

    import numpy as np

    from isac_common.slots import same_value

    @dataclasses.dataclass
    class Report:
        xy: np.ndarray
        cov: np.ndarray | None

    @dataclasses.dataclass
    class Other:
        xy: np.ndarray
        cov: np.ndarray | None

    rows = np.zeros(2, dtype=[('delay', '<f8'), ('snr', '<f4')])
    changed = rows.copy()
    changed['snr'][1] = 3.0
    cases = [
        (None, None, True),
        (None, 0.0, False),
        (0.0, None, False),
        (rows, rows.copy(), True),
        (rows, changed, False),
        (rows, rows[:1], False),  # a row fewer
        (rows, rows.reshape(1, 2), False),  # the same bytes in another shape
        (rows, rows.astype([('delay', '<f8'), ('snr', '<f8')]), False),  # another layout, same values
        (rows, np.zeros(2), False),  # echo rows against a plain array
        (np.array([1.0, np.nan]), np.array([1.0, np.nan]), True),
        (np.array([1.0, 2.0]), [1.0, 2.0], True),  # an array and the list of its values
        (np.array([1.0, 2.0]), np.array([1.0, 2.5]), False),
        (Report(np.ones(2), None), Report(np.ones(2), None), True),
        (Report(np.ones(2), None), Report(np.ones(2), np.eye(2)), False),
        (Report(np.ones(2), None), Report(np.zeros(2), None), False),
        (Report(np.ones(2), None), Other(np.ones(2), None), False),  # another type with the same fields
        ((1.0, 2.0), (1.0, 2.0), True),
        ((1.0, 2.0), (1.0, 2.0, 3.0), False),
        ((1.0, 2.0), (1.0, 3.0), False),
        ((1.0, float('nan')), (1.0, float('nan')), True),  # two NaN objects: == on the tuples says no
        (1.0, (1.0,), False),
        (float('nan'), float('nan'), True),
        (float('nan'), 1.0, False),
        (1.0, float('nan'), False),
        (1.0, 2.0, False),
        (3, 3, True),
    ]
    for a, b, expected in cases:
        assert same_value(a, b) is expected, (a, b)
        assert same_value(b, a) is expected, (b, a)


def test_same_value_of_values_that_cannot_be_compared_is_false():
    import numpy as np

    from isac_common.slots import same_value

    class Refuses:
        def __eq__(self, other):
            raise TypeError('no comparison')

        __hash__ = object.__hash__

    assert same_value(Refuses(), Refuses()) is False
    assert same_value(np.array([1.0, 2.0]), np.array(['a', 'b'], dtype=object)) is False


def test_a_slot_is_behind_once_past_or_once_the_witness_has_delivered_a_later_one():
    unwitnessed = SlotInbox(lambda s: {'pose'}, follows_clock=True, witness='pose', clock_slot=10)
    assert unwitnessed.is_behind(9) and not unwitnessed.is_behind(10) and not unwitnessed.is_behind(11)
    witnessed = SlotInbox(lambda s: {'pose'}, follows_clock=True, witness='pose', clock_slot=10, witness_slot=12)
    assert witnessed.is_behind(11) and not witnessed.is_behind(12)
    planner = SlotInbox(lambda s: {'pose'}, lead=1, follows_clock=True, witness='pose', clock_slot=10, witness_slot=12)
    assert planner.is_behind(12) and not planner.is_behind(13)


@pytest.mark.parametrize('name', ['sensing_node', 'tracker_node'])
def test_the_sensing_and_tracking_leads_act_on_the_slot_of_their_data(name):
    from isac_common.slots import DIAGNOSTICS_LEAD

    inbox = SlotInbox(lambda s: {'pose'}, lead=DIAGNOSTICS_LEAD[name], follows_clock=True, clock_slot=5)
    assert not inbox.is_past(5) and inbox.is_past(4)


def test_a_slot_stamp_is_its_time_in_nanoseconds():
    from isac_common.slots import slot_of, stamp_ns_of

    assert stamp_ns_of(3, 0.1) == 300_000_000 and stamp_ns_of(12_345, 0.1) == 1_234_500_000_000
    assert slot_of(0.30000000000000004, 0.1) == 3


def test_only_the_witness_stream_on_the_simulators_clock_vouches_for_a_tick():
    """A range (not the witness) on sim time, and a pose on wall time, move no witness."""
    on_sim_time = SlotInbox(lambda s: {'pose', 'range'}, follows_clock=True, witness='pose', clock_slot=10)
    on_sim_time.put(8, 'range', 1.0)
    assert on_sim_time.witness_slot is None
    on_wall_time = SlotInbox(lambda s: {'pose'}, witness='pose', clock_slot=10)
    on_wall_time.put(8, 'pose', 1.0)
    assert on_wall_time.witness_slot is None


def test_a_claim_two_ticks_ahead_is_a_resync_and_the_next_tick_is_not():
    inbox = SlotInbox(lambda s: {'pose'}, follows_clock=True, witness='pose', clock_slot=10, witness_slot=9)
    assert inbox.set_clock(12) == 'claimed' and inbox.resyncing()
    other = SlotInbox(lambda s: {'pose'}, follows_clock=True, witness='pose', clock_slot=10, witness_slot=8)
    assert other.set_clock(11) == 'claimed' and not other.resyncing()


# Against the mutants that survived the run of 2026-12-18 (docs/mutation.md).


def test_an_older_witness_never_moves_the_witness_back():
    """A pose older than the newest witnessed one (a late repeat) vouches for nothing new: the
    witness stays where the newest pose put it (`sim_slot > witness_slot`, not `!=`)."""
    inbox = SlotInbox(lambda s: {'pose'}, follows_clock=True, witness='pose', clock_slot=10, witness_slot=9)
    inbox.put(8, 'pose', 1.0)
    assert inbox.witness_slot == 9
    inbox.put(10, 'pose', 1.0)
    assert inbox.witness_slot == 10


def test_a_stream_exactly_at_the_ahead_limit_is_plausible_and_one_past_it_is_not():
    """newest_of: a stream whose newest slot is the ahead limit itself counts (`newest > limit`
    refuses, not `>=`); an input past the limit is refused as it comes."""
    inbox = SlotInbox(lambda s: {'pose', 'range'}, follows_clock=True, window=10, clock_slot=5)
    limit = inbox.ahead_limit()
    assert limit == 15
    assert inbox.put(limit, 'range', 1.0) is None
    assert inbox.newest_of('range') == limit
    assert inbox.put(limit + 1, 'range', 1.0) == 'future' and inbox.future_dropped == 1
    assert inbox.newest_of('range') == limit


def test_the_repeat_counters_start_at_zero_and_count_each_repeat_once():
    inbox = SlotInbox(lambda s: {'pose', 'range'})
    assert (inbox.duplicates, inbox.conflicting) == (0, 0)
    assert inbox.put(3, 'pose', 1.0) is None
    assert inbox.put(3, 'pose', 1.0) == 'duplicate' and (inbox.duplicates, inbox.conflicting) == (1, 0)
    assert inbox.put(3, 'pose', 2.0) == 'conflicting' and (inbox.duplicates, inbox.conflicting) == (2, 1)


def test_on_wall_time_the_window_counts_from_the_wall_clocks_slot_in_the_nodes_index():
    """reference() on wall time is now_slot + lead (the planner's index runs one ahead)."""
    inbox = SlotInbox(lambda s: {'pose'}, lead=1, window=10, now_slot=5)
    assert inbox.reference() == 6 and inbox.ahead_limit() == 16
    assert inbox.put(16, 'pose', 1.0) is None and inbox.put(17, 'pose', 1.0) == 'future'


def test_without_a_clock_the_window_counts_from_the_last_slot_done_then_the_oldest_waiting():
    inbox = SlotInbox(lambda s: {'pose', 'range'}, window=10)
    assert inbox.reference() is None
    inbox.put(7, 'pose', 1.0)
    assert inbox.reference() == 7  # the oldest waiting
    inbox.put(7, 'range', 1.0)
    assert [s for s, _ in inbox.pop_ready()] == [7] and not inbox.pending
    assert inbox.reference() == 7  # the last done


def test_the_next_tick_unwitnessed_keeps_give_ups_on_and_two_ahead_pauses_them():
    """Only a tick beyond the next one is a resync (`slot > clock + 1`)."""
    inbox = SlotInbox(lambda s: {'pose'}, follows_clock=True, witness='pose', clock_slot=10, witness_slot=8)
    inbox.enable_give_up()
    assert inbox.set_clock(11) == 'claimed' and inbox.give_up_enabled
    assert inbox.set_clock(12) == 'claimed' and not inbox.give_up_enabled


def test_a_pose_before_its_tick_vouches_for_its_own_simulator_slot_in_the_nodes_index():
    """The planner (lead 1) got the pose of its slot 12, the simulator's slot 11: that vouches for
    a tick up to 12, not for a claim of 14 (`newest - lead`, not `+ lead`)."""
    inbox = SlotInbox(lambda s: {'pose'}, lead=1, follows_clock=True, witness='pose', clock_slot=10, witness_slot=10)
    inbox.put(12, 'pose', 1.0)
    assert inbox.set_clock(14) == 'claimed'
    assert inbox.clock_slot == 10 and inbox.witness_slot == 11


def test_a_new_clock_drops_every_claim_at_or_below_it():
    inbox = SlotInbox(lambda s: {'pose'}, follows_clock=True, witness='pose', clock_slot=10, witness_slot=9)
    assert inbox.set_clock(12) == 'claimed' and inbox.set_clock(11) == 'claimed'
    assert set(inbox.claims) == {11, 12}
    inbox.put(12, 'pose', 1.0)  # the pose of slot 12 vouches for both ticks
    assert inbox.clock_slot == 12 and inbox.claims == {}


def test_a_claim_expires_after_its_time_to_live_and_not_before():
    now = [0.0]
    inbox = SlotInbox(
        lambda s: {'pose'}, follows_clock=True, witness='pose', clock_slot=10, witness_slot=9, monotonic=lambda: now[0]
    )
    assert inbox.claim_ttl_s == 3.0  # a forged tick is believed this long at most (docs/robustness.md)
    assert inbox.set_clock(13) == 'claimed'
    now[0] = 2.99
    inbox.pop_ready()
    assert 13 in inbox.claims and inbox.clock_unwitnessed == 0
    now[0] = 3.01
    inbox.pop_ready()
    assert 13 not in inbox.claims and inbox.clock_unwitnessed == 1


def test_a_slot_waiting_exactly_at_the_ahead_limit_is_not_pruned():
    inbox = SlotInbox(lambda s: {'pose', 'range'}, follows_clock=True, window=10, clock_slot=5)
    assert inbox.put(15, 'range', 1.0) is None
    assert inbox.pop_ready() == [] and 15 in inbox.pending and inbox.future_dropped == 0


def test_structured_rows_are_the_same_only_with_the_same_dtype_shape_and_bytes():
    import numpy as np

    from isac_common.slots import same_value

    rows = np.array([(1.0,), (2.0,)], dtype=[('range', 'f8')])
    other_values = np.array([(2.0,), (1.0,)], dtype=[('range', 'f8')])
    other_shape = rows.reshape(1, 2)
    other_dtype = np.array([(1.0,), (2.0,)], dtype=[('doppler', 'f8')])
    assert same_value(rows, rows.copy())
    for other in (other_values, other_shape, other_dtype):
        assert not same_value(rows, other) and not same_value(other, rows)


def test_a_resync_claim_pushed_out_of_a_full_claim_list_ends_the_resync_one_tick_later_as_ever():
    """Give-ups paused by a claim two ahead resume one tick after the resync ends, whether its
    claim was witnessed or pushed out by a newer one (the full list, counted as unwitnessed); only
    an expiry ends the resync at once (`if expired`, not `if not expired`)."""
    inbox = SlotInbox(
        lambda s: {'pose'}, follows_clock=True, witness='pose', clock_slot=10, witness_slot=8, max_claims=1
    )
    inbox.enable_give_up()
    assert inbox.set_clock(12) == 'claimed' and not inbox.give_up_enabled
    assert inbox.set_clock(11) == 'claimed' and inbox.clock_unwitnessed == 1 and set(inbox.claims) == {11}
    inbox.put(11, 'pose', 1.0)  # witnesses tick 11
    assert inbox.clock_slot == 11 and not inbox.give_up_enabled
    assert inbox.set_clock(12) is None  # witnessed by the pose of 11: taken at once
    assert inbox.clock_slot == 12 and inbox.give_up_enabled


def test_an_older_input_never_moves_its_streams_newest_back():
    inbox = SlotInbox(lambda s: {'pose', 'range'}, window=100)
    inbox.put(10, 'range', 1.0)
    inbox.put(5, 'range', 1.0)
    assert inbox.newest_of('range') == 10


def test_the_planners_pose_witnesses_its_simulator_slot_as_it_comes():
    """lead 1: the pose of the planner's slot 12 is the simulator's slot 11 (`slot - lead`)."""
    inbox = SlotInbox(lambda s: {'pose'}, lead=1, follows_clock=True, witness='pose', clock_slot=12, witness_slot=10)
    inbox.put(12, 'pose', 1.0)
    assert inbox.witness_slot == 11


def test_without_a_witness_a_tick_up_to_the_window_ahead_is_taken():
    inbox = SlotInbox(lambda s: {'pose'}, follows_clock=True, window=10, clock_slot=10)
    assert inbox.set_clock(20) is None and inbox.clock_slot == 20
    assert inbox.set_clock(31) == 'claimed' and inbox.clock_slot == 20


def test_on_wall_time_a_slot_after_the_newest_complete_one_still_waits():
    inbox = SlotInbox(lambda s: {'pose', 'range'}, window=100)
    inbox.put(5, 'pose', 1.0)
    inbox.put(5, 'range', 1.0)
    inbox.put(6, 'pose', 1.0)
    assert [s for s, _ in inbox.pop_ready()] == [5] and 6 in inbox.pending


def test_on_the_simulators_clock_the_window_counts_from_the_clock_in_the_nodes_index():
    """reference() is clock_slot + lead (the planner's index runs one ahead)."""
    inbox = SlotInbox(lambda s: {'pose'}, lead=1, follows_clock=True, window=10, clock_slot=5)
    assert inbox.reference() == 6 and inbox.ahead_limit() == 16


def test_the_same_tick_again_is_no_move_of_the_clock():
    """A repeated tick leaves 'when the clock last moved' alone: the wall-time allowance for a node
    stopped for 5 s (50 slots) stays (`slot <= clock_slot` returns before the tick is taken)."""
    now = [0.0]
    inbox = SlotInbox(lambda s: {'pose'}, follows_clock=True, window=10, slot_s=0.1, monotonic=lambda: now[0])
    assert inbox.set_clock(10) is None
    now[0] = 5.0
    assert inbox.set_clock(10) is None
    assert inbox.ahead_limit() == 10 + 10 + 50


def test_give_ups_resume_only_on_a_tick_after_the_resync_ended_even_if_a_claim_expires_meanwhile():
    """The resync ends (regain after the clock it ended at); a forged claim expiring at that same
    clock must not resume give-ups before the next tick (`clock > regain`, not `>=`)."""
    now = [0.0]
    inbox = SlotInbox(
        lambda s: {'pose'}, follows_clock=True, witness='pose', clock_slot=10, witness_slot=9, monotonic=lambda: now[0]
    )
    inbox.enable_give_up()
    assert inbox.set_clock(12) == 'claimed' and not inbox.give_up_enabled  # a resync
    inbox.put(12, 'pose', 1.0)  # witnessed: the clock at 12, the resync over; give-ups after 12
    assert inbox.clock_slot == 12 and inbox.regain_give_up_after == 12 and not inbox.give_up_enabled
    assert inbox.set_clock(20) == 'claimed'  # a forgery, never witnessed
    now[0] = 10.0
    inbox.pop_ready()  # it expires at clock 12
    assert 20 not in inbox.claims and not inbox.give_up_enabled
    assert inbox.set_clock(13) is None and inbox.give_up_enabled
