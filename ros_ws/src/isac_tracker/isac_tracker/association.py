"""Probabilistic data association (PDA) over a slot's candidate echoes: the weight of each
echo being Bob's and of none being his, and the combined update. Pure numpy."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


from .state import IDENTITY, Belief, symmetric
from .updater import JointInnovation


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
    s = symmetric(jac @ prior.cov @ jac.T + noise_cov)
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
    i_kh = IDENTITY - gain @ jac
    single = i_kh @ prior.cov @ i_kh.T + gain @ noise_cov @ gain.T
    spread = (residuals.T * weights.echoes) @ residuals - np.outer(combined, combined)
    cov = weights.none * prior.cov + (1.0 - weights.none) * single + gain @ spread @ gain.T
    return innov, Belief(prior.mean + gain @ combined, symmetric(cov)), weights
