"""The tracker's components one by one at their exact edges: the gate (what counts as a measurement)
and the state (its belief, process noise and what counts as a covariance). Written against the
mutants that survived make mutate (docs/mutation.md); the components are tested together through
the tracker in test_ekf.py, test_association.py and test_doppler.py."""

from __future__ import annotations

import math

import pytest

from isac_common.params import SystemParams
from isac_tracker.gate import (
    MAX_RANGE_RATE_MPS,
    InnovationGate,
    check_range,
    check_range_rate,
    range_bounds_m,
)
from isac_tracker.updater import Innovation

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()


def test_a_range_rate_of_exactly_1000_m_s_is_a_measurement_and_a_hair_more_is_not():
    assert MAX_RANGE_RATE_MPS == 1000.0
    assert check_range_rate(1000.0) is None and check_range_rate(-1000.0) is None
    assert 'beyond 1000 m/s' in check_range_rate(1000.001)
    assert 'not finite' in check_range_rate(math.nan)


def test_the_gate_accepts_an_innovation_exactly_at_its_quantile():
    gate = InnovationGate(0.99)
    assert gate.threshold == pytest.approx(6.6349, abs=1e-4)  # chi-square, 1 dof, 99 %
    gate.threshold = 4.0  # a quantile an innovation can meet exactly: 2^2 / 1
    assert Innovation(residual_m=2.0, variance_m2=1.0).nis == 4.0
    assert gate.accepts(Innovation(residual_m=2.0, variance_m2=1.0))
    assert not gate.accepts(Innovation(residual_m=2.0, variance_m2=0.999))
    assert InnovationGate(0.0).threshold == math.inf  # off


def test_a_range_may_fall_six_sigma_past_either_end_of_the_area():
    low, high = range_bounds_m(SYSTEM, 2.0)
    assert (low, high) == (SYSTEM.altitude_m - 12.0, SYSTEM.max_range_m + 12.0)
    assert check_range(low, SYSTEM, 2.0) is None and check_range(high, SYSTEM, 2.0) is None
    assert 'below the altitude' in check_range(math.nextafter(low, 0.0), SYSTEM, 2.0)
    assert 'beyond the largest range' in check_range(math.nextafter(high, math.inf), SYSTEM, 2.0)


@pytest.mark.parametrize(
    'range_m, reason', [(-0.5, 'negative'), (0.0, 'below the altitude'), (0.5, 'below the altitude')]
)
def test_only_a_range_under_zero_is_called_negative(range_m, reason):
    assert reason in check_range(range_m, SYSTEM, 2.0)


# -- isac_tracker.state, against its survivors ---------------------------------------------------


def test_a_belief_cannot_be_changed_once_made():
    import dataclasses

    import numpy as np

    from isac_tracker.state import Belief

    belief = Belief(np.zeros(4), np.eye(4))
    with pytest.raises(dataclasses.FrozenInstanceError):
        belief.mean = np.ones(4)


def test_the_process_noise_is_the_squares_of_its_four_stds():
    import numpy as np

    from isac_common.params import TrackerParams
    from isac_tracker.state import process_noise

    params = TrackerParams(sigma_x_m=0.5, sigma_vx_mps=0.3, sigma_y_m=0.7, sigma_vy_mps=2.0)
    np.testing.assert_allclose(process_noise(params), np.diag([0.25, 0.09, 0.49, 4.0]), rtol=1e-15)


def test_only_a_finite_symmetric_positive_definite_4x4_is_a_covariance():
    import numpy as np

    from isac_tracker.state import is_positive_definite

    cov = np.diag([4.0, 1.0, 9.0, 0.25])
    cov[0, 2] = cov[2, 0] = 1.5
    assert is_positive_definite(cov)
    assert not is_positive_definite(np.eye(3)) and not is_positive_definite(np.eye(5))
    nan = cov.copy()
    nan[1, 1] = np.nan
    assert not is_positive_definite(nan)
    relative = cov.copy()
    relative[0, 2] *= 1.0 + 1e-6  # a millionth off its mirror: not symmetric (rtol 1e-9)
    assert not is_positive_definite(relative)
    absolute = cov.copy()
    absolute[0, 1] = 1e-3  # its mirror is 0: not symmetric (atol 1e-12)
    assert not is_positive_definite(absolute)
    assert not is_positive_definite(-cov)  # symmetric, not positive definite
    rounding = cov.copy()
    rounding[0, 2] += 1e-14  # a rounding error from its mirror, as a filter's products leave it
    assert is_positive_definite(rounding)


