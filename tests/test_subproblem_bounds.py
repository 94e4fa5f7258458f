"""The exact subproblem held to what its answers must satisfy (isac_planner.subproblem): the
optimality condition on the step's circle, the reach about Bob as a circle the point ends on, the
cuts and the area as bounds no answer leaves, a point of C returned as it is. Written against the
mutants of subproblem.py that survived its other guard tests (docs/mutation.md), each test seen to
fail on the mutants it names; a file of its own, so that the record's older outcomes still hold
(scripts/mutate.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_subproblem_parts import bracketed, disk_cases

import isac_planner.subproblem as subproblem
from isac_common.params import SystemParams
from isac_planner.subproblem import REACH_TOL_M, ExactSubproblem, _root

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()


def test_a_newton_step_that_lands_on_the_lower_end_is_replaced_by_bisection():
    """The mirror of the upper end's case: from 5 (below the root 7, so the lower end) a slope half
    the true one goes to 9, and back to exactly 5: bisection takes 7 instead of evaluating 5 again."""
    f, seen = bracketed(7.0, slope=0.5)
    assert _root(f, 0.0, 10.0, 5.0) == 7.0
    assert seen == [5.0, 9.0, 7.0]


def unconstrained_outside(exact, args):
    """Whether the maximiser of phi alone (the multiplier 0) lies outside the step's disk: only
    then is the disk's maximiser on its circle, as solve asks of it."""
    a, e, bx, by, cx, cy, gx, gy, g_sq, l_0 = args
    z = subproblem._eve_root(exact.h2 + l_0 + gx * bx + gy * by, e * g_sq / (2.0 * a), exact.gamma_eve)
    m = e / (z * (z + exact.gamma_eve))
    return math.hypot(bx + m * gx / (2.0 * a) - cx, by + m * gy / (2.0 * a) - cy) > exact.radius_m


def gradient(exact, args, x, y):
    """grad phi at (x, y): -2a (q - b) + m(z) g, m(z) = e / (z (z + gamma_w)), z = H^2 + L(q)."""
    a, e, bx, by, _, _, gx, gy, _, l_0 = args
    z = exact.h2 + l_0 + gx * x + gy * y
    m = e / (z * (z + exact.gamma_eve))
    return -2.0 * a * (x - bx) + m * gx, -2.0 * a * (y - by) + m * gy


def test_the_disks_maximiser_meets_the_optimality_condition_on_its_circle(monkeypatch):
    """On the circle, grad phi = lambda (q - c) with lambda >= 0 (KKT): grad phi points straight
    out, and lambda is the multiplier the secular equation gave. Over 3000 slots near Eve, and 600
    with Bob just beyond the circle (1e-6 r to 0.1 r) and Eve's pull weakened (g scaled by 1e-3 to
    1: Eve nearer the centre), where lambda goes below 1 (measured: 12 slots, the least 0.07)."""
    multipliers = []

    def recording(*args):
        multipliers.append(_root(*args))
        return multipliers[-1]

    monkeypatch.setattr(subproblem, '_root', recording)
    rng = np.random.default_rng(4)
    checked = small = 0
    for n, (exact, args) in enumerate(disk_cases(3600, seed=5)):
        if n >= 3000:
            a, e, _, _, cx, cy, gx, gy, g_sq, _ = args
            d, k = rng.normal(size=2), 10.0 ** rng.uniform(-3.0, 0.0)
            d *= exact.radius_m * (1.0 + 10.0 ** rng.uniform(-6.0, -1.0)) / np.linalg.norm(d)
            # Eve at c - k g / 2: L(q) = k^2 |g|^2 / 4 + k g.(q - c)
            gx, gy = k * gx, k * gy
            args = (a, e, cx + d[0], cy + d[1], cx, cy, gx, gy, k * k * g_sq, k * k * g_sq / 4.0 - gx * cx - gy * cy)
        if not unconstrained_outside(exact, args):
            continue
        multipliers.clear()
        x, y = exact._disk_maximiser(*args)
        out_x, out_y = x - args[4], y - args[5]
        grad_x, grad_y = gradient(exact, args, x, y)
        scale = math.hypot(grad_x, grad_y) * exact.radius_m
        assert abs(grad_x * out_y - grad_y * out_x) <= 1e-7 * scale  # parallel ...
        assert grad_x * out_x + grad_y * out_y > 0.0  # ... and outward
        lam = (grad_x * out_x + grad_y * out_y) / exact.radius_m**2
        assert multipliers == [pytest.approx(lam, rel=1e-6)]
        checked += 1
        small += lam < 1.0
    assert checked >= 3000 and small >= 5, (checked, small)  # measured: 3537, 12


