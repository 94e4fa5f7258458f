"""The planner's global check: an upper bound on the optimum of (17) over the feasible disk, by
branch and bound (isac_planner.certificate), and the SCA restart it allows."""

from __future__ import annotations

import numpy as np
import pytest

from bench.planner import hard_instances
from isac_common.model import weighted_objective_bps
from isac_common.params import PlannerParams, SystemParams
from isac_planner.certificate import GlobalBound
from isac_planner.sca import ScaPlanner
from test_sca import grid_best, random_instance

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
TOLERANCE = 1000.0  # 1e-3 Mbit/s
BOXES = 2000  # the README's setting; the most any instance here needs is about 150


@pytest.fixture(scope='module')
def bound():
    return GlobalBound(
        SYSTEM.altitude_m,
        SYSTEM.bandwidth_hz,
        SYSTEM.snr_ref_bob,
        SYSTEM.snr_ref_eve,
        SYSTEM.step_m,
        SYSTEM.area_x_m,
        SYSTEM.area_y_m,
    )


def instances(count, seed):
    """Random ones, the benchmark's hard ones (Eve within 30 m of Bob, the UAV right above Eve, the
    UAV near Bob, corners, alpha near 0), and Eve right next to Bob."""
    rng = np.random.default_rng(seed)
    out = [random_instance(rng) for _ in range(count // 3)] + hard_instances(count // 3, seed=seed)
    for _ in range(count - len(out)):
        q = rng.uniform(0, 1000, 2)
        b = np.clip(q + rng.normal(0, 5, 2), 0, 1000)
        out.append((q, b, np.clip(b + rng.normal(0, 2, 2), 0, 1000), float(rng.uniform(0, 1))))
    return out


def test_the_bound_is_never_below_a_dense_grid_optimum_and_certifies_global_sca_points(bound):
    planner = ScaPlanner(SYSTEM, PlannerParams())
    global_points = certified = 0
    for q, b, w, alpha in instances(500, seed=11):
        start = tuple(np.clip(q, 0, 1000))
        result = planner.plan(q, b, w, alpha)
        got = bound.bound(start, tuple(b), tuple(w), alpha, TOLERANCE, BOXES, known=tuple(result.uav_xy))
        grid = grid_best(q, b, w, alpha)
        assert got.upper_bps >= grid - 1e-6, (q, b, w, alpha, got, grid)
        assert (
            got.upper_bps
            >= got.best_bps
            == pytest.approx(
                float(weighted_objective_bps(SYSTEM, alpha, np.array(got.best_xy), b, w)), rel=1e-12, abs=1e-6
            )
        )
        assert np.linalg.norm(np.array(got.best_xy) - start) <= SYSTEM.step_m + 1e-9
        if result.objective_bps >= grid - 1.0:  # the SCA point is global (the grid cannot beat it)
            global_points += 1
            certified += got.certified
            if got.certified:
                assert got.upper_bps - result.objective_bps <= TOLERANCE
    assert global_points >= 490 and certified == global_points


def test_where_bob_and_eve_nearly_cancel_the_second_order_bound_certifies_in_few_boxes(bound):
    # Bob and Eve 2.6 m apart, alpha near 0.5: the two rates nearly cancel and the objective is
    # flat. The per-term bound alone needed about 2 500 boxes here; with the second-order one,
    # far fewer.
    q, b, w, alpha = instances(500, seed=11)[372]
    assert np.linalg.norm(b - w) < 3.0 and 0.5 < alpha < 0.6
    got = bound.bound(tuple(np.clip(q, 0, 1000)), tuple(b), tuple(w), alpha, TOLERANCE, BOXES)
    assert got.certified and got.boxes < 500, got


def test_more_boxes_never_loosen_the_bound(bound):
    for q, b, w, alpha in instances(150, seed=3):
        start = tuple(np.clip(q, 0, 1000))
        uppers = [bound.bound(start, tuple(b), tuple(w), alpha, 1e-9, boxes).upper_bps for boxes in (1, 10, 100, 1000)]
        assert all(u1 <= u0 + 1e-12 * abs(u0) for u0, u1 in zip(uppers, uppers[1:])), uppers
        # Stopped early or late, what it returns is a bound: every box's own bound holds.
        assert uppers[-1] >= grid_best(q, b, w, alpha) - 1e-6, (q, b, w, alpha, uppers)


def test_the_planner_restarts_sca_where_the_bound_finds_a_better_point():
    # One of the paper's SCA's local optima from tests/test_sca.py's instance set (an area corner,
    # Eve close, alpha < 0.3): found by searching that set, as the test there does.
    from bench.planner import hard_instances as hard

    paper = ScaPlanner(SYSTEM, PlannerParams())
    checked = ScaPlanner(SYSTEM, PlannerParams(certificate_max_boxes=BOXES))
    restarted = 0
    for q, b, w, alpha in hard(5000, seed=7):
        first = paper.plan(q, b, w, alpha)
        if first.objective_bps >= grid_best(q, b, w, alpha) - TOLERANCE:
            continue
        again = checked.plan(q, b, w, alpha)
        assert again.restarted and again.sca_objective_bps == first.objective_bps
        assert again.objective_trace_bps == first.objective_trace_bps  # the paper's pass, untouched
        assert again.objective_bps >= grid_best(q, b, w, alpha) - TOLERANCE
        assert again.objective_bps == pytest.approx(
            float(weighted_objective_bps(SYSTEM, alpha, again.uav_xy, b, w)), rel=1e-12, abs=1e-6
        )
        assert 0.0 <= again.optimality_gap_bps <= 2 * TOLERANCE
        restarted += 1
    assert restarted >= 1  # the set holds at least one local optimum of the paper's SCA
