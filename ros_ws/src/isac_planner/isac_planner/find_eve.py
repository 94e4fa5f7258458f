"""Finding Eve (``planner.sensing: eve | both``, with ``eve.source: tracked``; issue 27, part 2).

One radar on one UAV measures Eve's range (and range rate), never her bearing. A UAV that flies on
a line sees two places fit every echo equally, mirror images across its path, and her particle
filter (isac_tracker.eve) settles on either: often the wrong one, and then it is confident. So
while her track is not usable (its position std above ``eve.max_position_std_m``: a ring, two
mirror modes, or a cloud too wide to plan against), the planner asks of each waypoint it could fly
to what the next echo from there would tell of her, and flies where that is most, as long as the
slot's expected objective (17) stays within ``planner.eve_search_share`` of the best it could have.
Once her track is usable the plan is the paper's (or ``bob``'s) again.

- **What an echo from q would tell**: the filter's predicted particles x_i[n+1|n] (a deterministic
  subsample, isac_common.eve_cloud.EveCloud) give the measurement each would make from q, h_i(q) =
  (range, and range rate with the Doppler, the UAV flying at (q - q[n]) / dt). Two particles the
  echo tells apart are those whose likelihoods overlap little: I(q) is the mean over the pairs of
  1 - exp(-(h_i - h_j)^T R^-1 (h_i - h_j) / 8) (one minus the Bhattacharyya coefficient of the two
  Gaussians, R the filter's own measurement noise), times P_D (a miss tells nothing here). Each
  pair counts at most 1, so pairs far apart, told apart from anywhere, do not steer the choice:
  what does is the pairs that fit this slot's echoes alike, such as two mirror modes, whose h part
  where the UAV leaves the line between them. (A Gaussian bound on the information, log det of
  the spread of h, was tried first: the cloud's background, the particles a miss keeps anywhere in
  the area, dominated it, and the UAV chased the spread of the background.)
- **The slot's objective while she is unknown** is its expectation over her cloud,
  E_i[alpha R_b(q) - (1 - alpha) R_w(q, x_i)], not its value at one guess of her.
- **Candidates**: the plan of the paper's SCA (against the planner's guess of her), the start
  (hovering), and points at the full and half step in DIRECTIONS directions, each made feasible;
  with ``both``, only those within Bob's sensing restriction (the SCA plan always is). Among those
  whose expected objective is at least best - share |best|, the one that tells most pairs apart;
  a tie (nothing to tell apart) keeps the best expected objective.

Why a budget and not a weighted sum: a weight of bits of secrecy against shares of pairs would
depend on the bandwidth, the distances and alpha; a share of the slot's objective bounds what the
search may cost, and what it does cost is measured (isac-reproduce --sensing-planner-study).
No rclpy.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from isac_common import model
from isac_common.eve_cloud import EveCloud
from isac_common.params import SystemParams

from .geometry import project_feasible_xy

DIRECTIONS = 16  # candidate headings, evenly spaced
STEP_SHARES = (1.0, 0.5)  # candidate distances, as shares of the step V_max dt
# Shares of pairs within this of the most count as equal: the best expected objective decides.
INFORMATION_TIE = 1e-9


@dataclass(frozen=True)
class SearchResult:
    """One slot's search: the waypoint, the share of pairs its echo tells apart, its expected objective (17)
    (bit/s), the best expected objective of any candidate, and how many candidates there were."""

    point: tuple[float, float]
    pairs_told_apart: float
    expected_objective_bps: float
    best_expected_objective_bps: float
    candidates: int


def candidates(
    start: tuple[float, float], planned: tuple[float, float], step_m: float, area: tuple[float, float]
) -> np.ndarray:
    """The plan, the start, and the full and half step in DIRECTIONS headings, each feasible: (C, 2)."""
    angles = 2.0 * math.pi * np.arange(DIRECTIONS) / DIRECTIONS
    points = [planned, start]
    for share in STEP_SHARES:
        for a in angles:
            raw = (start[0] + share * step_m * math.cos(a), start[1] + share * step_m * math.sin(a))
            points.append(tuple(project_feasible_xy(raw, start, step_m, *area)))
    return np.asarray(points, dtype=float)


@functools.lru_cache(maxsize=8)
def _pairs(k: int) -> tuple[np.ndarray, np.ndarray]:
    """The index pairs i < j of k particles (the cloud's size is fixed: made once, not per slot)."""
    return np.triu_indices(k, k=1)


def pairs_told_apart(
    points_xy: np.ndarray, start: tuple[float, float], cloud: EveCloud, altitude_m: float, slot_s: float
) -> np.ndarray:
    """I(q) at each row of ``points_xy`` (C, 2): P_D times the mean over the cloud's particle pairs
    of 1 - exp(-(h_i - h_j)^T R^-1 (h_i - h_j) / 8), one minus the Bhattacharyya coefficient of
    the two particles' echo likelihoods: the share of pairs that the echo from q tells apart."""
    q = np.asarray(points_xy, dtype=float)[:, None, :]  # (C, 1, 2)
    particles = np.asarray(cloud.particles, dtype=float)
    eve_xy = model.state_position_xy(particles)[None, :, :]  # (1, K, 2)
    ranges = model.slant_range_m(q, eve_xy, altitude_m)  # (C, K)
    i, j = _pairs(len(particles))
    separation = (ranges[:, i] - ranges[:, j]) ** 2 / cloud.range_variance_m2
    if cloud.range_rate_variance_m2ps2 is not None:
        uav_velocity = (q - np.asarray(start, dtype=float)) / slot_s
        rates = model.range_rate_mps(q, uav_velocity, eve_xy, model.state_velocity_xy(particles)[None], altitude_m)
        separation += (rates[:, i] - rates[:, j]) ** 2 / cloud.range_rate_variance_m2ps2
    return cloud.detection_probability * np.mean(-np.expm1(-separation / 8.0), axis=1)


def expected_objective_bps(
    system: SystemParams, alpha: float, points_xy: np.ndarray, bob: tuple[float, float], cloud: EveCloud
) -> np.ndarray:
    """E_i[alpha R_b(q) - (1 - alpha) R_w(q, x_i)] at each row of ``points_xy`` (C, 2), in bit/s."""
    q = np.asarray(points_xy, dtype=float)[:, None, :]
    eve_xy = model.state_position_xy(np.asarray(cloud.particles, dtype=float))[None, :, :]
    values = model.weighted_objective_bps(system, alpha, q, np.asarray(bob, dtype=float), eve_xy)
    return np.mean(values, axis=1)


def search(
    system: SystemParams,
    alpha: float,
    share: float,
    start: tuple[float, float],
    planned: tuple[float, float],
    bob: tuple[float, float],
    cloud: EveCloud,
    admissible=None,
) -> SearchResult:
    """The slot's waypoint while Eve is to be found (see the module's text). ``admissible(points)``:
    a boolean mask of the candidates allowed (``both``: Bob's restriction); the plan always is."""
    area = (float(system.area_x_m), float(system.area_y_m))
    points = candidates(start, planned, float(system.step_m), area)
    allowed = np.ones(len(points), dtype=bool) if admissible is None else np.asarray(admissible(points), dtype=bool)
    allowed[0] = True
    points = points[allowed]
    value = expected_objective_bps(system, alpha, points, bob, cloud)
    information = pairs_told_apart(points, start, cloud, float(system.altitude_m), float(system.slot_s))
    best = float(np.max(value))
    within = value >= best - share * abs(best)
    score = np.where(within, information, -np.inf)
    top = float(np.max(score))
    ties = np.flatnonzero(score >= top - INFORMATION_TIE)
    chosen = int(ties[np.argmax(value[ties])])
    return SearchResult(
        point=(float(points[chosen, 0]), float(points[chosen, 1])),
        pairs_told_apart=float(information[chosen]),
        expected_objective_bps=float(value[chosen]),
        best_expected_objective_bps=best,
        candidates=len(points),
    )
