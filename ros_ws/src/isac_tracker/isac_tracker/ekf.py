"""EKF tracking and one-slot prediction of Bob from echo ranges: the paper's eqs. (18)-(25).

:class:`BobTracker` runs one slot with components that each have one job and a module of their
own, as Stone Soup splits a tracker: the state and its belief (``state.py``), the
:class:`~isac_tracker.predictor.Predictor` (eqs. (22), (24)), the updaters on the range (eqs. (23),
(25)-(27) in the Joseph form) and on range and range rate (``updater.py``), the NIS gate and the
physical bounds of a measurement (``gate.py``), PDA over a slot's candidate echoes
(``association.py``), and the :class:`~isac_tracker.initiator.FeedbackInitiator` (the uplink report
that restarts each tracking period, Section V). Pure numpy: no rclpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from isac_common import model
from isac_common.params import SystemParams, TrackerParams

from .association import PdaWeights, pda_update
from .gate import IDENTITY_PROBABILITY, InnovationGate, check_range, check_range_rate
from .initiator import FeedbackInitiator, FeedbackReport
from .predictor import Predictor, predict_matrix_form
from .state import Belief
from .updater import (
    Innovation,
    JointInnovation,
    RangeDopplerUpdater,
    RangeUpdater,
    range_rate_variance_m2ps2,
    update_matrix_form,
)


class PoseVelocity:
    """The UAV's velocity from its poses: (q[n] - q[n-1]) / dt, what the flight controller flew
    over the last slot."""

    def __init__(self, slot_s: float) -> None:
        self.slot_s = slot_s
        self._last: tuple[int, np.ndarray] | None = None

    def update(self, slot: int, uav_xy) -> np.ndarray | None:
        """Records q[n]; returns the velocity, or None without the pose of the slot before."""
        last, self._last = self._last, (slot, np.asarray(uav_xy, dtype=float)) if uav_xy is not None else None
        if last is None or self._last is None or last[0] != slot - 1:
            return None
        return (self._last[1] - last[1]) / self.slot_s


@dataclass
class SlotOutcome:
    """What one slot of tracking produced."""

    slot: int
    filtered: Belief
    predicted: Belief  # x[n+1 | n]
    range_used: bool
    restarted: bool
    innovation: Innovation | None = None
    rejected_reason: str | None = None
    association: PdaWeights | None = None  # association: pda
    identity_confirmed: bool | None = None  # at a feedback slot with a track before it


@dataclass
class TrackerCounters:
    slots: int = 0
    updates: int = 0
    predict_only: int = 0
    gated: int = 0
    restarts: int = 0
    bad_range: int = 0
    no_detection: int = 0
    # range_doppler only: a Doppler that came but was no measurement (NaN, missing, impossible),
    # and the updates made with the range alone (no usable Doppler, or no UAV velocity yet).
    bad_doppler: int = 0
    range_only_updates: int = 0
    # Bob's identity at each feedback slot: his report inside the track's prediction (confirmed), or
    # not (lost: the track had followed another echo, and the report restarts it on Bob).
    identity_confirmed: int = 0
    identity_lost: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


@dataclass
class BobTracker:
    """One slot of Algorithm 1's tracking half: restart on feedback, update with the range, predict.

    ``step`` takes slot n's inputs and returns x[n] and x[n+1|n]. Same inputs, same outputs,
    bit for bit: there is no hidden randomness or clock here.
    """

    system: SystemParams
    params: TrackerParams
    counters: TrackerCounters = field(default_factory=TrackerCounters)
    predicted: Belief | None = None  # x[n | n-1] for the next slot to come

    def __post_init__(self) -> None:
        self.predictor = Predictor(self.system.slot_s, self.params)
        self.updater = RangeUpdater(self.system.altitude_m)
        self.joint_updater = RangeDopplerUpdater(self.system.altitude_m)
        self.gate = InnovationGate(self.params.gate_probability)
        self.joint_gate = InnovationGate(self.params.gate_probability, dof=2)
        self.initiator = FeedbackInitiator(self.params)
        self.uses_doppler = self.params.measurement == 'range_doppler'
        self.uses_pda = self.params.association == 'pda'
        self.identity_gate = InnovationGate(IDENTITY_PROBABILITY, dof=2)
        self.range_rate_variance = range_rate_variance_m2ps2(self.params.sigma_doppler_hz, self.system.carrier_hz)
        self.pose_velocity = PoseVelocity(self.system.slot_s)

    @property
    def has_track(self) -> bool:
        return self.predicted is not None

    def is_feedback_slot(self, slot: int) -> bool:
        return slot % self.params.tracking_period_slots == 0

    def step(
        self,
        slot: int,
        uav_xy: np.ndarray | None,
        range_m: float | None,
        range_variance_m2: float | None = None,
        feedback: FeedbackReport | None = None,
        range_rate_mps: float | None = None,
        candidates: np.ndarray | None = None,
    ) -> SlotOutcome | None:
        """Run slot n. Returns None while there is no track yet (before the first feedback).
        ``range_rate_mps`` (from the echo's Doppler) is used with ``measurement: range_doppler``;
        ``candidates`` (K, 2), [range, range rate] of every echo in sensing's gate, nearest first
        (so that row 0 is ``range_m``'s), with ``association: pda``."""
        uav_velocity = self.pose_velocity.update(slot, uav_xy) if self.uses_doppler else None
        restarted, identity = False, None
        if feedback is not None:
            if self.predicted is not None:
                identity = self._confirm_identity(self.predicted, feedback)
            prior = self.initiator.initiate(feedback)
            restarted = True
            self.counters.restarts += 1
        elif self.predicted is not None:
            prior = self.predicted
        else:
            return None
        self.counters.slots += 1
        variance = range_variance_m2 if range_variance_m2 else self.params.sigma_range_m**2
        filtered, innov, reason, association = prior, None, None, None
        if range_m is None or uav_xy is None:
            reason = 'no range' if range_m is None else 'no UAV pose for the range'
        elif range_m == math.inf:
            # REP 117: +inf is the sensor's "no return"; the front end found no echo of Bob's.
            reason = 'no detection'
            self.counters.no_detection += 1
        else:
            reason = check_range(range_m, self.system, math.sqrt(variance))
            if reason is not None:
                self.counters.bad_range += 1
            else:
                rate = self._usable_range_rate(range_rate_mps, uav_velocity) if self.uses_doppler else None
                if self.uses_pda and candidates is not None and len(candidates):
                    innov, posterior, association = self._update_pda(
                        prior,
                        np.asarray(candidates, dtype=float),
                        uav_xy,
                        uav_velocity if rate is not None else None,
                        variance,
                    )
                elif rate is None:
                    innov, posterior = self._update(prior, range_m, uav_xy, variance)
                else:
                    innov, posterior = self._update_joint(
                        prior,
                        np.array([range_m, rate]),
                        uav_xy,
                        uav_velocity,
                        np.diag([variance, self.range_rate_variance]),
                    )
                if posterior is not None:
                    filtered = posterior
                    self.counters.updates += 1
                elif association is not None:
                    reason = f'none of the {0 if candidates is None else len(candidates)} candidate echoes is inside the PDA gate'
                    self.counters.gated += 1
                else:
                    gate = self.joint_gate if isinstance(innov, JointInnovation) else self.gate
                    reason = f'innovation {innov.residual_m:.2f} m has NIS {innov.nis:.1f} > {gate.threshold:.1f}'
                    self.counters.gated += 1
        if filtered is prior:
            self.counters.predict_only += 1
        self.predicted = self._predict(filtered)
        return SlotOutcome(
            slot, filtered, self.predicted, filtered is not prior, restarted, innov, reason, association, identity
        )

    def _confirm_identity(self, predicted: Belief, report: FeedbackReport) -> bool:
        """Bob's report against the track's prediction for this slot (the paper's check of his
        identity at each feedback): the track was on Bob if the report lies inside the
        prediction's 99.9 % region (the two uncertainties added)."""
        pos = list(model.POSITION_INDICES)
        report_cov = (
            np.asarray(report.cov, dtype=float)[np.ix_(pos, pos)]
            if report.cov is not None
            else self.initiator.default_cov[np.ix_(pos, pos)]
        )
        miss = np.asarray(report.position_xy, dtype=float) - predicted.position_xy
        confirmed = self.identity_gate.accepts(JointInnovation(miss, predicted.cov[np.ix_(pos, pos)] + report_cov))
        if confirmed:
            self.counters.identity_confirmed += 1
        else:
            self.counters.identity_lost += 1
        return confirmed

    def _update_pda(self, prior: Belief, candidates: np.ndarray, uav_xy, uav_velocity, variance: float):
        """PDA over the candidates: on range and range rate when every candidate has a usable one
        (``uav_velocity`` not None), else on their ranges alone. Candidates whose range cannot be
        Bob's are dropped first (counted)."""
        sigma = math.sqrt(variance)
        usable = np.array([check_range(float(r), self.system, sigma) is None for r in candidates[:, 0]])
        self.counters.bad_range += int(np.count_nonzero(~usable[1:]))  # row 0 was checked as range_m
        rates_ok = uav_velocity is not None and all(check_range_rate(float(v)) is None for v in candidates[usable, 1])
        measured = candidates[:, :2] if rates_ok else candidates[:, :1]
        if rates_ok:
            predicted, jac = self.joint_updater._linearise(prior.mean, uav_xy, uav_velocity)
            noise = np.diag([variance, self.range_rate_variance])
            density = self.params.clutter_density_per_m / self.params.clutter_range_rate_width_mps
            gate = self.joint_gate
        else:
            predicted_range, hx, hy = self.updater._linearise(prior, uav_xy)
            predicted, jac = [predicted_range], np.array([[hx, 0.0, hy, 0.0]])
            noise, density, gate = np.array([[variance]]), self.params.clutter_density_per_m, self.gate
        residuals = measured - np.asarray(predicted)
        residuals[~usable] = 0.0  # masked out below; kept finite for the arithmetic
        gate_probability = self.params.gate_probability if self.params.gate_probability > 0 else 1.0
        return pda_update(
            prior,
            residuals,
            jac,
            noise,
            clutter_density=density,
            detection_probability=self.params.detection_probability,
            gate_threshold=gate.threshold,
            gate_probability=gate_probability,
            usable=usable,
        )

    def _usable_range_rate(self, range_rate_mps: float | None, uav_velocity) -> float | None:
        """The range rate if the slot's update can use it; else None, counted."""
        if range_rate_mps is not None and check_range_rate(range_rate_mps) is not None:
            self.counters.bad_doppler += 1
            range_rate_mps = None
        if range_rate_mps is None or uav_velocity is None:
            self.counters.range_only_updates += 1
            return None
        return range_rate_mps

    def _update_joint(
        self, prior: Belief, measured: np.ndarray, uav_xy, uav_velocity, noise_cov: np.ndarray
    ) -> tuple[JointInnovation, Belief | None]:
        innov, jac = self.joint_updater.innovation(prior, measured, uav_xy, uav_velocity, noise_cov)
        if not self.joint_gate.accepts(innov):
            return innov, None
        return innov, self.joint_updater.update_with(prior, innov, jac, noise_cov)

    def _update(self, prior: Belief, range_m: float, uav_xy, variance: float) -> tuple[Innovation, Belief | None]:
        """The innovation, and the posterior if the gate lets the range in (else None)."""
        innov, p, u, hx, hy = self.updater._innovation(prior, range_m, uav_xy, variance)
        if not self.gate.accepts(innov):
            return innov, None
        return innov, self.updater.update_with(prior, innov, p, u, hx, hy, variance)

    def _predict(self, belief: Belief) -> Belief:
        return self.predictor.predict(belief)


class MatrixFormTracker(BobTracker):
    """BobTracker with the EKF written as numpy matrix products, as it was before the float path:
    the reference that tests and bench/tracker.py hold BobTracker to."""

    def _update(self, prior, range_m, uav_xy, variance):
        jac = model.measurement_jacobian(prior.mean, uav_xy, self.system.altitude_m)
        predicted = float(model.measurement_range_m(prior.mean, uav_xy, self.system.altitude_m))
        innov = Innovation(range_m - predicted, float(jac @ prior.cov @ jac) + variance)
        if not self.gate.accepts(innov):
            return innov, None
        return innov, update_matrix_form(self.updater, prior, range_m, uav_xy, variance)

    def _predict(self, belief):
        return predict_matrix_form(self.predictor, belief)