# -- isac_tracker.initiator, against its survivors -----------------------------------------------


def test_a_report_without_a_covariance_starts_from_the_squares_of_the_initial_stds():
    import numpy as np

    from isac_common.params import TrackerParams
    from isac_tracker.initiator import FeedbackInitiator, FeedbackReport

    # 0.4, not 0.5: 0.5^2 = 0.5 / 2 would hide a halved std.
    initiator = FeedbackInitiator(TrackerParams(init_position_std_m=3.0, init_velocity_std_mps=0.4))
    belief = initiator.initiate(FeedbackReport(np.array([10.0, 20.0]), np.array([1.0, -2.0]), None))
    np.testing.assert_array_equal(belief.mean, [10.0, 1.0, 20.0, -2.0])
    np.testing.assert_allclose(belief.cov, np.diag([9.0, 0.16, 9.0, 0.16]), rtol=1e-15)


def test_a_report_is_fixed_once_made_and_one_of_the_wrong_size_is_refused():
    import dataclasses

    import numpy as np

    from isac_tracker.initiator import FeedbackReport, check_feedback

    report = FeedbackReport(np.zeros(2), np.zeros(2), None)
    assert check_feedback(report) is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        report.cov = np.eye(4)
    for position in (np.zeros(1), np.zeros(3)):  # three or five values in all, not four
        assert 'not two finite numbers each' in check_feedback(FeedbackReport(position, np.zeros(2), None))


# -- isac_tracker.association, against its survivors ---------------------------------------------


def _pda_one_dimension(residuals, gate_threshold=4.0, clutter_density=0.01, half_s=0.5):
    """PDA on a range alone where S = H P H^T + R = 2 half_s exactly (1 by default)."""
    import numpy as np

    from isac_tracker.association import pda_update
    from isac_tracker.state import Belief

    prior = Belief(np.zeros(4), np.diag([half_s, 1.0, 0.5, 1.0]))
    jac = np.array([[1.0, 0.0, 0.0, 0.0]])
    return pda_update(
        prior,
        np.array(residuals, dtype=float).reshape(-1, 1),
        jac,
        np.array([[half_s]]),
        clutter_density=clutter_density,
        detection_probability=0.9,
        gate_threshold=gate_threshold,
        gate_probability=0.95,
    )


def test_pda_weighs_a_candidate_by_the_gaussian_density_of_its_innovation_against_clutter():
    import math

    _, posterior, weights = _pda_one_dimension([1.0])
    density = math.exp(-0.5) / math.sqrt(2.0 * math.pi)  # N(1; 0, 1)
    ratio = 0.9 * density / 0.01
    miss = 1.0 - 0.9 * 0.95
    assert weights.echoes[0] == pytest.approx(ratio / (miss + ratio), rel=1e-12)
    assert weights.none == pytest.approx(miss / (miss + ratio), rel=1e-12)
    assert posterior is not None and weights.best == 0
    # With S = 3 the density's normalisation, sqrt(2 pi S), counts too.
    _, _, weights = _pda_one_dimension([1.0], gate_threshold=9.0, half_s=1.5)
    ratio = 0.9 * math.exp(-0.5 / 3.0) / math.sqrt(2.0 * math.pi * 3.0) / 0.01
    assert weights.echoes[0] == pytest.approx(ratio / (miss + ratio), rel=1e-12)


def test_a_candidate_exactly_at_the_gate_is_inside_it_and_none_inside_means_no_best():
    _, posterior, weights = _pda_one_dimension([2.0])  # d2 = 4 = the threshold, exactly
    assert posterior is not None and weights.echoes[0] > 0.0
    _, posterior, weights = _pda_one_dimension([2.5, -3.0])
    assert posterior is None and weights.best is None


