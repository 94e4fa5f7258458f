"""The leads of DIAGNOSTICS_LEAD as each planning node's inbox takes them: a file of its own, so that
the mutation record's outcomes under tests/test_slots.py still hold (scripts/mutate.py)."""

from __future__ import annotations

import pytest

from isac_common.slots import DIAGNOSTICS_LEAD, SlotInbox

pytestmark = pytest.mark.unit


@pytest.mark.parametrize('node', ['planner_node', 'jammer_node'])
def test_a_planning_nodes_lead_puts_its_slot_one_past_its_data(node):
    """The ISAC planner and the jammer's planner each plan slot n + 1 from slot n's data: their
    slot is the one they plan for, one past the simulator's (what sim_node and the summary count
    their heartbeat by)."""
    inbox = SlotInbox(lambda s: {'pose', 'predicted'}, lead=DIAGNOSTICS_LEAD[node], follows_clock=True)
    inbox.enable_give_up()
    inbox.put(6, 'pose', 'q5')  # planning slot 6 from q[5]
    inbox.set_clock(5)
    assert not inbox.is_past(6) and inbox.pop_ready() == []
    inbox.set_clock(6)  # slot 6 is being flown without this plan
    assert inbox.is_past(6) and inbox.pop_ready() == [(6, {'pose': 'q5'})]
