"""What the next slot's range measurement of Bob will tell about his horizontal position, as a
function of where the UAV is: the planner's model of its own radar (issue 27, ``planner.sensing``).

A range d = sqrt(H^2 + rho^2) to Bob, rho the horizontal distance, with noise variance var(d) and
detection probability P_d(d), carries the expected Fisher information

    J = P_d(d) (rho / d)^2 / var(d) u u^T = kappa(rho) u u^T

on his horizontal position, u the unit vector from him to the UAV (the range's gradient is
(rho / d) u; a missed echo carries none, hence the expectation's factor P_d, the "information
reduction factor" of tracking with missed detections). ``kappa`` depends on rho alone:

- ``radar.model: measurement`` (the paper's eq. (4)): var = sigma_d^2 and P_d = 1 wherever the UAV
  is, so kappa rises with rho towards 1 / sigma_d^2 (straight above Bob a range says nothing of
  where he is on the ground);
- ``radar.model: waveform``: the echo's integrated SNR from the radar equation (falling as d^-4),
  var the range's Cramer-Rao bound at that SNR (what the front end reaches and the tracker is told:
  growing as d^4), P_d the CA-CFAR detector's theory for a non-fluctuating target
  (FrontEnd.detection_probability). kappa rises from 0 straight above Bob, peaks near rho = H / sqrt 2
  and then falls as rho^-4 times P_d: far away Bob is not seen.

The planner keeps the UAV where kappa is at least what Bob's predicted covariance needs
(:func:`required_kappa`), which on rho is an interval: see isac_planner.sca.

With ``tracker.measurement: range_doppler`` the echo's range rate is measured too, with the
variance the tracker assumes. Its gradient on Bob's position, (u_rel - rate r / d) / d with r and
u_rel the relative position and velocity, depends on where the UAV flies and how fast, not on rho
alone; and on his velocity as well, so his velocity's uncertainty takes from what it tells of his
position. :func:`expected_posterior_cov` gives the 4 x 4 covariance after the slot's expected
measurement from a given waypoint, range alone or with the range rate (isac_planner.keep_sensing
counts it). No rclpy.
"""

from __future__ import annotations

import math

import numpy as np

from isac_common import model, ofdm_radar
from isac_common.params import RadarParams, SensingParams, SystemParams, TrackerParams

# kappa is tabulated once on this grid of horizontal distance (metres): fine enough that linear
# interpolation moves an interval's end by well under a metre.
RHO_STEP_M = 0.5
# Where one measurement cannot bring the error under its bound, the planner closes in on the
# information's peak: to within this share of it (the set would be a single circle at the peak).
PEAK_SHARE = 0.9


class RangeInformation:
    """kappa(rho) of one system, radar and sensing configuration, tabulated over the area's
    horizontal distances (0 to its diagonal), with the detection probability and range variance it
    is made of. ``tracker``: what the tracker measures; with ``range_doppler`` the range rate's
    variance it assumes is ``range_rate_variance_m2ps2`` (None: ranges alone)."""

    def __init__(
        self, system: SystemParams, radar: RadarParams, sensing: SensingParams, tracker: TrackerParams | None = None
    ) -> None:
        self.altitude_m = float(system.altitude_m)
        self.slot_s = float(system.slot_s)
        diagonal = math.hypot(system.area_x_m, system.area_y_m)
        self.rho_m = np.arange(0.0, diagonal + RHO_STEP_M, RHO_STEP_M)
        d2 = self.altitude_m**2 + self.rho_m**2
        geometry = self.rho_m**2 / d2  # (rho / d)^2
        if radar.model == 'measurement':
            self.detection_probability = np.ones_like(self.rho_m)
            self.range_variance_m2 = np.full_like(self.rho_m, sensing.sigma_range_m**2)
        else:
            from .frontend import front_end_for  # scipy's signal processing: only for the waveform model

            front_end = front_end_for(system, radar)
            num = front_end.num
            snr = ofdm_radar.echo_snr(system, radar, np.sqrt(d2), radar.bob_rcs_dbsm) * num.processing_gain
            self.detection_probability = np.asarray(front_end.detection_probability(snr), dtype=float)
            self.range_variance_m2 = np.asarray(ofdm_radar.range_crb_m2(snr, num), dtype=float)
        self.kappa = self.detection_probability * geometry / self.range_variance_m2
        self.peak_index = int(np.argmax(self.kappa))
        self.range_rate_variance_m2ps2 = (
            model.range_rate_variance_m2ps2(tracker.sigma_doppler_hz, system.carrier_hz)
            if tracker is not None and tracker.measurement == 'range_doppler'
            else None
        )

    def at(self, rho_m) -> np.ndarray:
        """kappa at the horizontal distances ``rho_m`` (1/m^2), by linear interpolation."""
        return np.interp(rho_m, self.rho_m, self.kappa)

    @property
    def peak(self) -> float:
        """The largest kappa over the area."""
        return float(self.kappa[self.peak_index])

    def interval(self, kappa_required: float) -> tuple[float, float]:
        """[rho_min, rho_max]: the horizontal distances around the peak where kappa reaches
        ``kappa_required`` (the connected set about the peak, a subset of all such distances if
        kappa were not unimodal). Above the peak, the distances within PEAK_SHARE of it. rho_max is
        inf where kappa is still above the requirement at the area's diagonal (the measurement model)."""
        if kappa_required <= 0.0:
            return 0.0, math.inf
        need = min(kappa_required, PEAK_SHARE * self.peak)
        k, rho, i = self.kappa, self.rho_m, self.peak_index
        lo = i
        while lo > 0 and k[lo - 1] >= need:
            lo -= 1
        hi = i
        while hi < len(k) - 1 and k[hi + 1] >= need:
            hi += 1
        rho_min = rho[lo] if lo == 0 else _crossing(rho[lo - 1], rho[lo], k[lo - 1], k[lo], need)
        rho_max = math.inf if hi == len(k) - 1 else _crossing(rho[hi], rho[hi + 1], k[hi], k[hi + 1], need)
        return float(rho_min), float(rho_max)


