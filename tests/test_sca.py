"""The SCA planner core: optimality against a dense global search, constraints, known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isac_planner.geometry import is_feasible, project_feasible
from isac_planner.sca import ScaPlanner
from isac_common.model import weighted_objective_bps
from isac_common.params import PlannerParams, SystemParams

SYSTEM = SystemParams()
STEP = SYSTEM.step_m  # 5 m


@pytest.fixture(scope='module')
def planner():
    return ScaPlanner(SYSTEM, PlannerParams())


def random_instance(rng):
    """q[n-1] anywhere in the area (a fifth near a border), Bob and Eve anywhere, some of them close."""
    q = rng.uniform(0, 1000, 2)
    if rng.random() < 0.2:
        q[rng.integers(2)] = rng.choice([rng.uniform(0, 3), rng.uniform(997, 1000)])
    b = rng.uniform(0, 1000, 2) if rng.random() < 0.7 else q + rng.normal(0, 10, 2)
    w = rng.uniform(0, 1000, 2) if rng.random() < 0.7 else q + rng.normal(0, 30, 2)
    return q, np.clip(b, 0, 1000), np.clip(w, 0, 1000), float(rng.uniform(0, 1))


def grid_best(q, b, w, alpha, rings=120, spokes=360):
    """The best value of (17) over a dense polar grid of the feasible disk ∩ area (plus its centre)."""
    radii = np.linspace(0, STEP, rings + 1)[1:]
    angles = np.linspace(0, 2 * math.pi, spokes, endpoint=False)
    pts = q + np.stack([np.outer(radii, np.cos(angles)).ravel(), np.outer(radii, np.sin(angles)).ravel()], -1)
    pts = np.vstack([pts, q[None, :]])
    inside = np.all((pts >= 0) & (pts <= 1000), axis=1)
    return float(np.max(weighted_objective_bps(SYSTEM, alpha, pts[inside], b, w)))


def test_sca_reaches_the_global_optimum_on_500_random_instances(planner):
    rng = np.random.default_rng(20240501)
    worst = math.inf
    for _ in range(500):
        q, b, w, alpha = random_instance(rng)
        result = planner.plan(q, b, w, alpha)
        best = grid_best(q, b, w, alpha)
        gap = result.objective_bps - best
        worst = min(worst, gap)
        assert gap >= -1e3, (q, b, w, alpha, result, best)  # within 1e-3 Mbit/s of the grid's best
        trace = result.objective_trace_bps
        assert all(t1 >= t0 for t0, t1 in zip(trace, trace[1:])), trace
        assert result.objective_bps == pytest.approx(weighted_objective_bps(SYSTEM, alpha, result.uav_xy, b, w))
        assert not result.flagged, result.flagged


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


def test_sqpmethod_agrees_with_ipopt_and_flags_its_failures(planner):
    # sqpmethod + qrqp is faster but less robust: now and then its SQP loop runs out of
    # iterations. The planner must then flag it and keep the best point so far, never worse.
    sqp = ScaPlanner(SYSTEM, PlannerParams(solver='sqpmethod'))
    rng = np.random.default_rng(5)
    flagged = 0
    for _ in range(200):
        q, b, w, alpha = random_instance(rng)
        a, c = planner.plan(q, b, w, alpha), sqp.plan(q, b, w, alpha)
        assert c.objective_bps >= c.objective_trace_bps[0]
        if c.flagged:
            flagged += 1
            assert c.status == 'solver_failed'
        else:
            assert abs(a.objective_bps - c.objective_bps) <= 1e3
    assert flagged <= 10, f'{flagged} of 200 sqpmethod plans flagged'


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
