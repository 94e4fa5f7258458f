"""Which Eve the planner uses each slot (``eve.source``). Core code, used by planner_node and the
batch loop alike so that the two choose the same Eve for a slot.

``known_path``: her known trajectory (the paper). ``tracked``: her predicted state from her echoes
(isac/eve/predicted, ``isac_tracker.eve``), carried forward at its velocity over a horizon, while
the track is usable: finite, a symmetric PSD covariance, inside the area, and a position std (largest
axis) of at most ``eve.max_position_std_m``. While it is not: her known path if there is one and
``eve.path_fallback`` is 1, else her last usable estimate, held; before any, the track's mean as it
is, inside the area. Never NaN.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from isac_common import model
from isac_common.eve_cloud import EveCloud
from isac_common.params import EveParams, SystemParams

from .geometry import clip_to_area, in_area, rounded
from .horizon import check_predicted_state


def eve_track_problem(position_xy, velocity_xy, cov, system: SystemParams, params: EveParams) -> str | None:
    """Why Eve's predicted state cannot be planned from, or None."""
    problem = check_predicted_state(position_xy, velocity_xy, cov)
    if problem is not None:
        return problem
    if not in_area(position_xy, system.area_x_m, system.area_y_m):
        return f'position {rounded(position_xy, 1)} is outside the area'
    std = model.position_std_m(cov)
    if std > params.max_position_std_m:
        return f'position std {std:.1f} m above eve_max_position_std_m = {params.max_position_std_m:g} m'
    return None


@dataclass
class PlannerEve:
    system: SystemParams
    params: EveParams
    last_usable_xy: np.ndarray | None = None

    @property
    def tracked(self) -> bool:
        return self.params.source == 'tracked'

    def cloud_to_search(self, label: str, cloud: EveCloud | None) -> EveCloud | None:
        """The cloud the planner's search for Eve weighs (planner.sensing: eve or both): the
        tracker's, while the slot's Eve came from anything but a usable track (``label`` from
        :meth:`choose`); None once she is tracked, or with her path known."""
        return cloud if self.tracked and label != 'track' else None

    def choose(
        self, slot: int, predicted: tuple | None, path_at: Callable[[int], np.ndarray] | None
    ) -> tuple[Callable[[int], np.ndarray] | None, str]:
        """Eve's w[k] for k >= ``slot`` as a function, and where it came from ('path', 'track',
        'path: track not usable', 'last usable estimate', 'track not yet usable'); None for the
        function only in known_path mode without a path."""
        if not self.tracked:
            return path_at, 'path'
        if predicted is None:
            problem: str | None = 'no prediction'
        else:
            position_xy, velocity_xy, cov = predicted
            problem = eve_track_problem(position_xy, velocity_xy, cov, self.system, self.params)
        if predicted is not None and problem is None:
            position, velocity = (np.asarray(v, dtype=float) for v in predicted[:2])
            self.last_usable_xy = position.copy()
            dt, area = self.system.slot_s, (self.system.area_x_m, self.system.area_y_m)
            return (lambda k: clip_to_area(position + (k - slot) * dt * velocity, *area)), 'track'
        if self.params.path_fallback and path_at is not None:
            return path_at, 'path: track not usable'
        if self.last_usable_xy is not None:
            held = self.last_usable_xy
            return (lambda k: held), 'last usable estimate'
        guess = np.asarray(predicted[0], dtype=float) if predicted is not None else None
        if guess is None or not np.all(np.isfinite(guess)):
            guess = np.array([0.5 * self.system.area_x_m, 0.5 * self.system.area_y_m])
        guess = clip_to_area(guess, self.system.area_x_m, self.system.area_y_m)
        return (lambda k: guess), 'track not yet usable'
