"""sca.py's CasADi subproblem (30) and the record around it: the NLP in another system than the
default (where an altitude of 50 m made H^2 in solver units 0.25 = 0.5 / 2, and a square area made
L_x and L_y interchangeable), what it is given (its start, its bounds), when a solver's stop is
trusted, what it prints, and the plan's record (its gap, its time, its restart at a tie). Written
against the mutants of sca.py that survived its guard tests (docs/mutation.md), each test seen to
fail on the mutants it names; a file of its own, so that the record's older outcomes still hold
(scripts/mutate.py).

Where a test needs a solver's stop that the real solvers do not give on demand (a status, a point
just outside the disk), the planner's own CasADi function is replaced on that one planner by an
object that records what it is called with and answers as told: only ``_solve_casadi``'s reading
of the answer is under test there; the real solvers are held to the exact one in the tests above
and in tests/test_sca_plan.py."""

from __future__ import annotations

import collections
import dataclasses
import math
import time

import numpy as np
import pytest

from bench.planner import hard_instances
from isac_common.params import PlannerParams, SystemParams
from isac_planner.sca import LENGTH_UNIT_M, SQP_START_FRACTION, PlanResult, ScaPlanner, sca_iterations
from test_sca_loop import PARAMS, scripted

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
# Not the default in the two ways the defaults hide: H = 80 m (H^2 = 0.64 solver units, where
# 0.8 ** 2 and 0.8 / 2 differ) and a 1000 m x 600 m area (L_x != L_y); a longer step too.
OTHER = SystemParams(altitude_m=80.0, area_y_m=600.0, v_max_mps=70.0)
# An area of 10 m x 10 m: its squared diagonal (0.02 in solver units) is the slack's largest value,
# which the NLP's bound on s (four times it) must not cut.
TINY = SystemParams(area_x_m=10.0, area_y_m=10.0, v_max_mps=20.0)
# sqpmethod's stop where it cannot improve: trusted only inside the disk (ScaPlanner._solve_casadi).
STOPPED = 'Search_Direction_Becomes_Too_Small'


def other_instance(rng, system):
    """q[n-1] anywhere in the system's area, a third of them within a step of a border, Bob and
    Eve anywhere, some of them close."""
    size = np.array([system.area_x_m, system.area_y_m])
    q = rng.uniform(0.0, 1.0, 2) * size
    if rng.random() < 0.33:
        axis = rng.integers(2)
        q[axis] = rng.choice([rng.uniform(0.0, 5.0), size[axis] - rng.uniform(0.0, 5.0)])
    b = rng.uniform(0.0, 1.0, 2) * size if rng.random() < 0.7 else q + rng.normal(0.0, 10.0, 2)
    w = rng.uniform(0.0, 1.0, 2) * size if rng.random() < 0.7 else q + rng.normal(0.0, 30.0, 2)
    return q, np.clip(b, 0.0, size), np.clip(w, 0.0, size), float(rng.uniform(0.0, 1.0))


def counting_statuses(planner):
    """Counts the return status of each subproblem the planner's CasADi solver ends, from now on."""
    solve, statuses = planner._solve_casadi, collections.Counter()

    def counted(*args, **kwargs):
        answer = solve(*args, **kwargs)
        statuses[planner._solver.stats()['return_status']] += 1
        return answer

    planner._solve_casadi = counted
    return statuses


@pytest.mark.parametrize('system', [OTHER, TINY], ids=['80m-oblong', '10m-area'])
@pytest.mark.parametrize('solver', ['ipopt', 'sqpmethod'])
def test_each_casadi_solver_reaches_the_exact_point_in_other_systems(solver, system):
    """The NLP's H^2, in its rate and its minorant, its bounds on x and y against L_x and L_y, and
    its bound on the slack in a small area: the same waypoint as the exact solver to 1 cm on 200
    instances, at most 3 % of them flagged (sqpmethod's worst unflagged on 1000 hard default slots
    is 5 mm), and every IPOPT solve to its own tolerance."""
    rng = np.random.default_rng(8)
    exact = ScaPlanner(system, PlannerParams())
    other = ScaPlanner(system, PlannerParams(solver=solver))
    statuses = counting_statuses(other)
    worst, flagged = 0.0, 0
    for _ in range(200):
        q, b, w, alpha = other_instance(rng, system)
        a, c = exact.plan(q, b, w, alpha), other.plan(q, b, w, alpha)
        assert not a.flagged
        if c.flagged:
            flagged += 1
            continue
        worst = max(worst, float(np.hypot(*(a.uav_xy - c.uav_xy))))
    assert worst < 1e-2, worst
    assert flagged <= 6, flagged
    if solver == 'ipopt':
        # IPOPT's acceptable level (a looser stop after 15 iterations at it) never ends a solve.
        assert set(statuses) == {'Solve_Succeeded'}, statuses


