"""Doppler in the echo model and the Doppler-aided EKF (issue 13 parts 1-2): the range-rate
measurement and its Jacobian, the 2-d update, the bound (isac_tracker.pcrb), bad Doppler."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isac_common import model
from isac_common.params import SystemParams, TrackerParams
from isac_sim.loop import run_closed_loop
from isac_sim.world import World, load_scenario
from isac_tracker.ekf import BobTracker, PoseVelocity
from isac_tracker.initiator import FeedbackReport
from isac_tracker.predictor import Predictor
from isac_tracker.state import Belief, is_positive_definite
from isac_common.model import range_rate_variance_m2ps2
from isac_tracker.updater import RangeDopplerUpdater
from isac_tracker.pcrb import position_mse_bound_m2, posterior_crb

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
H = SYSTEM.altitude_m
DOPPLER = {'tracker.measurement': 'range_doppler'}

states = st.tuples(st.floats(0, 1000), st.floats(-20, 20), st.floats(0, 1000), st.floats(-20, 20))
planar = st.tuples(st.floats(0, 1000), st.floats(0, 1000))
velocities = st.tuples(st.floats(-50, 50), st.floats(-50, 50))


@settings(max_examples=200, deadline=None, derandomize=True)
@given(states, planar, velocities)
def test_range_rate_jacobian_matches_central_differences(state, uav_xy, uav_velocity):
    x = np.array(state)
    jac = model.range_rate_jacobian(x, uav_xy, uav_velocity, H)
    step = 1e-5
    numeric = np.array(
        [
            (
                model.measurement_range_rate_mps(x + step * e, uav_xy, uav_velocity, H)
                - model.measurement_range_rate_mps(x - step * e, uav_xy, uav_velocity, H)
            )
            / (2 * step)
            for e in np.eye(4)
        ]
    )
    np.testing.assert_allclose(jac, numeric, rtol=1e-6, atol=1e-8)


def test_range_rate_is_the_derivative_of_the_range_along_the_motion():
    uav, uav_v = np.array([400.0, 380.0]), np.array([12.0, -30.0])
    x = np.array([350.0, 10.0, 470.0, -4.0])
    dt = 1e-6
    later = model.slant_range_m(uav + dt * uav_v, model.state_position_xy(x) + dt * model.state_velocity_xy(x), H)
    numeric = (later - model.slant_range_m(uav, model.state_position_xy(x), H)) / dt
    assert model.measurement_range_rate_mps(x, uav, uav_v, H) == pytest.approx(numeric, rel=1e-5)


def test_the_worlds_doppler_is_the_range_rate_from_the_last_slots_flight_exact_at_std_0():
    scenario = load_scenario(None, {'run.echo_doppler_std_hz': 0.0})
    world = World(scenario)
    world.observe()
    world.advance(np.array([600.0, 500.0]))
    before = world.uav_xy.copy()
    world.advance(np.array([700.0, 600.0]))
    obs = world.observe()
    uav_velocity = (obs.uav_xy - before) / SYSTEM.slot_s
    rate = model.measurement_range_rate_mps(obs.bob_state, obs.uav_xy, uav_velocity, H)
    assert model.range_rate_from_doppler_mps(obs.echo_doppler_hz[0], SYSTEM.carrier_hz) == pytest.approx(
        rate, abs=1e-12
    )


def test_doppler_noise_has_its_std_and_shifts_no_other_draw():
    noisy, exact = (
        World(load_scenario(None, {'run.echo_doppler_std_hz': std, 'run.clutter_echoes': 2})) for std in (3.0, 0.0)
    )
    errors = []
    for _ in range(2000):
        a, b = noisy.observe(), exact.observe()
        np.testing.assert_array_equal(a.echo_delay_s, b.echo_delay_s)
        np.testing.assert_array_equal(a.echo_snr_db, b.echo_snr_db)
        errors.append(a.echo_doppler_hz - b.echo_doppler_hz)
        noisy.advance(None)
        exact.advance(None)
    errors = np.array(errors)
    assert errors.shape == (2000, 3)  # Bob's echo and both clutter echoes carry the noise
    assert np.std(errors) == pytest.approx(3.0, rel=0.05)


def kalman_reference(prior, jac, residual, noise_cov):
    """The textbook form: K = P H^T (H P H^T + R)^-1, x + K r, (I - K H) P."""
    gain = prior.cov @ jac.T @ np.linalg.inv(jac @ prior.cov @ jac.T + noise_cov)
    return prior.mean + gain @ residual, (np.eye(4) - gain @ jac) @ prior.cov


@settings(max_examples=200, deadline=None, derandomize=True)
@given(states, planar, velocities, st.floats(0.1, 100.0), st.floats(1e-4, 10.0))
def test_joint_update_is_the_kalman_update_and_keeps_the_covariance_positive_definite(
    state, uav_xy, uav_velocity, range_var, rate_var
):
    prior = Belief(np.array(state), np.diag([4.0, 0.5, 9.0, 0.3]) + 0.1)
    updater = RangeDopplerUpdater(H)
    noise = np.diag([range_var, rate_var])
    truth = prior.mean + np.array([1.0, -0.3, -2.0, 0.2])
    measured = updater.predict_measurement(truth, uav_xy, uav_velocity)
    innov, jac = updater.innovation(prior, measured, uav_xy, uav_velocity, noise)
    posterior = updater.update_with(prior, innov, jac, noise)
    mean, cov = kalman_reference(prior, jac, innov.residual, noise)
    np.testing.assert_allclose(posterior.mean, mean, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(posterior.cov, cov, rtol=1e-6, atol=1e-9)
    assert is_positive_definite(posterior.cov)
    # The float path against the model's vectorised functions.
    predicted, float_jac = updater._linearise(prior.mean, uav_xy, uav_velocity)
    np.testing.assert_allclose(float_jac, updater.jacobian(prior.mean, uav_xy, uav_velocity), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(predicted, updater.predict_measurement(prior.mean, uav_xy, uav_velocity), rtol=1e-12)
    assert innov.nis == pytest.approx(float(innov.residual @ np.linalg.inv(innov.cov) @ innov.residual), rel=1e-9)


def feedback_for(state):
    return FeedbackReport(
        model.state_position_xy(state), model.state_velocity_xy(state), np.diag([1.0, 0.25, 1.0, 0.25])
    )


def test_the_uavs_velocity_comes_from_the_poses_of_consecutive_slots_only():
    velocity = PoseVelocity(0.1)
    assert velocity.update(0, np.array([0.0, 0.0])) is None  # no slot before
    np.testing.assert_allclose(velocity.update(1, np.array([1.0, -2.0])), [10.0, -20.0])
    assert velocity.update(3, np.array([2.0, -2.0])) is None  # slot 2's pose is missing
    assert velocity.update(4, None) is None and velocity.update(5, np.array([3.0, 0.0])) is None


def test_first_slot_and_bad_doppler_fall_back_to_the_range_alone_and_are_counted():
    params = TrackerParams(measurement='range_doppler')
    doppler, ranges_only = BobTracker(SYSTEM, params), BobTracker(SYSTEM, TrackerParams())
    x = np.array([350.0, 10.0, 470.0, 10.0])
    uav = np.array([500.0, 500.0])
    for tracker in (doppler, ranges_only):
        tracker.step(0, uav, 170.0, 4.0, feedback_for(x), 3.0)
    # Slot 0 has no UAV velocity yet: the same update as ranges alone.
    np.testing.assert_array_equal(doppler.predicted.mean, ranges_only.predicted.mean)
    assert doppler.counters.range_only_updates == 1 and doppler.counters.bad_doppler == 0
    for slot, rate in ((1, math.nan), (2, math.inf), (3, 5e3), (4, None)):
        a = doppler.step(slot, uav, 170.0, 4.0, None, rate)
        b = ranges_only.step(slot, uav, 170.0, 4.0, None, rate)
        np.testing.assert_array_equal(a.filtered.mean, b.filtered.mean)
        assert a.range_used
    assert doppler.counters.bad_doppler == 3  # NaN, inf and 5 km/s; a missing one (None) is no bad value
    assert doppler.counters.range_only_updates == 5
    moved = doppler.step(5, uav + [5.0, 0.0], 170.0, 4.0, None, 3.0)  # a velocity from slots 4 and 5
    assert doppler.counters.range_only_updates == 5 and moved.range_used
    assert not np.array_equal(moved.filtered.mean, ranges_only.step(5, uav + [5.0, 0.0], 170.0, 4.0).filtered.mean)


def test_the_bound_is_the_covariance_of_the_filter_linearised_at_the_truth():
    """J^-1 of the PCRB recursion against an independent route: the EKF's own predict and update,
    each linearised at the true state (for which its covariance recursion is the bound's)."""
    scenario = load_scenario(None, {'run.slots': 60, **DOPPLER})
    record = run_closed_loop(scenario)
    truth = record.bob_state
    q = np.diag([1.0, 0.25, 1.0, 0.25])
    feedback = np.diag([1.0, 0.25, 1.0, 0.25])
    rate_var = range_rate_variance_m2ps2(2.0, SYSTEM.carrier_hz)
    bounds = posterior_crb(
        record.uav_xy,
        truth,
        slot_s=0.1,
        altitude_m=H,
        process_noise=q,
        feedback_cov=feedback,
        tracking_period_slots=10,
        range_variance_m2=4.0,
        range_rate_variance_m2ps2=rate_var,
    )
    predictor, updater = Predictor(0.1, TrackerParams()), RangeDopplerUpdater(H)
    cov = None
    for n in range(60):
        cov = feedback if n % 10 == 0 else predictor.predict(Belief(truth[n - 1], cov)).cov
        prior = Belief(truth[n], cov)
        if n == 0:
            jac = updater.jacobian(truth[n], record.uav_xy[n], np.zeros(2))[:1]
            noise = np.array([[4.0]])
        else:
            jac = updater.jacobian(truth[n], record.uav_xy[n], (record.uav_xy[n] - record.uav_xy[n - 1]) / 0.1)
            noise = np.diag([4.0, rate_var])
        cov = kalman_reference(prior, jac, np.zeros(len(jac)), noise)[1]
        np.testing.assert_allclose(bounds[n], cov, rtol=1e-6, atol=1e-10)


def test_doppler_adds_information_slot_by_slot():
    scenario = load_scenario(None, {'run.slots': 100})
    record = run_closed_loop(scenario)
    truth = record.bob_state
    common = dict(
        slot_s=0.1,
        altitude_m=H,
        process_noise=np.diag([1.0, 0.25, 1.0, 0.25]),
        feedback_cov=np.diag([1.0, 0.25, 1.0, 0.25]),
        tracking_period_slots=10,
        range_variance_m2=4.0,
    )
    ranges_only = position_mse_bound_m2(posterior_crb(record.uav_xy, truth, **common))
    with_doppler = position_mse_bound_m2(posterior_crb(record.uav_xy, truth, range_rate_variance_m2ps2=0.02, **common))
    assert np.all(with_doppler <= ranges_only * (1 + 1e-12))
    assert np.mean(with_doppler) < 0.9 * np.mean(ranges_only)


def test_the_doppler_aided_closed_loop_tracks_closer_than_ranges_alone():
    """Three seeds of the paper default at a Doppler std of 2 Hz (issue 13's setting); the study
    (isac-reproduce --doppler-study) measures it over 20."""
    mse = {}
    for mode in ('range', 'range_doppler'):
        errors = [
            run_closed_loop(
                load_scenario(
                    None,
                    {
                        'tracker.measurement': mode,
                        'run.echo_doppler_std_hz': 2.0,
                        'tracker.sigma_doppler_hz': 2.0,
                        'run.seed': seed,
                        'run.slots': 150,
                    },
                )
            ).tracking_error_m
            for seed in (1, 2, 3)
        ]
        mse[mode] = np.mean(np.square(errors))
    assert math.sqrt(mse['range_doppler'] / mse['range']) < 0.85
