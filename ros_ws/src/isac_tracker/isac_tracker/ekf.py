"""EKF tracking and one-slot prediction of Bob from echo ranges: the paper's eqs. (18)-(25).

Components with one job each (in the spirit of Stone Soup): :class:`Predictor` (eqs. (22), (24)),
:class:`RangeUpdater` (eqs. (23), (25)-(27) with the Joseph form), :class:`RangeDopplerUpdater`
(range and range rate together, ``tracker.measurement: range_doppler``), :class:`InnovationGate`,
:class:`FeedbackInitiator` (the uplink report that restarts each tracking period, Section V), and
:class:`BobTracker`, which runs one slot with them. Pure numpy: no rclpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import chi2

from isac_common import model
from isac_common.params import SystemParams, TrackerParams

STATE_DIM = 4
_IDENTITY = np.eye(STATE_DIM)


@dataclass(frozen=True)
class Belief:
    """A Gaussian over x = [x_b, v_x, y_b, v_y]: mean and covariance (the paper's x-hat and P)."""

    mean: np.ndarray
    cov: np.ndarray

    @property
    def position_xy(self) -> np.ndarray:
        return model.state_position_xy(self.mean)

    @property
    def velocity_xy(self) -> np.ndarray:
        return model.state_velocity_xy(self.mean)


def transition_matrix(slot_s: float) -> np.ndarray:
    """Phi[n|n-1] of eq. (19): constant velocity over one slot."""
    phi = np.eye(STATE_DIM)
    phi[model.IX, model.IVX] = slot_s
    phi[model.IY, model.IVY] = slot_s
    return phi


def process_noise(params: TrackerParams) -> np.ndarray:
    """Q_w = diag(sigma_x^2, sigma_vx^2, sigma_y^2, sigma_vy^2) of eq. (20)."""
    return np.diag([params.sigma_x_m**2, params.sigma_vx_mps**2, params.sigma_y_m**2, params.sigma_vy_mps**2])


def _symmetric(matrix: np.ndarray) -> np.ndarray:
    return 0.5 * (matrix + matrix.T)


def is_positive_definite(cov: np.ndarray) -> bool:
    if cov.shape != (STATE_DIM, STATE_DIM) or not np.all(np.isfinite(cov)):
        return False
    if not np.allclose(cov, cov.T, rtol=1e-9, atol=1e-12):
        return False
    try:
        np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        return False
    return True


class Predictor:
    """x[n|n-1] = Phi x[n-1] (22) and P[n|n-1] = Phi P[n-1] Phi^T + Q (24).

    Written out on plain floats for the constant-velocity Phi: a 4x4 product in numpy is a few
    microseconds of call overhead for a few dozen flops. :func:`predict_matrix_form` is the same
    step as matrix products, the reference the tests hold this one to (within 1e-12)."""

    def __init__(self, slot_s: float, params: TrackerParams) -> None:
        self.phi = transition_matrix(slot_s)
        self.q = process_noise(params)
        self.slot_s = float(slot_s)
        self._q_diag = [float(v) for v in np.diag(self.q)]

    def predict(self, belief: Belief) -> Belief:
        d = self.slot_s
        q0, q1, q2, q3 = self._q_diag
        x, vx, y, vy = belief.mean.tolist()
        (p00, p01, p02, p03), (_, p11, p12, p13), (_, _, p22, p23), (_, _, _, p33) = belief.cov.tolist()
        # Phi P Phi^T on the upper triangle (P is symmetric), in the order of the matrix products
        # (Phi P) Phi^T; the lower triangle mirrors it, so the result is exactly symmetric.
        t01, t03, t23 = p01 + d * p11, p03 + d * p13, p23 + d * p33
        n00 = (p00 + d * p01) + d * t01 + q0
        n02 = (p02 + d * p12) + d * t03
        n12 = p12 + d * p13
        n22 = (p22 + d * p23) + d * t23 + q2
        n11, n33 = p11 + q1, p33 + q3
        cov = _matrix(n00, t01, n02, t03, t01, n11, n12, p13, n02, n12, n22, t23, t03, p13, t23, n33)
        return Belief(np.array([x + d * vx, vx, y + d * vy, vy]), cov)


def _matrix(*row_major: float) -> np.ndarray:
    """A 4x4 array from its 16 entries: half the time of np.array on nested lists."""
    return np.array(row_major).reshape(STATE_DIM, STATE_DIM)


def predict_matrix_form(predictor: Predictor, belief: Belief) -> Belief:
    """Predictor.predict as the matrix products of eqs. (22), (24) (the reference for the tests)."""
    return Belief(predictor.phi @ belief.mean, _symmetric(predictor.phi @ belief.cov @ predictor.phi.T + predictor.q))


@dataclass(frozen=True)
class Innovation:
    """What a range update saw: residual d-hat - h(x), its variance S and NIS = residual^2 / S."""

    residual_m: float
    variance_m2: float

    @property
    def nis(self) -> float:
        return self.residual_m**2 / self.variance_m2


class RangeUpdater:
    """The update with one range d-hat[n] taken from the UAV at q[n]: eqs. (23), (25)-(27).

    On plain floats, like Predictor; :func:`update_matrix_form` is the reference in matrix form."""

    def __init__(self, altitude_m: float) -> None:
        self.altitude_m = altitude_m
        self._h2 = float(altitude_m) ** 2

    def _linearise(self, prior: Belief, uav_xy) -> tuple[float, float, float]:
        """h(x[n|n-1]) and the two non-zero entries of H[n] = [dx/d, 0, dy/d, 0]."""
        dx = float(prior.mean[model.IX]) - float(uav_xy[0])
        dy = float(prior.mean[model.IY]) - float(uav_xy[1])
        predicted = math.sqrt(self._h2 + dx * dx + dy * dy)
        return predicted, dx / predicted, dy / predicted

    def innovation(self, prior: Belief, range_m: float, uav_xy: np.ndarray, variance_m2: float) -> Innovation:
        return self._innovation(prior, range_m, uav_xy, variance_m2)[0]

    def _innovation(self, prior, range_m, uav_xy, variance_m2) -> tuple[Innovation, list, list, float, float]:
        predicted, hx, hy = self._linearise(prior, uav_xy)
        p = prior.cov.tolist()
        u = [row[0] * hx + row[2] * hy for row in p]  # P H^T (H has entries at IX = 0 and IY = 2)
        variance = hx * u[0] + hy * u[2] + variance_m2  # S = H P H^T + R
        return Innovation(range_m - predicted, variance), p, u, hx, hy

    def update(self, prior: Belief, range_m: float, uav_xy: np.ndarray, variance_m2: float) -> Belief:
        innov, p, u, hx, hy = self._innovation(prior, range_m, uav_xy, variance_m2)
        return self.update_with(prior, innov, p, u, hx, hy, variance_m2)

    def update_with(
        self, prior: Belief, innov: Innovation, p: list, u: list, hx: float, hy: float, variance_m2: float
    ) -> Belief:
        """The update from the pieces _innovation computed (BobTracker gates on the innovation first)."""
        s_inv = 1.0 / innov.variance_m2
        k0, k1, k2, k3 = [ui * s_inv for ui in u]  # K[n], eq. (25): a scalar S, no inverse
        x, vx, y, vy = prior.mean.tolist()
        res = innov.residual_m
        mean = np.array([x + k0 * res, vx + k1 * res, y + k2 * res, vy + k3 * res])
        # Joseph form (I - KH) P (I - KH)^T + K R K^T instead of the paper's (I - KH) P of eq. (27):
        # the same value in exact arithmetic, but a sum of two positive semi-definite terms, so P
        # stays symmetric positive definite over thousands of slots in floating point. With
        # B = I - K H: B P = P - K (H P), then (B P) B^T = B P - ((B P) H^T) K^T; entry by entry, the
        # two triangles averaged as _symmetric does.
        u0, u1, u2, u3 = u
        (p00, p01, p02, p03), (p10, p11, p12, p13), (p20, p21, p22, p23), (p30, p31, p32, p33) = p
        r = variance_m2
        # C = B P - v K^T + R K K^T with v = (B P) H^T: C_ij = (B P)_ij + w_i K_j, w = R K - v.
        w0 = r * k0 - ((p00 - k0 * u0) * hx + (p02 - k0 * u2) * hy)
        w1 = r * k1 - ((p10 - k1 * u0) * hx + (p12 - k1 * u2) * hy)
        w2 = r * k2 - ((p20 - k2 * u0) * hx + (p22 - k2 * u2) * hy)
        w3 = r * k3 - ((p30 - k3 * u0) * hx + (p32 - k3 * u2) * hy)
        c00 = (p00 - k0 * u0) + w0 * k0
        c11 = (p11 - k1 * u1) + w1 * k1
        c22 = (p22 - k2 * u2) + w2 * k2
        c33 = (p33 - k3 * u3) + w3 * k3
        s01 = 0.5 * ((p01 - k0 * u1) + w0 * k1 + (p10 - k1 * u0) + w1 * k0)
        s02 = 0.5 * ((p02 - k0 * u2) + w0 * k2 + (p20 - k2 * u0) + w2 * k0)
        s03 = 0.5 * ((p03 - k0 * u3) + w0 * k3 + (p30 - k3 * u0) + w3 * k0)
        s12 = 0.5 * ((p12 - k1 * u2) + w1 * k2 + (p21 - k2 * u1) + w2 * k1)
        s13 = 0.5 * ((p13 - k1 * u3) + w1 * k3 + (p31 - k3 * u1) + w3 * k1)
        s23 = 0.5 * ((p23 - k2 * u3) + w2 * k3 + (p32 - k3 * u2) + w3 * k2)
        cov = _matrix(c00, s01, s02, s03, s01, c11, s12, s13, s02, s12, c22, s23, s03, s13, s23, c33)
        return Belief(mean, cov)


def update_matrix_form(
    updater: RangeUpdater, prior: Belief, range_m: float, uav_xy: np.ndarray, variance_m2: float
) -> Belief:
    """RangeUpdater.update as the matrix products of eqs. (23), (25), (27) in Joseph form (the
    reference for the tests)."""
    jac = model.measurement_jacobian(prior.mean, uav_xy, updater.altitude_m)
    residual = range_m - float(model.measurement_range_m(prior.mean, uav_xy, updater.altitude_m))
    gain = prior.cov @ jac / (float(jac @ prior.cov @ jac) + variance_m2)
    i_kh = np.eye(STATE_DIM) - np.outer(gain, jac)
    cov = i_kh @ prior.cov @ i_kh.T + variance_m2 * np.outer(gain, gain)
    return Belief(prior.mean + gain * residual, _symmetric(cov))


@dataclass(frozen=True)
class JointInnovation:
    """What a range and range-rate update saw: the residual [range, range rate], its covariance S
    (2 x 2) and the NIS r^T S^-1 r (2 dof); PDA's combined innovation on ranges alone is the 1-d
    case. ``residual_m`` and ``variance_m2`` are the range part, what the diagnostics report for
    either model."""

    residual: np.ndarray
    cov: np.ndarray

    @property
    def residual_m(self) -> float:
        return float(self.residual[0])

    @property
    def variance_m2(self) -> float:
        return float(self.cov[0, 0])

    @property
    def nis(self) -> float:
        if self.cov.shape == (1, 1):  # PDA on ranges alone
            return float(self.residual[0]) ** 2 / float(self.cov[0, 0])
        (a, b), (_, c) = self.cov.tolist()
        r0, r1 = self.residual.tolist()
        return (c * r0 * r0 - 2.0 * b * r0 * r1 + a * r1 * r1) / (a * c - b * b)  # r^T S^-1 r, S symmetric 2 x 2


class RangeDopplerUpdater:
    """The update with a range and a range rate together (``tracker.measurement: range_doppler``):
    h(x) = [d, ((b - q) . (v_b - v_q)) / d], the EKF's 2-d update in Joseph form.

    h(x) and its Jacobian are computed on plain floats (:meth:`_linearise`; the model's vectorised
    functions, :meth:`jacobian` and :meth:`predict_measurement`, are the reference the tests hold it
    to), S^-1 in closed form; the 4 x 4 products stay numpy's."""

    def __init__(self, altitude_m: float) -> None:
        self.altitude_m = altitude_m
        self._h2 = float(altitude_m) ** 2

    def _linearise(self, state: np.ndarray, uav_xy, uav_velocity_xy) -> tuple[list[float], np.ndarray]:
        x, vx, y, vy = state.tolist()
        rx, ry = x - float(uav_xy[0]), y - float(uav_xy[1])
        ux, uy = vx - float(uav_velocity_xy[0]), vy - float(uav_velocity_xy[1])
        d = math.sqrt(self._h2 + rx * rx + ry * ry)
        rate = (rx * ux + ry * uy) / d
        jac = np.array(
            [[rx / d, 0.0, ry / d, 0.0], [(ux - rate * rx / d) / d, rx / d, (uy - rate * ry / d) / d, ry / d]]
        )
        return [d, rate], jac

    def jacobian(self, state: np.ndarray, uav_xy, uav_velocity_xy) -> np.ndarray:
        return np.vstack(
            [
                model.measurement_jacobian(state, uav_xy, self.altitude_m),
                model.range_rate_jacobian(state, uav_xy, uav_velocity_xy, self.altitude_m),
            ]
        )

    def predict_measurement(self, state: np.ndarray, uav_xy, uav_velocity_xy) -> np.ndarray:
        return np.array(
            [
                float(model.measurement_range_m(state, uav_xy, self.altitude_m)),
                float(model.measurement_range_rate_mps(state, uav_xy, uav_velocity_xy, self.altitude_m)),
            ]
        )

    def innovation(
        self, prior: Belief, measured: np.ndarray, uav_xy, uav_velocity_xy, noise_cov: np.ndarray
    ) -> tuple[JointInnovation, np.ndarray]:
        """The innovation and the Jacobian it was linearised with."""
        predicted, jac = self._linearise(prior.mean, uav_xy, uav_velocity_xy)
        residual = np.array([float(measured[0]) - predicted[0], float(measured[1]) - predicted[1]])
        return JointInnovation(residual, _symmetric(jac @ prior.cov @ jac.T + noise_cov)), jac

    def update_with(self, prior: Belief, innov: JointInnovation, jac: np.ndarray, noise_cov: np.ndarray) -> Belief:
        (a, b), (_, c) = innov.cov.tolist()
        det = a * c - b * b  # S is symmetric positive definite: det > 0
        s_inv = np.array([[c / det, -b / det], [-b / det, a / det]])
        gain = (prior.cov @ jac.T) @ s_inv  # K = P H^T S^-1
        i_kh = _IDENTITY - gain @ jac
        cov = i_kh @ prior.cov @ i_kh.T + gain @ noise_cov @ gain.T  # Joseph form, as RangeUpdater
        return Belief(prior.mean + gain @ innov.residual, _symmetric(cov))


@dataclass(frozen=True)
class PdaWeights:
    """PDA's association of one slot: beta_i for each candidate echo (0 outside the gate) and
    beta_0, the weight of "none of them is Bob's"."""

    echoes: np.ndarray
    none: float

    @property
    def best(self) -> int | None:
        """The candidate most likely Bob's, or None when every one is outside the gate."""
        return int(np.argmax(self.echoes)) if np.any(self.echoes > 0.0) else None


def pda_update(
    prior: Belief,
    residuals: np.ndarray,
    jac: np.ndarray,
    noise_cov: np.ndarray,
    *,
    clutter_density: float,
    detection_probability: float,
    gate_threshold: float,
    gate_probability: float,
    usable: np.ndarray | None = None,
) -> tuple[JointInnovation, Belief | None, PdaWeights]:
    """Probabilistic data association (Bar-Shalom and Tse): one update with every candidate echo,
    each innovation weighted by the probability that it is Bob's, against clutter of uniform
    ``clutter_density`` (per unit of the measurement space) and a missed detection.

    ``residuals`` (K, m): z_i - h(x[n|n-1]) of each candidate, one linearisation (``jac``, m x 4)
    for all; ``usable`` (K,) False for a candidate that is no measurement at all. Returns the
    combined innovation, the posterior (None when no candidate is inside the gate) and the weights. The covariance is beta_0 P + (1 - beta_0) P_c + K (sum beta_i v_i v_i^T
    - v v^T) K^T, with P_c the Joseph form of a single update: the spread of the candidates widens
    it, so a slot with two plausible echoes is not trusted like a slot with one."""
    s = _symmetric(jac @ prior.cov @ jac.T + noise_cov)
    s_inv = np.linalg.inv(s)
    d2 = np.einsum('ki,ij,kj->k', residuals, s_inv, residuals)
    inside = d2 <= gate_threshold
    if usable is not None:
        inside &= usable
    dim = jac.shape[0]
    density = np.exp(-0.5 * d2) / math.sqrt((2.0 * math.pi) ** dim * np.linalg.det(s))
    ratio = np.where(inside, detection_probability * density / clutter_density, 0.0)
    miss = 1.0 - detection_probability * gate_probability
    total = miss + float(np.sum(ratio))
    weights = PdaWeights(ratio / total, miss / total)
    combined = weights.echoes @ residuals
    innov = JointInnovation(combined, s)
    if not np.any(inside):
        return innov, None, weights
    gain = prior.cov @ jac.T @ s_inv
    i_kh = _IDENTITY - gain @ jac
    single = i_kh @ prior.cov @ i_kh.T + gain @ noise_cov @ gain.T
    spread = (residuals.T * weights.echoes) @ residuals - np.outer(combined, combined)
    cov = weights.none * prior.cov + (1.0 - weights.none) * single + gain @ spread @ gain.T
    return innov, Belief(prior.mean + gain @ combined, _symmetric(cov)), weights


def range_rate_variance_m2ps2(sigma_doppler_hz: float, carrier_hz: float) -> float:
    """The range-rate variance of a Doppler std: (c sigma_f / (2 f_c))^2."""
    return float(model.range_rate_from_doppler_mps(sigma_doppler_hz, carrier_hz)) ** 2


# Bob's report is taken as confirming the track unless it lies outside the prediction's region of
# this probability: a miss of 0.1 % of the slots where the track was on Bob.
IDENTITY_PROBABILITY = 0.999

# No UAV or ground user closes in faster than this: a range rate beyond it is not a measurement.
MAX_RANGE_RATE_MPS = 1000.0


def check_range_rate(range_rate_mps: float) -> str | None:
    if not math.isfinite(range_rate_mps):
        return f'range rate {range_rate_mps!r} (from the Doppler) is not finite'
    if abs(range_rate_mps) > MAX_RANGE_RATE_MPS:
        return f'range rate {range_rate_mps:g} m/s is beyond {MAX_RANGE_RATE_MPS:g} m/s'
    return None


class InnovationGate:
    """Rejects a measurement whose NIS exceeds the chi-square quantile (``dof`` degrees of freedom,
    the measurement's size) at ``probability``.

    A probability of 0 turns the gate off (every measurement is accepted).
    """

    def __init__(self, probability: float, dof: int = 1) -> None:
        self.threshold = float(chi2.ppf(probability, df=dof)) if probability > 0.0 else math.inf

    def accepts(self, innovation: Innovation | JointInnovation) -> bool:
        return innovation.nis <= self.threshold


@dataclass(frozen=True)
class FeedbackReport:
    """Bob's uplink report at the start of a tracking period: where he is, how fast he goes."""

    position_xy: np.ndarray
    velocity_xy: np.ndarray
    cov: np.ndarray  # over [x_b, v_x, y_b, v_y]


class FeedbackInitiator:
    """Restarts the filter from a feedback report (Section V: EKF tracking runs per period)."""

    def __init__(self, params: TrackerParams) -> None:
        self.default_cov = np.diag(
            [
                params.init_position_std_m**2,
                params.init_velocity_std_mps**2,
                params.init_position_std_m**2,
                params.init_velocity_std_mps**2,
            ]
        )

    def initiate(self, report: FeedbackReport) -> Belief:
        mean = np.zeros(STATE_DIM)
        mean[list(model.POSITION_INDICES)] = report.position_xy
        mean[list(model.VELOCITY_INDICES)] = report.velocity_xy
        cov = report.cov if report.cov is not None else self.default_cov
        return Belief(mean, _symmetric(np.array(cov, dtype=float)))


def range_bounds_m(system: SystemParams, sigma_range_m: float) -> tuple[float, float]:
    """The smallest and largest range a measurement of Bob can have (6 sigma of noise allowed)."""
    slack = 6.0 * sigma_range_m
    return system.altitude_m - slack, system.max_range_m + slack


def check_range(range_m: float, system: SystemParams, sigma_range_m: float) -> str | None:
    """Why a measured range cannot be Bob's (a reason for the log and the counters), or None.

    Bob is on the ground inside the area and the UAV flies at H, so a true range lies in
    [H, sqrt(H^2 + L_x^2 + L_y^2)]; noise may push a measurement a few sigma_d past either end.
    """
    if not math.isfinite(range_m):
        return f'range {range_m!r} is not finite'
    if range_m < 0.0:
        return f'range {range_m:g} m is negative'
    low, high = range_bounds_m(system, sigma_range_m)
    if range_m < low:
        return f'range {range_m:g} m is below the altitude H = {system.altitude_m:g} m'
    if range_m > high:
        return f'range {range_m:g} m is beyond the largest range the area allows ({system.max_range_m:.1f} m)'
    return None


def check_feedback(report: FeedbackReport) -> str | None:
    values = np.concatenate([np.ravel(report.position_xy), np.ravel(report.velocity_xy)])
    if values.shape != (4,) or not np.all(np.isfinite(values)):
        return 'feedback position or velocity is not finite'
    if report.cov is not None and not is_positive_definite(np.asarray(report.cov, dtype=float)):
        return 'feedback covariance is not symmetric positive definite'
    return None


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