def test_newton_on_the_secular_equation_starts_near_its_root(monkeypatch):
    """The multiplier's start, pull / r - 2a, is exact where Eve's pull m(z) g is the same over the
    disk: with Eve 100 m to 300 m away and Bob 1.2 to 4 steps from the centre (so that Bob's 2a and
    the multiplier are alike), 90 % of the starts are within 15 % of their root (measured: 7.7 %;
    a start with 3a for 2a, or with a wrong component in the pull, misses by 67 % or more)."""
    starts = []

    def recording(f, lo, hi, x):
        root = _root(f, lo, hi, x)
        starts.append(abs(x - root) / root)
        return root

    monkeypatch.setattr(subproblem, '_root', recording)
    exact = ExactSubproblem(SYSTEM)
    rng = np.random.default_rng(6)
    for _ in range(500):
        c, to_bob, to_eve = rng.uniform(300.0, 700.0, 2), rng.normal(size=2), rng.normal(size=2)
        b = c + to_bob / np.linalg.norm(to_bob) * exact.radius_m * rng.uniform(1.2, 4.0)
        w = c + to_eve / np.linalg.norm(to_eve) * rng.uniform(100.0, 300.0)
        exact.solve(tuple(c), tuple(b), tuple(w), tuple(c), float(rng.uniform(0.05, 0.95)))
    assert len(starts) >= 400 and np.quantile(starts, 0.9) <= 0.15, (len(starts), np.quantile(starts, 0.9))


def test_a_bob_just_beyond_a_short_step_is_met_on_the_circle_toward_him():
    """No Eve term (alpha = 1): the answer is Bob projected onto the step's circle, for steps of
    0.1 m (1 m/s) and 5 m (the paper's), Bob from 1.01 to 3 radii away in eight directions."""
    for system in (SystemParams(v_max_mps=1.0), SYSTEM):
        exact = ExactSubproblem(system)
        radius, centre = exact.radius_m, (400.0, 600.0)
        for angle in np.linspace(0.0, 2.0 * math.pi, 8, endpoint=False):
            for distance in (1.01, 1.2, 1.5, 2.0, 3.0):
                d = (math.cos(angle), math.sin(angle))
                bob = (centre[0] + distance * radius * d[0], centre[1] + distance * radius * d[1])
                x, y = exact.solve(centre, bob, (100.0, 100.0), centre, 1.0)
                assert (x, y) == pytest.approx((centre[0] + radius * d[0], centre[1] + radius * d[1]), abs=1e-9)


@pytest.mark.parametrize('alpha', [1.0, 0.5])
@pytest.mark.parametrize('inside_m', [5e-10, 0.0])
def test_a_point_of_c_however_near_a_cuts_edge_is_the_answer_itself(alpha, inside_m):
    """The unconstrained maximiser is returned as it is, bit for bit, when a cut's edge runs 5e-10 m
    from it, or through it."""
    exact = ExactSubproblem(SYSTEM)
    args = ((500.0, 500.0), (501.0, 499.5), (900.0, 800.0), (500.0, 500.0), alpha)
    free = exact.solve(*args)
    assert math.hypot(free[0] - 500.0, free[1] - 500.0) < exact.radius_m  # inside C: step 1's point
    for angle in np.linspace(0.0, 2.0 * math.pi, 12, endpoint=False):
        nx, ny = math.cos(angle), math.sin(angle)
        cut = (nx, ny, nx * free[0] + ny * free[1] - inside_m)
        assert exact.solve(*args, halfplanes=(cut,)) == free


def test_a_cut_that_lies_outside_the_area_adds_no_point_outside_it():
    """Cuts parallel to the area's edges, beyond them (1 m and 0.5 m out), with the step's disk
    across the edge and Bob far out beyond it: the answer stays in the area (its edge, to 1e-9 m)."""
    exact = ExactSubproblem(SYSTEM)
    size_x, size_y = exact.area_x_m, exact.area_y_m
    for beyond in (1.0, 0.5):
        cases = [  # (centre, Bob, cut (n_x, n_y, c): n.q >= c)
            ((0.5, 500.0), (-300.0, 500.0), (1.0, 0.0, -beyond)),
            ((size_x - 0.5, 500.0), (size_x + 300.0, 500.0), (-1.0, 0.0, -(size_x + beyond))),
            ((500.0, 0.5), (500.0, -300.0), (0.0, 1.0, -beyond)),
            ((500.0, size_y - 0.5), (500.0, size_y + 300.0), (0.0, -1.0, -(size_y + beyond))),
        ]
        for centre, bob, cut in cases:
            for alpha in (1.0, 0.6):
                x, y = exact.solve(centre, bob, (520.0, 480.0), centre, alpha, halfplanes=(cut,))
                assert -1e-9 <= x <= size_x + 1e-9 and -1e-9 <= y <= size_y + 1e-9, (centre, cut, x, y)