@pytest.mark.parametrize('solver', ['ipopt', 'sqpmethod'])
def test_a_casadi_planner_solves_with_the_nlp_it_built_once(solver):
    """The planner builds its NLP in its constructor and every subproblem is solved by it (only
    the benchmark's baseline rebuilds): after a plan, that function has run, to a stop it names."""
    planner = ScaPlanner(SYSTEM, PlannerParams(solver=solver))
    assert planner.rebuild_every_iteration is False
    result = planner.plan(np.array([500.0, 500.0]), np.array([100.0, 100.0]), np.array([700.0, 700.0]), 0.5)
    assert result.iterations >= 1 and not result.flagged
    stats = planner._solver.stats()
    assert stats['return_status'] in ('Solve_Succeeded', STOPPED) and stats['iter_count'] >= 1


def test_sqpmethod_meets_its_own_tolerances_on_hard_slots():
    """sqpmethod's primal and dual tolerances are ones it reaches: the last subproblem of a slot
    ends Solve_Succeeded on 988 of 1000 hard slots (measured), not by a step too small; here at
    least 90 % of 200."""
    planner = ScaPlanner(SYSTEM, PlannerParams(solver='sqpmethod'))
    statuses = collections.Counter()
    for q, b, w, alpha in hard_instances(200, seed=11):
        planner.plan(q, b, w, alpha)
        statuses[planner._solver.stats()['return_status']] += 1
    assert statuses['Solve_Succeeded'] >= 180, statuses


def test_the_nlps_objective_stays_defined_wherever_the_line_search_may_look():
    """s >= 0 is only a bound: sqpmethod's line search may evaluate (30) below it, and the rate of
    Eve there reads s no lower than just above -H^2, where H^2 + s > 0 keeps the log defined."""
    planner = ScaPlanner(SYSTEM, PlannerParams(solver='sqpmethod'))
    objective = planner._solver.get_function('nlp_fg')  # f and g, as sqpmethod evaluates them
    h2 = (SYSTEM.altitude_m / LENGTH_UNIT_M) ** 2
    p = [5.0, 5.0, 4.0, 4.0, 6.0, 6.0, 5.0, 5.0, 0.5]
    for s in (0.0, -0.5 * h2, -0.99 * h2, -h2, -10.0 * h2, -1e3):
        value = float(objective(x=[5.0, 5.0, s], p=p)['f'])
        assert math.isfinite(value), (s, value)


@pytest.mark.parametrize('solver', ['ipopt', 'sqpmethod'])
def test_a_subproblem_the_solver_cannot_solve_is_named_not_raised(solver):
    """A parameter the solver cannot evaluate (a NaN Bob) ends the solve with its status as the
    problem: the slot is flagged, the planner's loop goes on (error_on_fail off)."""
    planner = ScaPlanner(SYSTEM, PlannerParams(solver=solver))
    xy, problem = planner._solve_casadi((500.0, 500.0), (math.nan, math.nan), (700.0, 700.0), (500.0, 500.0), 0.5)
    assert isinstance(problem, str) and problem


@pytest.mark.parametrize('solver', ['ipopt', 'sqpmethod'])
def test_the_casadi_solvers_print_nothing(solver, capfd):
    """The planner runs in a node at 10 Hz: neither solver, nor sqpmethod's QP solver, writes to
    the terminal on a plan (their prints, timings, headers and iterations all off)."""
    planner = ScaPlanner(SYSTEM, PlannerParams(solver=solver))
    for q, b, w, alpha in hard_instances(5, seed=3):
        planner.plan(q, b, w, alpha)
    out, err = capfd.readouterr()
    assert out == '' and err == '', (out[:300], err[:300])


class AnsweringSolver:
    """Stands for the planner's CasADi function: records each call's arguments and answers with
    the point (in metres) and the stats it was given."""

    def __init__(self, xy=(0.0, 0.0), stats=None):
        self.xy, self._stats, self.calls = xy, dict(stats or {}), []

    def __call__(self, **kwargs):
        self.calls.append(kwargs)
        return {'x': np.array([self.xy[0] / LENGTH_UNIT_M, self.xy[1] / LENGTH_UNIT_M, 0.0])}

    def stats(self):
        return dict(self._stats)


def answered(xy, stats, start=(0.0, 0.0), solver='sqpmethod'):
    """_solve_casadi's verdict on an answer, from the corner (0, 0), where the distances from the
    start are exact in floating point."""
    planner = ScaPlanner(SYSTEM, PlannerParams(solver=solver))
    planner._solver = AnsweringSolver(xy, stats)
    return planner._solve_casadi(start, (300.0, 300.0), (600.0, 100.0), start, 0.5)


