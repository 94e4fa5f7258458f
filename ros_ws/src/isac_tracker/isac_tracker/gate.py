"""What counts as a measurement: the NIS gate of an innovation (chi-square), and the
physical bounds of a range and a range rate. Pure numpy."""

from __future__ import annotations

import math

# chi2.ppf(p, k) = 2 gammaincinv(k / 2, p), bit for bit: scipy.special, not scipy.stats, whose
# import alone cost every tracker process 1.2 s of CPU at start.
from scipy.special import gammaincinv

from isac_common.params import SystemParams

from .updater import Innovation, JointInnovation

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
        self.threshold = 2.0 * float(gammaincinv(0.5 * dof, probability)) if probability > 0.0 else math.inf

    def accepts(self, innovation: Innovation | JointInnovation) -> bool:
        return innovation.nis <= self.threshold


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