def reach_cases(count, seed):
    """(the solver, its solve's arguments, the unrestricted point) on ``count`` slots with Eve at
    least two steps from the centre (so L(q) >= 0 cuts nothing of the disk and the disk and area are
    C), on four systems: the paper's, 200 m up, 1 m/s, and a 50 kHz band."""
    systems = [SYSTEM, SystemParams(altitude_m=200.0), SystemParams(v_max_mps=1.0), SystemParams(bandwidth_hz=5e4)]
    rng = np.random.default_rng(seed)
    for n in range(count):
        exact = ExactSubproblem(systems[n % len(systems)])
        c, to_bob, to_eve = rng.uniform(0.0, 1000.0, 2), rng.normal(size=2), rng.normal(size=2)
        b = c + to_bob / np.linalg.norm(to_bob) * exact.radius_m * rng.uniform(0.0, 3.0)  # near: a reach can bind
        if n % 2:
            b = rng.uniform(-100.0, 1100.0, 2)  # ... or anywhere: mostly none of C within reach
        w = c + to_eve / np.linalg.norm(to_eve) * rng.uniform(2.0 * exact.radius_m, 500.0)
        args = (tuple(c), tuple(b), tuple(w), tuple(c), float(rng.uniform(0.0, 1.0)))
        yield exact, args, exact.solve(*args)


def distance(point, bob):
    return math.hypot(point[0] - bob[0], point[1] - bob[1])


def test_a_reach_about_bob_that_binds_puts_the_point_on_its_circle():
    """A reach shorter than the unrestricted point's distance from Bob (by 1e-6 of it to a half),
    where C has points within it: the answer is within reach and on the reach's circle to
    REACH_TOL_M. Where C has none, the answer is C's point nearest Bob."""
    on_circle = nearest_taken = 0
    for n, (exact, args, free) in enumerate(reach_cases(800, seed=7)):
        bob = args[1]
        nearest = exact.nearest(bob, args[3])
        shortfall = (1e-6, 1e-3, 0.1, 0.5)[n % 4]
        reach = distance(free, bob) * (1.0 - shortfall)
        if reach <= distance(nearest, bob) + 1e-3:
            reach = distance(nearest, bob) * 0.9  # none of C within reach
            assert exact.solve(*args, reach_m=reach) == pytest.approx(nearest, abs=1e-6)
            nearest_taken += 1
            continue
        point = exact.solve(*args, reach_m=reach)
        assert reach - REACH_TOL_M <= distance(point, bob) <= reach, (args, reach, point)
        on_circle += 1
    assert on_circle >= 400 and nearest_taken >= 200, (on_circle, nearest_taken)  # measured: 492, 308


def test_the_reachs_bisection_stops_at_its_first_point_within_tolerance(monkeypatch):
    """The multiplier's bisection ends on the first point it finds between REACH_TOL_M inside the
    reach's circle and the circle: no solve follows it, and none of the bisection's before it was
    there. (The bracket's growth ends on the first point within reach.)"""
    real = ExactSubproblem._solve
    for exact, args, free in reach_cases(200, seed=8):
        bob = args[1]
        reach = distance(free, bob) * 0.7
        if reach <= distance(exact.nearest(bob, args[3]), bob) + 1e-3:
            continue
        excesses = []

        def recording(self, *solve_args, _excesses=excesses, _bob=bob, _reach=reach):
            point = real(self, *solve_args)
            _excesses.append(distance(point, _bob) - _reach)
            return point

        monkeypatch.setattr(ExactSubproblem, '_solve', recording)
        exact.solve(*args, reach_m=reach)
        monkeypatch.setattr(ExactSubproblem, '_solve', real)
        first_within = next(n for n, value in enumerate(excesses) if value <= 0.0)
        bisection = excesses[first_within + 1 :]
        within = [n for n, value in enumerate(bisection) if -REACH_TOL_M <= value <= 0.0]
        assert within == [len(bisection) - 1], excesses


