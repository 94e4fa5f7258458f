"""The sensing front end: which echo of a slot is Bob's, and the range it gives. Core code.

Bob's echo is the one whose range lies nearest the range predicted from the tracker's b[n|n-1]
and the UAV pose q[n], inside a gate; before there is a prediction, the strongest echo (the only
one, when there is no clutter). The range is what the wire carries: ``sensor_msgs/Range.range``
is float32, so the batch loop rounds the same way and the two paths agree to the bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from isac_common import model
from isac_common.params import SensingParams

# REP 117: a Range of +inf means "no return". Published when no echo of the slot can be Bob's, so
# that the tracker knows the slot's range is not coming and runs predict-only instead of waiting.
NO_DETECTION = math.inf


@dataclass(frozen=True)
class Pick:
    range_m: float  # NO_DETECTION when no echo qualifies
    index: int | None
    reason: str = ''
    bad_delays: int = 0  # echoes skipped for a NaN, infinite, negative or zero delay
    # Every echo inside the gate, nearest first (the pick first; the pick alone before there is a
    # prediction): the candidates of the tracker's PDA, published on isac/bob/echo.
    in_gate: tuple[int, ...] = ()

    def others(self, count: int) -> list[int]:
        """The indices of a slot's ``count`` echoes but the one taken as Bob's, at most
        MAX_OTHER_ECHOES: what Eve's track is given (isac/echoes/others; the batch loop alike)."""
        return [k for k in range(count) if k != self.index][: model.MAX_OTHER_ECHOES]


def wire_range(range_m: float) -> float:
    """The range as sensor_msgs/Range carries it (float32)."""
    return float(np.float32(range_m))


def range_variance(params: SensingParams, range_vars_m2: np.ndarray | None, index: int | None) -> float:
    """The variance a slot's Range carries (as the wire does, float32): the paper's sigma_d^2, or
    with the front end's measured variances (radar.model: waveform) that of the echo taken."""
    if range_vars_m2 is None or index is None:
        return wire_range(params.sigma_range_m**2)
    return wire_range(range_vars_m2[index])


def pick_bob_echo(
    delay_s: np.ndarray, snr_db: np.ndarray, predicted_range_m: float | None, params: SensingParams
) -> Pick:
    delays = np.asarray(delay_s, dtype=float)
    usable = np.isfinite(delays) & (delays > 0.0)
    bad = int(np.count_nonzero(~usable))
    if not np.any(usable):
        return Pick(NO_DETECTION, None, 'no echo with a finite positive delay', bad)
    ranges = model.range_from_delay_m(delays)
    candidates = np.flatnonzero(usable)
    if predicted_range_m is None:
        snr = np.asarray(snr_db, dtype=float)[candidates]
        index = int(candidates[np.argmax(np.where(np.isnan(snr), -np.inf, snr))])  # a NaN SNR is never the strongest
        return Pick(wire_range(ranges[index]), index, bad_delays=bad, in_gate=(index,))
    miss = np.abs(ranges[candidates] - predicted_range_m)
    order = np.argsort(miss, kind='stable')
    best = int(order[0])
    if miss[best] > params.gate_m:
        return Pick(
            NO_DETECTION,
            None,
            f'nearest echo is {miss[best]:.1f} m from the predicted range '
            f'{predicted_range_m:.1f} m (gate {params.gate_m:g} m)',
            bad,
        )
    in_gate = tuple(int(candidates[k]) for k in order[: model.MAX_CANDIDATE_ECHOES] if miss[k] <= params.gate_m)
    return Pick(wire_range(ranges[in_gate[0]]), in_gate[0], bad_delays=bad, in_gate=in_gate)


def predicted_range_m(predicted_bob_xy: np.ndarray | None, uav_xy: np.ndarray, altitude_m: float) -> float | None:
    if predicted_bob_xy is None:
        return None
    return float(model.slant_range_m(uav_xy, predicted_bob_xy, altitude_m))