def test_pda_on_range_and_range_rate_normalises_by_the_two_dimensional_gaussian():
    """With range and Doppler (m = 2) the density of an innovation is N(v; 0, S) in two dimensions:
    its normalisation is sqrt((2 pi)^2 det S), which in one dimension equals 2 pi S, 2 pi / 1 and
    (2 pi)^1 alike (the 1-d test cannot tell them apart)."""
    import numpy as np
    from scipy.stats import multivariate_normal

    from isac_tracker.association import pda_update
    from isac_tracker.state import Belief

    prior = Belief(np.zeros(4), np.diag([1.0, 2.0, 0.5, 0.7]))
    jac = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    noise = np.diag([2.0, 1.5])
    s = jac @ prior.cov @ jac.T + noise  # diag(3, 2)
    residuals = np.array([[1.0, -0.5], [-2.0, 1.0]])
    _, posterior, weights = pda_update(
        prior,
        residuals,
        jac,
        noise,
        clutter_density=0.01,
        detection_probability=0.9,
        gate_threshold=9.21,
        gate_probability=0.99,
    )
    ratio = 0.9 * multivariate_normal(np.zeros(2), s).pdf(residuals) / 0.01
    miss = 1.0 - 0.9 * 0.99
    assert weights.echoes == pytest.approx(ratio / (miss + ratio.sum()), rel=1e-12)
    assert weights.none == pytest.approx(miss / (miss + ratio.sum()), rel=1e-12)
    assert posterior is not None and weights.best == 0


def test_pda_weights_are_frozen_and_its_figures_are_passed_by_name():
    """A slot's association cannot be changed after the fact, and the four figures of the
    clutter and the detector (all floats) cannot be swapped by their position in a call."""
    import dataclasses

    import numpy as np

    from isac_tracker.association import pda_update
    from isac_tracker.state import Belief

    _, _, weights = _pda_one_dimension([1.0])
    with pytest.raises(dataclasses.FrozenInstanceError):
        weights.none = 0.0
    prior = Belief(np.zeros(4), np.eye(4))
    jac = np.array([[1.0, 0.0, 0.0, 0.0]])
    with pytest.raises(TypeError):
        pda_update(prior, np.array([[1.0]]), jac, np.array([[1.0]]), 0.01, 0.9, 4.0, 0.95)


# Against the updater's mutants that survived the run of 2026-12-18 (docs/mutation.md).


def test_an_innovation_is_frozen_and_the_updater_hands_it_out_whole():
    import dataclasses

    import numpy as np

    from isac_tracker.state import Belief
    from isac_tracker.updater import RangeUpdater

    innov = Innovation(3.0, 4.0)
    assert innov.nis == 2.25
    with pytest.raises(dataclasses.FrozenInstanceError):
        innov.residual_m = 0.0  # type: ignore[misc]
    updater = RangeUpdater(50.0)
    prior = Belief(np.array([100.0, 1.0, 200.0, -1.0]), np.diag([4.0, 1.0, 9.0, 1.0]))
    got = updater.innovation(prior, 300.0, np.array([0.0, 0.0]), 2.0)
    d = math.sqrt(50.0**2 + 100.0**2 + 200.0**2)
    hx, hy = 100.0 / d, 200.0 / d
    assert isinstance(got, Innovation)
    assert got.residual_m == pytest.approx(300.0 - d) and got.variance_m2 == pytest.approx(4 * hx**2 + 9 * hy**2 + 2.0)


def test_a_joint_innovation_reports_its_range_part_and_its_nis_in_one_and_two_dimensions():
    import numpy as np

    from isac_tracker.updater import JointInnovation

    import dataclasses

    joint = JointInnovation(np.array([3.0, -2.0]), np.array([[4.0, 1.0], [1.0, 9.0]]))
    with pytest.raises(dataclasses.FrozenInstanceError):
        joint.cov = np.eye(2)  # type: ignore[misc]
    assert (joint.residual_m, joint.variance_m2) == (3.0, 4.0)
    r, s = joint.residual, joint.cov
    assert joint.nis == pytest.approx(float(r @ np.linalg.solve(s, r)))
    one = JointInnovation(np.array([3.0]), np.array([[4.0]]))  # PDA on ranges alone
    assert (one.residual_m, one.variance_m2, one.nis) == (3.0, 4.0, 2.25)


