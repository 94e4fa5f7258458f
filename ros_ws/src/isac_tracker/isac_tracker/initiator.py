"""The uplink report that restarts each tracking period (Section V) and the belief it
initiates. Pure numpy."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from isac_common import model
from isac_common.params import TrackerParams

from .state import STATE_DIM, Belief, is_positive_definite, symmetric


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
        return Belief(mean, symmetric(np.array(cov, dtype=float)))


def check_feedback(report: FeedbackReport) -> str | None:
    values = np.concatenate([np.ravel(report.position_xy), np.ravel(report.velocity_xy)])
    if values.shape != (4,) or not np.all(np.isfinite(values)):
        return 'feedback position or velocity is not two finite numbers each'
    if report.cov is not None and not is_positive_definite(np.asarray(report.cov, dtype=float)):
        return 'feedback covariance is not symmetric positive definite'
    return None
