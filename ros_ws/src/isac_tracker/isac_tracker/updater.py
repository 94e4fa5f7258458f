"""The measurement updates of a belief: on the echo's range, eqs. (23), (25)-(27) in the
Joseph form, and on range and range rate together (tracker.measurement: range_doppler). Pure numpy."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from isac_common import model

from .state import IDENTITY, STATE_DIM, Belief, matrix_4x4, symmetric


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
        # two triangles averaged as symmetric does.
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
        cov = matrix_4x4(c00, s01, s02, s03, s01, c11, s12, s13, s02, s12, c22, s23, s03, s13, s23, c33)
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
    return Belief(prior.mean + gain * residual, symmetric(cov))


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
        return JointInnovation(residual, symmetric(jac @ prior.cov @ jac.T + noise_cov)), jac

    def update_with(self, prior: Belief, innov: JointInnovation, jac: np.ndarray, noise_cov: np.ndarray) -> Belief:
        (a, b), (_, c) = innov.cov.tolist()
        det = a * c - b * b  # S is symmetric positive definite: det > 0
        s_inv = np.array([[c / det, -b / det], [-b / det, a / det]])
        gain = (prior.cov @ jac.T) @ s_inv  # K = P H^T S^-1
        i_kh = IDENTITY - gain @ jac
        cov = i_kh @ prior.cov @ i_kh.T + gain @ noise_cov @ gain.T  # Joseph form, as RangeUpdater
        return Belief(prior.mean + gain @ innov.residual, symmetric(cov))


# The tracker's name for the model's one definition (isac_common.model), which the planner shares.
range_rate_variance_m2ps2 = model.range_rate_variance_m2ps2


# Bob's report is taken as confirming the track unless it lies outside the prediction's region of
