"""The EKF core of Section IV-A: components, consistency, the paper's Fig. 4 setting, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import chi2

from isac_common import model
from isac_common.params import SystemParams, TrackerParams
from isac_tracker.ekf import BobTracker, MatrixFormTracker
from isac_tracker.gate import InnovationGate
from isac_tracker.initiator import FeedbackReport, check_feedback
from isac_tracker.predictor import Predictor
from isac_tracker.state import Belief, is_positive_definite, process_noise, transition_matrix
from isac_tracker.updater import RangeUpdater

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
PARAMS = TrackerParams()
P0 = np.diag([1.0, 0.25, 1.0, 0.25])  # feedback accuracy: 1 m and 0.5 m/s per axis


def simulate_truth(rng, slots, start=(350.0, 10.0, 470.0, 10.0), turns=None, process_noise_on=True):
    """Bob's state per slot under the paper's evolution model (18); ``turns`` maps slot -> new velocity."""
    phi = transition_matrix(SYSTEM.slot_s)
    q_chol = np.sqrt(np.diag(process_noise(PARAMS)))
    states = [np.array(start, dtype=float)]
    for n in range(1, slots):
        x = phi @ states[-1]
        if process_noise_on:
            x = x + q_chol * rng.standard_normal(4)
        if turns and n in turns:
            x[model.IVX], x[model.IVY] = turns[n]
        states.append(x)
    return np.array(states)


def run_filter(truth, rng, uav_xy_of, tracker=None, feedback_cov=P0):
    tracker = tracker or BobTracker(SYSTEM, PARAMS)
    chol = np.linalg.cholesky(feedback_cov)
    outcomes = []
    for n, x in enumerate(truth):
        report = None
        if tracker.is_feedback_slot(n):
            noisy = x + chol @ rng.standard_normal(4)
            report = FeedbackReport(model.state_position_xy(noisy), model.state_velocity_xy(noisy), feedback_cov)
        uav_xy = uav_xy_of(n)
        rng_m = (
            float(model.measurement_range_m(x, uav_xy, SYSTEM.altitude_m))
            + PARAMS.sigma_range_m * rng.standard_normal()
        )
        outcomes.append(tracker.step(n, uav_xy, rng_m, None, report))
    return outcomes


def circling_uav(n):
    return np.array([500.0 + 120.0 * math.cos(0.05 * n), 500.0 + 120.0 * math.sin(0.05 * n)])


def test_transition_and_noise_matrices_are_the_papers():
    phi = transition_matrix(0.1)
    np.testing.assert_array_equal(phi, [[1, 0.1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.1], [0, 0, 0, 1]])
    np.testing.assert_array_equal(process_noise(PARAMS), np.diag([1.0, 0.25, 1.0, 0.25]))


@pytest.mark.parametrize('direction', [(1.0, 0.0), (0.0, 1.0), (0.6, 0.8)], ids=['along x', 'along y', 'diagonal'])
def test_ekf_agrees_with_linear_kalman_filter_when_measurement_is_near_linear(direction):
    # A UAV 1e9 m away along the unit vector u sees d = |q - b| ~= u.q - u.b: a linear measurement
    # with H = [-u_x, 0, -u_y, 0]. The textbook KF below must then agree with the EKF. Along x
    # alone the y half of the Jacobian would go untested: each direction holds one half, the
    # diagonal both at once.
    rng = np.random.default_rng(3)
    u = np.array(direction)
    far = np.array([350.0, 470.0]) + 1e9 * u
    predictor, updater = Predictor(SYSTEM.slot_s, PARAMS), RangeUpdater(SYSTEM.altitude_m)
    ekf = Belief(np.array([350.0, 10.0, 470.0, 10.0]), P0.copy())
    x_kf, p_kf = ekf.mean.copy(), ekf.cov.copy()
    phi, q = transition_matrix(SYSTEM.slot_s), process_noise(PARAMS)
    h_lin = np.array([-u[0], 0.0, -u[1], 0.0])
    r = 4.0
    truth = simulate_truth(rng, 40)
    for n, x in enumerate(truth):
        d = float(model.measurement_range_m(x, far, SYSTEM.altitude_m)) + 2.0 * rng.standard_normal()
        if n > 0:
            ekf = predictor.predict(ekf)
            x_kf, p_kf = phi @ x_kf, phi @ p_kf @ phi.T + q
        ekf = updater.update(ekf, d, far, r)
        z = d - u @ far  # z = -u.b + noise
        s = h_lin @ p_kf @ h_lin + r
        k = p_kf @ h_lin / s
        x_kf = x_kf + k * (z - h_lin @ x_kf)
        p_kf = (np.eye(4) - np.outer(k, h_lin)) @ p_kf
        np.testing.assert_allclose(ekf.mean, x_kf, atol=1e-3)
        np.testing.assert_allclose(ekf.cov, p_kf, rtol=1e-5, atol=1e-5)


def test_nees_is_consistent_over_monte_carlo_runs():
    # 100 runs of the model the filter assumes. The run-average NEES of the 4-d state, times 100,
    # is chi-square with 400 dof: its two-sided 95 % interval is [3.46, 4.57] for the average.
    runs, slots = 100, 60
    lo, hi = chi2.ppf([0.025, 0.975], df=4 * runs) / runs
    assert (round(lo, 2), round(hi, 2)) == (3.46, 4.57)
    nees = np.zeros((runs, slots))
    for k in range(runs):
        rng = np.random.default_rng(1000 + k)
        truth = simulate_truth(rng, slots)
        for n, out in enumerate(run_filter(truth, rng, circling_uav)):
            err = truth[n] - out.filtered.mean
            nees[k, n] = err @ np.linalg.solve(out.filtered.cov, err)
    avg = nees.mean(axis=0)
    inside = np.mean((avg >= lo) & (avg <= hi))
    assert inside >= 0.9, f'only {inside:.0%} of slots inside [{lo:.2f}, {hi:.2f}]; averages {avg.round(2)}'


def fig4_rmse(runs=200, slots=100, seed=0):
    """Position RMSE per slot in the paper's Fig. 4 setting: b[1] = [350, 470] m, v[1] = [10, 10] m/s,
    feedback every 10 slots, a turn to [14.1, 0] m/s at slot 75, the UAV circling nearby."""
    sq = np.zeros(slots)
    for k in range(runs):
        rng = np.random.default_rng(seed + k)
        truth = simulate_truth(rng, slots, turns={75: (10 * math.sqrt(2), 0.0)})
        for n, out in enumerate(run_filter(truth, rng, circling_uav)):
            sq[n] += np.sum((model.state_position_xy(truth[n]) - out.filtered.position_xy) ** 2)
    return np.sqrt(sq / runs)


def test_fig4_rmse_bounded_and_back_to_feedback_accuracy_each_period():
    rmse = fig4_rmse()
    starts = rmse[::10]
    # Feedback gives 1 m per axis, so sqrt(2) = 1.41 m of position RMSE before the range update; the
    # update can only lower it. Measured here (200 runs, seed 0): period starts 1.27-1.40 m, the
    # worst slot 4.27 m at slot 79, the end of the period with the turn; asserted with margin.
    assert np.all(starts <= math.sqrt(2) * 1.15), starts.round(2)
    assert rmse.max() < 6.0, rmse.round(2)
    assert int(np.argmax(rmse)) in range(75, 80)
    # The turn at slot 75 shows up as the period's worst error, and the next feedback clears it.
    assert rmse[75:80].max() > rmse[65:70].max()
    assert rmse[80] < 0.5 * rmse[79]


def test_float_path_matches_the_matrix_form_within_1e_12_over_thousands_of_slots():
    # The same 3000 slots (feedback every 10, ranges with outliers the gate rejects, a turn) through
    # BobTracker and through the numpy matrix products it replaced: every filtered and predicted
    # mean and covariance agrees to 1e-12 relative to its scale, and every gate decision is the same.
    rng = np.random.default_rng(12)
    truth = simulate_truth(rng, 3000, start=(300.0, 1.0, 400.0, 1.0), turns={1500: (-1.5, 1.0)}, process_noise_on=False)
    gated = TrackerParams(gate_probability=0.9999)
    fast, reference = BobTracker(SYSTEM, gated), MatrixFormTracker(SYSTEM, gated)
    worst = 0.0
    for n, x in enumerate(truth):
        uav = circling_uav(n)
        rng_m = float(model.measurement_range_m(x, uav, SYSTEM.altitude_m)) + 2.0 * rng.standard_normal()
        if n % 97 == 5:
            rng_m += 60.0  # an outlier for the gate
        report = None
        if n % 10 == 0:
            report = FeedbackReport(model.state_position_xy(x), model.state_velocity_xy(x), None)
        a = fast.step(n, uav, rng_m, 4.0, report)
        b = reference.step(n, uav, rng_m, 4.0, report)
        assert a.range_used == b.range_used and a.rejected_reason == b.rejected_reason
        for got, want in ((a.filtered, b.filtered), (a.predicted, b.predicted)):
            worst = max(
                worst,
                float(np.max(np.abs(got.mean - want.mean))) / (1.0 + float(np.max(np.abs(want.mean)))),
                float(np.max(np.abs(got.cov - want.cov))) / float(np.max(np.abs(want.cov))),
            )
            assert np.array_equal(got.cov, got.cov.T)
    assert fast.counters.gated > 0 and fast.counters.as_dict() == reference.counters.as_dict()
    assert worst <= 1e-12, worst


def test_covariance_stays_symmetric_positive_definite_over_thousands_of_slots():
    rng = np.random.default_rng(5)
    tracker = BobTracker(SYSTEM, TrackerParams(tracking_period_slots=100000))
    truth = simulate_truth(rng, 5000, start=(500.0, 0.0, 500.0, 0.0), process_noise_on=False)
    for out in run_filter(truth, rng, circling_uav, tracker=tracker):
        assert is_positive_definite(out.filtered.cov)
        assert is_positive_definite(out.predicted.cov)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.floats(0, 1000), st.floats(0, 1000), st.floats(-30, 30)), min_size=1, max_size=30),
    st.floats(0.01, 100.0),
)
def test_update_keeps_covariance_positive_definite_for_any_geometry(steps, variance):
    predictor, updater = Predictor(SYSTEM.slot_s, PARAMS), RangeUpdater(SYSTEM.altitude_m)
    belief = Belief(np.array([500.0, 1.0, 500.0, -1.0]), P0.copy())
    for qx, qy, residual in steps:
        belief = predictor.predict(belief)
        expected = float(model.measurement_range_m(belief.mean, [qx, qy], SYSTEM.altitude_m))
        belief = updater.update(belief, expected + residual, np.array([qx, qy]), variance)
        assert is_positive_definite(belief.cov)
        np.testing.assert_array_equal(belief.cov, belief.cov.T)


def test_same_inputs_give_bit_identical_outputs():
    rng_a, rng_b = np.random.default_rng(9), np.random.default_rng(9)
    truth = simulate_truth(np.random.default_rng(1), 50)
    a = run_filter(truth, rng_a, circling_uav)
    b = run_filter(truth, rng_b, circling_uav)
    for x, y in zip(a, b):
        assert x.filtered.mean.tobytes() == y.filtered.mean.tobytes()
        assert x.predicted.cov.tobytes() == y.predicted.cov.tobytes()


def test_feedback_restarts_the_filter_from_the_report():
    tracker = BobTracker(SYSTEM, PARAMS)
    report = FeedbackReport(np.array([100.0, 200.0]), np.array([3.0, -4.0]), P0)
    out = tracker.step(0, None, None, None, report)
    assert out.restarted and not out.range_used
    np.testing.assert_array_equal(out.filtered.mean, [100.0, 3.0, 200.0, -4.0])
    np.testing.assert_array_equal(out.filtered.cov, P0)
    # The prediction is one slot of constant velocity ahead.
    np.testing.assert_allclose(out.predicted.position_xy, [100.3, 199.6])


def test_predict_only_when_the_range_is_missing():
    tracker = BobTracker(SYSTEM, PARAMS)
    tracker.step(0, None, None, None, FeedbackReport(np.array([100.0, 200.0]), np.array([3.0, -4.0]), P0))
    before = tracker.predicted
    out = tracker.step(1, np.array([0.0, 0.0]), None)
    assert not out.range_used and out.rejected_reason == 'no range'
    np.testing.assert_array_equal(out.filtered.mean, before.mean)
    assert tracker.counters.predict_only == 2


def test_no_output_before_first_feedback():
    tracker = BobTracker(SYSTEM, PARAMS)
    assert tracker.step(3, np.array([0.0, 0.0]), 100.0) is None
    assert not tracker.has_track


def test_gate_rejects_an_outlier_and_counts_it():
    tracker = BobTracker(SYSTEM, TrackerParams(gate_probability=0.999))
    assert tracker.gate.threshold == pytest.approx(10.8276, rel=1e-4)  # chi2.ppf(0.999, 1)
    tracker.step(0, None, None, None, FeedbackReport(np.array([300.0, 300.0]), np.array([0.0, 0.0]), P0))
    uav = np.array([500.0, 500.0])
    expected = float(model.slant_range_m(uav, [300.0, 300.0], SYSTEM.altitude_m))
    out = tracker.step(1, uav, expected + 80.0)
    assert not out.range_used and tracker.counters.gated == 1 and 'NIS' in out.rejected_reason
    out = tracker.step(2, uav, expected + 1.0)
    assert out.range_used and tracker.counters.updates == 1


def test_gate_off_by_default_accepts_everything():
    assert InnovationGate(0.0).threshold == math.inf


@pytest.mark.parametrize(
    'bad_range, counter_reason',
    [
        (math.nan, 'not finite'),
        (-math.inf, 'not finite'),
        (-5.0, 'negative'),
        (10.0, 'below the altitude'),
        (5000.0, 'beyond the largest range'),
    ],
)
def test_bad_range_is_refused_and_filter_carries_on(bad_range, counter_reason):
    tracker = BobTracker(SYSTEM, PARAMS)
    tracker.step(0, None, None, None, FeedbackReport(np.array([300.0, 300.0]), np.array([1.0, 1.0]), P0))
    out = tracker.step(1, np.array([500.0, 500.0]), bad_range)
    assert counter_reason in out.rejected_reason
    assert tracker.counters.bad_range == 1 and not out.range_used
    assert np.all(np.isfinite(out.predicted.mean)) and np.all(np.isfinite(out.predicted.cov))


def test_infinite_range_is_no_detection_and_filter_predicts():
    tracker = BobTracker(SYSTEM, PARAMS)
    tracker.step(0, None, None, None, FeedbackReport(np.array([300.0, 300.0]), np.array([1.0, 1.0]), P0))
    out = tracker.step(1, np.array([500.0, 500.0]), math.inf)
    assert out.rejected_reason == 'no detection' and tracker.counters.no_detection == 1
    assert not out.range_used and np.all(np.isfinite(out.predicted.mean))


def test_feedback_checks():
    good = FeedbackReport(np.array([1.0, 2.0]), np.array([0.0, 0.0]), P0)
    assert check_feedback(good) is None
    not_pd = FeedbackReport(np.array([1.0, 2.0]), np.array([0.0, 0.0]), np.diag([1.0, -1.0, 1.0, 1.0]))
    assert 'positive definite' in check_feedback(not_pd)
    nan_pos = FeedbackReport(np.array([math.nan, 2.0]), np.array([0.0, 0.0]), P0)
    assert 'not two finite numbers each' in check_feedback(nan_pos)


def test_closed_loop_tracking_is_held_to_its_posterior_cramer_rao_bound():
    """The paper's loop (3 seeds x 100 slots, as isac-reproduce --quick): the EKF's mean squared
    position error against the PCRB on each run's own flown geometry (isac_tracker.pcrb). No
    unbiased filter beats the bound in expectation (the 0.8 leaves room for 300 samples' spread);
    the EKF comes within 60 % of it (measured: 1.17)."""
    from isac_experiments.doppler_study import position_bound_m2
    from isac_sim.loop import run_closed_loop
    from isac_sim.world import load_scenario

    squared, bound = [], []
    for seed in (1, 2, 3):
        record = run_closed_loop(load_scenario(None, {'run.slots': 100, 'run.seed': seed}))
        squared.append(record.tracking_error_m**2)
        bound.append(position_bound_m2(record))
    ratio = float(np.mean(squared) / np.mean(bound))
    assert 0.8 <= ratio <= 1.6, ratio
