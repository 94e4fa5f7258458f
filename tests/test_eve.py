"""Eve tracked from her echoes (issue 13 part 4): her echo in the world, the particle filter's ring
and convergence, a lost track dropped, and the planner's choice of Eve with its fallbacks."""

from __future__ import annotations

import pytest

import math

import numpy as np

from isac_common import model
from isac_common.params import EveParams, SystemParams, TrackerParams
from isac_planner.eve_source import PlannerEve
from isac_sim.loop import run_closed_loop
from isac_sim.world import World, load_scenario
from isac_tracker.eve import EveTracker

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
TRACKED = {'eve.source': 'tracked', 'eve.path_fallback': 0}
PRIOR = {'eve.prior_x_m': 650.0, 'eve.prior_y_m': 300.0, 'eve.prior_std_m': 30.0}


def test_the_world_gives_eve_an_echo_when_she_is_tracked_and_shifts_no_other_draw():
    plain, tracked = (
        World(load_scenario(None, {'run.clutter_echoes': 2})),
        World(load_scenario(None, {'run.clutter_echoes': 2, **TRACKED})),
    )
    for _ in range(50):
        a, b = plain.observe(), tracked.observe()
        assert len(b.echo_delay_s) == len(a.echo_delay_s) + 1
        keep = [0, 2, 3]  # Bob's and the clutter's: the same draws
        np.testing.assert_array_equal(b.echo_delay_s[keep], a.echo_delay_s)
        np.testing.assert_array_equal(b.echo_doppler_hz[keep], a.echo_doppler_hz)
        eve_range = float(model.range_from_delay_m(b.echo_delay_s[World.EVE_ECHO]))
        assert abs(eve_range - float(model.slant_range_m(b.uav_xy, b.eve_xy, SYSTEM.altitude_m))) < 5 * 2.0
        plain.advance(np.array([600.0, 500.0]))
        tracked.advance(np.array([600.0, 500.0]))


def test_run_eve_echo_gives_her_an_echo_with_her_known_path_too():
    with_echo = World(load_scenario(None, {'run.eve_echo': 1})).observe()
    assert len(with_echo.echo_delay_s) == 2 and with_echo.echo_snr_db[World.EVE_ECHO] == 15.0
    assert len(World(load_scenario(None)).observe().echo_delay_s) == 1  # the paper's echo set


def test_one_range_leaves_her_on_its_ring_and_unusable():
    eve = EveTracker(SYSTEM, TrackerParams(), EveParams(source='tracked', particles=4000))
    uav, truth = np.array([500.0, 500.0]), np.array([650.0, 300.0])
    measured = float(model.slant_range_m(uav, truth, SYSTEM.altitude_m))
    outcome = eve.step(0, uav, np.array([[measured, np.nan]]))
    assert not outcome.usable
    weights = np.exp(eve.log_weights)
    ranges = model.slant_range_m(uav, eve.particles[:, [0, 2]], SYSTEM.altitude_m)
    # Most of the weight on the ring (within 3 sigma of the range): with P_D = 0.9 the echo may be
    # clutter, so the rest of the area keeps some. The ring is under 2 % of the area.
    on_ring = np.abs(ranges - measured) < 3 * 2.0
    ring_share = 2 * math.pi * math.sqrt(measured**2 - SYSTEM.altitude_m**2) * 12.0 / 1e6
    assert ring_share < 0.02 and weights[on_ring].sum() > 0.6
    # Spread all round the ring, not collapsed to a side of it.
    bearings = np.arctan2(*(eve.particles[on_ring][:, [2, 0]] - uav).T)
    assert np.histogram(bearings, bins=8, range=(-math.pi, math.pi))[0].min() > 0.05 * on_ring.sum() / 8
    assert model.position_std_m(outcome.filtered.cov) > 50.0


def slots_to_10m(record):
    error = np.hypot(*(record.eve_estimate_xy - record.eve_xy).T)
    below = np.flatnonzero(error < 10.0)
    return (int(below[0]) if len(below) else None), error