def expected_posterior_cov(
    information: RangeInformation,
    cov: np.ndarray,
    state: np.ndarray,
    uav_xy: tuple[float, float],
    uav_velocity_xy: tuple[float, float],
    with_range: bool = True,
    with_range_rate: bool = True,
) -> np.ndarray:
    """Bob's 4 x 4 covariance over [x, v_x, y, v_y] after the slot's expected measurement from the
    UAV at ``uav_xy`` flying at ``uav_velocity_xy``: his prior ``cov`` and ``state`` (its mean),
    the expected Fisher information P_d (h h^T / var) of the range and, where the tracker measures
    it (``with_range_rate`` and a range-rate variance), of the range rate added in information form.
    The Kalman form of that sum (P - P H^T (H P H^T + R / P_d)^-1 H P) keeps P_d -> 0 finite."""
    cov = np.asarray(cov, dtype=float)
    rho = math.hypot(uav_xy[0] - float(state[model.IX]), uav_xy[1] - float(state[model.IY]))
    detection = float(np.interp(rho, information.rho_m, information.detection_probability))
    if detection <= 0.0:
        return cov
    rows, variances = [], []
    if with_range:
        rows.append(model.measurement_jacobian(state, np.asarray(uav_xy, dtype=float), information.altitude_m))
        variances.append(float(np.interp(rho, information.rho_m, information.range_variance_m2)))
    if with_range_rate and information.range_rate_variance_m2ps2 is not None:
        rows.append(
            model.range_rate_jacobian(
                state, np.asarray(uav_xy, dtype=float), np.asarray(uav_velocity_xy, dtype=float), information.altitude_m
            )
        )
        variances.append(information.range_rate_variance_m2ps2)
    if not rows:
        return cov
    jac = np.vstack(rows)
    innovation_cov = jac @ cov @ jac.T + np.diag(variances) / detection
    gain = np.linalg.solve(innovation_cov, jac @ cov).T
    posterior = cov - gain @ jac @ cov
    return 0.5 * (posterior + posterior.T)


def _crossing(x0: float, x1: float, y0: float, y1: float, level: float) -> float:
    """Where the segment from (x0, y0) to (x1, y1) crosses ``level`` (linear)."""
    if y1 == y0:
        return x0
    return x0 + (level - y0) * (x1 - x0) / (y1 - y0)


def required_kappa(position_cov: np.ndarray, max_std_m: float) -> float:
    """The least kappa with which one range measurement brings Bob's position error, sqrt of the
    trace of his 2 x 2 position covariance, under ``max_std_m``, whatever direction it comes from.

    A measurement of information kappa along the unit u turns P into
    P - kappa P u u^T P / (1 + kappa u^T P u), lowering the trace by kappa u^T P^2 u / (1 + kappa u^T P u):
    linear-fractional in the squares of u's components on P's eigenvectors, so least along the
    eigenvector of the smallest eigenvalue lam: kappa lam^2 / (1 + kappa lam). Bringing the trace T to
    s^2 needs that to reach D = T - s^2: kappa >= D / (lam (lam - D)). 0 where T <= s^2 already; inf
    where lam <= D (no measurement from any direction is certain to be enough: only the geometry of
    several slots is)."""
    cov = np.asarray(position_cov, dtype=float)
    excess = float(np.trace(cov)) - max_std_m**2
    if excess <= 0.0:
        return 0.0
    lam = float(np.linalg.eigvalsh(0.5 * (cov + cov.T))[0])
    if lam <= excess:
        return math.inf
    return excess / (lam * (lam - excess))