def test_a_binding_reach_is_bracketed_from_the_multipliers_own_scale(monkeypatch):
    """The bracket on the reach's multiplier starts where Bob's term matches Eve's pull, so each
    binding reach takes at most 40 solves (measured: median 22, at most 28 over 274 slots); started
    (1 + gamma_w / H^2)^2 times or more too high, a median of 60 to 84."""
    real = ExactSubproblem._solve
    solves = [0]

    def counting(self, *solve_args):
        solves[0] += 1
        return real(self, *solve_args)

    monkeypatch.setattr(ExactSubproblem, '_solve', counting)
    counts = []
    for exact, args, free in reach_cases(400, seed=7):
        bob = args[1]
        reach = distance(free, bob) * 0.7
        if reach <= distance(exact.nearest(bob, args[3]), bob) + 1e-3:
            continue
        solves[0] = 0
        exact.solve(*args, reach_m=reach)
        counts.append(solves[0])
    assert len(counts) >= 100 and max(counts) <= 40, (len(counts), max(counts))


def test_where_phi_is_constant_the_start_is_the_answer():
    """alpha = 0 with Eve at q^r: no term of phi depends on q (g = 0), every point of C is optimal,
    and q^r is returned as the one chosen."""
    exact = ExactSubproblem(SYSTEM)
    for q_r in ((500.0, 500.0), (0.0, 0.0), (1000.0, 3.0)):
        assert exact.solve(q_r, (100.0, 900.0), q_r, q_r, 0.0) == q_r


def test_a_cut_parallel_to_an_edge_or_another_cut_keeps_that_line_out():
    """A line of C's boundary that a cut parallel to it excludes (the area's edge x = 0 behind the
    cut x >= 1; the cut x >= 499 behind the cut x >= 500) gives no point: the answer keeps to
    every cut, with Bob far beyond them."""
    exact = ExactSubproblem(SYSTEM)
    cases = [
        ((2.0, 500.0), (-300.0, 500.0), ((1.0, 0.0, 1.0),)),
        ((501.0, 500.0), (-300.0, 500.0), ((1.0, 0.0, 499.0), (1.0, 0.0, 500.0))),
        ((500.0, 2.0), (500.0, -300.0), ((0.0, 1.0, 1.0),)),
    ]
    for centre, bob, cuts in cases:
        for alpha in (1.0, 0.6):
            x, y = exact.solve(centre, bob, (520.0, 480.0), centre, alpha, halfplanes=cuts)
            assert all(nx * x + ny * y >= c - 1e-9 for nx, ny, c in cuts), (centre, cuts, x, y)


def objective(exact, q_r, bob, eve, alpha):
    """phi of (30) up to its constant, as a function of arrays of x and y (the module's docstring)."""
    u_r = (q_r[0] - bob[0]) ** 2 + (q_r[1] - bob[1]) ** 2
    snr = exact.gamma_bob / (exact.h2 + u_r)
    a = alpha * exact.bandwidth_hz * snr / ((1.0 + snr) * (exact.h2 + u_r) * subproblem.LN2)
    e = (1.0 - alpha) * exact.bandwidth_hz * exact.gamma_eve / subproblem.LN2
    gx, gy = 2.0 * (q_r[0] - eve[0]), 2.0 * (q_r[1] - eve[1])
    l_0 = (q_r[0] - eve[0]) ** 2 + (q_r[1] - eve[1]) ** 2 - gx * q_r[0] - gy * q_r[1]

    def phi(x, y):
        z = exact.h2 + np.maximum(l_0 + gx * x + gy * y, 0.0)
        return -a * ((x - bob[0]) ** 2 + (y - bob[1]) ** 2) - (e / exact.gamma_eve) * np.log1p(exact.gamma_eve / z)

    return phi, (lambda x, y: l_0 + gx * x + gy * y)