def test_with_doppler_and_a_prior_region_the_track_converges_and_the_planner_uses_it():
    record = run_closed_loop(
        load_scenario(None, {**TRACKED, **PRIOR, 'tracker.measurement': 'range_doppler', 'run.slots': 150})
    )
    first, error = slots_to_10m(record)
    assert first is not None and first < 60
    assert np.median(error[100:]) < 5.0
    assert np.mean(record.eve_track_usable[100:]) > 0.9
    usable = record.eve_track_usable == 1
    # Slot n+1's Eve from x[n+1|n]: her estimate moved on by a slot (she walks 0.5 m a slot).
    assert np.max(np.hypot(*(record.eve_planned_xy[usable] - record.eve_estimate_xy[usable]).T)) < 2.0


def converged_track(particles=500):
    """A track started from a tight prior about her and fed her true ranges for 5 slots."""
    eve = EveTracker(
        SYSTEM,
        TrackerParams(measurement='range_doppler'),
        EveParams(source='tracked', prior_x_m=650.0, prior_y_m=300.0, prior_std_m=3.0, particles=particles),
    )
    uav, truth = np.array([500.0, 500.0]), np.array([650.0, 300.0])
    for n in range(5):
        measured = float(model.slant_range_m(uav + [n, 0.0], truth, SYSTEM.altitude_m))
        outcome = eve.step(n, uav + [n, 0.0], np.array([[measured, np.nan]]))
    assert outcome.usable and eve.counters.restarts == 1
    return eve, uav, truth


def test_a_track_that_explains_no_echo_for_lost_slots_in_a_row_is_dropped_and_started_again():
    eve, uav, truth = converged_track()
    lost = EveParams().lost_slots
    for n in range(5, 5 + lost):
        # Her echo 100 m beyond where the track has her (50 sigma_d): the track does not explain it.
        far = float(model.slant_range_m(uav + [n, 0.0], truth, SYSTEM.altitude_m)) + 100.0
        outcome = eve.step(n, uav + [n, 0.0], np.array([[far, np.nan]]))
        assert outcome.dropped == (n == 4 + lost), n
    assert eve.counters.dropped == 1 and eve.counters.restarts == 2
    assert np.all(np.isfinite(outcome.predicted.mean)) and np.all(np.isfinite(outcome.predicted.cov))


def test_slots_without_an_echo_or_with_one_it_explains_do_not_count_towards_a_loss():
    eve, uav, truth = converged_track()
    lost = EveParams().lost_slots
    n = 5
    for _ in range(3):
        for _ in range(lost - 1):
            far = float(model.slant_range_m(uav + [n, 0.0], truth, SYSTEM.altitude_m)) + 100.0
            assert not eve.step(n, uav + [n, 0.0], np.array([[far, np.nan]])).dropped
            n += 1
        assert not eve.step(n, uav + [n, 0.0], None).dropped  # a miss: no echo at all
        n += 1
        measured = float(model.slant_range_m(uav + [n, 0.0], truth, SYSTEM.altitude_m))
        assert not eve.step(n, uav + [n, 0.0], np.array([[measured, np.nan]])).dropped  # hers again
        n += 1
    assert eve.counters.dropped == 0


def test_a_track_grown_wide_is_kept_while_it_explains_her_echoes():
    # Where the UAV's path tells little of her a track widens by itself; it still holds what it knew.
    eve, uav, truth = converged_track()
    eve.particles[:, [0, 2]] = np.random.default_rng(3).uniform(0, 1000, (500, 2))  # the cloud blown apart
    for n in range(5, 8):
        measured = float(model.slant_range_m(uav + [n, 0.0], truth, SYSTEM.altitude_m))
        outcome = eve.step(n, uav + [n, 0.0], np.array([[measured, np.nan]]))
        assert not outcome.dropped and not outcome.usable
    assert eve.counters.dropped == 0 and eve.counters.restarts == 1


