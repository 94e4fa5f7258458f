"""The planners beyond the greedy slot (isac_planner.horizon): receding horizon, expected rate,
Eve's position error. Seeded instances; every property checked on each."""

from __future__ import annotations

import numpy as np
import pytest

from isac_common import model
from isac_common.params import PlannerParams, SystemParams
from isac_planner.horizon import (
    UNSCENTED_WEIGHTS,
    HorizonPlanner,
    bob_forecast,
    check_predicted_state,
    eve_points,
    make_planner,
    plan_next,
    unscented_points,
    worst_case_radius_m,
)
from isac_planner.sca import ScaPlanner
from isac_tracker.state import transition_matrix

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
AREA = SYSTEM.area_x_m


def instances(count, seed, horizon):
    """(q[n], Bob's predicted state, Eve's path over the horizon, alpha), some of them hard: Eve next
    to Bob, the UAV above Eve, a corner of the area."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        q = rng.uniform(0, AREA, 2)
        bob = rng.uniform(0, AREA, 2)
        eve = rng.uniform(0, AREA, 2)
        if k % 4 == 1:
            eve = bob + rng.uniform(-20, 20, 2)
        elif k % 4 == 2:
            eve, q = q + rng.normal(0, 2, 2), q
        elif k % 4 == 3:
            q = np.array([rng.choice([0.0, AREA]), rng.choice([0.0, AREA])])
            bob = np.clip(q + rng.uniform(-40, 40, 2), 0, AREA)
        velocity = rng.uniform(-15, 15, 2)
        eve_velocity = rng.uniform(-5, 5, 2)
        a = rng.normal(0, 1, (4, 4))
        cov = a @ a.T + np.diag([4.0, 1.0, 4.0, 1.0])
        eve_path = np.clip(eve + SYSTEM.slot_s * np.arange(horizon)[:, None] * eve_velocity, 0, AREA)
        out.append((np.clip(q, 0, AREA), (np.clip(bob, 0, AREA), velocity, cov), eve_path, float(rng.uniform(0, 1))))
    return out


def test_unscented_points_carry_the_gaussians_mean_and_covariance():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a = rng.normal(0, 3, (2, 2))
        cov, mean = a @ a.T, rng.uniform(0, 100, 2)
        points = unscented_points(mean, cov)
        centred = points - mean
        np.testing.assert_allclose(UNSCENTED_WEIGHTS @ points, mean, atol=1e-9)
        np.testing.assert_allclose(np.einsum('k,ki,kj->ij', UNSCENTED_WEIGHTS, centred, centred), cov, atol=1e-9)
    assert np.all(UNSCENTED_WEIGHTS > 0) and UNSCENTED_WEIGHTS.sum() == pytest.approx(1.0)
    # A covariance of zero: every point on the mean.
    np.testing.assert_allclose(unscented_points(mean, np.zeros((2, 2))), np.tile(mean, (5, 1)))


def test_the_forecast_is_the_constant_velocity_prediction_of_eq_19_without_process_noise():
    rng = np.random.default_rng(4)
    a = rng.normal(0, 1, (4, 4))
    cov = a @ a.T + np.eye(4)
    state = np.array([300.0, 8.0, 400.0, -3.0])
    xy, covs = bob_forecast(model.state_position_xy(state), model.state_velocity_xy(state), cov, 7, SYSTEM.slot_s)
    phi = transition_matrix(SYSTEM.slot_s)
    mean, p = state.copy(), cov.copy()
    for k in range(7):
        np.testing.assert_allclose(xy[k], model.state_position_xy(mean), atol=1e-9)
        np.testing.assert_allclose(covs[k], p[np.ix_([0, 2], [0, 2])], atol=1e-9)
        mean, p = phi @ mean, phi @ p @ phi.T


def test_eves_worst_case_is_the_leakage_at_the_nearest_point_of_her_95_percent_disk():
    from isac_planner.horizon import CONFIDENCE_RADIUS_STD, slack_minorants, worst_case_radius_m

    assert worst_case_radius_m(PlannerParams(eve_position_std_m=10.0, eve_model='worst_case')) == pytest.approx(
        24.477, abs=1e-3
    )
    assert worst_case_radius_m(PlannerParams(eve_position_std_m=10.0, eve_model='expected')) == 0.0
    assert 1.0 - np.exp(-(CONFIDENCE_RADIUS_STD**2) / 2) == pytest.approx(0.95)  # an isotropic 2-D Gaussian
    planner = HorizonPlanner(SYSTEM, PlannerParams(horizon_slots=1, eve_position_std_m=10.0, eve_model='worst_case'))
    rng = np.random.default_rng(8)
    rho = 24.477
    angles = np.linspace(0.0, 2 * np.pi, 3600, endpoint=False)
    ring = rho * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    for _ in range(30):
        q, bob, eve = rng.uniform(400, 600, (3, 2))
        alpha = float(rng.uniform(0, 1))
        worst = planner.objective_bps(q[None], bob[None, None], eve[None, None], alpha, rho)
        # Brute force over the disk: its circle, and q itself when q is inside (the leakage is
        # largest at the disk's point nearest to q).
        candidates = np.vstack([eve + ring] + ([q] if np.hypot(*(q - eve)) <= rho else []))
        brute = min(float(model.weighted_objective_bps(SYSTEM, alpha, q, bob, w)) for w in candidates)
        assert worst == pytest.approx(brute, rel=1e-6, abs=1.0)
    # Each slack's affine bound lies below the squared distance to the disk everywhere, and is
    # exact at the plan it was taken at.
    for _ in range(30):
        q_r, eve = rng.uniform(0, 200, (2, 2))
        slope, offset = slack_minorants(q_r[None], eve[None, None], rho)
        points = rng.uniform(-100, 300, (500, 2))
        true = np.maximum(np.hypot(*(points - eve).T) - rho, 0.0) ** 2
        bound = points @ slope[0, 0] + offset[0, 0]
        assert np.all(bound <= true + 1e-6)
        assert q_r @ slope[0, 0] + offset[0, 0] == pytest.approx(max(np.hypot(*(q_r - eve)) - rho, 0.0) ** 2, abs=1e-6)


def test_one_slot_with_the_mean_is_the_papers_planner():
    greedy = ScaPlanner(SYSTEM, PlannerParams(solver='ipopt'))
    one = HorizonPlanner(SYSTEM, PlannerParams(horizon_slots=1))
    assert isinstance(make_planner(SYSTEM, PlannerParams()), ScaPlanner)
    for q, (bob, _, _), eve, alpha in instances(60, 5, 1):
        want = greedy.plan(q, bob, eve[0], alpha=alpha)
        one.reset()
        got = one.plan(q, bob[None], None, eve, alpha=alpha)
        # Both SCA from q[n-1]: the same point, or one no worse by more than the SCA tolerance.
        assert got.objective_bps >= want.objective_bps - 2 * PlannerParams().sca_tolerance_bps


@pytest.mark.parametrize(
    'params',
    [
        PlannerParams(horizon_slots=5),
        PlannerParams(horizon_slots=20),
        PlannerParams(horizon_slots=5, objective='expected'),
        PlannerParams(horizon_slots=10, eve_position_std_m=10.0, eve_model='expected'),
        PlannerParams(horizon_slots=10, objective='expected', eve_position_std_m=30.0, eve_model='worst_case'),
        PlannerParams(horizon_slots=1, objective='expected', eve_position_std_m=10.0, eve_model='worst_case'),
    ],
    ids=['H5', 'H20', 'H5-expected', 'H10-eve-expected', 'H10-expected-eve-worst', 'H1-expected-eve-worst'],
)
def test_every_plan_is_feasible_and_the_objective_never_decreases(params):
    planner = make_planner(SYSTEM, params)
    radius = SYSTEM.step_m
    for q, state, eve, alpha in instances(25, 6, params.horizon_slots):
        for _ in range(3):  # and again from the shifted plan: the warm start of the next slot
            result = plan_next(
                planner, q, state[0], state, lambda k: eve[min(k - 1, len(eve) - 1)], 1, SYSTEM.slot_s, alpha=alpha
            )
            plan = result.plan_xy
            steps = np.diff(np.vstack([q, plan]), axis=0)
            assert np.all(np.hypot(*steps.T) <= radius + 1e-9)
            assert np.all((plan >= 0) & (plan <= AREA))
            np.testing.assert_array_equal(plan[0], result.uav_xy)
            assert np.all(np.diff(result.objective_trace_bps) >= 0)
            # The plan is at least as good as hovering for the whole horizon (the SCA's worst start).
            hover = np.tile(np.clip(q, 0, AREA), (params.horizon_slots, 1))
            bob_xy, bob_cov = bob_forecast(*state, params.horizon_slots, SYSTEM.slot_s)
            bob = unscented_points(bob_xy, bob_cov) if params.objective == 'expected' else bob_xy[:, None]
            eve_pts, _ = eve_points(eve, params.eve_position_std_m, params.eve_model)
            rho = worst_case_radius_m(params)
            assert result.objective_bps >= planner.objective_bps(hover, bob, eve_pts, alpha, rho) - 1e-6
            assert result.objective_bps == pytest.approx(planner.objective_bps(plan, bob, eve_pts, alpha, rho))
            assert not result.flagged, result.flagged
            if params.horizon_slots > 1:
                assert result.iterations <= params.horizon_sca_max_iterations
            q = result.uav_xy


def test_a_worst_case_eve_costs_the_plan_at_least_as_much_as_her_path_alone():
    planner = HorizonPlanner(SYSTEM, PlannerParams(horizon_slots=3))
    rng = np.random.default_rng(7)
    for _ in range(50):
        plan, bob, eve = (rng.uniform(0, AREA, (3, 2)) for _ in range(3))
        alpha = float(rng.uniform(0, 1))
        at_path = planner.objective_bps(plan, bob[:, None], eve[:, None], alpha)
        assert planner.objective_bps(plan, bob[:, None], eve[:, None], alpha, 48.9) <= at_path + 1e-9


def test_a_predicted_state_from_outside_is_checked():
    good = np.diag([4.0, 1.0, 4.0, 1.0])
    assert check_predicted_state([1, 2], [0, 0], good) is None
    assert 'not finite' in check_predicted_state([np.nan, 2], [0, 0], good)
    assert 'no covariance' in check_predicted_state([1, 2], [0, 0], None)
    assert 'beyond' in check_predicted_state([1e9, 2], [0, 0], good)
    assert 'speed 2e+03 m/s beyond' in check_predicted_state([1, 2], [2e3, 0], good)
    asym = good.copy()
    asym[0, 1] = 1.0
    assert 'not symmetric' in check_predicted_state([1, 2], [0, 0], asym)
    assert 'eigenvalues' in check_predicted_state([1, 2], [0, 0], -good)
    assert 'eigenvalues' in check_predicted_state([1, 2], [0, 0], 1e9 * good)


def test_a_horizon_plan_needs_its_shapes_and_the_expected_rate_its_covariance():
    planner = HorizonPlanner(SYSTEM, PlannerParams(horizon_slots=3, objective='expected'))
    with pytest.raises(ValueError, match=r'\(3, 2\)'):
        planner.plan(np.array([1.0, 1.0]), np.zeros((2, 2)), None, np.zeros((3, 2)))
    with pytest.raises(ValueError, match='covariance'):
        planner.plan(np.array([1.0, 1.0]), np.zeros((3, 2)), None, np.zeros((3, 2)))
