"""The posterior Cramer-Rao bound (PCRB) of tracking Bob, for either measurement model, on a given
geometry (the UAV's flown trajectory and Bob's true one). Core code: numpy only.

The recursion is Tichavsky, Muravchik and Nehorai's for linear-Gaussian motion and a nonlinear
measurement with additive Gaussian noise:

    J[n] = (Phi J[n-1]^-1 Phi^T + Q)^-1 + H[n]^T R^-1 H[n],

with H[n] the measurement Jacobian at the *true* state (the expectation over the state is taken on
the one true trajectory of a run, so the bound is conditional on that run's geometry; averaged over
runs it bounds the averaged MSE). J[n]^-1 bounds the MSE matrix of any unbiased estimator of x[n]
from the same information.

The information is what :class:`isac_tracker.ekf.BobTracker` uses: each tracking period starts from
Bob's feedback report alone (J = its covariance^-1; the filter forgets the period before), then one
measurement a slot: a range, and with the Doppler also a range rate once the UAV's velocity is known
(from the second pose on, as the tracker takes it). What the bound does not know: Bob's turns and
the area's edge, which the motion model does not have either (they show as the EKF's excess over it).
"""

from __future__ import annotations

import numpy as np

from isac_common import model

STATE_DIM = 4


def posterior_crb(
    uav_xy: np.ndarray,
    bob_state: np.ndarray,
    *,
    slot_s: float,
    altitude_m: float,
    process_noise: np.ndarray,
    feedback_cov: np.ndarray,
    tracking_period_slots: int,
    range_variance_m2: float,
    range_rate_variance_m2ps2: float | None = None,
) -> np.ndarray:
    """Bounds on the MSE matrix of the filtered x[n], shape (N, 4, 4), for a run of N slots.

    ``uav_xy`` (N, 2) is q[n], ``bob_state`` (N, 4) the true x[n]; ``range_rate_variance_m2ps2``
    None: ranges only."""
    uav_xy = np.asarray(uav_xy, dtype=float)
    bob_state = np.asarray(bob_state, dtype=float)
    if uav_xy.ndim != 2 or uav_xy.shape[1] != 2 or bob_state.shape != (len(uav_xy), STATE_DIM):
        raise ValueError(f'uav_xy must be (N, 2) and bob_state (N, 4); got {uav_xy.shape} and {bob_state.shape}')
    phi = np.eye(STATE_DIM)
    phi[model.IX, model.IVX] = phi[model.IY, model.IVY] = slot_s
    feedback_info = np.linalg.inv(feedback_cov)
    bounds = np.empty((len(uav_xy), STATE_DIM, STATE_DIM))
    bound: np.ndarray | None = None
    for n in range(len(uav_xy)):
        if n % tracking_period_slots == 0:
            info = feedback_info.copy()
        else:
            assert bound is not None  # slot 0 starts a tracking period
            info = np.linalg.inv(phi @ bound @ phi.T + process_noise)
        h_range = model.measurement_jacobian(bob_state[n], uav_xy[n], altitude_m)
        info += np.outer(h_range, h_range) / range_variance_m2
        if range_rate_variance_m2ps2 is not None and n > 0:
            uav_velocity = (uav_xy[n] - uav_xy[n - 1]) / slot_s
            h_rate = model.range_rate_jacobian(bob_state[n], uav_xy[n], uav_velocity, altitude_m)
            info += np.outer(h_rate, h_rate) / range_rate_variance_m2ps2
        bound = np.linalg.inv(info)
        bound = 0.5 * (bound + bound.T)
        bounds[n] = bound
    return bounds


def position_mse_bound_m2(bounds: np.ndarray) -> np.ndarray:
    """The bound on E||b-hat - b||^2 per slot: the trace of each bound's position block."""
    return bounds[:, model.IX, model.IX] + bounds[:, model.IY, model.IY]
