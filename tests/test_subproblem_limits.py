"""The exact subproblem at its limits (isac_planner.subproblem): Eve's cubic solved to a few units
in the last place; a phi that does not depend on q, where the start is the one answer chosen with
a reach about Bob as without; C's point nearest Bob where none of C is within reach; the bound on L
along an edge with Eve under the start; Bob at the area's edge returned as he is. Written against the mutants of subproblem.py that survived
tests/test_subproblem_bounds.py and the other guard tests (docs/mutation.md), each test seen to
fail on the mutant it names; a file of its own, so that the record's older outcomes still hold
(scripts/mutate.py)."""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import numpy as np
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


def test_where_none_of_c_is_within_reach_the_answer_is_the_point_nearest_bob():
    """The multiplier given up at MAX_REACH_MULTIPLIER times its scale leaves Eve's pull a share of
    1e-12: the answer is C's point nearest Bob to 1e-9 m (measured: 1.8e-12 m), with Eve 10.5 m to
    30 m from the centre (beyond two steps, so that L(q) >= 0 cuts nothing) and pulling hard."""
    exact = ExactSubproblem(SystemParams())
    rng = np.random.default_rng(3)
    for _ in range(300):
        c, to_eve = rng.uniform(100.0, 900.0, 2), rng.normal(size=2)
        w = c + to_eve / np.linalg.norm(to_eve) * rng.uniform(10.5, 30.0)
        b = tuple(rng.uniform(0.0, 1000.0, 2))
        nearest = exact.nearest(b, tuple(c))
        reach = 0.5 * math.hypot(nearest[0] - b[0], nearest[1] - b[1])
        x, y = exact.solve(tuple(c), b, tuple(w), tuple(c), float(rng.uniform(0.05, 0.95)), reach_m=reach)
        assert math.hypot(x - nearest[0], y - nearest[1]) <= 1e-9


def test_with_eve_under_the_start_an_edge_is_cut_by_the_bound_on_l():
    """Eve 0.2 m from q^r near the area's corner: |g| = 0.4, so L changes by less than 1 a metre
    along each edge, and the bound L(q) >= 0 (here x <= 1.1) still cuts the edge y = 0 that the
    answer is on, Bob being far beyond it."""
    exact = ExactSubproblem(SystemParams())
    q_r, eve = (1.0, 1.0), (1.2, 1.0)
    x, y = exact.solve(q_r, (600.0, -300.0), eve, q_r, 0.5)
    bound = (q_r[0] - eve[0]) ** 2 + 2.0 * (q_r[0] - eve[0]) * (x - q_r[0])  # L(q); q_r and Eve share y
    assert bound >= -1e-12 and (x, y) == pytest.approx((1.1, 0.0), abs=1e-9)


@pytest.mark.parametrize('inside_m', [5e-10, 0.0])
def test_a_bob_however_near_the_areas_edge_is_the_answer_itself(inside_m):
    """Bob in the step's disk, 5e-10 m inside an edge of the area or on it: he is the answer, bit
    for bit, at each of the four edges."""
    exact = ExactSubproblem(SystemParams())
    size_x, size_y = exact.area_x_m, exact.area_y_m
    for bob, centre in (
        ((500.0, size_y - inside_m), (500.0, size_y - 2.0)),
        ((500.0, inside_m), (500.0, 2.0)),
        ((size_x - inside_m, 500.0), (size_x - 2.0, 500.0)),
        ((inside_m, 500.0), (2.0, 500.0)),
    ):
        assert exact.solve(centre, bob, (100.0, 100.0), centre, 1.0) == bob
