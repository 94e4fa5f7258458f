"""The SCA loop of Algorithm 1 (isac_planner.sca.sca_iterations) around steps written out here:
when it stops, what it keeps, what it flags, and the tolerance it holds a step to. Written against
the mutants of sca.py that survived its guard tests (docs/mutation.md); a file of its own, so that
the mutation record's outcomes under the older guard files still hold (scripts/mutate.py)."""

from __future__ import annotations

import pytest

from isac_common.params import PlannerParams
from isac_planner.sca import sca_iterations

pytestmark = pytest.mark.unit

PARAMS = PlannerParams(sca_tolerance_bps=1.0, sca_max_iterations=20)


def scripted(values, problems=None):
    """A step that returns the points 1, 2, 3, ... in turn (None where ``values`` holds None), each
    point's true objective the value at its index; point 0 is the start, its value values[0]."""
    problems = problems or {}
    calls = []

    def step(q_r):
        k = len(calls) + 1
        calls.append(q_r)
        if k >= len(values):
            return k, None  # past the script: the same value as the last, a converged step
        return (None if values[k] is None else k), problems.get(k)

    def objective(q):
        return values[min(q, len(values) - 1)]

    return step, objective, calls


def test_it_stops_once_a_step_gains_no_more_than_the_tolerance_and_keeps_that_point():
    step, objective, calls = scripted([0.0, 100.0, 150.0, 150.5, 151.0, 152.0])
    best, trace, iterations, status, flagged = sca_iterations(0, step, objective, PARAMS)
    assert (best, trace, iterations, status, flagged) == (3, [0.0, 100.0, 150.0, 150.5], 3, 'converged', [])
    assert len(calls) == 3  # no step after it converged


def test_a_gain_of_exactly_the_tolerance_is_converged():
    step, objective, _ = scripted([0.0, 10.0, 11.0, 50.0])
    best, trace, iterations, status, _ = sca_iterations(0, step, objective, PARAMS)
    assert (best, trace, iterations, status) == (2, [0.0, 10.0, 11.0], 2, 'converged')


def test_an_equal_value_is_no_loss_it_converges_on_the_new_point():
    step, objective, _ = scripted([0.0, 10.0, 10.0, 50.0])
    best, trace, iterations, status, flagged = sca_iterations(0, step, objective, PARAMS)
    assert (best, trace, iterations, status, flagged) == (2, [0.0, 10.0, 10.0], 2, 'converged', [])


def test_a_loss_beyond_the_tolerance_is_flagged_and_the_best_point_kept():
    step, objective, calls = scripted([0.0, 10.0, 7.0, 50.0])
    best, trace, iterations, status, flagged = sca_iterations(0, step, objective, PARAMS)
    assert (best, trace, iterations, status) == (1, [0.0, 10.0], 2, 'solver_failed')
    assert flagged == ['iteration 2: objective fell by 3 bit/s; kept the best']
    assert len(calls) == 2


def test_a_loss_within_the_tolerance_is_round_off_unless_the_solver_said_something():
    step, objective, _ = scripted([0.0, 10.0, 9.5, 50.0])
    best, trace, iterations, status, flagged = sca_iterations(0, step, objective, PARAMS)
    assert (best, trace, iterations, status, flagged) == (1, [0.0, 10.0], 2, 'converged', [])
    step, objective, _ = scripted([0.0, 10.0, 9.0, 50.0])  # a loss of exactly the tolerance: round-off still
    assert sca_iterations(0, step, objective, PARAMS)[3:] == ('converged', [])
    step, objective, _ = scripted([0.0, 10.0, 9.5, 50.0], problems={2: 'Maximum_Iterations_Exceeded'})
    best, trace, iterations, status, flagged = sca_iterations(0, step, objective, PARAMS)
    assert (best, status) == (1, 'solver_failed')
    assert flagged == [
        'iteration 2: Maximum_Iterations_Exceeded',
        'iteration 2: objective fell by 0.5 bit/s; kept the best',
    ]


def test_a_non_finite_point_stops_the_loop_with_the_best_so_far():
    step, objective, calls = scripted([0.0, 10.0, None, 50.0])
    best, trace, iterations, status, flagged = sca_iterations(0, step, objective, PARAMS)
    assert (best, trace, iterations, status) == (1, [0.0, 10.0], 2, 'solver_failed')
    assert flagged == ['iteration 2: solver returned a non-finite point']
    assert len(calls) == 2


def test_a_problem_on_a_step_that_gains_is_flagged_and_the_point_taken():
    step, objective, _ = scripted([0.0, 10.0, 20.0, 20.5], problems={1: 'Restoration_Failed'})
    best, trace, iterations, status, flagged = sca_iterations(0, step, objective, PARAMS)
    assert (best, trace, status) == (3, [0.0, 10.0, 20.0, 20.5], 'converged')
    assert flagged == ['iteration 1: Restoration_Failed']


def test_the_iterations_stop_at_r_max_and_a_horizon_holds_each_of_its_slots_to_epsilon():
    values = [float(10 * k) for k in range(40)]
    step, objective, calls = scripted(values)
    best, trace, iterations, status, _ = sca_iterations(0, step, objective, PARAMS)
    assert (best, iterations, status, len(calls)) == (20, 20, 'max_iterations', 20)
    step, objective, calls = scripted(values)
    assert sca_iterations(0, step, objective, PARAMS, max_iterations=5)[2:4] == (5, 'max_iterations')
    # Five slots' objectives summed: the tolerance is 5 bit/s, so a gain of 4 is converged.
    step, objective, _ = scripted([0.0, 100.0, 104.0, 200.0])
    best, trace, iterations, status, _ = sca_iterations(0, step, objective, PARAMS, slots=5)
    assert (best, iterations, status) == (2, 2, 'converged')
    step, objective, _ = scripted([0.0, 100.0, 104.0, 200.0, 200.5])
    assert sca_iterations(0, step, objective, PARAMS, slots=1)[0] == 4
