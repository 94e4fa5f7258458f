"""The exact subproblem's own parts (isac_planner.subproblem), each against an independent answer:
its safeguarded Newton root, the cubic of Eve's stationarity, and the feasible segment of a line,
which the whole-problem tests of test_sca.py and test_keep_sensing.py reach only now and then."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isac_common.params import SystemParams
from isac_planner import subproblem
from isac_planner.subproblem import ExactSubproblem, _eve_root, _root

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()


def counted(f):
    calls = []

    def g(x):
        calls.append(x)
        return f(x)

    return g, calls


@pytest.mark.parametrize(
    'f, lo, hi, x, root',
    [
        # Smooth and increasing: Newton from inside the bracket.
        (lambda x: (x**3 - 2.0, 3.0 * x * x), 0.0, 10.0, 1.0, 2.0 ** (1 / 3)),
        # No upper end: the bracket grows by doubling the distance from lo.
        (lambda x: (x - 1000.0, 1.0e-9), 0.0, math.inf, 1.0, 1000.0),
        # A slope reported as 0: bisection.
        (lambda x: (x - 1.25, 0.0), 0.0, 3.0, 2.0, 1.25),
        # Newton overshoots out of the bracket (an arctan): bisection brings it back.
        (lambda x: (math.atan(x - 5.0), 1.0 / (1.0 + (x - 5.0) ** 2)), -10.0, 20.0, -9.0, 5.0),
        # A start outside the bracket is moved into it.
        (lambda x: (x - 0.3, 1.0), 0.0, 1.0, 7.0, 0.3),
    ],
)
def test_the_safeguarded_newton_root_finds_the_root_whatever_newton_does(f, lo, hi, x, root):
    g, calls = counted(f)
    assert _root(g, lo, hi, x) == pytest.approx(root, rel=1e-12, abs=1e-12)
    assert len(calls) <= subproblem.ROOT_ITERATIONS


def test_a_smooth_root_takes_newtons_few_steps_and_an_exact_zero_ends_at_once():
    g, calls = counted(lambda x: (x * x - 2.0, 2.0 * x))
    assert _root(g, 0.0, 10.0, 1.0) == pytest.approx(math.sqrt(2.0), rel=1e-15)
    assert len(calls) <= 7  # quadratic convergence; bisection alone would take about 50
    g, calls = counted(lambda x: (x - 4.0, 1.0))
    assert _root(g, 0.0, 10.0, 4.0) == 4.0 and len(calls) == 1


def test_eves_cubic_root_is_the_one_real_root_above_both_shift_and_zero():
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(2000):
        shift = float(rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-2, 7))
        k = float(10 ** rng.uniform(-6, 18))
        gamma = float(10 ** rng.uniform(0, 9))
        z = _eve_root(shift, k, gamma)
        assert z >= max(shift, 0.0)  # equal only where the root is within round-off of shift
        if z < 1.0:
            # z = H^2 + L in the planner, H^2 = 2500 m^2 here: a root below 1 m^2 is none it solves
            # for, and Newton's first step from the upper bound then cancels to round-off of it.
            continue
        checked += 1
        # Increasing above max(shift, 0): the root is unique there, and within 1e-11 of z (relative)
        # the cubic changes sign. (Its residual at z is no measure: where z - shift is a hair of z,
        # z's last bit moves the cubic by far more than k's.)
        below, above = max(z * (1 - 1e-11), max(shift, 0.0)), z * (1 + 1e-11)
        assert (below - shift) * below * (below + gamma) <= k <= (above - shift) * above * (above + gamma), (
            shift,
            k,
            gamma,
            z,
        )
    assert checked > 1200


def feasible_segment(exact: ExactSubproblem, p, d, c, g, l_0, halfplanes):
    """The subproblem's own segment, with the tolerance on L that its solve uses."""
    g_sq = float(g @ g)
    tol_l = 1e-12 * (1.0 + abs(l_0) + math.sqrt(g_sq) * (abs(c[0]) + abs(c[1]) + exact.radius_m))
    return exact._feasible_segment(*p, *d, *c, *g, g_sq, l_0, tol_l, halfplanes)


def brute_segment(exact: ExactSubproblem, p, d, c, g, l_0, halfplanes, step=5e-4):
    """The feasible taus of p + tau d by sampling, with the subproblem's own set C: the step's disk
    about c, the area, L(q) = l_0 + g.q >= 0, and the half-planes."""
    reach = exact.radius_m + np.hypot(*(np.asarray(p) - c))
    tau = np.arange(-reach, reach, step)
    x, y = p[0] + tau * d[0], p[1] + tau * d[1]
    ok = (x - c[0]) ** 2 + (y - c[1]) ** 2 <= exact.radius_m**2
    ok &= (x >= 0) & (x <= exact.area_x_m) & (y >= 0) & (y <= exact.area_y_m)
    ok &= l_0 + g[0] * x + g[1] * y >= 0
    for nx, ny, cut in halfplanes:
        ok &= nx * x + ny * y >= cut
    return (tau[ok][0], tau[ok][-1]) if ok.any() else None


def test_the_feasible_segment_of_a_line_is_where_sampling_finds_it_feasible():
    exact = ExactSubproblem(SYSTEM)
    rng = np.random.default_rng(5)
    found = missed = 0
    for _ in range(400):
        c = rng.uniform(0, 1000, 2)
        if rng.random() < 0.4:
            c[rng.integers(2)] = rng.choice([rng.uniform(0, 3), rng.uniform(997, 1000)])
        p = c + rng.normal(0, 4, 2)
        theta = rng.uniform(0, 2 * math.pi)
        d = np.array([math.cos(theta), math.sin(theta)])
        if rng.random() < 0.1:
            d = np.array([0.0, 1.0]) if rng.random() < 0.5 else np.array([-1.0, 0.0])  # axis-parallel
        w = c + rng.normal(0, 10, 2)
        q_r = c + rng.normal(0, 2, 2)
        g = 2.0 * (q_r - w)
        l_0 = float(np.sum((q_r - w) ** 2) - g @ q_r)
        halfplanes = ()
        if rng.random() < 0.5:
            phi = rng.uniform(0, 2 * math.pi)
            n = np.array([math.cos(phi), math.sin(phi)])
            halfplanes = ((float(n[0]), float(n[1]), float(n @ c) + rng.uniform(-4, 4)),)
        got = feasible_segment(exact, p, d, c, g, l_0, halfplanes)
        want = brute_segment(exact, p, d, c, g, l_0, halfplanes)
        if want is None:
            # A sliver thinner than the sampling step may be missed by it, never the other way round.
            assert got is None or got[1] - got[0] < 1e-3
            missed += got is None
            continue
        assert got is not None, (p, d, c, halfplanes)
        assert got[0] == pytest.approx(want[0], abs=1e-3) and got[1] == pytest.approx(want[1], abs=1e-3)
        found += 1
    assert found > 150 and missed > 50