def test_a_solvers_stop_is_trusted_on_success_or_a_step_too_small_inside_the_disk():
    radius = SYSTEM.step_m
    # Success is trusted wherever it lands (the point is projected onto the set afterwards).
    assert answered((10.0, 0.0), {'success': True})[1] is None
    # Stats that say nothing are not a success.
    assert answered((0.0, 0.0), {})[1] == 'solver failed'
    # A step too small: trusted inside the disk, at its edge and within a millionth of the radius beyond.
    for xy in ((0.0, 0.0), (radius, 0.0), (radius * (1.0 + 0.5e-6), 0.0), (radius * (1.0 + 1e-6), 0.0)):
        assert answered(xy, {'success': False, 'return_status': STOPPED})[1] is None, xy
    # ... and not beyond: along x or along y.
    for xy in ((radius * (1.0 + 2e-6), 0.0), (0.0, 1.5 * radius), (1.5 * radius, 0.0)):
        assert answered(xy, {'success': False, 'return_status': STOPPED}) == (xy, STOPPED), xy
    # Any other stop is not trusted, inside the disk too, and is named.
    for status in ('Maximum_Iterations_Exceeded', 'User_Requested_Stop'):
        assert answered((0.0, 0.0), {'success': False, 'return_status': status})[1] == status


def test_the_nlp_is_bounded_to_the_disks_square_within_the_area_and_starts_with_the_slack_at_eve():
    """What each subproblem is given, in solver units: x and y bounded by the square around the
    disk (cut to the area: L_x along x, L_y along y), s from 0; the start q^r (sqpmethod's first
    subproblem of a slot: its start off the centre, ScaPlanner._sqp_start) with s at its squared
    distance to Eve."""
    radius, unit = OTHER.step_m, LENGTH_UNIT_M
    bob, eve = (300.0, 200.0), (650.0, 420.0)
    for solver in ('ipopt', 'sqpmethod'):
        for start in ((500.0, 300.0), (998.0, 598.0), (2.0, 1.0), (997.0, 1.0)):
            planner = ScaPlanner(OTHER, PlannerParams(solver=solver))
            answer = AnsweringSolver(start, {'success': True})
            planner._solver = answer
            planner._solve_casadi(start, bob, eve, start, 0.5)
            # A later iteration's q^r, away from the start.
            q_r = (start[0] + (0.5 if start[0] < 500 else -0.5), start[1] + (0.3 if start[1] < 300 else -0.3))
            planner._solve_casadi(q_r, bob, eve, start, 0.5)
            first, later = answer.calls
            for call in answer.calls:
                np.testing.assert_allclose(
                    call['lbx'], [max(start[0] - radius, 0.0) / unit, max(start[1] - radius, 0.0) / unit, 0.0]
                )
                np.testing.assert_allclose(
                    call['ubx'][:2],
                    [min(start[0] + radius, OTHER.area_x_m) / unit, min(start[1] + radius, OTHER.area_y_m) / unit],
                )
            x0 = planner._sqp_start(start, bob, eve, 0.5) if solver == 'sqpmethod' else start
            for call, point in ((first, x0), (later, q_r)):
                want = [
                    point[0] / unit,
                    point[1] / unit,
                    ((point[0] - eve[0]) ** 2 + (point[1] - eve[1]) ** 2) / unit**2,
                ]
                np.testing.assert_allclose(call['x0'], want, rtol=1e-12, err_msg=f'{solver} {start}')
            if solver == 'sqpmethod' and start == (500.0, 300.0):
                assert np.hypot(x0[0] - start[0], x0[1] - start[1]) > 0.5 * radius  # off the centre


def test_sqpmethods_start_where_the_ascent_is_flat_tiny_or_undefined():
    """At Bob's own spot with alpha = 1 the gradient of (17) is zero: the start stays (no
    division by its norm); a tiny gradient (Bob a micrometre away) still gives a full step along
    it; a gradient that is not a number leaves the start."""
    sqp = ScaPlanner(SYSTEM, PlannerParams(solver='sqpmethod'))
    start = (400.0, 600.0)
    assert sqp._sqp_start(start, start, (900.0, 100.0), 1.0) == start
    near = (start[0] + 1e-6, start[1])
    assert 0.0 < math.hypot(*sqp._bound.gradient(*start, near, (900.0, 100.0), 1.0)) < 1.0
    x0 = sqp._sqp_start(start, near, (900.0, 100.0), 1.0)
    assert x0[0] - start[0] == pytest.approx(SQP_START_FRACTION * SYSTEM.step_m) and x0[1] == pytest.approx(start[1])
    assert sqp._sqp_start(start, (math.nan, math.nan), (900.0, 100.0), 0.5) == start