def test_the_gate_threshold_is_chi_squares_quantile_at_each_dimension():
    """2 gammaincinv(dof / 2, p): the range gate (1 dof) and the range and range-rate gate (2 dof);
    at 2 dof, 0.5 / dof would be 0.25, not 1 (a survivor of the gate's run of 2026-12-18)."""
    from scipy.stats import chi2

    from isac_tracker.gate import InnovationGate

    for dof in (1, 2):
        for p in (0.9, 0.99, 0.999):
            assert InnovationGate(p, dof).threshold == pytest.approx(float(chi2.ppf(p, df=dof)), rel=1e-12)
    assert InnovationGate(0.99, 2).threshold == pytest.approx(9.2103404, rel=1e-7)


# Against the tracker's (ekf.py) mutants that survived the run of 2026-12-21 (docs/mutation.md).


def _report(x: float, y: float, position_var: float):
    import numpy as np

    from isac_tracker.initiator import FeedbackReport

    return FeedbackReport(np.array([x, y]), np.zeros(2), np.diag([position_var, 1.0, position_var, 1.0]))


def test_each_feedback_restarts_the_track_once_and_bobs_identity_is_checked_against_both_uncertainties():
    """Bob's report is checked against the track's prediction with the two covariances added
    (P + R), at the 99.9 % quantile of two degrees of freedom (13.8): a miss of 40 m with
    P = R' = 100 and R = 50 has NIS 1600 / 150 = 10.7 (confirmed; with P - R it would be 32), one of
    47.4 m has NIS 15 (lost; inside the 3-dof quantile, 16.3)."""
    import numpy as np

    from isac_common.params import TrackerParams
    from isac_tracker.ekf import BobTracker
    from isac_tracker.state import Belief

    tracker = BobTracker(SYSTEM, TrackerParams())
    assert tracker.step(0, None, None, feedback=_report(300.0, 400.0, 1.0)).restarted
    assert tracker.counters.restarts == 1
    assert not tracker.step(1, None, None).restarted  # a slot without feedback goes on with the track
    checks = ((10, 40.0, True), (20, 30.0, True), (30, math.sqrt(15.0 * 150.0), False))
    for slot, miss_m, confirmed in checks:
        tracker.predicted = Belief(np.array([300.0, 0.0, 400.0, 0.0]), np.diag([100.0, 1.0, 100.0, 1.0]))
        outcome = tracker.step(slot, None, None, feedback=_report(300.0 + miss_m, 400.0, 50.0))
        assert outcome.identity_confirmed is confirmed, (slot, miss_m)
    counters = tracker.counters
    assert (counters.restarts, counters.identity_confirmed, counters.identity_lost) == (4, 2, 1)
    assert counters.slots == 5  # each slot run with a track


def test_the_trackers_gates_have_the_degrees_of_freedom_of_what_they_gate():
    from scipy.stats import chi2

    from isac_common.params import TrackerParams
    from isac_tracker.ekf import BobTracker
    from isac_tracker.gate import IDENTITY_PROBABILITY

    tracker = BobTracker(SYSTEM, TrackerParams(gate_probability=0.99))
    assert tracker.gate.threshold == pytest.approx(chi2.ppf(0.99, 1), rel=1e-12)  # a range
    assert tracker.joint_gate.threshold == pytest.approx(chi2.ppf(0.99, 2), rel=1e-12)  # range and range rate
    assert tracker.identity_gate.threshold == pytest.approx(chi2.ppf(IDENTITY_PROBABILITY, 2), rel=1e-12)  # x, y


def _doppler_tracker(**params):
    """A range_doppler tracker with a track from slot 0 and the UAV's velocity known from slot 1."""
    import numpy as np

    from isac_common.params import TrackerParams
    from isac_tracker.ekf import BobTracker

    tracker = BobTracker(SYSTEM, TrackerParams(measurement='range_doppler', **params))
    uav0 = np.array([400.0, 420.0])
    tracker.step(0, uav0, None, feedback=_report(350.0, 470.0, 9.0))
    return tracker, uav0 + np.array([1.0, 0.0])


def _range(uav, bob_xy) -> float:
    return math.sqrt((uav[0] - bob_xy[0]) ** 2 + (uav[1] - bob_xy[1]) ** 2 + SYSTEM.altitude_m**2)