def test_a_track_without_a_prior_starts_on_the_first_echoes_rings_at_the_exact_posterior():
    # The particles are drawn on the rings, but their weights make them the posterior of a uniform
    # prior over the area given the first echoes: its mean and spread, by brute force on a grid.
    tracker = TrackerParams()
    params = EveParams(source='tracked', particles=40_000, particle_seed=5)
    eve = EveTracker(SYSTEM, tracker, params)
    uav, truth = np.array([300.0, 250.0]), np.array([650.0, 300.0])
    measured = float(model.slant_range_m(uav, truth, SYSTEM.altitude_m))
    echoes = np.array([[measured, np.nan], [measured + 180.0, np.nan]])  # hers and a clutter echo
    outcome = eve.step(0, uav, echoes)
    grid = np.stack(np.meshgrid(np.arange(0.5, 1000.0, 1.0), np.arange(0.5, 1000.0, 1.0)), axis=-1).reshape(-1, 2)
    d = model.slant_range_m(uav, grid, SYSTEM.altitude_m)
    var = tracker.sigma_range_m**2
    gauss = np.exp(-0.5 * (d[:, None] - echoes[None, :, 0]) ** 2 / var) / math.sqrt(2 * math.pi * var)
    p_d = params.detection_probability
    posterior = (1 - p_d) + p_d / tracker.clutter_density_per_m * gauss.sum(axis=1)
    posterior /= posterior.sum()
    mean = posterior @ grid
    std = np.sqrt(posterior @ (grid - mean) ** 2)
    np.testing.assert_allclose(outcome.filtered.position_xy, mean, atol=6.0)
    np.testing.assert_allclose(np.sqrt(np.diag(outcome.filtered.cov)[[0, 2]]), std, rtol=0.03)
    # And most particles sit on a ring (all but the background share), not spread over the area.
    ranges = model.slant_range_m(uav, eve.particles[:, [0, 2]], SYSTEM.altitude_m)
    near = np.min(np.abs(ranges[:, None] - echoes[None, :, 0]), axis=1) < 4 * tracker.sigma_range_m
    assert np.mean(near) > 0.75


def predicted(xy, std):
    cov = np.diag([std**2, 0.01, std**2, 0.01])
    return np.array(xy, dtype=float), np.array([1.0, 0.0]), cov


def path_at(k):
    return np.array([100.0, 100.0 + k])


def test_the_planner_takes_the_track_while_usable_then_the_path_or_the_last_good_estimate():
    eve = PlannerEve(SYSTEM, EveParams(source='tracked', max_position_std_m=10.0, path_fallback=1))
    at, source = eve.choose(10, predicted([600.0, 300.0], 2.0), path_at)
    assert source == 'track'
    np.testing.assert_allclose(at(10), [600.0, 300.0])
    np.testing.assert_allclose(at(12), [600.0 + 2 * SYSTEM.slot_s, 300.0])  # carried at her velocity
    at, source = eve.choose(11, predicted([610.0, 300.0], 50.0), path_at)
    assert source == 'path: track not usable' and at(11).tolist() == [100.0, 111.0]
    no_path = PlannerEve(SYSTEM, EveParams(source='tracked', max_position_std_m=10.0, path_fallback=0))
    no_path.choose(10, predicted([600.0, 300.0], 2.0), path_at)
    for bad in (
        predicted([np.nan, 300.0], 2.0),
        predicted([5000.0, 300.0], 2.0),
        predicted([600.0, 300.0], 50.0),
        None,
    ):
        at, source = no_path.choose(11, bad, path_at)
        assert source == 'last usable estimate' and at(11).tolist() == [600.0, 300.0]
    fresh = PlannerEve(SYSTEM, EveParams(source='tracked', path_fallback=0))
    at, source = fresh.choose(0, predicted([np.nan, np.nan], 2.0), None)
    assert source == 'track not yet usable' and np.all(np.isfinite(at(0)))  # never NaN
    known = PlannerEve(SYSTEM, EveParams())
    assert known.choose(3, predicted([600.0, 300.0], 1.0), path_at)[1] == 'path'


# -- against the mutants that survived make mutate (docs/mutation.md) ---------------------------


