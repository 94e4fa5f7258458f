"""The feasible set of one slot, {q : ||q - q[n-1]|| <= V_max dt, 0 <= q <= [L_x, L_y]}, and the exact
Euclidean projection onto it. Core code: numpy only."""

from __future__ import annotations

import math

import numpy as np


def clip_to_area(xy: np.ndarray, area_x_m: float, area_y_m: float) -> np.ndarray:
    """Projection onto the area D of constraints (15)-(16)."""
    return np.array([min(max(float(xy[0]), 0.0), area_x_m), min(max(float(xy[1]), 0.0), area_y_m)])


def in_area(xy: np.ndarray, area_x_m: float, area_y_m: float, tol_m: float = 0.0) -> bool:
    x, y = float(xy[0]), float(xy[1])
    return -tol_m <= x <= area_x_m + tol_m and -tol_m <= y <= area_y_m + tol_m


def is_feasible(xy: np.ndarray, center_xy: np.ndarray, radius_m: float, area_x_m: float, area_y_m: float,
                tol_m: float = 1e-9) -> bool:
    return (in_area(xy, area_x_m, area_y_m, tol_m)
            and math.hypot(float(xy[0]) - center_xy[0], float(xy[1]) - center_xy[1]) <= radius_m + tol_m)


def project_feasible(point_xy: np.ndarray, center_xy: np.ndarray, radius_m: float, area_x_m: float,
                     area_y_m: float) -> np.ndarray:
    """The point of disk(center, radius) ∩ area nearest to ``point_xy`` (center must lie in the area).

    The set is convex, so the nearest point is unique. If the point is outside, the nearest point
    lies on the set's boundary: on the circle inside the area, or on an area edge inside the disk.
    Each candidate below is the nearest point of one such piece; the nearest candidate wins.
    """
    p = np.asarray(point_xy, dtype=float)
    c = np.asarray(center_xy, dtype=float)
    if is_feasible(p, c, radius_m, area_x_m, area_y_m, tol_m=0.0):
        return p.copy()
    candidates = []
    offset = p - c
    dist = math.hypot(*offset)
    if dist > 0.0:
        on_circle = c + offset * (radius_m / dist)
        # On the circle by construction (up to round-off): only the area can rule it out.
        if in_area(on_circle, area_x_m, area_y_m):
            candidates.append(on_circle)
    # The four edges: x = 0, x = L_x (varying y) and y = 0, y = L_y (varying x).
    for axis, fixed in ((0, 0.0), (0, area_x_m), (1, 0.0), (1, area_y_m)):
        other = 1 - axis
        half_chord_sq = radius_m ** 2 - (fixed - c[axis]) ** 2
        if half_chord_sq < 0.0:
            continue
        half_chord = math.sqrt(half_chord_sq)
        other_len = area_y_m if other == 1 else area_x_m
        lo, hi = max(c[other] - half_chord, 0.0), min(c[other] + half_chord, other_len)
        if lo > hi:
            continue
        q = np.empty(2)
        q[axis] = fixed
        q[other] = min(max(p[other], lo), hi)
        candidates.append(q)
    if not candidates:  # radius 0, or a degenerate corner: the centre is the only feasible point
        return c.copy()
    best = min(candidates, key=lambda q: float(np.sum((q - p) ** 2)))
    # Floating point may leave a circle point a hair outside: pull it onto the set.
    if math.hypot(*(best - c)) > radius_m:
        best = c + (best - c) * (radius_m / math.hypot(*(best - c)))
    return clip_to_area(best, area_x_m, area_y_m)
