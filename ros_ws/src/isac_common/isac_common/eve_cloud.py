"""Eve's predicted particle cloud, as her tracker (isac_tracker.eve) hands it to the planner's search
for her (isac_planner.find_eve): one definition for the tracker, the planner and the topic. No rclpy."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# The filter's predicted particles the planner weighs (equal weights): enough for the spread of two
# modes, few enough to carry on a topic each slot.
CLOUD_POINTS = 64


@dataclass(frozen=True)
class EveCloud:
    """Eve's predicted state x_i[n+1|n] as equally weighted particles, (K, 4) rows [x, v_x, y, v_y],
    with the measurement model her filter weighs them by: range variance (m^2), range-rate variance
    ((m/s)^2; None: ranges alone) and the detection probability."""

    particles: np.ndarray
    range_variance_m2: float
    range_rate_variance_m2ps2: float | None
    detection_probability: float

    def problem(self, max_points: int = CLOUD_POINTS) -> str | None:
        """Why the planner cannot weigh this cloud (None: it can)."""
        p = np.asarray(self.particles)
        if p.ndim != 2 or p.shape[1] != 4 or not 2 <= len(p) <= max_points:
            return f'particles of shape {p.shape} (wants (2..{max_points}, 4))'
        if not np.all(np.isfinite(p)):
            return 'particles not finite'
        variances = [self.range_variance_m2] + (
            [] if self.range_rate_variance_m2ps2 is None else [self.range_rate_variance_m2ps2]
        )
        if not all(math.isfinite(v) and v > 0.0 for v in variances):
            return f'measurement variances {variances} not finite and positive'
        if not 0.0 < self.detection_probability <= 1.0:
            return f'detection probability {self.detection_probability} outside (0, 1]'
        return None
