"""The exact subproblem at its limits (isac_planner.subproblem): Eve's cubic solved to a few units
in the last place, and a phi that does not depend on q, where the start is the one answer chosen
with a reach about Bob as without. Written against the mutants of subproblem.py that survived
tests/test_subproblem_bounds.py and the other guard tests (docs/mutation.md), each test seen to
fail on the mutant it names; a file of its own, so that the record's older outcomes still hold
(scripts/mutate.py)."""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import pytest

from isac_common.params import SystemParams
from isac_planner.subproblem import ExactSubproblem, _eve_root

pytestmark = pytest.mark.unit


def newton_error_ulps(z: float, shift: float, k: float, gamma: float) -> float:
    """How far z is from the cubic's root, in units in the last place of z: Newton's correction
    |f(z) / f'(z)| of (z - shift) z (z + gamma) - k, computed in exact rational arithmetic."""
    zf, sf, kf, gf = Fraction(z), Fraction(shift), Fraction(k), Fraction(gamma)
    value = (zf - sf) * zf * (zf + gf) - kf
    slope = zf * (zf + gf) + (zf - sf) * (2 * zf + gf)
    return abs(float(value / slope)) / math.ulp(z)


def test_eves_cubic_root_is_exact_to_a_few_units_in_the_last_place():
    """Newton on the cubic's exact slope converges quadratically, so the root ends within round-off
    of the cubic's evaluation: at most 8 ulps over products from 1e-9 to 1e15 (measured: 4; with
    3z for 2z in the slope, 330)."""
    worst = 0.0
    for k, shift, gamma in itertools.product(
        [1e-9, 1e-3, 1.0, 1e3, 1e9, 1e15, 3.7e6, 2.2e11],
        [-100.0, 0.0, 1e-3, 5.0, 2500.0, 42500.0, 1e6],
        [0.0, 1.0, 3.3e4, 1e6],
    ):
        worst = max(worst, newton_error_ulps(_eve_root(shift, k, gamma), shift, k, gamma))
    assert worst <= 8.0, worst


def test_where_phi_is_constant_the_start_is_the_answer_within_a_reach_too():
    """alpha = 0 with Eve at q^r: every point of C is optimal and q^r is the one returned; a reach
    about Bob that q^r is within keeps it (the multiplier's bisection would take the point nearest
    Bob instead, an optimum too, but not the one chosen)."""
    exact = ExactSubproblem(SystemParams())
    bob = (600.0, 400.0)
    for q_r in ((500.0, 500.0), (0.0, 0.0), (3.0, 1000.0)):
        within = math.hypot(q_r[0] - bob[0], q_r[1] - bob[1]) * 1.5
        assert exact.solve(q_r, bob, q_r, q_r, 0.0, reach_m=within) == q_r
