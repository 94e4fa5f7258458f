"""sca.py's plan as the record it returns, and its CasADi subproblem solvers held to the exact one
point by point: written against the mutants of sca.py that survived its guard tests
(docs/mutation.md), in a file of its own so that the record's older outcomes still hold."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isac_common.params import PlannerParams, RadarParams, SensingParams, SystemParams
from isac_planner.horizon import HorizonPlanner
from isac_planner.sca import ScaPlanner
from isac_sensing.information import RangeInformation
from test_sca import random_instance

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()


def test_a_plan_without_the_global_check_claims_no_certificate_and_no_restart():
    rng = np.random.default_rng(3)
    q, b, w, alpha = random_instance(rng)
    result = ScaPlanner(SYSTEM, PlannerParams()).plan(q, b, w, alpha)
    assert result.certified is False and result.restarted is False
    assert math.isnan(result.upper_bound_bps) and math.isnan(result.final_objective_bps)
    horizon = HorizonPlanner(SYSTEM, PlannerParams(horizon_slots=3)).plan(
        q, np.array([b, b, b]), np.zeros((3, 2, 2)), np.array([w, w, w]), alpha
    )
    assert horizon.certified is False and horizon.restarted is False


def test_the_global_check_runs_with_a_single_box_and_not_with_none():
    rng = np.random.default_rng(4)
    q, b, w, alpha = random_instance(rng)
    one = ScaPlanner(SYSTEM, PlannerParams(certificate_max_boxes=1)).plan(q, b, w, alpha)
    assert math.isfinite(one.upper_bound_bps) and one.upper_bound_bps >= one.objective_bps - 1e-6
    assert math.isnan(ScaPlanner(SYSTEM, PlannerParams(certificate_max_boxes=0)).plan(q, b, w, alpha).upper_bound_bps)


def test_a_slot_that_closes_in_on_bob_takes_no_sca_iteration():
    information = RangeInformation(SYSTEM, RadarParams(model='waveform'), SensingParams())
    planner = ScaPlanner(SYSTEM, PlannerParams(sensing='bob'), information=information)
    uav, bob, eve = np.array([100.0, 100.0]), np.array([900.0, 900.0]), np.array([500.0, 100.0])
    result = planner.plan(uav, bob, eve, 0.5, np.diag([16.0, 16.0]))
    assert result.status == 'closing_in' and result.iterations == 0
    assert result.objective_trace_bps == [pytest.approx(result.objective_bps)]


def test_a_non_finite_point_from_the_subproblem_stops_the_slot_as_a_failed_solve():
    """The subproblem's point made non-finite in either coordinate (the solver's own object,
    replaced on this planner only): the slot keeps its start and says why."""
    rng = np.random.default_rng(5)
    q, b, w, alpha = random_instance(rng)
    for bad in ((math.nan, 500.0), (500.0, math.inf)):
        planner = ScaPlanner(SYSTEM, PlannerParams())
        planner._exact.solve = lambda *args, bad=bad, **kwargs: bad
        result = planner.plan(q, b, w, alpha)
        assert result.status == 'solver_failed' and result.iterations == 1
        assert result.flagged == ['iteration 1: solver returned a non-finite point']
        np.testing.assert_allclose(result.uav_xy, np.clip(q, 0, 1000))


@pytest.mark.parametrize('solver', ['ipopt', 'sqpmethod'])
def test_each_casadi_solver_reaches_the_exact_solvers_point(solver):
    """The same SCA with the subproblem solved by CasADi's NLP instead of its optimality conditions:
    the same waypoint to 1 mm on 150 instances (the NLP's units, bounds, tolerances and starts all
    count here; the objective's agreement alone, to 1 kbit/s, let them drift)."""
    rng = np.random.default_rng(6)
    exact = ScaPlanner(SYSTEM, PlannerParams())
    other = ScaPlanner(SYSTEM, PlannerParams(solver=solver))
    worst = 0.0
    for _ in range(150):
        q, b, w, alpha = random_instance(rng)
        a, c = exact.plan(q, b, w, alpha), other.plan(q, b, w, alpha)
        if a.flagged or c.flagged:
            continue
        worst = max(worst, float(np.hypot(*(a.uav_xy - c.uav_xy))))
    assert worst < 1e-3, worst
