"""The paper's Section II system model, vectorised over slots with numpy.

Positions are horizontal ground-plane coordinates in metres with the last axis of size 2
(``uav_xy`` is q[n], ``bob_xy`` b[n], ``eve_xy`` w[n]); any leading axes broadcast, so one call
evaluates a whole trajectory. The UAV flies at the constant altitude H, Bob and Eve at zero.

The tracker's state is x = [x_b, v_x, y_b, v_y] (the paper's ordering, eq. (18)).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .params import SystemParams

SPEED_OF_LIGHT_MPS = 299_792_458.0

# Indices into the state x = [x_b, v_x, y_b, v_y].
IX, IVX, IY, IVY = 0, 1, 2, 3
POSITION_INDICES = (IX, IY)
VELOCITY_INDICES = (IVX, IVY)


def horizontal_distance_sq_m2(uav_xy: Any, ground_xy: Any) -> np.ndarray:
    """||q - b||^2, the squared horizontal distance."""
    diff = np.asarray(uav_xy, dtype=float) - np.asarray(ground_xy, dtype=float)
    return np.sum(diff * diff, axis=-1)


def slant_range_m(uav_xy: Any, ground_xy: Any, altitude_m: float) -> np.ndarray:
    """d[n] = sqrt(H^2 + ||q[n] - b[n]||^2): eqs. (2)-(3)."""
    return np.sqrt(altitude_m**2 + horizontal_distance_sq_m2(uav_xy, ground_xy))


def channel_gain(uav_xy: Any, ground_xy: Any, altitude_m: float, rho0: float) -> np.ndarray:
    """h[n] = rho_0 / (H^2 + ||q[n] - b[n]||^2): free-space power gain, eqs. (5)-(6). ``rho0`` linear."""
    return rho0 / (altitude_m**2 + horizontal_distance_sq_m2(uav_xy, ground_xy))


def rate_bps(gain: Any, tx_power_w: float, noise_w: float, bandwidth_hz: float) -> np.ndarray:
    """R[n] = B log2(1 + p_0 h[n] / sigma^2): eqs. (7)-(8)."""
    return bandwidth_hz * np.log2(1.0 + tx_power_w * np.asarray(gain, dtype=float) / noise_w)


def secrecy_rate_bps(rate_bob_bps: Any, rate_eve_bps: Any, *, suspend_when_negative: bool = True) -> np.ndarray:
    """R_s[n] = R_b[n] - R_w[n], eq. (9).

    With ``suspend_when_negative`` (the default) it is [R_b - R_w]^+: the paper suspends
    transmission when the secrecy rate would be negative, so the achieved rate is zero there.
    """
    diff = np.asarray(rate_bob_bps, dtype=float) - np.asarray(rate_eve_bps, dtype=float)
    return np.maximum(diff, 0.0) if suspend_when_negative else diff


def link_rates_bps(params: SystemParams, uav_xy: Any, bob_xy: Any, eve_xy: Any) -> tuple[np.ndarray, ...]:
    """(R_b, R_w, [R_s]^+) for the given positions under the system parameters."""
    rate_bob = rate_bps(
        channel_gain(uav_xy, bob_xy, params.altitude_m, params.rho0),
        params.tx_power_w,
        params.noise_bob_w,
        params.bandwidth_hz,
    )
    rate_eve = rate_bps(
        channel_gain(uav_xy, eve_xy, params.altitude_m, params.rho0),
        params.tx_power_w,
        params.noise_eve_w,
        params.bandwidth_hz,
    )
    return rate_bob, rate_eve, secrecy_rate_bps(rate_bob, rate_eve)


def weighted_objective_bps(params: SystemParams, alpha: float, uav_xy: Any, bob_xy: Any, eve_xy: Any) -> np.ndarray:
    """The objective of problem (17): alpha R_b - (1 - alpha) R_w."""
    rate_bob, rate_eve, _ = link_rates_bps(params, uav_xy, bob_xy, eve_xy)
    return alpha * rate_bob - (1.0 - alpha) * rate_eve


def range_from_delay_m(delay_s: Any) -> np.ndarray:
    """Range from a round-trip delay: d = c tau / 2. A delay as received (anyone may send 1e308 s)
    beyond any range comes out as inf, without a warning: every range check refuses it."""
    with np.errstate(over='ignore'):
        return SPEED_OF_LIGHT_MPS * np.asarray(delay_s, dtype=float) / 2.0


def delay_from_range_s(range_m: Any) -> np.ndarray:
    """Round-trip delay of an echo from range d: tau = 2 d / c."""
    return 2.0 * np.asarray(range_m, dtype=float) / SPEED_OF_LIGHT_MPS


# At most this many of a slot's echoes go on to the tracker as Bob's candidates: a gate of 25 m
# holds a few in any scenario here; a flood of echoes in it is cut to the nearest.
MAX_CANDIDATE_ECHOES = 32
# And at most this many of the others go on to Eve's track (each costs her particle filter a
# likelihood per particle): far more than any scenario here makes.
MAX_OTHER_ECHOES = 256


def echo_measurements(delay_s: Any, doppler_hz: Any, carrier_hz: float) -> np.ndarray:
    """[range, range rate] of each echo, shape (K, 2): what the tracker's PDA takes, decoded from
    isac/bob/echo in the graph and from the world's echoes in the batch loop alike."""
    return np.column_stack([range_from_delay_m(delay_s), range_rate_from_doppler_mps(doppler_hz, carrier_hz)]).reshape(
        -1, 2
    )


def doppler_from_range_rate_hz(range_rate_mps: Any, carrier_hz: float) -> np.ndarray:
    """Monostatic Doppler shift f_d = -2 f_c (dd/dt) / c: positive while the target closes in."""
    return -2.0 * carrier_hz * np.asarray(range_rate_mps, dtype=float) / SPEED_OF_LIGHT_MPS


