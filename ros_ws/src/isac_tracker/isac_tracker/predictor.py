"""The one-slot prediction of a belief, eqs. (22) and (24), in closed form for the
constant-velocity model (and the matrix form it is tested against). Pure numpy."""

from __future__ import annotations


import numpy as np

from isac_common.params import TrackerParams

from .state import Belief, matrix_4x4, process_noise, symmetric, transition_matrix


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
        cov = matrix_4x4(n00, t01, n02, t03, t01, n11, n12, p13, n02, n12, n22, t23, t03, p13, t23, n33)
        return Belief(np.array([x + d * vx, vx, y + d * vy, vy]), cov)


def predict_matrix_form(predictor: Predictor, belief: Belief) -> Belief:
    """Predictor.predict as the matrix products of eqs. (22), (24) (the reference for the tests)."""
    return Belief(predictor.phi @ belief.mean, symmetric(predictor.phi @ belief.cov @ predictor.phi.T + predictor.q))