def test_a_gated_range_and_range_rate_is_named_with_the_joint_gates_threshold():
    tracker, uav = _doppler_tracker(gate_probability=0.99)
    far = _range(uav, (350.0, 470.0)) + 60.0  # a valid range, far outside the gate
    outcome = tracker.step(1, uav, far, range_rate_mps=0.0)
    assert not outcome.range_used and tracker.counters.gated == 1
    assert outcome.innovation.residual.shape == (2,)
    assert f'> {tracker.joint_gate.threshold:.1f}' in outcome.rejected_reason, outcome.rejected_reason
    assert f'{tracker.gate.threshold:.1f}' not in outcome.rejected_reason


def test_pda_takes_the_range_rates_only_when_every_candidates_is_possible():
    """One candidate's range rate of 5000 m/s (no echo moves so fast): the PDA then weighs the
    candidates on their ranges alone (a 1-d innovation), as the docstring says."""
    import numpy as np

    tracker, uav = _doppler_tracker(association='pda')
    near = _range(uav, (350.0, 470.0))
    outcome = tracker.step(1, uav, near, range_rate_mps=0.0, candidates=np.array([[near, 0.0], [near + 3.0, 5000.0]]))
    assert outcome.innovation.residual.shape == (1,)
    tracker, uav = _doppler_tracker(association='pda')
    outcome = tracker.step(1, uav, near, range_rate_mps=0.0, candidates=np.array([[near, 0.0], [near + 3.0, 1.0]]))
    assert outcome.innovation.residual.shape == (2,)
    # Its second row a range rate's residual (a few m/s here), not a range's (hundreds of metres).
    assert abs(outcome.innovation.residual[1]) < 10.0 and outcome.range_used, outcome.innovation


def test_pda_counts_the_missed_detection_with_the_gates_probability_or_one_without_a_gate():
    """beta_0 / beta_1 is (1 - P_D P_G) / ratio: with the same candidate inside both gates, the
    odds with P_G = 0.99 over those without a gate (P_G = 0: every echo in, P_G taken as 1) are
    (1 - 0.99 P_D) / (1 - P_D)."""
    import numpy as np

    from isac_common.params import TrackerParams
    from isac_tracker.ekf import BobTracker

    odds = {}
    for gate_probability in (0.99, 0.0):
        params = TrackerParams(association='pda', gate_probability=gate_probability, detection_probability=0.9)
        tracker = BobTracker(SYSTEM, params)
        uav = np.array([400.0, 420.0])
        measured = _range(uav, (350.0, 470.0)) + 1.0
        outcome = tracker.step(
            0, uav, measured, feedback=_report(350.0, 470.0, 9.0), candidates=np.array([[measured, 0.0]])
        )
        odds[gate_probability] = outcome.association.none / outcome.association.echoes[0]
    assert odds[0.99] / odds[0.0] == pytest.approx((1.0 - 0.9 * 0.99) / (1.0 - 0.9), rel=1e-9)


def test_pda_drops_and_counts_each_candidate_whose_range_cannot_be_bobs_but_the_first():
    """Row 0 is the range the slot's Range carried, already checked (and counted when bad); of the
    others each impossible range (beyond the area) is one bad_range, and it gets no weight."""
    import numpy as np

    tracker, uav = _doppler_tracker(association='pda')
    near = _range(uav, (350.0, 470.0))
    candidates = np.array([[near, 0.0], [5000.0, 0.0], [near + 2.0, 0.0], [9000.0, 0.0]])
    outcome = tracker.step(1, uav, near, range_rate_mps=0.0, candidates=candidates)
    assert tracker.counters.bad_range == 2
    assert outcome.association.echoes[1] == 0.0 and outcome.association.echoes[3] == 0.0
    assert outcome.association.echoes[0] > 0.0 and outcome.range_used


