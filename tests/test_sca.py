"""The SCA planner core: optimality against a dense global search, constraints, known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isac_planner.geometry import is_feasible, project_feasible
from isac_planner.sca import ScaPlanner
from isac_common.model import weighted_objective_bps
from isac_common.params import PlannerParams, SystemParams

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
STEP = SYSTEM.step_m  # 5 m


@pytest.fixture(scope='module')
def planner():
    return ScaPlanner(SYSTEM, PlannerParams(solver='exact'))


def random_instance(rng):
    """q[n-1] anywhere in the area (a fifth near a border), Bob and Eve anywhere, some of them close."""
    q = rng.uniform(0, 1000, 2)
    if rng.random() < 0.2:
        q[rng.integers(2)] = rng.choice([rng.uniform(0, 3), rng.uniform(997, 1000)])
    b = rng.uniform(0, 1000, 2) if rng.random() < 0.7 else q + rng.normal(0, 10, 2)
    w = rng.uniform(0, 1000, 2) if rng.random() < 0.7 else q + rng.normal(0, 30, 2)
    return q, np.clip(b, 0, 1000), np.clip(w, 0, 1000), float(rng.uniform(0, 1))


def grid_best(q, b, w, alpha, rings=60, spokes=180):
    """The best value of (17) over a dense polar grid of the feasible disk (plus its centre), each
    point clipped into the area: the clip keeps it in the disk (the centre is inside the area) and
    puts grid points on the area's edges, where a border optimum lies."""
    radii = np.linspace(0, STEP, rings + 1)[1:]
    angles = np.linspace(0, 2 * math.pi, spokes, endpoint=False)
    pts = q + np.stack([np.outer(radii, np.cos(angles)).ravel(), np.outer(radii, np.sin(angles)).ravel()], -1)
    pts = np.clip(np.vstack([pts, q[None, :]]), 0.0, 1000.0)
    return float(np.max(weighted_objective_bps(SYSTEM, alpha, pts, b, w)))


def test_sca_reaches_the_dense_grid_optimum_on_10000_instances(planner):
    # 5000 instances over the whole area (a fifth at a border, some with Bob or Eve close) and the
    # benchmark's 5000 hard ones (the UAV within 5 m of Bob, Eve within 30 m of Bob, the UAV right
    # above Eve, the area's corners, alpha near 0): the objective trace never falls, no solve is
    # flagged, and the plan is within 1e-3 Mbit/s of the grid's best -- except where the paper's SCA
    # itself stops at a local optimum of the non-convex (17): there IPOPT's SCA stops at the same
    # point (so it is the algorithm, not the subproblem's solver). Measured: 3 of the 10 000, all in
    # an area corner with Eve close and alpha < 0.3, 2.1-5.7 kbit/s below the grid. With the
    # planner's global check on (certificate_max_boxes), no instance is more than 1e-3 Mbit/s below.
    from bench.planner import hard_instances

    rng = np.random.default_rng(20240501)
    cases = [random_instance(rng) for _ in range(5000)] + hard_instances(5000, seed=7)
    ipopt = ScaPlanner(SYSTEM, PlannerParams(solver='ipopt'))
    # With the global check on, SCA restarts from the bound's better point: every instance then
    # ends within 1e-3 Mbit/s of the grid.
    checked = ScaPlanner(SYSTEM, PlannerParams(certificate_max_boxes=2000))
    local_optima = []
    for q, b, w, alpha in cases:
        grid = grid_best(q, b, w, alpha)
        final = checked.plan(q, b, w, alpha)
        assert final.objective_bps >= grid - 1e3, (q, b, w, alpha, final)
        assert final.upper_bound_bps >= grid - 1e-6
        result = planner.plan(q, b, w, alpha)
        trace = result.objective_trace_bps
        assert all(t1 >= t0 for t0, t1 in zip(trace, trace[1:])), trace
        assert not result.flagged, result.flagged
        assert result.objective_bps == pytest.approx(
            weighted_objective_bps(SYSTEM, alpha, result.uav_xy, b, w), rel=1e-12, abs=1e-6
        )
        gap = result.objective_bps - grid
        assert final.restarted == (final.objective_bps > result.objective_bps)
        if gap < -1e3:
            same = ipopt.plan(q, b, w, alpha)
            assert abs(same.objective_bps - result.objective_bps) <= 1.0, (q, b, w, alpha, result, same)
            local_optima.append(gap)
    assert len(local_optima) <= 10, local_optima  # at most 0.1 %