def range_rate_from_doppler_mps(doppler_hz: Any, carrier_hz: float) -> np.ndarray:
    """Inverse of :func:`doppler_from_range_rate_hz`. A Doppler as received beyond any speed comes
    out as +-inf, without a warning: the range-rate check refuses it."""
    with np.errstate(over='ignore'):
        return -SPEED_OF_LIGHT_MPS * np.asarray(doppler_hz, dtype=float) / (2.0 * carrier_hz)


def range_rate_variance_m2ps2(sigma_doppler_hz: float, carrier_hz: float) -> float:
    """The range-rate variance of a Doppler std: (c sigma_f / (2 f_c))^2 (the tracker's, and the
    planner's model of it)."""
    return float(range_rate_from_doppler_mps(sigma_doppler_hz, carrier_hz)) ** 2


def range_rate_mps(
    uav_xy: Any, uav_velocity_xy: Any, ground_xy: Any, ground_velocity_xy: Any, altitude_m: float
) -> np.ndarray:
    """d(d)/dt for a UAV at constant altitude and a ground target, both moving in the plane."""
    rel = np.asarray(ground_xy, dtype=float) - np.asarray(uav_xy, dtype=float)
    rel_velocity = np.asarray(ground_velocity_xy, dtype=float) - np.asarray(uav_velocity_xy, dtype=float)
    return np.sum(rel * rel_velocity, axis=-1) / slant_range_m(uav_xy, ground_xy, altitude_m)


def state_position_xy(state: Any) -> np.ndarray:
    """b = [x_b, y_b] out of x = [x_b, v_x, y_b, v_y] (any leading axes)."""
    state = np.asarray(state, dtype=float)
    return state[..., list(POSITION_INDICES)]


def state_velocity_xy(state: Any) -> np.ndarray:
    state = np.asarray(state, dtype=float)
    return state[..., list(VELOCITY_INDICES)]


def without_cross_covariance(cov: Any) -> np.ndarray:
    """The 4x4 covariance over [x, v_x, y, v_y] with the position-velocity terms zeroed: what a
    nav_msgs/Odometry carries of it (a pose covariance and a twist covariance, nothing between)."""
    out = np.array(cov, dtype=float)
    pos, vel = list(POSITION_INDICES), list(VELOCITY_INDICES)
    out[np.ix_(pos, vel)] = 0.0
    out[np.ix_(vel, pos)] = 0.0
    return out


def position_cov(cov: Any) -> np.ndarray:
    """The 2x2 position block of a 4x4 covariance over [x, v_x, y, v_y]."""
    pos = list(POSITION_INDICES)
    return np.asarray(cov, dtype=float)[np.ix_(pos, pos)]


def position_std_m(cov: Any) -> float:
    """The std of a 4x4 covariance over [x, v_x, y, v_y] along its position block's widest axis:
    what decides whether Eve's track is usable, in her tracker and in the planner alike."""
    return float(np.sqrt(max(float(np.max(np.linalg.eigvalsh(position_cov(cov)))), 0.0)))


def measurement_range_m(state: Any, uav_xy: Any, altitude_m: float) -> np.ndarray:
    """h(x): the range the UAV at q would measure to Bob in state x (the measurement model (18))."""
    return slant_range_m(uav_xy, state_position_xy(state), altitude_m)


def measurement_jacobian(state: Any, uav_xy: Any, altitude_m: float) -> np.ndarray:
    """dh/dx = [(x_b - x_q)/d, 0, (y_b - y_q)/d, 0], the Jacobian after eq. (21); shape (..., 4)."""
    state = np.asarray(state, dtype=float)
    uav_xy = np.asarray(uav_xy, dtype=float)
    rng = measurement_range_m(state, uav_xy, altitude_m)
    jac = np.zeros(np.broadcast_shapes(state.shape, uav_xy.shape[:-1] + (4,)))
    jac[..., IX] = (state[..., IX] - uav_xy[..., 0]) / rng
    jac[..., IY] = (state[..., IY] - uav_xy[..., 1]) / rng
    return jac


def measurement_range_rate_mps(state: Any, uav_xy: Any, uav_velocity_xy: Any, altitude_m: float) -> np.ndarray:
    """The range rate ((b - q) . (v_b - v_q)) / d the UAV at q, flying at v_q, would measure to Bob
    in state x (from the echo's Doppler)."""
    return range_rate_mps(uav_xy, uav_velocity_xy, state_position_xy(state), state_velocity_xy(state), altitude_m)


def range_rate_jacobian(state: Any, uav_xy: Any, uav_velocity_xy: Any, altitude_m: float) -> np.ndarray:
    """d(range rate)/dx, shape (..., 4): with r = b - q, u = v_b - v_q and rho = r . u / d,
    d rho / d b = (u - rho r / d) / d and d rho / d v_b = r / d."""
    state = np.asarray(state, dtype=float)
    rel = state_position_xy(state) - np.asarray(uav_xy, dtype=float)
    rel_velocity = state_velocity_xy(state) - np.asarray(uav_velocity_xy, dtype=float)
    rng = np.sqrt(altitude_m**2 + np.sum(rel * rel, axis=-1))[..., None]
    rate = np.sum(rel * rel_velocity, axis=-1)[..., None] / rng
    d_position = (rel_velocity - rate * rel / rng) / rng
    d_velocity = rel / rng
    jac = np.zeros(np.broadcast_shapes(state.shape, rel.shape[:-1] + (4,)))
    jac[..., list(POSITION_INDICES)] = d_position
    jac[..., list(VELOCITY_INDICES)] = d_velocity
    return jac
