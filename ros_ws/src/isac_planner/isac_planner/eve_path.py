"""Eve's known trajectory w(t): stamped positions, linearly interpolated between stamps. Core code.

The path arrives on a topic anyone on the DDS domain can publish to, so it is checked before it
is believed: bounded in length, stamps strictly increasing, every position finite and inside the
area; and a path that replaces one already in use must agree with it on the slots already flown.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import rounded

# How far a replacement path may differ from the one in use over the slots already flown.
AGREE_TOLERANCE_M = 1e-6


@dataclass(frozen=True)
class EvePath:
    times_s: np.ndarray  # strictly increasing
    xy: np.ndarray  # (len(times_s), 2)

    @classmethod
    def from_samples(cls, times_s, xy, area_xy_m: tuple[float, float] | None = None) -> 'EvePath':
        """Raises ValueError saying what is wrong with the samples (for the log and the counters)."""
        times = np.asarray(times_s, dtype=float)
        points = np.asarray(xy, dtype=float).reshape(-1, 2)
        if len(times) == 0 or len(times) != len(points):
            raise ValueError(f'an Eve path needs one position per stamp; got {len(times)} stamps, {len(points)} points')
        bad = ~(np.all(np.isfinite(points), axis=1) & np.isfinite(times))
        if np.any(bad):
            raise ValueError(
                f'the Eve path has {int(np.count_nonzero(bad))} pose(s) without a finite position or '
                f'stamp, the first at index {int(np.argmax(bad))}'
            )
        if len(times) > 1 and not np.all(np.diff(times) > 0):
            first = int(np.argmax(np.diff(times) <= 0)) + 1
            raise ValueError(
                f'the Eve path stamps are not strictly increasing (pose {first}: '
                f'{times[first]:.3f} s after {times[first - 1]:.3f} s)'
            )
        if area_xy_m is not None:
            outside = np.any((points < 0.0) | (points > np.asarray(area_xy_m)), axis=1)
            if np.any(outside):
                k = int(np.argmax(outside))
                raise ValueError(
                    f'the Eve path leaves the area at pose {k}: {rounded(points[k], 2)} is outside '
                    f'[0, {area_xy_m[0]:g}] x [0, {area_xy_m[1]:g}]'
                )
        return cls(times, points)

    def position_at(self, t_s: float) -> tuple[np.ndarray, bool]:
        """w(t) and whether t lies within the path's stamps (False: the nearest end is held)."""
        inside = bool(self.times_s[0] - 1e-9 <= t_s <= self.times_s[-1] + 1e-9)
        x = np.interp(t_s, self.times_s, self.xy[:, 0])
        y = np.interp(t_s, self.times_s, self.xy[:, 1])
        return np.array([x, y]), inside

    def agrees_with(self, old: 'EvePath', until_s: float) -> bool:
        """This path puts Eve where ``old`` did at every stamp of ``old`` up to ``until_s``, and then."""
        times = np.append(old.times_s[old.times_s <= until_s], until_s)
        mine = np.stack([np.interp(times, self.times_s, self.xy[:, k]) for k in (0, 1)], axis=1)
        theirs = np.stack([np.interp(times, old.times_s, old.xy[:, k]) for k in (0, 1)], axis=1)
        return bool(np.all(np.linalg.norm(mine - theirs, axis=1) <= AGREE_TOLERANCE_M))