def test_constraints_hold_on_every_instance_including_starts_outside_the_area(planner):
    rng = np.random.default_rng(77)
    for k in range(300):
        q, b, w, alpha = random_instance(rng)
        if k % 3 == 0:  # start outside the area, by up to 50 m
            q = q + rng.choice([-1, 1], 2) * rng.uniform(0, 50, 2) + np.where(q < 500, -1000.0, 1000.0) * (k % 2)
        result = planner.plan(q, b, w, alpha)
        start = np.clip(q, 0, 1000)
        assert result.start_projected == bool(np.any(start != q))
        x, y = result.uav_xy
        assert -1e-9 <= x <= 1000 + 1e-9 and -1e-9 <= y <= 1000 + 1e-9
        assert np.linalg.norm(result.uav_xy - start) <= STEP + 1e-9


def test_alpha_one_flies_to_the_feasible_point_nearest_bob(planner):
    # Bob far away: the nearest feasible point is V_max dt along the line towards him.
    q, b = np.array([500.0, 500.0]), np.array([800.0, 900.0])
    result = planner.plan(q, b, np.array([100.0, 100.0]), alpha=1.0)
    np.testing.assert_allclose(result.uav_xy, q + STEP * (b - q) / np.linalg.norm(b - q), atol=1e-6)
    # Bob within reach: straight onto him.
    result = planner.plan(q, np.array([502.0, 497.0]), np.array([100.0, 100.0]), alpha=1.0)
    np.testing.assert_allclose(result.uav_xy, [502.0, 497.0], atol=1e-6)
    # Against the border: q = (998, 500), Bob at (1200, 520) outside the area; the nearest
    # feasible point is on x = 1000 at y = 500 + min(sqrt(25 - 4), 20) = 504.583.
    result = planner.plan(np.array([998.0, 500.0]), np.array([1200.0, 520.0]), np.array([100.0, 100.0]), 1.0)
    np.testing.assert_allclose(result.uav_xy, [1000.0, 500.0 + math.sqrt(21.0)], atol=1e-4)


def test_alpha_zero_moves_straight_away_from_eve(planner):
    q, w = np.array([500.0, 500.0]), np.array([400.0, 450.0])
    result = planner.plan(q, np.array([900.0, 900.0]), w, alpha=0.0)
    np.testing.assert_allclose(result.uav_xy, q + STEP * (q - w) / np.linalg.norm(q - w), atol=1e-6)
    # In the corner (1000, 1000) with Eve 10 m to the west, straight away is outside the area.
    # On the arc (1000 - 5 sin p, 1000 - 5 cos p) the squared distance to Eve is 125 - 100 sin p,
    # largest at p = 0: down the wall to (1000, 995), sqrt(125) = 11.18 m from Eve.
    result = planner.plan(np.array([1000.0, 1000.0]), np.array([0.0, 0.0]), np.array([990.0, 1000.0]), 0.0)
    np.testing.assert_allclose(result.uav_xy, [1000.0, 995.0], atol=1e-3)


def test_bob_and_eve_at_the_same_spot_with_equal_noise_give_zero_secrecy(planner):
    spot = np.array([300.0, 600.0])
    result = planner.plan(np.array([320.0, 610.0]), spot, spot, alpha=0.5)
    assert result.objective_bps == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize('instance_set', ['uniform', 'hard'])
