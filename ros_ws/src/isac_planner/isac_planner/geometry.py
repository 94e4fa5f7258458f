"""The feasible set of one slot, {q : ||q - q[n-1]|| <= V_max dt, 0 <= q <= [L_x, L_y]}, and the exact
Euclidean projection onto it. Core code: numpy only."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

# A point in the plane: an array of two or a pair of floats.
XY = Sequence[float] | np.ndarray


def clip_to_area(xy: np.ndarray, area_x_m: float, area_y_m: float) -> np.ndarray:
    """Projection onto the area D of constraints (15)-(16)."""
    return np.array([min(max(float(xy[0]), 0.0), area_x_m), min(max(float(xy[1]), 0.0), area_y_m)])


def in_area(xy: XY, area_x_m: float, area_y_m: float, tol_m: float = 0.0) -> bool:
    x, y = float(xy[0]), float(xy[1])
    return -tol_m <= x <= area_x_m + tol_m and -tol_m <= y <= area_y_m + tol_m


def is_feasible(xy: XY, center_xy: XY, radius_m: float, area_x_m: float, area_y_m: float, tol_m: float = 1e-9) -> bool:
    return (
        in_area(xy, area_x_m, area_y_m, tol_m)
        and math.hypot(float(xy[0]) - center_xy[0], float(xy[1]) - center_xy[1]) <= radius_m + tol_m
    )


def project_feasible(point_xy: XY, center_xy: XY, radius_m: float, area_x_m: float, area_y_m: float) -> np.ndarray:
    """The point of disk(center, radius) ∩ area nearest to ``point_xy`` (center must lie in the area)."""
    return np.array(
        project_feasible_xy(
            (float(point_xy[0]), float(point_xy[1])),
            (float(center_xy[0]), float(center_xy[1])),
            float(radius_m),
            float(area_x_m),
            float(area_y_m),
        )
    )


def project_feasible_xy(
    point: tuple[float, float], center: tuple[float, float], radius_m: float, area_x_m: float, area_y_m: float
) -> tuple[float, float]:
    """project_feasible on plain floats (the planner calls it once an SCA iteration, where numpy's
    per-call overhead on 2-vectors would cost more than the arithmetic).

    The set is convex, so the nearest point is unique. If the point is outside, the nearest point
    lies on the set's boundary: on the circle inside the area, or on an area edge inside the disk.
    Each candidate below is the nearest point of one such piece; the nearest candidate wins.
    """
    px, py = point
    cx, cy = center
    if is_feasible(point, center, radius_m, area_x_m, area_y_m, tol_m=0.0):
        return px, py
    candidates = []
    dist = math.hypot(px - cx, py - cy)
    if dist > 0.0:
        on_circle = (cx + (px - cx) * (radius_m / dist), cy + (py - cy) * (radius_m / dist))
        # On the circle by construction (up to round-off): only the area can rule it out.
        if in_area(on_circle, area_x_m, area_y_m):
            candidates.append(on_circle)
    # The four edges: x = 0, x = L_x (varying y) and y = 0, y = L_y (varying x).
    for axis, fixed in ((0, 0.0), (0, area_x_m), (1, 0.0), (1, area_y_m)):
        c_axis, c_other, p_other = (cx, cy, py) if axis == 0 else (cy, cx, px)
        half_chord_sq = radius_m**2 - (fixed - c_axis) ** 2
        if half_chord_sq < 0.0:
            continue
        half_chord = math.sqrt(half_chord_sq)
        other_len = area_y_m if axis == 0 else area_x_m
        lo, hi = max(c_other - half_chord, 0.0), min(c_other + half_chord, other_len)
        if lo > hi:
            continue
        other = min(max(p_other, lo), hi)
        candidates.append((fixed, other) if axis == 0 else (other, fixed))
    if not candidates:  # radius 0, or a degenerate corner: the centre is the only feasible point
        return cx, cy
    bx, by = min(candidates, key=lambda q: (q[0] - px) ** 2 + (q[1] - py) ** 2)
    # Floating point may leave a circle point a hair outside: pull it onto the set.
    dist = math.hypot(bx - cx, by - cy)
    if dist > radius_m:
        bx, by = cx + (bx - cx) * (radius_m / dist), cy + (by - cy) * (radius_m / dist)
    return min(max(bx, 0.0), area_x_m), min(max(by, 0.0), area_y_m)


def rounded(xy, digits: int) -> list[float]:
    """A point's coordinates rounded for a message. Python's round, not numpy's: numpy's multiplies
    by 10^digits first, which overflows (a warning) on a forged coordinate near the float maximum."""
    return [round(float(v), digits) for v in np.asarray(xy, dtype=float).ravel()]
