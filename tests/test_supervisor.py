"""run's supervisor on the lines its children log: which stall declarations it acts on."""

from __future__ import annotations

import time

import pytest

from isac_bringup.run import Child, Supervisor
from isac_sim.sim_node import STALL_TEXT

pytestmark = pytest.mark.unit

GRACE_S = 20.0  # stall_restart_slots 200 of dt 0.1 s


def supervisor_with_planner(tmp_path, up_for_s: float) -> tuple[Supervisor, Child]:
    """A supervisor whose planner process came up ``up_for_s`` ago (made by hand, never spawned)."""
    supervisor = Supervisor(tmp_path, max_restarts=3, respawn_delay_s=1.0, driver=None, fresh_grace_s=GRACE_S)
    child = Child('planner_node', ['true'], ['true'], {}, True, False, managed='planner_node')
    child.up_at = time.monotonic() - up_for_s
    child.up.set()
    supervisor.children[child.name] = child
    return supervisor, child


def declaration(slots: int) -> str:
    return f'[WARN] [1797569209.1] [sim_node]: {STALL_TEXT}planner_node has sent no status for {slots} slots'


def test_a_stall_declared_as_a_restarted_node_comes_up_is_not_its_own(tmp_path, capsys):
    # CI9: the silence the simulator counted began with the killed predecessor; the new process
    # had been up for a moment and its first status was still on its way.
    supervisor, child = supervisor_with_planner(tmp_path, up_for_s=0.5)
    supervisor._on_line(declaration(201))
    assert child.stalled is None
    assert 'planner_node is silent but came up only 0.5 s ago' in capsys.readouterr().out


def test_a_node_up_for_longer_than_the_stall_limit_is_held_to_a_declaration(tmp_path):
    supervisor, child = supervisor_with_planner(tmp_path, up_for_s=GRACE_S + 1.0)
    supervisor._on_line(declaration(201))
    assert child.stalled == 'planner_node has sent no status for 201 slots'