def test_exact_subproblem_agrees_with_ipopt_and_sqpmethod(planner, instance_set):
    # The default (exact) SCA against the CasADi NLP solvers on the same slots. IPOPT: never more
    # than 1 bit/s (the SCA tolerance) apart. sqpmethod + qrqp: never better than exact; it flags
    # a few solves (stuck outside the disk, ScaPlanner._sqp_start: 1 and 3 of these 150 with its
    # start off the centre, 15 and 9 without) and then keeps the best point so far, never worse
    # than the start; unflagged, it is within the SCA tolerance of exact.
    from bench.planner import hard_instances, uniform_instances

    cases = (uniform_instances if instance_set == 'uniform' else hard_instances)(150, seed=11)
    assert planner.params.solver == 'exact'
    ipopt = ScaPlanner(SYSTEM, PlannerParams(solver='ipopt'))
    sqp = ScaPlanner(SYSTEM, PlannerParams(solver='sqpmethod'))
    flagged = 0
    for q, b, w, alpha in cases:
        exact, reference, other = planner.plan(q, b, w, alpha), ipopt.plan(q, b, w, alpha), sqp.plan(q, b, w, alpha)
        assert not exact.flagged and not reference.flagged
        assert abs(exact.objective_bps - reference.objective_bps) <= 1.0, (q, b, w, alpha)
        assert other.objective_bps >= other.objective_trace_bps[0]
        assert other.objective_bps <= exact.objective_bps + 1.0
        trace = other.objective_trace_bps
        assert all(t1 >= t0 for t0, t1 in zip(trace, trace[1:])), trace
        if other.flagged:
            flagged += 1
        else:
            assert exact.objective_bps - other.objective_bps <= 1.0, (q, b, w, alpha)
    assert flagged <= 0.03 * len(cases), f'{flagged} of {len(cases)} sqpmethod plans flagged'


def test_sqpmethod_starts_a_slot_just_inside_the_circle_along_the_ascent():
    from isac_planner.sca import SQP_START_FRACTION

    sqp = ScaPlanner(SYSTEM, PlannerParams(solver='sqpmethod'))
    bound = sqp._bound
    rng = np.random.default_rng(5)
    for _ in range(200):
        start = tuple(rng.uniform(0.0, 1000.0, 2))
        bob, eve, alpha = tuple(rng.uniform(0.0, 1000.0, 2)), tuple(rng.uniform(0.0, 1000.0, 2)), rng.uniform()
        # The gradient against central differences of (17), relative to its size.
        h = 1e-4
        numeric = [
            (bound.value(*sq(start, bob, eve, dx, dy), alpha) - bound.value(*sq(start, bob, eve, -dx, -dy), alpha))
            / (2 * h)
            for dx, dy in ((h, 0.0), (0.0, h))
        ]
        grad = bound.gradient(*start, bob, eve, alpha)
        assert np.allclose(grad, numeric, rtol=1e-5, atol=1e-6 * np.hypot(*numeric)), (start, bob, eve, alpha)
        x0 = sqp._sqp_start(start, bob, eve, alpha)
        step = np.subtract(x0, start)
        assert np.hypot(*step) <= SQP_START_FRACTION * SYSTEM.step_m + 1e-9
        assert 0.0 <= x0[0] <= SYSTEM.area_x_m and 0.0 <= x0[1] <= SYSTEM.area_y_m
        assert np.dot(step, grad) >= 0.0  # uphill (clipping to the area only shortens it)
        if 20.0 < min(start) and max(start) < 980.0:
            assert np.hypot(*step) == pytest.approx(SQP_START_FRACTION * SYSTEM.step_m)


def sq(q, bob, eve, dx, dy):
    """The squared distances to Bob and Eve from q + (dx, dy)."""
    x, y = q[0] + dx, q[1] + dy
    return (x - bob[0]) ** 2 + (y - bob[1]) ** 2, (x - eve[0]) ** 2 + (y - eve[1]) ** 2


def surrogate(q, q_r, b, w, alpha):
    """(30) with the slack on its bound, up to a constant; q may be (..., 2) points."""
    h2 = SYSTEM.altitude_m**2
    q, q_r, b, w = (np.asarray(v, dtype=float) for v in (q, q_r, b, w))
    u_r = np.sum((q_r - b) ** 2)
    snr = SYSTEM.snr_ref_bob / (h2 + u_r)
    k = SYSTEM.bandwidth_hz * snr / ((1 + snr) * (h2 + u_r) * math.log(2))
    lin = np.sum((q_r - w) ** 2) + 2 * np.sum((q_r - w) * (q - q_r), axis=-1)
    return -alpha * k * np.sum((q - b) ** 2, axis=-1) - (1 - alpha) * SYSTEM.bandwidth_hz * np.log2(
        1 + SYSTEM.snr_ref_eve / (h2 + np.maximum(lin, 0.0))
    )


