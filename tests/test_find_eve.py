"""Finding Eve (planner.sensing: eve | both; issue 27, part 2): what the next echo from a waypoint
tells of her mirror modes, the budget the search keeps, and the plan it leaves alone."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isac_common import model
from isac_common.eve_cloud import CLOUD_POINTS, EveCloud
from isac_common.params import PlannerParams, RadarParams, SensingParams, SystemParams
from isac_planner.find_eve import DIRECTIONS, STEP_SHARES, candidates, expected_objective_bps, pairs_told_apart, search
from isac_planner.geometry import is_feasible
from isac_planner.sca import ScaPlanner
from isac_sensing.information import RangeInformation
from isac_sim.loop import run_closed_loop
from isac_sim.world import load_scenario

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
AREA = (SYSTEM.area_x_m, SYSTEM.area_y_m)
START = (500.0, 400.0)


def mirror_cloud(doppler=False, per_mode=20, spread_m=0.5):
    """Two modes mirrored across the line y = 400 through the start, at rest."""
    rng = np.random.default_rng(1)
    modes = np.array([[650.0, 480.0], [650.0, 320.0]])
    xy = np.repeat(modes, per_mode, axis=0) + spread_m * rng.standard_normal((2 * per_mode, 2))
    particles = np.zeros((2 * per_mode, 4))
    particles[:, list(model.POSITION_INDICES)] = xy
    return EveCloud(particles, 4.0, 0.03 if doppler else None, 0.9)


@pytest.mark.parametrize('doppler', [False, True])
def test_flying_along_the_mirror_line_tells_the_modes_apart_not_at_all_and_across_it_most(doppler):
    cloud = mirror_cloud(doppler)
    step = SYSTEM.step_m
    along = np.array([[START[0] + step, START[1]], [START[0] - step, START[1]]])
    across = np.array([[START[0], START[1] + step], [START[0], START[1] - step]])
    told_along = pairs_told_apart(along, START, cloud, SYSTEM.altitude_m, SYSTEM.slot_s)
    told_across = pairs_told_apart(across, START, cloud, SYSTEM.altitude_m, SYSTEM.slot_s)
    # Along the line the two modes give the same range and range rate: only the within-mode pairs
    # (0.5 m apart, a quarter sigma_d) part, a little.
    assert np.all(told_along < 0.05)
    assert np.all(told_across > 10.0 * told_along)
    if not doppler:
        # Across it, the pairs between the modes (400 of the 780) part by the modes' range difference
        # Delta: P_D (1 - exp(-Delta^2 / (8 sigma_d^2))) each, near enough.
        modes = np.array([[650.0, 480.0], [650.0, 320.0]])
        for q, told in zip(across, told_across):
            delta = np.diff(model.slant_range_m(q, modes, SYSTEM.altitude_m))[0]
            expected = 0.9 * (400 / 780) * -math.expm1(-(delta**2) / (8 * cloud.range_variance_m2))
            assert told == pytest.approx(expected, rel=0.1, abs=0.02)
    # And exactly, pair by pair, as the formula says (one minus the Bhattacharyya coefficient of two
    # Gaussians of the same covariance R: exp(-(h_i - h_j)^T R^-1 (h_i - h_j) / 8)).
    for q, told in zip(np.vstack([along, across]), np.concatenate([told_along, told_across])):
        h = [measurement(q, START, p, cloud) for p in cloud.particles]
        inverse = np.diag([1 / cloud.range_variance_m2] + ([1 / cloud.range_rate_variance_m2ps2] if doppler else []))
        parts = [
            1 - math.exp(-(h[i] - h[j]) @ inverse @ (h[i] - h[j]) / 8)
            for i in range(len(h))
            for j in range(i + 1, len(h))
        ]
        assert told == pytest.approx(0.9 * np.mean(parts), rel=1e-9)


def measurement(q, start, particle, cloud):
    """The echo a particle would give from q, the UAV flying there from start in a slot: its range,
    and with the Doppler its range rate."""
    velocity = (np.asarray(q) - np.asarray(start)) / SYSTEM.slot_s
    position, eve_velocity = particle[[0, 2]], particle[[1, 3]]
    rng = float(model.slant_range_m(q, position, SYSTEM.altitude_m))
    if cloud.range_rate_variance_m2ps2 is None:
        return np.array([rng])
    return np.array([rng, float((position - q) @ (eve_velocity - velocity)) / rng])


def test_the_candidates_are_the_plan_the_hover_and_the_full_and_half_step_every_22_5_degrees():
    planned = (START[0] + 1.0, START[1] - 2.0)
    points = candidates(START, planned, SYSTEM.step_m, AREA)
    assert len(points) == 34
    np.testing.assert_array_equal(points[0], planned)
    np.testing.assert_array_equal(points[1], START)
    offsets = points[2:] - START
    for ring, share in enumerate((1.0, 0.5)):
        ring_offsets = offsets[16 * ring : 16 * (ring + 1)]
        np.testing.assert_allclose(np.hypot(*ring_offsets.T), share * SYSTEM.step_m, rtol=1e-12)
        headings = np.sort(np.mod(np.degrees(np.arctan2(ring_offsets[:, 1], ring_offsets[:, 0])), 360.0))
        np.testing.assert_allclose(headings, 22.5 * np.arange(16), atol=1e-9)
    # By an edge of the area, the steps across it are made feasible (projected onto it).
    corner = candidates((1.0, 1.0), (1.0, 1.0), SYSTEM.step_m, AREA)
    assert np.all(corner >= 0.0) and np.all(np.hypot(*(corner - 1.0).T) <= SYSTEM.step_m + 1e-9)


def test_a_search_result_is_frozen_as_the_plan_result_that_carries_it():
    import dataclasses

    found = search(SYSTEM, 0.5, 0.01, START, START, (450.0, 420.0), mirror_cloud())
    with pytest.raises(dataclasses.FrozenInstanceError):
        found.point = (0.0, 0.0)


def test_a_cloud_of_one_point_has_nothing_to_tell_and_the_best_expected_objective_is_flown():
    one = np.tile([[650.0, 0.0, 320.0, 0.0]], (10, 1))
    cloud = EveCloud(one, 4.0, None, 0.9)
    points = candidates(START, START, SYSTEM.step_m, AREA)
    assert np.all(pairs_told_apart(points, START, cloud, SYSTEM.altitude_m, SYSTEM.slot_s) == 0.0)
    found = search(SYSTEM, 0.5, 0.5, START, START, (450.0, 420.0), cloud)
    values = expected_objective_bps(SYSTEM, 0.5, points, (450.0, 420.0), cloud)
    assert found.expected_objective_bps == pytest.approx(np.max(values))
    # Against a single Eve the expected objective is (17) itself.
    assert found.expected_objective_bps == pytest.approx(
        float(model.weighted_objective_bps(SYSTEM, 0.5, np.array(found.point), (450.0, 420.0), (650.0, 320.0)))
    )


@pytest.mark.parametrize('share', [0.0, 0.01, 0.1, 1.0])
def test_the_search_keeps_its_budget_and_its_point_is_feasible(share):
    rng = np.random.default_rng(7)
    for _ in range(200):
        start = tuple(rng.uniform(0, 1000, 2))
        bob = tuple(rng.uniform(0, 1000, 2))
        particles = np.zeros((CLOUD_POINTS, 4))
        particles[:, list(model.POSITION_INDICES)] = rng.uniform(0, 1000, 2) + rng.normal(0, 60, (CLOUD_POINTS, 2))
        particles[:, list(model.VELOCITY_INDICES)] = rng.normal(0, 1, (CLOUD_POINTS, 2))
        cloud = EveCloud(particles, 4.0, 0.03 if rng.random() < 0.5 else None, 0.9)
        found = search(SYSTEM, rng.uniform(0, 1), share, start, start, bob, cloud)
        best = found.best_expected_objective_bps
        assert found.expected_objective_bps >= best - share * abs(best) - 1e-6
        assert is_feasible(np.array(found.point), np.array(start), SYSTEM.step_m, *AREA)
        assert found.candidates == 2 + DIRECTIONS * len(STEP_SHARES)
        if share == 0.0:
            assert found.expected_objective_bps == best


def test_an_admissible_mask_confines_the_search_and_the_plan_is_always_admitted():
    cloud = mirror_cloud()
    planned = (START[0] + 1.0, START[1])
    found = search(SYSTEM, 0.5, 1.0, START, planned, (450.0, 420.0), cloud, lambda p: np.zeros(len(p), bool))
    assert found.point == planned and found.candidates == 1
    # Allowed only below the line: the search goes across it downwards.
    found = search(SYSTEM, 0.5, 1.0, START, planned, (450.0, 420.0), cloud, lambda p: p[:, 1] < START[1] - 1.0)
    assert found.point[1] < START[1] - 1.0 and found.pairs_told_apart > 0.15


def planner(sensing, **more):
    params = PlannerParams(sensing=sensing, **more)
    information = RangeInformation(SYSTEM, RadarParams(), SensingParams())
    return ScaPlanner(SYSTEM, params, information=information)


def test_without_a_cloud_or_with_one_that_cannot_be_weighed_the_plan_is_the_papers():
    paper = planner('none').plan(np.array(START), np.array([450.0, 420.0]), np.array([650.0, 320.0]))
    eve = planner('eve')
    same = eve.plan(np.array(START), np.array([450.0, 420.0]), np.array([650.0, 320.0]))
    np.testing.assert_array_equal(same.uav_xy, paper.uav_xy)
    assert same.eve_search is None and same.eve_cloud_problem is None
    bad = mirror_cloud()
    for cloud, says in (
        (EveCloud(np.full((10, 4), np.nan), 4.0, None, 0.9), 'not finite'),
        (EveCloud(np.zeros((CLOUD_POINTS + 1, 4)), 4.0, None, 0.9), 'shape'),
        (EveCloud(bad.particles, -1.0, None, 0.9), 'variances'),
        (EveCloud(bad.particles, 4.0, math.inf, 0.9), 'variances'),
        (EveCloud(bad.particles, 4.0, None, 0.0), 'detection probability'),
    ):
        result = eve.plan(np.array(START), np.array([450.0, 420.0]), np.array([650.0, 320.0]), eve_cloud=cloud)
        np.testing.assert_array_equal(result.uav_xy, paper.uav_xy)
        assert result.eve_search is None and says in result.eve_cloud_problem


def test_with_a_cloud_the_plan_is_the_search_and_both_keeps_bobs_restriction():
    bob = np.array([450.0, 420.0])
    cloud = mirror_cloud()
    cov = np.diag([9.0, 9.0])  # Bob's predicted position covariance: the restriction bites
    result = planner('eve').plan(np.array(START), bob, np.array([650.0, 320.0]), None, cov, cloud)
    assert result.eve_search is not None and result.sensing is None
    np.testing.assert_array_equal(result.uav_xy, result.eve_search.point)
    both = planner('both').plan(np.array(START), bob, np.array([650.0, 320.0]), None, cov, cloud)
    assert both.eve_search is not None and both.sensing is not None
    rho = math.hypot(*(both.uav_xy - bob))
    kept = both.sensing
    assert kept.rho_min_m - 1e-9 <= rho <= kept.rho_max_m + 1e-9
    # 'bob' never searches.
    assert planner('bob').plan(np.array(START), bob, np.array([650.0, 320.0]), None, cov, cloud).eve_search is None


def test_in_the_closed_loop_the_search_runs_only_while_her_track_is_not_usable():
    overrides = {'eve.source': 'tracked', 'eve.path_fallback': 0, 'run.slots': 120, 'run.seed': 2}
    record = run_closed_loop(load_scenario(None, {**overrides, 'planner.sensing': 'eve'}))
    searching, usable = record.eve_searching == 1, record.eve_track_usable == 1
    # Slot n's search plans n+1 from x[n+1|n], wider than x[n]: in every slot whose x[n] is not usable
    # (the first slot has no Bob track yet to plan from), and seldom in one whose x[n] is.
    assert np.all(searching[1:] | usable[1:])
    assert np.sum(searching & usable) <= 0.05 * np.sum(usable)
    assert 0 < np.sum(searching) < 120
    # Her path known: there is nothing to find, and the plan is the paper's.
    known = {'run.slots': 60, 'run.seed': 2}
    paper = run_closed_loop(load_scenario(None, known))
    same = run_closed_loop(load_scenario(None, {**known, 'planner.sensing': 'eve'}))
    np.testing.assert_array_equal(same.uav_xy, paper.uav_xy)
    assert not np.any(same.eve_searching)


def test_two_points_on_one_ring_about_the_waypoint_are_told_apart_by_the_doppler_of_the_uavs_own_motion():
    q = np.array([[START[0] + SYSTEM.step_m, START[1]]])  # flying +x at V_max
    rho = 150.0
    particles = np.zeros((2, 4))
    for k, bearing in enumerate((0.0, math.pi / 2)):  # ahead of the UAV, and abeam: the same range
        particles[k, list(model.POSITION_INDICES)] = q[0] + rho * np.array([math.cos(bearing), math.sin(bearing)])
    ranges_alone = EveCloud(particles, 4.0, None, 0.9)
    with_doppler = EveCloud(particles, 4.0, 0.03, 0.9)
    assert pairs_told_apart(q, START, ranges_alone, SYSTEM.altitude_m, SYSTEM.slot_s)[0] == pytest.approx(
        0.0, abs=1e-12
    )
    # Ahead, the range closes at V_max rho / d; abeam it does not change: 50 sigma apart, told apart.
    told = pairs_told_apart(q, START, with_doppler, SYSTEM.altitude_m, SYSTEM.slot_s)[0]
    assert told == pytest.approx(0.9, rel=1e-6)
    # Hovering (q = start), nothing moves: the Doppler says nothing either.
    assert pairs_told_apart(q, tuple(q[0]), with_doppler, SYSTEM.altitude_m, SYSTEM.slot_s)[0] == pytest.approx(0.0)