def test_before_any_usable_track_the_planner_takes_the_tracks_mean_inside_the_area_or_the_centre():
    centre = [0.5 * SYSTEM.area_x_m, 0.5 * SYSTEM.area_y_m]
    cases = [
        (None, centre),  # no prediction at all
        (predicted([np.nan, 300.0], 2.0), centre),  # a mean that is not finite
        (predicted([620.0, 310.0], 50.0), [620.0, 310.0]),  # finite but too uncertain: its mean
        (predicted([5000.0, -40.0], 2.0), [SYSTEM.area_x_m, 0.0]),  # outside: brought to the edge
    ]
    for guess, want in cases:
        eve = PlannerEve(SYSTEM, EveParams(source='tracked', max_position_std_m=10.0, path_fallback=0))
        at, source = eve.choose(0, guess, None)
        assert source == 'track not yet usable'
        assert at(0).tolist() == want and at(7).tolist() == want, (guess, want)  # held over a horizon


def test_a_track_exactly_at_its_std_bound_is_usable_and_the_refusals_name_their_values():
    from isac_planner.eve_source import eve_track_problem

    params = EveParams(source='tracked', max_position_std_m=10.0)
    position, velocity, cov = predicted([600.0, 300.0], 10.0)  # a position std of exactly 10 m
    assert model.position_std_m(cov) == 10.0
    assert eve_track_problem(position, velocity, cov, SYSTEM, params) is None
    outside = eve_track_problem([1234.56, 300.0], velocity, cov, SYSTEM, params)
    assert outside == 'position [1234.6, 300.0] is outside the area'
    wide = eve_track_problem(position, velocity, predicted([600.0, 300.0], 12.5)[2], SYSTEM, params)
    assert wide == 'position std 12.5 m above eve_max_position_std_m = 10 m'


def test_the_planner_searches_with_her_cloud_only_while_her_track_is_not_what_it_plans_against():
    cloud = object()  # what the planner hands on, whatever it is
    tracked = PlannerEve(SYSTEM, EveParams(source='tracked'))
    for label in ('track not yet usable', 'last usable estimate', 'path: track not usable'):
        assert tracked.cloud_to_search(label, cloud) is cloud
    assert tracked.cloud_to_search('track', cloud) is None
    assert tracked.cloud_to_search('track not yet usable', None) is None
    known = PlannerEve(SYSTEM, EveParams(source='known_path'))
    for label in ('path', 'track', 'track not yet usable'):
        assert known.cloud_to_search(label, cloud) is None


def test_echoes_she_could_not_give_or_a_uav_off_the_area_leave_the_track_waiting_for_real_rings():
    eve = EveTracker(SYSTEM, TrackerParams(), EveParams(source='tracked', particles=2000))
    spread = eve.particles.copy()
    uav, truth = np.array([500.0, 500.0]), np.array([650.0, 300.0])
    measured = float(model.slant_range_m(uav, truth, SYSTEM.altitude_m))
    # A range beyond the area's diagonal, one below the altitude, and a real one seen from a UAV
    # off the area: none can start her rings.
    for n, (at, echo) in enumerate(((uav, 5000.0), (uav, 10.0), (np.array([-400.0, 500.0]), measured))):
        eve.step(n, at, np.array([[echo, np.nan]]))
        assert eve.awaiting_echoes, (at, echo)
    positions = list(model.POSITION_INDICES)
    # Still the area-wide cloud, only moved by the motion model (0.3 m a slot per axis).
    assert np.max(np.abs(eve.particles[:, positions] - spread[:, positions])) < 10.0
    eve.step(3, uav, np.array([[measured, np.nan]]))
    assert not eve.awaiting_echoes
    ranges = model.slant_range_m(uav, eve.particles[:, positions], SYSTEM.altitude_m)
    assert np.mean(np.abs(ranges - measured) < 4 * 2.0) > 0.75  # on her ring now


def test_a_forged_position_near_the_float_maximum_is_refused_by_its_value_without_a_warning():
    # Warnings are errors in the tests: numpy's round (x 10^digits first) overflowed here.
    from isac_planner.eve_source import eve_track_problem
    from isac_planner.geometry import rounded
    from isac_planner.horizon import check_predicted_state

    huge = np.array([1.7e308, -1.7e308])
    assert rounded(huge, 2) == [1.7e308, -1.7e308]
    problem = eve_track_problem(huge, np.zeros(2), np.diag([1.0, 0.01, 1.0, 0.01]), SYSTEM, EveParams())
    assert problem is not None and '1.7e+308' in problem
    assert '1.7e+308' in check_predicted_state(huge, np.zeros(2), None)