def test_exact_subproblem_is_the_optimum_of_problem_30():
    # The subproblem alone, from q^r anywhere in the disk (not only at its centre, as in SCA's
    # first iteration), against IPOPT on the same convex NLP: feasible, and never worse.
    from isac_planner.subproblem import ExactSubproblem

    exact = ExactSubproblem(SYSTEM)
    reference = ScaPlanner(SYSTEM, PlannerParams(solver='ipopt'))
    rng = np.random.default_rng(31)

    for _ in range(400):
        c = rng.uniform(0, 1000, 2)
        if rng.random() < 0.3:
            c[rng.integers(2)] = rng.choice([rng.uniform(0, 3), rng.uniform(997, 1000)])
        q_r = project_feasible(c + rng.normal(0, 3, 2), c, STEP, 1000.0, 1000.0)
        b = np.clip(c + rng.normal(0, 8, 2), 0, 1000) if rng.random() < 0.5 else rng.uniform(0, 1000, 2)
        w = np.clip(c + rng.normal(0, 8, 2), 0, 1000) if rng.random() < 0.5 else rng.uniform(0, 1000, 2)
        alpha = float(rng.choice([0.0, 1.0])) if rng.random() < 0.1 else float(rng.uniform())
        got = np.array(exact.solve(q_r, b, w, c, alpha))
        assert is_feasible(got, c, STEP, 1000.0, 1000.0)
        assert np.sum((q_r - w) ** 2) + 2 * np.dot(q_r - w, got - q_r) >= -1e-6  # the slack's bound s >= 0
        xy, problem = reference._solve_casadi(tuple(q_r), tuple(b), tuple(w), tuple(c), alpha)
        assert problem is None
        want = project_feasible(np.array(xy), c, STEP, 1000.0, 1000.0)
        # 1 bit/s, the SCA tolerance: IPOPT meets the slack's bound s >= 0 only to its own
        # tolerance, and a point a few micrometres past it can score a fraction of a bit/s more.
        assert surrogate(got, q_r, b, w, alpha) >= surrogate(want, q_r, b, w, alpha) - 1.0, (q_r, b, w, c, alpha)


def test_projection_is_the_nearest_feasible_point():
    rng = np.random.default_rng(3)
    for _ in range(300):
        c = rng.uniform(0, 1000, 2)
        if rng.random() < 0.5:
            c[rng.integers(2)] = rng.choice([rng.uniform(0, 4), rng.uniform(996, 1000)])
        p = c + rng.normal(0, 10, 2)
        proj = project_feasible(p, c, STEP, 1000.0, 1000.0)
        assert is_feasible(proj, c, STEP, 1000.0, 1000.0)
        # No feasible grid point is nearer than the projection.
        ang = np.linspace(0, 2 * math.pi, 720)
        rad = np.linspace(0, STEP, 60)
        pts = c + np.stack([np.outer(rad, np.cos(ang)).ravel(), np.outer(rad, np.sin(ang)).ravel()], -1)
        pts = pts[np.all((pts >= 0) & (pts <= 1000), axis=1)]
        assert np.linalg.norm(proj - p) <= np.min(np.linalg.norm(pts - p, axis=1)) + 1e-9


def test_eve_path_interpolates_between_stamps_and_holds_its_ends():
    from isac_planner.eve_path import EvePath

    path = EvePath.from_samples([0.0, 0.1, 0.2], [[0.0, 0.0], [10.0, 5.0], [20.0, 0.0]])
    xy, inside = path.position_at(0.05)
    np.testing.assert_allclose(xy, [5.0, 2.5])
    assert inside
    xy, inside = path.position_at(0.5)
    np.testing.assert_array_equal(xy, [20.0, 0.0])
    assert not inside
    with pytest.raises(ValueError, match='without a finite position'):
        EvePath.from_samples([0.0], [[math.nan, 1.0]])
    with pytest.raises(ValueError, match='not strictly increasing'):  # out of order, or a repeat: refused
        EvePath.from_samples([0.2, 0.0, 0.1], [[20.0, 0.0], [0.0, 0.0], [10.0, 5.0]])
    with pytest.raises(ValueError, match='leaves the area'):
        EvePath.from_samples([0.0, 0.1], [[0.0, 0.0], [-5.0, 0.0]], (1000.0, 1000.0))
    with pytest.raises(ValueError, match='one position per stamp'):
        EvePath.from_samples([0.0, 0.1], [[1.0, 1.0]])
