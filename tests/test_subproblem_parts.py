"""The exact subproblem's parts one by one (isac_planner.subproblem): the safeguarded root, Eve's
cubic, the rate of L along a line, the secular equation's Newton, and the reach about Bob. Written
against the mutants of subproblem.py that survived its guard tests (docs/mutation.md), each test
seen to fail on the mutants it names; a file of its own, so that the record's older outcomes still
hold (scripts/mutate.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import isac_planner.subproblem as subproblem
from isac_common.params import SystemParams
from isac_planner.subproblem import ExactSubproblem, _along, _eve_root, _root

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()


def bracketed(root, slope=1.0):
    """An increasing f with its root at ``root`` and the slope it reports (right or wrong), that
    records where it is evaluated."""
    seen = []

    def f(x):
        seen.append(x)
        return x - root, slope

    return f, seen


@pytest.mark.parametrize(
    'lo, hi, start, root',
    [
        (0.0, 10.0, -1.0, 7.0),  # a start below the bracket
        (0.0, 10.0, 0.0, 7.0),  # ... at its lower end
        (0.0, 10.0, 10.0, 7.0),  # ... at its upper end
        (0.0, 10.0, 12.0, 7.0),  # ... above it
        (5.0, 6.0, 0.0, 5.5),  # a narrow bracket away from 0
        (5.0, math.inf, 0.0, 7.0),  # no upper end: its start one more than twice lo
        (0.0, math.inf, -1.0, 7.0),
        (-3.0, math.inf, -10.0, 7.0),
    ],
)
def test_the_root_is_found_evaluating_f_only_strictly_inside_its_bracket(lo, hi, start, root):
    """f may be undefined outside (lo, hi) (the secular equation at a negative multiplier): _root
    never evaluates it there, nor at an end, wherever it is asked to start."""
    f, seen = bracketed(root)
    assert _root(f, lo, hi, start) == pytest.approx(root, abs=1e-12)
    assert seen and all(lo < x < hi for x in seen), seen


def test_a_newton_step_that_lands_on_the_bracket_is_replaced_by_bisection():
    """A slope half the true one: from 9 (above the root, so the bracket's upper end) Newton goes
    to 5, then back to exactly 9, an end already evaluated: bisection takes 7, the root, instead."""
    f, seen = bracketed(7.0, slope=0.5)
    assert _root(f, 0.0, 10.0, 9.0) == 7.0
    assert seen == [9.0, 5.0, 7.0]


@pytest.mark.parametrize('gamma', [0.0, 1.0, 1e6])
@pytest.mark.parametrize('shift', [-100.0, 0.0, 1e-3, 5.0, 2500.0, 1e6])
@pytest.mark.parametrize('k', [1e-9, 1e-3, 1.0, 1e3, 1e9, 1e15])
def test_eves_cubic_root_is_its_largest_real_root(k, shift, gamma):
    """_eve_root against numpy's roots of (z - shift) z (z + gamma) - k: the one above max(shift, 0)
    (at it, where z - shift is below shift's round-off), for products from 1e-9 to 1e15 (a start
    below the root would be returned as it is)."""
    z = _eve_root(shift, k, gamma)
    assert z >= max(shift, 0.0)
    roots = np.roots([1.0, gamma - shift, -shift * gamma, -k])
    want = max(r.real for r in roots if abs(r.imag) <= 1e-9 * max(1.0, abs(r)))
    assert z == pytest.approx(want, rel=1e-9, abs=1e-12)


def test_the_rate_of_l_along_a_line_is_zero_only_where_the_line_is_perpendicular_to_g_up_to_round_off():
    g = (1000.0, 0.0)
    g_sq = g[0] ** 2
    assert _along(*g, 0.6, 0.8, g_sq) == pytest.approx(600.0)
    assert _along(*g, 0.0, 1.0, g_sq) == 0.0
    # Off perpendicular by 5e-13 (a rate of 5e-10 per metre): round-off, taken as 0.
    assert _along(*g, 5e-13, 1.0, g_sq) == 0.0
    # By 1e-9 (1e-6 per metre): a real rate.
    assert _along(*g, 1e-9, 1.0, g_sq) == pytest.approx(1e-6)


def disk_cases(count, seed):
    """(a, e, Bob, the centre, g, g^2, l_0) of the disk maximiser on ``count`` slots near Eve, with
    alpha in (0.05, 0.95): Bob anywhere, Eve within about 30 m of the start (q^r the centre)."""
    exact = ExactSubproblem(SYSTEM)
    rng = np.random.default_rng(seed)
    for _ in range(count):
        c, b = rng.uniform(100.0, 900.0, 2), rng.uniform(0.0, 1000.0, 2)
        w, alpha = c + rng.normal(0.0, 30.0, 2), rng.uniform(0.05, 0.95)
        e = (1.0 - alpha) * exact.bandwidth_hz * exact.gamma_eve / subproblem.LN2
        u_r = float(np.sum((c - b) ** 2))
        snr = exact.gamma_bob / (exact.h2 + u_r)
        a = alpha * exact.bandwidth_hz * snr / ((1.0 + snr) * (exact.h2 + u_r) * subproblem.LN2)
        gx, gy = 2.0 * (c[0] - w[0]), 2.0 * (c[1] - w[1])
        l_0 = float(np.sum((c - w) ** 2)) - gx * c[0] - gy * c[1]
        yield exact, (a, e, b[0], b[1], c[0], c[1], gx, gy, gx * gx + gy * gy, l_0)


def test_the_secular_equation_is_solved_by_newton_on_its_exact_slope(monkeypatch):
    """The disk's multiplier by Newton on the secular equation's exact derivative (Sherman-Morrison
    on phi's Hessian): 4.73 evaluations a solve on average over 3000 slots (measured), each one a
    root of Eve's cubic; a wrong slope leaves Newton to bisection and doubling (6.4 to 45 measured
    on each of the derivative's survivors). Each answer is on the circle."""
    calls = [0]

    def counting(*args):
        calls[0] += 1
        return _eve_root(*args)

    monkeypatch.setattr(subproblem, '_eve_root', counting)
    total = 0
    for exact, args in disk_cases(3000, seed=2):
        calls[0] = 0
        x, y = exact._disk_maximiser(*args)
        total += calls[0]
        assert math.hypot(x - args[4], y - args[5]) == pytest.approx(SYSTEM.step_m, rel=1e-12)
    assert total / 3000 <= 5.5, total / 3000


def test_a_reach_about_bob_that_the_point_is_within_changes_nothing():
    """planner.sensing's disk about Bob, just wider than the unrestricted point's distance from him
    (by 0.5 m): the same point, bit for bit, on 300 slots."""
    exact = ExactSubproblem(SYSTEM)
    rng = np.random.default_rng(9)
    for _ in range(300):
        c, b, w = rng.uniform(0.0, 1000.0, 2), rng.uniform(0.0, 1000.0, 2), rng.uniform(0.0, 1000.0, 2)
        alpha = float(rng.uniform(0.05, 0.95))
        args = (tuple(c), tuple(b), tuple(w), tuple(c), alpha)
        point = exact.solve(*args)
        reach = math.hypot(point[0] - b[0], point[1] - b[1]) + 0.5
        assert exact.solve(*args, reach_m=reach) == point
