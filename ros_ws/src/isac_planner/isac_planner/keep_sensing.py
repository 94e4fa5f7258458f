"""Tracking-aware planning (``planner.sensing: bob``, issue 27): the slot's waypoint is kept where
the next range measurement will hold Bob's position error under ``planner.max_bob_position_std_m``.

The radar's expected information on Bob's position, kappa(rho) at horizontal distance rho
(isac_sensing.information), must reach what his predicted covariance needs from one measurement
from its least favourable direction (information.required_kappa). On rho that is an interval
[rho_min, rho_max] about the information's peak; the planner restricts SCA's subproblem (30) to it:

- rho <= rho_max is a disk about Bob's predicted position: convex, kept exactly (subproblem.py's
  reach_m);
- rho >= rho_min is the outside of a disk, not convex: SCA replaces it, around each iterate q^r,
  by the half-plane beyond the circle's tangent at the point nearest q^r, which lies wholly outside
  the disk (a convex restriction, the same device as the paper's bound (29) on Eve's distance).

Each iteration's feasible set then contains q^r whenever the slot's first point meets both, and
the surrogate is a minorant touching (17) at q^r: the trace stays monotone as in the paper. The
first point is made to meet them: where the UAV starts outside the interval, the restriction is
relaxed to what its one step can reach (a UAV out of Bob's reach closes in at full speed, one above
him moves out), so that every slot still has a feasible plan. Why a constraint and not a weighted
term: a weight trades the track against secrecy at a rate that depends on alpha and on the
distances, and would have to be tuned per scenario; the bound on the error is what a tracker needs,
in metres, and the secrecy it costs is what the study measures.

With the Doppler (``tracker.measurement: range_doppler``) the echo's range rate tells of Bob's
position too, by how fast the line of sight turns: its information depends on the UAV's velocity,
that is on the waypoint itself, and not on rho alone, so it cannot shape the interval. Without it
the interval is a restriction of the set where range and range rate together hold the bound
(information only adds), so the first plan holds it too. :func:`count_range_rate` then plans the
slot a second time against Bob's covariance as the range rate from the first plan's waypoint
would leave it (a wider interval where that helps) and takes the second plan only if the two
together, from its own waypoint and velocity, hold the bound (checked exactly, expected P_d
included) and its objective (17) is no lower: every plan still holds the bound, and counting the
range rate never costs secrecy. No rclpy.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from isac_common import model
from isac_sensing.information import RangeInformation, expected_posterior_cov, required_kappa

from .subproblem import ExactSubproblem

# Where the UAV's one step can come no nearer to the reach than this, it flies its step straight
# at Bob (the subproblem's feasible set would be a sliver of this width).
CLOSING_IN_TOL_M = 1e-3
# The first point, moved into the reach, lies this far inside it.
INSIDE_M = 1e-6


@dataclass(frozen=True)
class Restriction:
    """One slot's sensing restriction: rho_min_m <= ||q - b|| <= rho_max_m (rho_max_m may be inf),
    as relaxed to what the step reaches; ``initial`` a point of the step's disk that meets it."""

    required_kappa: float
    rho_min_m: float
    rho_max_m: float
    initial: tuple[float, float]
    relaxed: bool  # the interval had to be widened to what one step reaches
    closing_in: bool  # Bob out of reach: ``initial`` is the step straight at him, the slot's plan
    # The plan was made counting the range rate's information (count_range_rate's second plan).
    counted_range_rate: bool = False

    def admits(self, points_xy: np.ndarray, bob: tuple[float, float]) -> np.ndarray:
        """Which rows of ``points_xy`` (C, 2) meet rho_min <= ||q - b|| <= rho_max (closing in: none,
        the step straight at Bob being the slot's only plan)."""
        points = np.asarray(points_xy, dtype=float)
        if self.closing_in:
            return np.zeros(len(points), dtype=bool)
        rho = np.hypot(points[:, 0] - bob[0], points[:, 1] - bob[1])
        return (rho >= self.rho_min_m) & (rho <= self.rho_max_m)

    def halfplanes(self, q_r: tuple[float, float], bob: tuple[float, float]) -> tuple[tuple[float, float, float], ...]:
        """rho >= rho_min around q^r: the half-plane beyond the tangent at the circle's point
        nearest q^r (none where rho_min is 0)."""
        if self.rho_min_m <= 0.0:
            return ()
        dx, dy = q_r[0] - bob[0], q_r[1] - bob[1]
        norm = math.hypot(dx, dy)
        if norm == 0.0:
            return ()  # only with rho_min 0, which returned above; kept for safety
        nx, ny = dx / norm, dy / norm
        return ((nx, ny, nx * bob[0] + ny * bob[1] + self.rho_min_m),)


