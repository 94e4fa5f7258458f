"""Eve's known trajectory w(t): stamped positions, linearly interpolated between stamps. Core code."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EvePath:
    times_s: np.ndarray  # increasing
    xy: np.ndarray  # (len(times_s), 2)

    @classmethod
    def from_samples(cls, times_s, xy) -> 'EvePath':
        times = np.asarray(times_s, dtype=float)
        points = np.asarray(xy, dtype=float).reshape(-1, 2)
        if len(times) == 0 or len(times) != len(points):
            raise ValueError(f'an Eve path needs one position per stamp; got {len(times)} stamps, {len(points)} points')
        keep = np.all(np.isfinite(points), axis=1) & np.isfinite(times)
        times, points = times[keep], points[keep]
        if len(times) == 0:
            raise ValueError('the Eve path has no finite position')
        order = np.argsort(times, kind='stable')
        return cls(times[order], points[order])

    def position_at(self, t_s: float) -> tuple[np.ndarray, bool]:
        """w(t) and whether t lies within the path's stamps (False: the nearest end is held)."""
        inside = bool(self.times_s[0] - 1e-9 <= t_s <= self.times_s[-1] + 1e-9)
        x = np.interp(t_s, self.times_s, self.xy[:, 0])
        y = np.interp(t_s, self.times_s, self.xy[:, 1])
        return np.array([x, y]), inside
