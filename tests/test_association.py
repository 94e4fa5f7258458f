"""Data association among Bob's echo and clutter (issue 13 part 3): PDA's weights and update, Bob's
identity at each feedback, and a scenario whose truth says which echo was Bob's."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isac_common import model
from isac_common.params import SystemParams, TrackerParams
from isac_sim.loop import run_closed_loop
from isac_sim.world import load_scenario
from isac_tracker.association import pda_update
from isac_tracker.ekf import BobTracker
from isac_tracker.gate import InnovationGate
from isac_tracker.initiator import FeedbackReport
from isac_tracker.state import Belief, is_positive_definite

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
PRIOR = Belief(np.array([350.0, 10.0, 470.0, 10.0]), np.diag([9.0, 1.0, 16.0, 1.0]))
UAV = np.array([400.0, 420.0])
JAC = model.measurement_jacobian(PRIOR.mean, UAV, SYSTEM.altitude_m)[None, :]
NOISE = np.array([[4.0]])
GATE = InnovationGate(0.999).threshold


def kalman(prior, jac, residual, noise):
    gain = prior.cov @ jac.T @ np.linalg.inv(jac @ prior.cov @ jac.T + noise)
    return prior.mean + gain @ residual, (np.eye(4) - gain @ jac) @ prior.cov


def test_one_echo_and_no_clutter_is_the_kalman_update():
    innov, posterior, weights = pda_update(
        PRIOR,
        np.array([[1.5]]),
        JAC,
        NOISE,
        clutter_density=1e-12,
        detection_probability=1.0,
        gate_threshold=GATE,
        gate_probability=1.0,
    )
    mean, cov = kalman(PRIOR, JAC, np.array([1.5]), NOISE)
    assert innov.nis == pytest.approx(1.5**2 / float((JAC @ PRIOR.cov @ JAC.T + NOISE)[0, 0]), rel=1e-9)
    assert weights.echoes[0] == pytest.approx(1.0, abs=1e-9) and weights.none == 0.0
    np.testing.assert_allclose(posterior.mean, mean, rtol=0, atol=1e-8)
    np.testing.assert_allclose(posterior.cov, cov, rtol=1e-6, atol=1e-9)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.lists(st.floats(-60.0, 60.0), min_size=1, max_size=12), st.floats(1e-5, 1.0), st.floats(0.5, 1.0))
def test_weights_are_a_distribution_and_the_covariance_stays_positive_definite(residuals, density, p_d):
    res = np.array(residuals)[:, None]
    innov, posterior, weights = pda_update(
        PRIOR,
        res,
        JAC,
        NOISE,
        clutter_density=density,
        detection_probability=p_d,
        gate_threshold=GATE,
        gate_probability=0.999,
    )
    assert np.all(weights.echoes >= 0.0) and weights.none > 0.0
    assert weights.none + weights.echoes.sum() == pytest.approx(1.0, rel=1e-12)
    s = float((JAC @ PRIOR.cov @ JAC.T + NOISE)[0, 0])
    outside = res[:, 0] ** 2 / s > GATE
    assert np.all(weights.echoes[outside] == 0.0)  # outside the gate: no part in the update
    if posterior is None:
        assert np.all(outside)
    else:
        assert is_positive_definite(posterior.cov)
        # The nearest echo (in the innovation's metric) has the largest weight.
        assert weights.echoes[int(np.argmin(np.abs(res[:, 0])))] == weights.echoes[weights.best]


def test_two_echoes_widen_the_covariance_beyond_one():
    one = pda_update(
        PRIOR,
        np.array([[0.0]]),
        JAC,
        NOISE,
        clutter_density=0.004,
        detection_probability=0.99,
        gate_threshold=GATE,
        gate_probability=1.0,
    )[1]
    two = pda_update(
        PRIOR,
        np.array([[-4.0], [4.0]]),
        JAC,
        NOISE,
        clutter_density=0.004,
        detection_probability=0.99,
        gate_threshold=GATE,
        gate_probability=1.0,
    )[1]
    assert np.all(np.linalg.eigvalsh(two.cov - one.cov) > -1e-9) and np.trace(two.cov) > np.trace(one.cov)


def test_a_candidate_that_is_no_measurement_has_no_weight():
    weights = pda_update(
        PRIOR,
        np.array([[0.5], [0.0]]),
        JAC,
        NOISE,
        clutter_density=0.004,
        detection_probability=0.99,
        gate_threshold=GATE,
        gate_probability=1.0,
        usable=np.array([True, False]),
    )[2]
    assert weights.echoes[1] == 0.0 and weights.best == 0


def test_bobs_identity_is_confirmed_or_found_lost_at_each_feedback():
    tracker = BobTracker(SYSTEM, TrackerParams())
    x = np.array([350.0, 10.0, 470.0, 10.0])
    cov = np.diag([1.0, 0.25, 1.0, 0.25])
    first = tracker.step(0, UAV, None, None, FeedbackReport(x[[0, 2]], x[[1, 3]], cov))
    assert first.identity_confirmed is None  # no track before the first report
    for n in range(1, 10):
        tracker.step(n, UAV, None)
    near = tracker.predicted.position_xy + [2.0, -1.0]
    assert tracker.step(10, UAV, None, None, FeedbackReport(near, x[[1, 3]], cov)).identity_confirmed
    for n in range(11, 20):
        tracker.step(n, UAV, None)
    far = tracker.predicted.position_xy + [60.0, 0.0]  # the track had followed another echo
    assert tracker.step(20, UAV, None, None, FeedbackReport(far, x[[1, 3]], cov)).identity_confirmed is False
    assert (tracker.counters.identity_confirmed, tracker.counters.identity_lost) == (1, 1)


def run_mse_and_choice(clutter, association, measurement, seeds=(1, 2, 3), slots=150):
    records = [
        run_closed_loop(
            load_scenario(
                None,
                {
                    'run.clutter_echoes': clutter,
                    'run.seed': seed,
                    'run.slots': slots,
                    'tracker.association': association,
                    'tracker.measurement': measurement,
                },
            )
        )
        for seed in seeds
    ]
    return (
        float(np.mean([r.tracking_error_m**2 for r in records])),
        float(np.nanmean([r.bob_echo_chosen for r in records])),
    )


def test_with_known_truth_pda_keeps_to_bobs_echo_where_the_nearest_loses_it():
    """20 clutter echoes a slot; the world says which echo is Bob's. With Doppler, the nearest
    range can be clutter with a wrong Doppler; PDA weighs both and keeps near the clutter-free RMSE."""
    clean, all_bob = run_mse_and_choice(0, 'pda', 'range_doppler')
    assert all_bob == 1.0
    pda, pda_choice = run_mse_and_choice(20, 'pda', 'range_doppler')
    nearest, nearest_choice = run_mse_and_choice(20, 'nearest', 'range_doppler')
    assert pda_choice > 0.98 and nearest_choice < pda_choice
    assert math.sqrt(pda / clean) < 1.15
    assert nearest > 2.0 * pda