def sampled_c(exact, centre, q_r, eve, polar=(100, 400), along=20001):
    """Points of C: a polar grid over the step's disk, and dense rows along each line that can
    bound it (the area's four edges and L(q) = 0), each kept where it is in C (L to round-off)."""
    r, (cx, cy) = exact.radius_m, centre
    radii, angles = np.meshgrid(np.sqrt(np.linspace(0.0, 1.0, polar[0])) * r, np.linspace(0.0, 2.0 * math.pi, polar[1]))
    xs, ys = [cx + radii.ravel() * np.cos(angles.ravel())], [cy + radii.ravel() * np.sin(angles.ravel())]
    t = np.linspace(-r, r, along)
    for fixed_x in (0.0, exact.area_x_m):
        xs.append(np.full_like(t, fixed_x)), ys.append(cy + t)
    for fixed_y in (0.0, exact.area_y_m):
        xs.append(cx + t), ys.append(np.full_like(t, fixed_y))
    gx, gy = 2.0 * (q_r[0] - eve[0]), 2.0 * (q_r[1] - eve[1])
    g_sq = gx * gx + gy * gy
    if g_sq > 0.0:  # L(q) = 0: through the foot of the centre on it, perpendicular to g
        at_centre = (q_r[0] - eve[0]) ** 2 + (q_r[1] - eve[1]) ** 2 + gx * (cx - q_r[0]) + gy * (cy - q_r[1])
        foot_x, foot_y, norm = cx - at_centre * gx / g_sq, cy - at_centre * gy / g_sq, math.sqrt(g_sq)
        xs.append(foot_x - t * gy / norm), ys.append(foot_y + t * gx / norm)
    x, y = np.concatenate(xs), np.concatenate(ys)
    _, bound = objective(exact, q_r, q_r, eve, 1.0)
    inside = (np.hypot(x - cx, y - cy) <= r) & (x >= 0.0) & (x <= exact.area_x_m) & (y >= 0.0) & (y <= exact.area_y_m)
    inside &= bound(x, y) >= -1e-9
    return x[inside], y[inside]


# Slots where the best of the lines' maxima wins by some 20 to 90 bit/s (of phi's 2.6e6 to 6.5e6),
# found by a search over 20000 slots like the random ones below: (centre, q^r, Eve, Bob, alpha).
CLOSE_CHOICES = [
    (
        (0.03584911175151695, 169.52224475726263),
        (0.25449572867418335, 171.82243517101122),
        (2.6270415137101244, 175.33481315253636),
        (89.35385917914107, 1060.0056135683778),
        0.7605831491906094,
    ),
    (
        (885.2788979883359, 1.6664720621243356),
        (885.4872616746384, -0.5007552238680191),
        (885.4649066297462, 0.7279793905032519),
        (197.38735719297011, 1023.1114448268347),
        0.2674655545648088,
    ),
    (
        (3.127415908577327, 589.7168851376786),
        (2.8779461050281383, 589.2349669719134),
        (2.60471306020205, 588.248583940373),
        (-165.33859956396662, 588.2490495517745),
        0.8177850202064724,
    ),
]


def test_with_eve_under_the_step_the_answer_beats_every_sampled_point_of_c():
    """Eve within two steps of q^r, so that L(q) >= 0 cuts the disk, and the centre often at the
    area's edge: phi at the answer is at least phi at every point sampled over C and along each
    line that can bound it, on 300 random slots and three where the choice between lines is
    close. Where several lines bound C, the best of their maxima is chosen by phi itself, L
    floored at round-off only."""
    exact = ExactSubproblem(SYSTEM)
    r = exact.radius_m
    rng = np.random.default_rng(10)
    slots = list(CLOSE_CHOICES)
    for n in range(300):
        c = (rng.uniform(0.0, r) if n % 2 else rng.uniform(0.0, 1000.0), rng.uniform(0.0, 1000.0))
        q_r = (c[0] + rng.uniform(-0.5, 0.5) * r, c[1] + rng.uniform(-0.5, 0.5) * r)
        angle, spread = rng.uniform(0.0, 2.0 * math.pi), rng.uniform(0.0, 2.0 * r)
        w = (q_r[0] + spread * math.cos(angle), q_r[1] + spread * math.sin(angle))
        slots.append((c, q_r, w, tuple(rng.uniform(-200.0, 1200.0, 2)), float(rng.uniform(0.0, 1.0))))
    for c, q_r, w, b, alpha in slots:
        x, y = sampled_c(exact, c, q_r, w)
        if not x.size:
            continue
        phi, _ = objective(exact, q_r, b, w, alpha)
        answer = exact.solve(q_r, b, w, c, alpha)
        best = float(np.max(phi(x, y)))
        value = float(phi(np.array(answer[0]), np.array(answer[1])))
        assert value >= best - 1e-9 * abs(best), (c, q_r, w, b, alpha, answer, value, best)