def test_sqpmethods_start_is_clipped_to_the_area_at_zero():
    """A start half a metre from the x = 0 (y = 0) border with the ascent pointing out: the start
    is cut back to the border itself, not short of it."""
    sqp = ScaPlanner(SYSTEM, PlannerParams(solver='sqpmethod'))
    x0 = sqp._sqp_start((0.5, 500.0), (0.0, 500.0), (900.0, 500.0), 1.0)
    assert x0 == (0.0, pytest.approx(500.0))
    y0 = sqp._sqp_start((500.0, 0.5), (500.0, 0.0), (500.0, 900.0), 1.0)
    assert y0 == (pytest.approx(500.0), 0.0)


def test_the_optimality_gap_is_the_bound_above_the_flown_point_and_never_negative():
    def record(upper):
        return PlanResult(np.zeros(2), [10.0, 25.0], 1, 'converged', 0.0, upper_bound_bps=upper)

    assert record(30.0).optimality_gap_bps == 5.0
    assert record(25.5).optimality_gap_bps == 0.5
    assert record(20.0).optimality_gap_bps == 0.0  # a bound below the point is the check's tolerance
    assert math.isnan(record(math.nan).optimality_gap_bps)
    assert record(30.0).start_projected is False  # said only where plan() projected the start


def test_the_plans_solve_time_is_its_own_wall_time():
    planner = ScaPlanner(SYSTEM, PlannerParams())
    before = time.perf_counter()
    result = planner.plan(np.array([500.0, 500.0]), np.array([100.0, 100.0]), np.array([700.0, 700.0]), 0.5)
    assert 0.0 < result.solve_time_s <= time.perf_counter() - before


def test_a_global_check_whose_best_is_only_the_tolerance_above_sca_restarts_nothing():
    """SCA runs again only from a point better than its own by more than the check's tolerance:
    at exactly the tolerance above, the plan stands (and by a bit/s more, it restarts)."""
    q, b, w, alpha = hard_instances(1, seed=12)[0]
    params = PlannerParams(certificate_max_boxes=50)
    sca_value = max(ScaPlanner(SYSTEM, PlannerParams()).plan(q, b, w, alpha).objective_trace_bps)
    for above, restarts in ((params.certificate_tolerance_bps, False), (params.certificate_tolerance_bps + 1.0, True)):
        planner = ScaPlanner(SYSTEM, params)
        real = planner._bound.bound

        def bound(*args, above=above, real=real, **kwargs):
            return dataclasses.replace(real(*args, **kwargs), best_bps=sca_value + above)

        planner._bound.bound = bound
        result = planner.plan(q, b, w, alpha)
        assert result.restarted is restarts, above


def test_the_loop_holds_one_slot_to_the_tolerance_itself():
    """sca_iterations of one slot (the default) stops at a gain of the tolerance, not twice it."""
    step, objective, _ = scripted([0.0, 1.5, 3.0, 3.2, 9.0])
    best, trace, iterations, status, _ = sca_iterations(0, step, objective, PARAMS)
    assert (best, trace, iterations, status) == (3, [0.0, 1.5, 3.0, 3.2], 3, 'converged')


def test_a_loss_is_measured_from_the_last_value_not_the_first_step():
    """A loss after two gains is measured from the best so far: 5 bit/s below 20 is flagged,
    although it is above the first step's 10."""
    step, objective, _ = scripted([0.0, 10.0, 20.0, 15.0])
    best, trace, iterations, status, flagged = sca_iterations(0, step, objective, PARAMS)
    assert (best, trace, iterations, status) == (2, [0.0, 10.0, 20.0], 3, 'solver_failed')
    assert flagged == ['iteration 3: objective fell by 5 bit/s; kept the best']


def test_the_planners_options_are_keyword_only():
    """rebuild_every_iteration and information are named at every call: a third positional
    argument is refused rather than taken for one of them."""
    with pytest.raises(TypeError):
        ScaPlanner(SYSTEM, PlannerParams(), True)


def test_ipopt_solves_every_subproblem_to_its_own_tolerance():
    """IPOPT's acceptable level (a looser stop, taken after 15 iterations at it) never ends a
    subproblem: every solve of 250 uniform slots ends Solve_Succeeded (all 4666 solves of 1000 hard
    and 1000 uniform slots, measured; the first subproblem of a slot, from the disk's centre, takes
    up to 22 iterations)."""
    from bench.planner import uniform_instances

    planner = ScaPlanner(SYSTEM, PlannerParams(solver='ipopt'))
    statuses = counting_statuses(planner)
    for q, b, w, alpha in uniform_instances(250, seed=11):
        planner.plan(q, b, w, alpha)
    assert set(statuses) == {'Solve_Succeeded'}, statuses
