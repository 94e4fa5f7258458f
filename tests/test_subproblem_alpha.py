"""The exact subproblem at the ends of alpha (isac_planner.subproblem): at alpha = 0 (Eve's
leakage alone) the answer is C's point farthest along g; at a small alpha (Bob's weight a below 1)
a binding reach still ends on its circle; the bound L(q) >= 0 keeps out an edge of the area that
lies wholly beyond it; a Bob inside the step's disk but cut off is met at his foot on the cut; and
Eve's cubic is solved from above for products below 1 too (a small Eve term). Written against the
mutants of subproblem.py that survived the other guard tests (docs/mutation.md), each test seen to
fail on the mutant it names; a file of its own, so that the record's older outcomes still hold
(scripts/mutate.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_subproblem_bounds import objective, reach_cases, sampled_c

from isac_common.params import SystemParams
from isac_planner.subproblem import REACH_TOL_M, ExactSubproblem, _eve_root

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()


@pytest.mark.parametrize('eve_offset', [(0.2, -0.1), (0.2, 0.1), (0.3, -0.4), (-0.2, 0.2)])
def test_at_alpha_zero_the_answer_is_cs_point_farthest_along_g(eve_offset):
    """phi grows with L alone at alpha = 0, so the answer maximises g.q over C: here Eve is at most
    half a metre of q^r near the area's corner (|g| <= 1, so L changes by at most 1 a metre along
    each line), and the answer is held to the largest L of C sampled densely."""
    exact = ExactSubproblem(SYSTEM)
    q_r = (2.0, 3.0)
    eve = (q_r[0] + eve_offset[0], q_r[1] + eve_offset[1])
    x, y = exact.solve(q_r, (600.0, 600.0), eve, q_r, 0.0)
    _, bound = objective(exact, q_r, q_r, eve, 0.0)
    sx, sy = sampled_c(exact, q_r, q_r, eve)
    assert bound(x, y) >= float(np.max(bound(sx, sy))) - 1e-9


def test_a_reach_binds_on_its_circle_whatever_bobs_weight():
    """alpha from 1e-4 to 1e-2 (Bob's weight a well below 1, where a multiplier below -a would flip
    phi's curvature), the reach short of the unrestricted point by 1e-6 of its distance to a tenth:
    the answer is within reach and on its circle to REACH_TOL_M."""
    checked = 0
    for n, (exact, args, free) in enumerate(reach_cases(400, seed=12)):
        centre, bob, eve, _, _ = args
        alpha = (1e-4, 1e-3, 1e-2)[n % 3]
        args = (centre, bob, eve, centre, alpha)
        free = exact.solve(*args)
        reach = math.hypot(free[0] - bob[0], free[1] - bob[1]) * (1.0 - (1e-6, 1e-3, 0.1)[n % 3])
        nearest = exact.nearest(bob, centre)
        if reach <= math.hypot(nearest[0] - bob[0], nearest[1] - bob[1]) + 1e-3:
            continue
        x, y = exact.solve(*args, reach_m=reach)
        assert reach - REACH_TOL_M <= math.hypot(x - bob[0], y - bob[1]) <= reach, (args, reach, (x, y))
        checked += 1
    assert checked >= 100, checked


def test_an_edge_wholly_beyond_the_bound_on_l_gives_no_point():
    """Eve between q^r and the edge x = 0 (q^r at x = 3, Eve at x = 1): L(q) >= 0 is x >= 2, so
    the edge, inside the step's disk, is beyond it; with Bob far out past the edge the answer is on
    x = 2, not on the edge."""
    exact = ExactSubproblem(SYSTEM)
    q_r, eve = (3.0, 500.0), (1.0, 500.0)
    for alpha in (1.0, 0.9, 0.5):
        x, y = exact.solve(q_r, (-300.0, 500.0), eve, q_r, alpha)
        assert x >= 2.0 - 1e-9, (alpha, x, y)


def test_a_bob_in_the_steps_disk_but_cut_off_is_met_at_his_foot_on_the_cut():
    """alpha = 1 (Bob's term alone), Bob within the step's disk (at its centre, or up to 0.8 of its
    radius off) and a cut that leaves him out by up to a fifth of the radius: the maximiser of phi is
    then inside the disk and outside C, and the answer is Bob's foot on the cut's line (inside the
    disk), not a point of the step's circle."""
    exact = ExactSubproblem(SYSTEM)
    r, c = exact.radius_m, (500.0, 500.0)
    rng = np.random.default_rng(13)
    for n in range(200):
        off, angle, normal = (
            rng.uniform(0.0, 0.8 * r) if n % 4 else 0.0,
            rng.uniform(0.0, 2.0 * math.pi),
            rng.uniform(0.0, 2.0 * math.pi),
        )
        b = (c[0] + off * math.cos(angle), c[1] + off * math.sin(angle))
        nx, ny, beyond = math.cos(normal), math.sin(normal), rng.uniform(1e-3, 0.2) * r
        foot = (b[0] + beyond * nx, b[1] + beyond * ny)
        if math.hypot(foot[0] - c[0], foot[1] - c[1]) > r:
            continue
        cut = (nx, ny, nx * b[0] + ny * b[1] + beyond)
        assert exact.solve(c, b, (100.0, 100.0), c, 1.0, halfplanes=(cut,)) == pytest.approx(foot, abs=1e-9)


@pytest.mark.parametrize('k', [0.03, 0.125, 0.3, 0.6])
def test_eves_cubic_starts_above_its_root_for_products_below_one(k):
    """With no shift and no gamma the cubic is z^3 = k: Newton must start at or above k^(1/3) (it
    returns a start below the root as it is), here for products between 0.03 and 0.6, where k + 1/3
    (for instance) would start below it."""
    assert _eve_root(0.0, k, 0.0) == pytest.approx(k ** (1.0 / 3.0), rel=1e-14)


def test_every_answer_is_in_c_and_its_cuts():
    """Over 2000 random slots (centres at the area's edges and corners and inside, q^r off the
    centre, Eve near and far, alpha from 0 to 1, none to two cuts through the step's disk that the
    centre is within) every answer is in the step's disk, the area and each cut, and keeps L(q) >= 0,
    each to round-off: no line's segment that misses C gives a point."""
    exact = ExactSubproblem(SYSTEM)
    r = exact.radius_m
    rng = np.random.default_rng(14)
    for n in range(2000):
        c = (
            tuple(rng.choice([0.0, 1000.0, rng.uniform(0.0, 1000.0)]) for _ in range(2))
            if n % 3 == 0
            else tuple(rng.uniform(0.0, 1000.0, 2))
        )
        q_r = c  # an SCA iterate: in the step's disk and the area
        if n % 2:
            q_r = tuple(float(np.clip(v + rng.uniform(-0.7, 0.7) * r, 0.0, 1000.0)) for v in c)
        w = tuple(np.array(q_r) + rng.normal(0.0, 2.0 * r if n % 4 else 100.0, 2))
        b = tuple(rng.uniform(-100.0, 1100.0, 2))
        cuts = []
        for _ in range(int(rng.integers(0, 3))):
            angle = rng.uniform(0.0, 2.0 * math.pi)
            nx, ny = math.cos(angle), math.sin(angle)
            cuts.append((nx, ny, nx * c[0] + ny * c[1] - rng.uniform(0.0, r)))  # the centre within each
        if cuts:
            q_r = c  # so that C and the cuts share a point, the centre (L(c) = ||c - w||^2 >= 0)
        x, y = exact.solve(q_r, b, w, c, float(rng.uniform(0.0, 1.0)), halfplanes=tuple(cuts))
        _, bound = objective(exact, q_r, q_r, w, 1.0)
        scale = 1.0 + math.hypot(2.0 * (q_r[0] - w[0]), 2.0 * (q_r[1] - w[1])) * 2000.0
        assert math.hypot(x - c[0], y - c[1]) <= r * (1.0 + 1e-9), (n, x, y)
        assert -1e-9 <= x <= exact.area_x_m + 1e-9 and -1e-9 <= y <= exact.area_y_m + 1e-9, (n, x, y)
        assert all(nx * x + ny * y >= cc - 1e-9 for nx, ny, cc in cuts), (n, x, y, cuts)
        assert bound(x, y) >= -1e-12 * scale, (n, x, y)
