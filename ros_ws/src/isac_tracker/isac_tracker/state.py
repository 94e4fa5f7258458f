"""The tracked state x = [x_b, v_x, y_b, v_y] and its belief (mean, covariance), the
constant-velocity transition and its process noise (the paper's eqs. (18)-(21)). Pure numpy."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from isac_common import model
from isac_common.params import TrackerParams

STATE_DIM = 4
IDENTITY = np.eye(STATE_DIM)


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


def symmetric(matrix: np.ndarray) -> np.ndarray:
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


def matrix_4x4(*row_major: float) -> np.ndarray:
    """A 4x4 array from its 16 entries: half the time of np.array on nested lists."""
    return np.array(row_major).reshape(STATE_DIM, STATE_DIM)