def restriction(
    information: RangeInformation,
    exact: ExactSubproblem,
    max_std_m: float,
    start: tuple[float, float],
    bob: tuple[float, float],
    position_cov: np.ndarray,
) -> Restriction:
    """The slot's restriction from Bob's predicted position and its 2 x 2 covariance."""
    need = required_kappa(position_cov, max_std_m)
    rho_min, rho_max = information.interval(need)
    rho_start = math.hypot(start[0] - bob[0], start[1] - bob[1])
    if rho_min <= rho_start <= rho_max:
        return Restriction(need, rho_min, rho_max, start, False, False)
    if rho_start > rho_max:
        nearest = exact.nearest(bob, start)
        rho_near = math.hypot(nearest[0] - bob[0], nearest[1] - bob[1])
        if rho_near >= rho_max - CLOSING_IN_TOL_M:
            return Restriction(need, min(rho_min, rho_near), rho_near, nearest, True, True)
        # Along the segment from the start to the nearest point (inside the step's convex set) the
        # distance to Bob falls: the point where it crosses the reach, just inside.
        target = rho_max - INSIDE_M
        lo, hi = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            x, y = start[0] + mid * (nearest[0] - start[0]), start[1] + mid * (nearest[1] - start[1])
            if math.hypot(x - bob[0], y - bob[1]) > target:
                lo = mid
            else:
                hi = mid
        point = (start[0] + hi * (nearest[0] - start[0]), start[1] + hi * (nearest[1] - start[1]))
        rho_point = math.hypot(point[0] - bob[0], point[1] - bob[1])
        return Restriction(need, min(rho_min, rho_point), rho_max, point, rho_point < rho_min, False)
    # Too close (above Bob): the point of the step's set farthest out along the way from him.
    dx, dy = start[0] - bob[0], start[1] - bob[1]
    norm = math.hypot(dx, dy)
    ux, uy = (dx / norm, dy / norm) if norm > 0.0 else (1.0, 0.0)
    far = exact.nearest((start[0] + 10.0 * exact.radius_m * ux, start[1] + 10.0 * exact.radius_m * uy), start)
    rho_far = math.hypot(far[0] - bob[0], far[1] - bob[1])
    if rho_far >= rho_min:
        return Restriction(need, rho_min, rho_max, far, False, False)
    return Restriction(need, rho_far, rho_max, far, True, False)


# The bound is held to within this share of its square (the check's round-off).
BOUND_TOL = 1e-9


def bob_state_vector(position_xy: Any, velocity_xy: Any) -> np.ndarray:
    """x = [x_b, v_x, y_b, v_y] from his position and velocity."""
    state = np.zeros(4)
    state[list(model.POSITION_INDICES)] = np.asarray(position_xy, dtype=float)
    state[list(model.VELOCITY_INDICES)] = np.asarray(velocity_xy, dtype=float)
    return state


def holds_bound(
    information: RangeInformation,
    max_std_m: float,
    uav_prev_xy: tuple[float, float],
    waypoint_xy: tuple[float, float],
    state: np.ndarray,
    cov: np.ndarray,
) -> bool:
    """Whether the expected measurement from ``waypoint_xy`` (range, and range rate where the
    tracker measures it, the UAV flying there from ``uav_prev_xy`` in one slot) brings Bob's
    position error, sqrt of the trace of his position covariance, under ``max_std_m``."""
    velocity = (
        (waypoint_xy[0] - uav_prev_xy[0]) / information.slot_s,
        (waypoint_xy[1] - uav_prev_xy[1]) / information.slot_s,
    )
    after = expected_posterior_cov(information, cov, state, waypoint_xy, velocity)
    return float(np.trace(model.position_cov(after))) <= max_std_m**2 * (1.0 + BOUND_TOL)


def count_range_rate(planner, first, uav_xy: np.ndarray, bob_state: tuple, eve_xy: np.ndarray, alpha, eve_cloud):
    """The slot's plan counting the range rate's information on Bob (module docstring): ``first``
    is ``planner``'s plan (an isac_planner.sca.ScaPlanner) with the range's alone, ``bob_state``
    his predicted (position, velocity, 4 x 4 covariance). ``first`` where the range rate is not
    measured, the restriction was relaxed or the second plan does not do better."""
    information = planner.information
    kept = first.sensing
    if not planner.params.bob_range_rate or kept is None:
        return first
    if information is None or information.range_rate_variance_m2ps2 is None:
        return first
    if kept.relaxed or kept.closing_in or kept.required_kappa == 0.0:
        return first  # a bound out of one step's reach, or one the prediction already holds
    position, velocity, cov = bob_state
    state = bob_state_vector(position, velocity)
    prev = (float(uav_xy[0]), float(uav_xy[1]))
    q0 = (float(first.uav_xy[0]), float(first.uav_xy[1]))
    v0 = ((q0[0] - prev[0]) / information.slot_s, (q0[1] - prev[1]) / information.slot_s)
    after_rate = expected_posterior_cov(information, cov, state, q0, v0, with_range=False)
    second = planner.plan(uav_xy, position, eve_xy, alpha, model.position_cov(after_rate), eve_cloud)
    if second.sensing is None:
        return first
    q1 = (float(second.uav_xy[0]), float(second.uav_xy[1]))
    if not holds_bound(information, planner.params.max_bob_position_std_m, prev, q1, state, cov):
        return first
    weight = float(planner.params.alpha if alpha is None else alpha)
    value = [float(model.weighted_objective_bps(planner.system, weight, q, position, eve_xy)) for q in (q0, q1)]
    searched = first.eve_search is not None or second.eve_search is not None
    if not searched and value[1] < value[0]:
        return first
    return dataclasses.replace(
        second,
        sensing=dataclasses.replace(second.sensing, counted_range_rate=True),
        solve_time_s=first.solve_time_s + second.solve_time_s,
    )