def test_a_range_without_its_variance_takes_sigma_d_squared():
    """A Range of variance 0 (or none) is taken with sigma_d^2: the same slot as one that carries
    9 m^2 when sigma_d = 3 m (at the default 2 m, sigma ** 2 and sigma + 2 agree)."""
    import numpy as np

    from isac_common.params import TrackerParams
    from isac_tracker.ekf import BobTracker

    outcomes = []
    for variance in (None, 0.0, 9.0, 5.0):
        tracker = BobTracker(SYSTEM, TrackerParams(sigma_range_m=3.0))
        uav = np.array([400.0, 420.0])
        measured = _range(uav, (350.0, 470.0)) + 2.0
        outcomes.append(tracker.step(0, uav, measured, variance, feedback=_report(350.0, 470.0, 9.0)))
    none, zero, nine, five = (o.innovation.variance_m2 for o in outcomes)
    assert none == zero == nine != five
    assert np.array_equal(outcomes[0].filtered.mean, outcomes[2].filtered.mean)


def test_pda_with_one_certain_echo_and_no_gate_is_the_kalman_update_of_its_range():
    """P_D = 1 with the gate off leaves no weight to "none of them": PDA's update with its one
    candidate is the nearest-echo tracker's, to round-off (the range's Jacobian has no velocity
    terms)."""
    import numpy as np

    from isac_common.params import TrackerParams
    from isac_tracker.ekf import BobTracker

    filtered = {}
    for association in ('nearest', 'pda'):
        tracker = BobTracker(SYSTEM, TrackerParams(association=association, detection_probability=1.0))
        uav = np.array([400.0, 420.0])
        tracker.step(0, uav, None, feedback=_report(350.0, 470.0, 9.0))
        measured = _range(uav, (352.0, 468.0))
        outcome = tracker.step(1, uav, measured, candidates=np.array([[measured, 0.0]]))
        assert outcome.range_used
        filtered[association] = outcome.filtered
    assert filtered['pda'].mean == pytest.approx(filtered['nearest'].mean, rel=1e-12, abs=1e-9)
    assert filtered['pda'].cov == pytest.approx(filtered['nearest'].cov, rel=1e-9, abs=1e-12)


def test_pda_clutter_on_range_and_range_rate_is_per_metre_and_per_metre_a_second():
    """Clutter spread uniformly over a range-rate interval twice as wide is half as dense there:
    the odds of "none of them" against an echo halve."""
    import numpy as np

    odds = {}
    for width in (10.0, 20.0):
        tracker, uav = _doppler_tracker(association='pda', clutter_range_rate_width_mps=width)
        near = _range(uav, (350.0, 470.0))
        outcome = tracker.step(1, uav, near, range_rate_mps=0.0, candidates=np.array([[near, 0.0]]))
        assert outcome.innovation.residual.shape == (2,)
        odds[width] = outcome.association.none / outcome.association.echoes[0]
    assert odds[20.0] / odds[10.0] == pytest.approx(0.5, rel=1e-9)


def test_a_pda_slot_with_every_candidate_outside_the_gate_says_how_many_and_counts_once():
    import numpy as np

    tracker, uav = _doppler_tracker(association='pda', gate_probability=0.99)
    near = _range(uav, (350.0, 470.0))
    candidates = np.array([[near + 80.0, 0.0], [near + 120.0, 0.0]])
    outcome = tracker.step(1, uav, near + 80.0, range_rate_mps=0.0, candidates=candidates)
    assert not outcome.range_used and outcome.filtered is not None
    assert outcome.rejected_reason == 'none of the 2 candidate echoes is inside the PDA gate'
    assert tracker.counters.gated == 1 and tracker.counters.predict_only == 2  # slot 0 had no range


def test_the_uavs_velocity_comes_only_from_the_pose_of_the_slot_just_before():
    import numpy as np

    from isac_tracker.ekf import PoseVelocity

    poses = PoseVelocity(0.1)
    assert poses.update(4, np.array([0.0, 0.0])) is None  # no pose before
    assert poses.update(5, np.array([1.0, 2.0])) == pytest.approx(np.array([10.0, 20.0]))
    assert poses.update(5, np.array([2.0, 2.0])) is None  # the same slot again: no time between
    assert poses.update(4, np.array([2.0, 3.0])) is None  # an older slot
    assert poses.update(7, np.array([3.0, 3.0])) is None  # a gap: slot 6 is missing
    assert poses.update(8, None) is None
    assert poses.update(9, np.array([3.0, 3.0])) is None  # the slot before had no pose
