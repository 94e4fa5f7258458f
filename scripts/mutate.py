"""make mutate: mutation testing of the core modules with cosmic-ray, against the unit tier.

Each mutant is one small change to one line of an installed core module (an operator swapped, a
comparison turned, a number changed, a condition negated, a loop skipped); the module's unit tests
run against it, and a mutant they do not fail *survived*. cosmic-ray mutates the file in place,
so it works on the installed copy under ros_ws/install (what the tests import) and restores it
after each mutant; `make setup` afterwards rebuilds that copy from the sources in any case.

    scripts/isac-env python scripts/mutate.py [MODULE ...]   # default: every module below
    make mutate [MUTATE_MODULES='slots model']

Writes build/mutate/<module>.sqlite (cosmic-ray's session: a second run goes on where the first
stopped), docs/mutation.json (what each module's session measured, committed, so that a fresh
checkout can report it and a new session need not run again a mutant whose module and tests are
unchanged since) and docs/mutation.md (per module: mutants, killed, survived, the survivors by line).
Not in CI: it takes minutes to hours per module (a pytest process per mutant). Two modules never
run at once in one checkout: the one's tests import the other, whose installed copy holds a mutant
while it runs (a baseline that failed so, 2026-12-21, is how this was found); run them one after
the other, or in separate clones.
"""

from __future__ import annotations

import argparse
import ast
import datetime
import hashlib
import json
import os
import pathlib
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
SITE = 'lib/python3.11/site-packages'
OUT = ROOT / 'build' / 'mutate'
REPORT = ROOT / 'docs' / 'mutation.md'
RECORD = ROOT / 'docs' / 'mutation.json'

# The tracker's components are tested together, through the tracker as well as one by one.
TRACKER_TESTS = [
    'tests/test_ekf.py',
    'tests/test_association.py',
    'tests/test_doppler.py',
    'tests/test_tracker_parts.py',
]
# module -> (package, the unit-tier test files that guard it)
MODULES = {
    # test_slots_leads.py: written against the survivors of the run of 2026-12-22 (jammer_node's lead).
    'slots': ('isac_common', ['tests/test_slots.py', 'tests/test_slots_leads.py']),
    # The models are exercised through the trackers' Jacobians and Doppler as much as one by one.
    'model': ('isac_common', ['tests/test_model.py', 'tests/test_doppler.py', 'tests/test_ekf.py']),
    'state': ('isac_tracker', TRACKER_TESTS),
    'predictor': ('isac_tracker', TRACKER_TESTS),
    'updater': ('isac_tracker', TRACKER_TESTS),
    'gate': ('isac_tracker', TRACKER_TESTS),
    'association': ('isac_tracker', TRACKER_TESTS),
    'initiator': ('isac_tracker', TRACKER_TESTS),
    'ekf': ('isac_tracker', TRACKER_TESTS),
    'sensing': ('isac_sensing', ['tests/test_sensing.py']),
    'sca': (
        'isac_planner',
        [
            # Written against the survivors of the second run of 2026-12-22; first, so that a mutant it
            # kills (a few seconds) does not wait for the files below (half a minute), which it survived.
            'tests/test_sca_solvers.py',
            'tests/test_sca.py',
            'tests/test_certificate.py',
            'tests/test_keep_sensing.py',
            'tests/test_find_eve.py',
            # Written against the survivors of the first run of 2026-12-22 (its outcomes under the four above hold).
            'tests/test_sca_loop.py',
            'tests/test_sca_plan.py',
        ],
    ),
    # The restricted subproblem (planner.sensing) is held to its grid in test_keep_sensing.py.
    'subproblem': (
        'isac_planner',
        [
            # Written against the survivors of the run of 2026-12-22 from 731 of 1036 on (first, as each
            # file below was before it: a mutant it kills does not wait for the others).
            'tests/test_subproblem_alpha.py',
            # Written against the survivors that test_subproblem_bounds.py left.
            'tests/test_subproblem_limits.py',
            # Written against the survivors the run had reached at 731 of 1036 on 2026-12-22.
            'tests/test_subproblem_bounds.py',
            # Written against the survivors of the run of 2026-12-22 (first: a mutant it kills does not
            # wait for the grid checks of the files below, which it survived).
            'tests/test_subproblem_parts.py',
            'tests/test_subproblem.py',
            'tests/test_sca.py',
            'tests/test_keep_sensing.py',
        ],
    ),
    'eve_source': ('isac_planner', ['tests/test_eve.py']),
    'find_eve': ('isac_planner', ['tests/test_find_eve.py']),
}
# Tests that take most of a module's run (the grid checks over thousands of instances) run last,
# by scripts/mutate_order.py: a mutant that a quick test kills does not wait for them.
RUN_LAST = {
    'sca': ['test_sca_reaches_the_dense_grid_optimum_on_10000_instances'],
    'subproblem': ['test_sca_reaches_the_dense_grid_optimum_on_10000_instances'],
}

# The operators left out: swaps to bitwise, shift, power, modulo and floor-division operators
# (code with no such operator gains nothing from a mutant that invents one), identity and
# membership replacing an ordering or equality, and the deletion of unary operators other than
# negation. What stays: + <-> -, * <-> /, every ordering and equality swap, and/or, not,
# True/False, numbers, break/continue, exceptions, zero-iteration loops.
EXCLUDED_OPERATORS = [
    r'core/ReplaceBinaryOperator_\w+_(FloorDiv|Mod|Pow|RShift|LShift|BitOr|BitAnd|BitXor)$',
    # From |: the only | in these modules is in type annotations (X | None), which are never
    # evaluated (from __future__ import annotations): every such mutant is equivalent.
    r'core/ReplaceBinaryOperator_BitOr_\w+$',
    r'core/ReplaceBinaryOperator_(Add_(Mul|Div)|Sub_(Mul|Div)|Mul_(Add|Sub)|Div_(Add|Sub))$',
    r'core/ReplaceComparisonOperator_(Eq|NotEq|Lt|LtE|Gt|GtE)_(Is|IsNot|In|NotIn)$',
    r'core/ReplaceUnaryOperator_\w*(Invert|UAdd)\w*$',
    r'core/(VariableReplacer|VariableInserter|RemoveDecorator)$',
]


# Survivors held equivalent (no test can tell them from the code), by module, a piece of the
# mutated line and the operator: the report names the reason beside each.
EQUIVALENT = [
    (
        'sca',
        "LENGTH_UNIT_M = 100.0  # the solver's unit of length",
        'NumberReplacer',
        "the CasADi NLP's unit of length (the exact solver has none): a scale of its variables, the same "
        "point to the solvers' tolerance (tests/test_sca_plan.py holds IPOPT and sqpmethod to the exact "
        "solver's waypoint to 1 mm with it at 101 m)",
    ),
    (
        'sca',
        "RATE_UNIT_BPS = 1e6  # the solver's unit of rate (Mbit/s)",
        'NumberReplacer',
        "the CasADi NLP's unit of rate: a scale of its objective, the same point (checked as the unit of length)",
    ),
    (
        'sca',
        "'ipopt.print_level': 0,",
        'NumberReplacer',
        "IPOPT's verbosity: what it prints, not what it solves",
    ),
    (
        'sca',
        "'ipopt.bound_push': 1e-6,",
        'NumberReplacer',
        'how far inside its bounds IPOPT starts (1 + 1e-6 for 1e-6): its iterations, not its point '
        '(the same waypoint to 1 mm, tests/test_sca_plan.py)',
    ),
    (
        'sca',
        'LN2 = math.log(2.0)',
        'NumberReplacer',
        "ln 2 divides every rate of the NLP alike (Bob's minorant and Eve's rate): a scale of its "
        'objective, the same point (log 1 = 0 for it is killed)',
    ),
    (
        'sca',
        ') * (u - u_r)',
        'ReplaceBinaryOperator_Sub_Add',
        "(u + u^r) for (u - u^r) shifts Bob's minorant by 2 u^r times its slope, a constant of the NLP's "
        'variables: the same maximiser',
    ),
    (
        'sca',
        "if solver == 'ipopt':",
        'ReplaceComparisonOperator_Eq_LtE',
        "the NLP is built for planner.solver 'ipopt' or 'sqpmethod' only (its spec's choices; 'exact' "
        "builds none): 'sqpmethod' sorts after 'ipopt', so <= and == agree on both",
    ),
    (
        'sca',
        "self._solver = None if params.solver == 'exact' else",
        'ReplaceComparisonOperator_Eq_LtE',
        "planner.solver is 'exact', 'ipopt' or 'sqpmethod' (its spec's choices): the other two sort "
        "after 'exact', so <= and == agree on all three",
    ),
    (
        'sca',
        "if self.params.solver == 'sqpmethod' and q_r == start:",
        'ReplaceComparisonOperator_Eq_GtE',
        "of the spec's choices that reach the NLP ('exact' never does), only 'sqpmethod' sorts at or after "
        "'sqpmethod': >= and == agree (q_r >= start, the same operator on the line, is killed)",
    ),
    (
        'sca',
        'if self.params.certificate_max_boxes > 0 and kept is None:',
        'ReplaceComparisonOperator_Gt_NotEq',
        'planner.certificate_max_boxes is never negative (its spec: from 0): > 0 and != 0 agree',
    ),
    (
        'sca',
        'self._lbg = [-ca.inf, -ca.inf]',
        'ReplaceUnaryOperator_USub_Not',
        'not inf is False, a lower bound of 0: on |q - q[n-1]|^2, never negative, no bound at all; on '
        "s - (29) it puts s on its bound (29), where the optimum has it anyway (Eve's rate falls as s "
        'grows, so with alpha < 1 s rises to its bound; at alpha = 1 s is in no term), and with s >= 0 '
        'either form admits the same q: where (29) >= 0',
    ),
    (
        'sca',
        "'qpsol_options': {'print_iter': False, 'print_header': False, 'print_info': False,",
        'ReplaceFalseWithTrue',
        "qrqp's print_info: with it on, the QPs of 1000 hard and 1000 uniform slots, the 13 flagged among "
        'them included, printed nothing (measured): it prints on events none of them met (tests/'
        'test_sca_solvers.py holds the terminal empty, and the other prints of this line are killed there)',
    ),
    (
        'sca',
        "'ipopt.mu_init': 1e-5,",
        'NumberReplacer',
        "IPOPT's initial barrier parameter: its iterations (p99 17 -> 22 over 4666 subproblems of 2000 "
        'slots, measured; bench/planner.py times them), not its point (the same waypoints)',
    ),
    (
        'sca',
        "'max_iter': 100,",
        'NumberReplacer',
        "sqpmethod's cap on iterations: no subproblem comes near it (at most 23 over 4673 subproblems of "
        '2000 hard and uniform slots, measured), so 99 and 101 stop each one where 100 does',
    ),
    (
        'sca',
        "'tol_pr': 1e-10,",
        'NumberReplacer',
        "sqpmethod's primal tolerance at 1 for 1e-10: each QP step meets the linearised constraints, so the "
        'iterates where it stops are primal feasible far below either: over 4673 subproblems one status '
        'changed and no waypoint moved (measured; its negative, never met, is killed)',
    ),
    (
        'sca',
        'big_s = float(np.sum(area**2)) * 4.0',
        'NumberReplacer',
        "the slack's upper bound is never active: s <= (29) <= |q - w|^2 (a tangent of a convex function "
        "lies below it), at most the area's squared diagonal, which 3 and 5 times it both exceed (the "
        'sum of cubes of the sides, below it in a 10 m area, is killed)',
    ),
    (
        'sca',
        'p = np.array([*q_r, *bob, *eve, *start, 0.0]) / LENGTH_UNIT_M',
        'NumberReplacer',
        "the last entry is alpha's place, written by the line after (p[_P_ALPHA] = alpha): its "
        'placeholder is never read',
    ),
    (
        'sca',
        'iterations = 0',
        'NumberReplacer',
        'the loop runs at least once (planner.sca_max_iterations and horizon_sca_max_iterations are from 1 '
        'by their specs; a max_iterations of 0 falls back to them) and sets iterations: the first value is '
        'never returned',
    ),
    (
        'find_eve',
        'STEP_SHARES = (1.0, 0.5)',
        'NumberReplacer',
        'a step beyond V_max dt is made feasible by projection onto the disk, whose edge the full step '
        'already reaches (2.0 for 1.0: the same candidates), and -0.5 for 0.5 is the half ring reflected '
        'through the start, the same points again (the headings are symmetric)',
    ),
    (
        'find_eve',
        '@functools.lru_cache(maxsize=8)',
        'NumberReplacer',
        "the cache's size decides how many clouds' sizes keep their pair indices, not what they are",
    ),
    (
        'find_eve',
        'raw = (start[0] + share * step_m * math.cos(a), start[1] + share * step_m * math.sin(a))',
        'ReplaceBinaryOperator_Add_Sub',
        'the DIRECTIONS headings are evenly spaced from 0, a set that a reflection in either axis maps onto '
        'itself: the candidates are the same points in another order, which decides only exact ties of both '
        'the pairs told apart and the expected objective',
    ),
    (
        'find_eve',
        'within = value >= best - share * abs(best)',
        'ReplaceComparisonOperator_GtE_Gt',
        'the best candidate is within at share > 0 either way; at share 0 nothing is within, every score is '
        '-inf, all tie and the best expected objective is taken: the same point',
    ),
    (
        'find_eve',
        'score = np.where(within, information, -np.inf)',
        'ReplaceUnaryOperator_USub_Not',
        'not inf is 0: a candidate outside the budget then scores 0, which ties the top only where no '
        'candidate tells any pair apart, and then the best expected objective, within the budget, is taken',
    ),
    (
        'find_eve',
        'ties = np.flatnonzero(score >= top - INFORMATION_TIE)',
        'ReplaceComparisonOperator_GtE_Gt',
        'top is finite (the best candidate is always within), so the top itself is above top - 1e-9 either way',
    ),
    (
        'subproblem',
        'x = 0.5 * (lo + hi) if hi < math.inf else lo + 1.0 + abs(lo)',
        'ReplaceComparisonOperator_Lt_NotEq',
        "the bracket's upper end is inf or a point f was evaluated at, never NaN and never above inf: "
        '!= inf and < inf agree',
    ),
    (
        'subproblem',
        'if value < 0.0:',
        'ReplaceComparisonOperator_Lt_LtE',
        'a value of exactly 0 has returned on the line before: < 0 and <= 0 agree on what reaches here',
    ),
    (
        'subproblem',
        'nxt = x - value / slope if slope > 0.0 else math.inf',
        'ReplaceComparisonOperator_Gt_NotEq',
        'a Newton step on a negative slope always leaves the bracket (a negative value has just made x its '
        'lower end and the step goes down; a positive one its upper end and the step goes up), so it falls '
        'back as inf does',
    ),
    (
        'subproblem',
        'if value <= 0.0:',
        'ReplaceComparisonOperator_LtE_Lt',
        'at a value of exactly 0 the next Newton step is 0, and the step test returns the same z',
    ),
    (
        'subproblem',
        'if rho == 0.0:',
        'ReplaceComparisonOperator_Eq_LtE',
        'rho is a hypot, never negative: <= 0 and == 0 agree',
    ),
    (
        'subproblem',
        'else x + 2.0 * (x - lo)',
        'ReplaceBinaryOperator_Add_Sub',
        "_root's fall-back with no upper end yet, taken only at a negative value whose slope is not positive: its one caller, the secular equation, has a positive slope wherever its value is negative (rho > r, and d rho / d lambda = -(q - c)^T (lambda I - Hess phi)^-1 (q - c) / rho < 0 for a concave phi), so no solve reaches it. The fall-back itself doubles nothing (lo has just been set to x): noticed, see the module's notes",
    ),
    (
        'subproblem',
        'else x + 2.0 * (x - lo)',
        'ReplaceBinaryOperator_Sub_Add',
        "_root's fall-back with no upper end yet, taken only at a negative value whose slope is not positive: its one caller, the secular equation, has a positive slope wherever its value is negative (rho > r, and d rho / d lambda = -(q - c)^T (lambda I - Hess phi)^-1 (q - c) / rho < 0 for a concave phi), so no solve reaches it. The fall-back itself doubles nothing (lo has just been set to x): noticed, see the module's notes",
    ),
    (
        'subproblem',
        'else x + 2.0 * (x - lo)',
        'NumberReplacer',
        "_root's fall-back with no upper end yet, taken only at a negative value whose slope is not positive: its one caller, the secular equation, has a positive slope wherever its value is negative (rho > r, and d rho / d lambda = -(q - c)^T (lambda I - Hess phi)^-1 (q - c) / rho < 0 for a concave phi), so no solve reaches it. The fall-back itself doubles nothing (lo has just been set to x): noticed, see the module's notes",
    ),
    (
        'subproblem',
        'lo + 1.0 + abs(lo)',
        'NumberReplacer',
        'the start taken where none is given inside the bracket: its one caller starts at guess >= 1e-12 (1 + a) > 0 = lo, inside, and from any start above lo the same root follows',
    ),
    (
        'subproblem',
        'ROOT_ITERATIONS = 200',
        'NumberReplacer',
        'a cap no root comes near (Newton ends in a few steps and bisection in about 60), so 201 ends each where 200 does',
    ),
    (
        'subproblem',
        'if abs(nxt - x) <= _REL_TOL * (1.0 + abs(x)):',
        'ReplaceComparisonOperator_LtE_Lt',
        "the step test's edge and scale: < differs only at a step of exactly the tolerance, and (0 + |x|) only at a root near 0, where the root then ends one step later or on an exact zero, at the same root to round-off",
    ),
    (
        'subproblem',
        'if abs(nxt - x) <= _REL_TOL * (1.0 + abs(x)):',
        'NumberReplacer',
        "the step test's edge and scale: < differs only at a step of exactly the tolerance, and (0 + |x|) only at a root near 0, where the root then ends one step later or on an exact zero, at the same root to round-off",
    ),
    (
        'subproblem',
        'if value <= 0.0:',
        'NumberReplacer',
        "Newton comes down to the cubic's root from above, so its value stays positive until the step test ends it; <= -1 for <= 0 changes only a return at a value round-off took below 0, where the step test returns the same z",
    ),
    (
        'subproblem',
        'if step <= _REL_TOL * z:',
        'ReplaceComparisonOperator_LtE_Eq',
        'without the step test the monotone descent ends on the value test (round-off takes it to <= 0) or the cap, at the same z to round-off (to 1.2e-13 m over 4000 slots with the mutant)',
    ),
    (
        'subproblem',
        'scale = max(a, self.bandwidth_hz',
        'NumberReplacer',
        "the floor of the reach's bracket scale: the Eve term B gamma_w / (ln 2 H^2 (H^2 + gamma_w)) is positive on every system, so -1 never wins, and 1.0 wins only where both it and a are below 1 (a band below 0.7 H^2 Hz), where the same multiplier is bracketed from a higher start and found to REACH_TOL_M",
    ),
    (
        'subproblem',
        'if hi >= MAX_REACH_MULTIPLIER * scale:',
        'ReplaceComparisonOperator_GtE_Gt',
        'hi is scale 4^k, exact in floating point, and never equal to 1e12 scale (1e12 is no power of 4)',
    ),
    (
        'subproblem',
        'if value >= -REACH_TOL_M:',
        'ReplaceComparisonOperator_GtE_Gt',
        'differs only at an excess of exactly -1e-6 m, which then ends one halving later within the same tolerance',
    ),
    (
        'subproblem',
        'if hi - lo <= 1e-15 * hi:',
        'ReplaceComparisonOperator_LtE_Eq',
        "the bisection's end at a bracket collapsed to round-off: further halvings evaluate the same multiplier and end at REACH_ITERATIONS with the same best point",
    ),
    (
        'subproblem',
        'if hi - lo <= 1e-15 * hi:',
        'ReplaceComparisonOperator_LtE_Lt',
        "the bisection's end at a bracket collapsed to round-off: further halvings evaluate the same multiplier and end at REACH_ITERATIONS with the same best point",
    ),
    (
        'subproblem',
        'leaks = e > 0.0 and g_sq > 0.0',
        'ReplaceComparisonOperator_Gt_NotEq',
        'e = (1 - alpha) B gamma_w / ln 2 is never negative (alpha is held to [0, 1] by its spec) and g_sq is a sum of squares, so != 0 and > 0 agree; e > -1 takes alpha = 1 (e = 0) through the leaking path, whose Eve terms are then 0: the same points the long way (to 3e-13 m over 4000 slots with the mutant)',
    ),
    (
        'subproblem',
        'leaks = e > 0.0 and g_sq > 0.0',
        'NumberReplacer',
        'e = (1 - alpha) B gamma_w / ln 2 is never negative (alpha is held to [0, 1] by its spec) and g_sq is a sum of squares, so != 0 and > 0 agree; e > -1 takes alpha = 1 (e = 0) through the leaking path, whose Eve terms are then 0: the same points the long way (to 3e-13 m over 4000 slots with the mutant)',
    ),
    (
        'subproblem',
        'if g_sq > 0.0:',
        'ReplaceComparisonOperator_Gt_NotEq',
        'g_sq is a sum of squares: != 0 and > 0 agree',
    ),
    (
        'subproblem',
        'elif a == 0.0:',
        'ReplaceComparisonOperator_Eq_LtE',
        'a = alpha k is never negative, so <= 0 and == 0 agree; with == -1, a = 0 goes to the disk maximiser, which finds the same point along g (to 1.6e-13 m over 4000 slots with the mutant)',
    ),
    (
        'subproblem',
        'elif a == 0.0:',
        'NumberReplacer',
        'a = alpha k is never negative, so <= 0 and == 0 agree; with == -1, a = 0 goes to the disk maximiser, which finds the same point along g (to 1.6e-13 m over 4000 slots with the mutant)',
    ),
    (
        'subproblem',
        'if a == 0.0:',
        'ReplaceComparisonOperator_Eq_LtE',
        'a = alpha k is never negative: <= 0 and == 0 agree',
    ),
    (
        'subproblem',
        'elif e == 0.0 or along == 0.0:',
        'ReplaceComparisonOperator_Eq_Lt',
        "e is never negative, and exactly 1 only at one alpha within 1e-15 of 1: with e = 0 taken through Eve's cubic, tau is -to_b where L there is >= -H^2, and otherwise a point with L < 0 that the segment clamps to the same end as -to_b (to 7.3e-13 m over 4000 slots with the mutant)",
    ),
    (
        'subproblem',
        'elif e == 0.0 or along == 0.0:',
        'NumberReplacer',
        "e is never negative, and exactly 1 only at one alpha within 1e-15 of 1: with e = 0 taken through Eve's cubic, tau is -to_b where L there is >= -H^2, and otherwise a point with L < 0 that the segment clamps to the same end as -to_b (to 7.3e-13 m over 4000 slots with the mutant)",
    ),
    (
        'subproblem',
        '(unconstrained[1] - cy) ** 2 <= radius**2:',
        'ReplaceComparisonOperator_LtE_Lt',
        "differs only for an unconstrained point exactly on the circle, where the disk's maximiser returns that point",
    ),
    (
        'subproblem',
        '((0.0, 0.0), (0.0, 1.0)),',
        'NumberReplacer',
        "the point of the area's edge line x = 0 moved along it, to (0, -1): the same line, only the origin of its parameter moves (the same points to 2.3e-13 m over 4000 slots; a changed direction is another line, and is killed)",
    ),
    (
        'subproblem',
        '((self.area_x_m, 0.0), (0.0, 1.0)),',
        'NumberReplacer',
        "a point of the edge line x = L_x moved along it: the same line, only its parameter's origin moves",
    ),
    (
        'subproblem',
        '((0.0, 0.0), (1.0, 0.0)),',
        'NumberReplacer',
        "a point of the edge line y = 0 moved along it: the same line, only its parameter's origin moves",
    ),
    (
        'subproblem',
        '((0.0, self.area_y_m), (1.0, 0.0)),',
        'NumberReplacer',
        "a point of the edge line y = L_y moved along it: the same line, only its parameter's origin moves",
    ),
    (
        'subproblem',
        'return math.inf, 1.0',
        'NumberReplacer',
        'the slope given with an infinite value: any positive slope makes the Newton step -inf, outside the bracket, and bisection follows',
    ),
    (
        'subproblem',
        'if rho == 0.0:',
        'NumberReplacer',
        'rho = 0 needs q(lambda) = c exactly, 2a (b - c) + m(z(lambda)) g = 0, a coincidence of round-off that no slot reached (none of 4000 with the mutant, which would divide by 0 there)',
    ),
    (
        'subproblem',
        'if disc < 0.0:',
        'ReplaceComparisonOperator_Lt_LtE',
        "a line that only touches the step's circle gives one point, which is also the disk's maximiser or an end of the segment of the line that is active there, so dropping it changes no answer",
    ),
    (
        'subproblem',
        'return (lo, hi) if lo <= hi else None',
        'ReplaceComparisonOperator_LtE_Lt',
        'a one-point segment is a corner of C, an end of the segment of the line that cut it there (or a tangent point, as for disc above), so dropping it changes no answer',
    ),
    (
        'subproblem',
        'elif not -1e-9 <= value <= upper + 1e-9:',
        'ReplaceComparisonOperator_LtE_Lt',
        '< differs from <= only at a line exactly 1e-9 m outside the area, a tolerance either way',
    ),
    (
        'subproblem',
        'and -tol_xy <= x <= self.area_x_m + tol_xy',
        'ReplaceComparisonOperator_LtE_Lt',
        '< differs from <= only at a point exactly 1e-9 m outside the area, a tolerance either way',
    ),
    (
        'subproblem',
        'if abs(along) <= 1e-12:',
        'ReplaceComparisonOperator_LtE_Lt',
        "differs only at a rate of exactly 1e-12 along a cut's normal, where either branch gives the same segment",
    ),
    (
        'subproblem',
        'if at_p < -1e-9 * (1.0 + abs(c)):',
        'NumberReplacer',
        'the tolerance a line parallel to a cut is held to: the variants differ only for a line between 1e-9 / (1 + |c|) and 2e-9 (1 + |c|) m outside the cut, whose points are within that of C',
    ),
    (
        'subproblem',
        'if at_p < -1e-9 * (1.0 + abs(c)):',
        'ReplaceBinaryOperator_Mul_Div',
        'the tolerance a line parallel to a cut is held to: the variants differ only for a line between 1e-9 / (1 + |c|) and 2e-9 (1 + |c|) m outside the cut, whose points are within that of C',
    ),
    (
        'subproblem',
        'tol_l = 1e-12 * (1.0 + abs(l_0)',
        'NumberReplacer',
        "the round-off allowance of L(q) >= 0, 1e-12 of L's scale: its constant term (0, 1 or 2 of 1e-12) changes the allowance by at most 2e-12 where the scale is at least |g| (|c_x| + |c_y| + r), so no answer moves",
    ),
    (
        'subproblem',
        'm_c = e / (z_c * (z_c + gamma_e)) if z_c > 0.0 else e / (h2 * (h2 + gamma_e))',
        'ReplaceBinaryOperator_Div_Mul',
        "the start of Newton where z at the centre is not positive: z_c = H^2 + L(c) >= H^2 - r^2 (L(c) = ||c - w||^2 - ||c - q^r||^2, q^r in the disk), so only a step longer than the altitude reaches the fall-back, and a start changes Newton's steps, not its root",
    ),
    (
        'subproblem',
        'm_c = e / (z_c * (z_c + gamma_e)) if z_c > 0.0 else e / (h2 * (h2 + gamma_e))',
        'ReplaceComparisonOperator_Gt_NotEq',
        "the start of Newton where z at the centre is not positive: z_c = H^2 + L(c) >= H^2 - r^2 (L(c) = ||c - w||^2 - ||c - q^r||^2, q^r in the disk), so only a step longer than the altitude reaches the fall-back, and a start changes Newton's steps, not its root",
    ),
    (
        'subproblem',
        'guess = max(pull / radius - 2.0 * a, 1e-12 * (1.0 + a))',
        'ReplaceBinaryOperator_Mul_Div',
        "the floor of Newton's start, met only where pull / r - 2a is below it (the multiplier near 0): a start, which changes Newton's steps, not its root (the start itself is held to its root by test_subproblem_bounds.py, which kills the 3a for 2a)",
    ),
    (
        'subproblem',
        'guess = max(pull / radius - 2.0 * a, 1e-12 * (1.0 + a))',
        'NumberReplacer',
        "the floor of Newton's start, met only where pull / r - 2a is below it (the multiplier near 0): a start, which changes Newton's steps, not its root (the start itself is held to its root by test_subproblem_bounds.py, which kills the 3a for 2a)",
    ),
    (
        'subproblem',
        'z = h2 + max(l_0 + gx * x + gy * y, 0.0)',
        'NumberReplacer',
        'L is below 0 on C only by round-off (C holds L >= -tol_l), where max(L, -1) and max(L, 0) differ by that round-off; max(L, 1), which is not equivalent, is killed by test_subproblem_bounds.py (phi against sampled C)',
    ),
    (
        'subproblem',
        'math.hypot(point[0] - bx, point[1] - by) <= reach_m:',
        'ReplaceComparisonOperator_LtE_Lt',
        "differs only for a point exactly at reach, which then goes to the multiplier's bisection, and that ends within REACH_TOL_M of it (no point moved over 4000 slots with the mutant); the == mutant, which sends every point within reach there, is killed by test_subproblem_limits.py (with phi constant the bisection takes the point nearest Bob)",
    ),
    (
        'subproblem',
        'nxt = 0.5 * (lo + hi) if hi < math.inf else',
        'ReplaceComparisonOperator_Lt_NotEq',
        "the bracket's upper end is inf or a point f was evaluated at, never NaN and never above inf: != inf and < inf agree",
    ),
    (
        'subproblem',
        'tol_l = 1e-12 * (1.0 + abs(l_0)',
        'ReplaceBinaryOperator_Add_Sub',
        'the round-off allowance of L(q) >= 0 with -|l_0| for +|l_0|: it matters only where the line L = 0 crosses the disk, and there |l_0| = |(w - q^r).(w + q^r)| <= |g| (|q^r| + r), so a point moves by at most 2e-12 (|q^r| + r) m, 3e-9 m in a 1 km area (none moved over 4000 slots with the mutant)',
    ),
    (
        'subproblem',
        '(x - cx) ** 2 + (y - cy) ** 2 <= radius * radius * (1.0 + 1e-10) + 1e-18',
        'ReplaceBinaryOperator_Add_Sub',
        "the absolute 1e-18 m^2 of the disk's allowance outweighs its relative 1e-10 r^2 only for a step under 1e-4 m, and there the answer moves by less than the step (to q^r); no point moved over 4000 slots with the mutant",
    ),
    (
        'subproblem',
        'm_c = e / (z_c * (z_c + gamma_e)) if z_c > 0.0 else e / (h2 * (h2 + gamma_e))',
        'NumberReplacer',
        "the edge of the fall-back of Newton's start (z_c > 1 or > -1 for > 0): both branches are starts, which change Newton's steps and not its root, and z_c is below H^2 - r^2 only for a step longer than the altitude",
    ),
    (
        'subproblem',
        'nxt = 0.5 * (lo + hi) if hi < math.inf else',
        'ReplaceComparisonOperator_Lt_LtE',
        "<= inf sends hi = inf to bisection too, which happens only where the doubling would be taken, and that is unreachable from _root's one caller (see the doubling's mutants)",
    ),
    (
        'subproblem',
        'return 0.0 if along * along <= 1e-24 * g_sq else along',
        'ReplaceComparisonOperator_LtE_Lt',
        'differs only at a rate exactly at the round-off threshold, where 0 and the rate itself (1e-12 |g|) move no answer',
    ),
    (
        'subproblem',
        'if z_0 > 0.0:',
        'ReplaceComparisonOperator_Gt_NotEq',
        'z_0 = max(shift, 0) is never negative: != 0 and > 0 agree',
    ),
    (
        'subproblem',
        'if a > 0.0:',
        'ReplaceComparisonOperator_Gt_NotEq',
        'a = alpha k is never negative: != 0 and > 0 agree',
    ),
    (
        'subproblem',
        'if g_sq > 0.0:',
        'ReplaceComparisonOperator_Gt_GtE',
        'in the feasible segment: with g = 0 (Eve at q^r) L(q) = ||q^r - w||^2 = 0 everywhere, so at_p = l_0 = 0 and the block cuts nothing; the same line in step 3 divides by |g| = 0 there, and that mutant is killed',
    ),
    (
        'subproblem',
        'lo, hi = hi, 4.0 * hi',
        'NumberReplacer',
        "the bracket's growth factor: 5 brackets the same multiplier, and the bisection ends within REACH_TOL_M of the reach's circle either way (points within 3.4e-6 m of each other over 4000 slots); the solves it takes are held to 40 by test_subproblem_bounds.py",
    ),
    (
        'subproblem',
        'else x + 2.0 * (x - lo)',
        'ReplaceBinaryOperator_Mul_Div',
        "_root's fall-back with no upper end yet, taken only at a negative value whose slope is not positive: its one caller, the secular equation, has a positive slope wherever its value is negative (rho > r, and d rho / d lambda = -(q - c)^T (lambda I - Hess phi)^-1 (q - c) / rho < 0 for a concave phi), so no solve reaches it. The fall-back itself doubles nothing (lo has just been set to x): noticed, see the module's notes",
    ),
    (
        'subproblem',
        'elif e == 0.0 or along == 0.0:',
        'ReplaceComparisonOperator_Eq_LtE',
        'e is never negative: <= 0 and == 0 agree',
    ),
    (
        'subproblem',
        '(x - cx) ** 2 + (y - cy) ** 2 <= radius * radius * (1.0 + 1e-10) + 1e-18',
        'ReplaceComparisonOperator_LtE_Lt',
        "< differs from <= only at a point exactly at the disk's allowance, a tolerance either way",
    ),
    (
        'subproblem',
        'while value > 0.0:',
        'ReplaceComparisonOperator_Gt_GtE',
        "differs only at an excess of exactly 0 at a bracket's end, where the bracket grows once more and the bisection ends within REACH_TOL_M all the same",
    ),
    (
        'subproblem',
        'if value > 0.0:',
        'ReplaceComparisonOperator_Gt_GtE',
        "differs only at an excess of exactly 0, which >= takes as the bracket's lower end: the bisection ends within REACH_TOL_M all the same",
    ),
    (
        'subproblem',
        'break',
        'ReplaceBreakWithContinue',
        "the break at the bracket's collapse (hi - lo <= 1e-15 hi): the halvings after it evaluate the same multiplier, and the bisection ends at REACH_ITERATIONS with the same best point; the break on a point within tolerance is another line, and its continue is killed",
    ),
    (
        'subproblem',
        'LN2 = math.log(2.0)',
        'NumberReplacer',
        "the unit of phi: every term of phi (a, e and the reach's scale) is divided by it, so its maximiser is the same (to 4.1e-13 m over 4000 slots with the mutant)",
    ),
    (
        'subproblem',
        'REACH_ITERATIONS = 100',
        'NumberReplacer',
        "a cap the reach's bisection does not come near (at most 28 solves, tests/test_subproblem_bounds.py), so 101 ends each where 100 does",
    ),
    (
        'subproblem',
        'if z_0 > 0.0:',
        'NumberReplacer',
        'z_0 > 1 for z_0 > 0 leaves z_0 in (0, 1] to the cube-root start, another bound from above: Newton comes down from either to the same root',
    ),
    (
        'subproblem',
        'if hi - lo <= 1e-15 * hi:',
        'NumberReplacer',
        "-0.999... for 1e-15 is never met, as the == mutant: the halvings after the bracket's collapse evaluate the same multiplier and end at REACH_ITERATIONS with the same best point",
    ),
    (
        'subproblem',
        'and (g_sq == 0.0 or l_0 + gx * x + gy * y >= -tol_l)',
        'NumberReplacer',
        'with g = 0, L(q) = l_0 = 0 and the bound passes either way; g_sq == 1 adds a pass only where |g|^2 is exactly 1 (Eve exactly 0.5 m from q^r)',
    ),
    (
        'subproblem',
        'guess = max(pull / radius - 2.0 * a, 1e-12 * (1.0 + a))',
        'ReplaceBinaryOperator_Add_Sub',
        "the floor of Newton's start with 1 - a for 1 + a: met only where pull / r - 2a is below it, a start, which changes Newton's steps, not its root",
    ),
    (
        'subproblem',
        'm_c = e / (z_c * (z_c + gamma_e)) if z_c > 0.0 else e / (h2 * (h2 + gamma_e))',
        'ReplaceBinaryOperator_Mul_Div',
        "the fall-back of Newton's start (z_c not positive, which needs a step longer than the altitude) with h2 / (h2 + gamma_w) for h2 (h2 + gamma_w): a start, which changes Newton's steps, not its root",
    ),
    (
        'subproblem',
        'm_c = e / (z_c * (z_c + gamma_e)) if z_c > 0.0 else e / (h2 * (h2 + gamma_e))',
        'ReplaceComparisonOperator_Gt_GtE',
        'differs only at z_c exactly 0, which needs a step at least the altitude and an exact cancellation in H^2 + L(c)',
    ),
    (
        'subproblem',
        'if a == 0.0 and not leaks:',
        'ReplaceComparisonOperator_Eq_LtE',
        'a = alpha k is never negative: <= 0 and == 0 agree',
    ),
    (
        'subproblem',
        'elif along < 0.0:',
        'ReplaceComparisonOperator_Lt_NotEq',
        'the branch after along > 0.0: there != 0 and < 0 agree',
    ),
    (
        'subproblem',
        'return self._solve(1.0, centre, target, centre, centre, 1.0, ())',
        'NumberReplacer',
        "a positive weight of Bob's term alone (2 for 1) has the same maximiser, the point nearest the target; alpha weighs nothing there, Eve being at q^r (g = 0)",
    ),
    (
        'subproblem',
        'tol_l = 1e-12 * (1.0 + abs(l_0)',
        'ReplaceBinaryOperator_Mul_Div',
        'the round-off allowance of L(q) >= 0 scaled down (its product with |g| made a quotient): a point computed on the line L = 0 that it then refuses is found on that line by step 3, the same point (none moved over 4000 slots with the mutant)',
    ),
    (
        'subproblem',
        'and (g_sq == 0.0 or l_0 + gx * x + gy * y >= -tol_l)',
        'ReplaceComparisonOperator_Eq_LtE',
        'g_sq is a sum of squares: <= 0 and == 0 agree',
    ),
    (
        'subproblem',
        'elif slope < 0.0:',
        'ReplaceComparisonOperator_Lt_NotEq',
        'the branch after slope > 0.0: there != 0 and < 0 agree',
    ),
    (
        'subproblem',
        'elif along > 0.0:',
        'ReplaceComparisonOperator_Gt_GtE',
        'the branch after abs(along) <= 1e-12: along is not 0 there, so >= 0 and > 0 agree',
    ),
    (
        'subproblem',
        'm_c = e / (z_c * (z_c + gamma_e)) if z_c > 0.0 else e / (h2 * (h2 + gamma_e))',
        'ReplaceBinaryOperator_Add_Sub',
        "the fall-back of Newton's start (z_c not positive, which needs a step longer than the altitude) with h2 - gamma_w for h2 + gamma_w: a start, which changes Newton's steps, not its root",
    ),
    (
        'subproblem',
        'if hi - lo <= 1e-15 * hi:',
        'ReplaceBinaryOperator_Mul_Div',
        "1e-15 / hi for 1e-15 hi: for a multiplier above 3e-8 a tighter collapse test, met at the cap with the same best point; below, a looser one, which the tolerance on the reach's circle ends the bisection before (no point moved over 4000 slots with the mutant)",
    ),
    (
        'subproblem',
        'if step <= _REL_TOL * z:',
        'ReplaceComparisonOperator_LtE_Lt',
        'differs only at a step of exactly 1e-13 z, which ends one step later at the same root to round-off',
    ),
    (
        'subproblem',
        'MAX_REACH_MULTIPLIER = 1e12',
        'NumberReplacer',
        "the give-up point of the reach's bracket, scale 4^k >= 1e12 scale: no power of 4 lies between 999999999999 and 1e12 (4^19 = 2.7e11, 4^20 = 1.1e12), so the bracket gives up at the same k",
    ),
    (
        'subproblem',
        'if hi - lo <= 1e-15 * hi:',
        'ReplaceBinaryOperator_Sub_Add',
        'hi + lo <= 1e-15 hi is never met (lo >= 0), as the == mutant: the bisection ends at REACH_ITERATIONS with the same best point',
    ),
    (
        'subproblem',
        'scale = max(a, self.bandwidth_hz',
        'ReplaceBinaryOperator_Div_Mul',
        "ln 2 as a factor of the Eve term for its divisor: the bracket's start (and its give-up point) 0.48 times as high, where the same multiplier is bracketed and found to REACH_TOL_M (to 1.3e-6 m over 4000 slots); the start made (H^2 (H^2 + gamma_w))^2 times higher is killed",
    ),
    (
        'subproblem',
        'and (g_sq == 0.0 or l_0 + gx * x + gy * y >= -tol_l)',
        'ReplaceComparisonOperator_Eq_Lt',
        'g_sq < 0 is never met, so L is checked where g = 0 too, and there L = l_0 = 0 passes',
    ),
    (
        'subproblem',
        'and (g_sq == 0.0 or l_0 + gx * x + gy * y >= -tol_l)',
        'ReplaceComparisonOperator_GtE_Gt',
        'differs only at L exactly -tol_l, a tolerance either way',
    ),
    (
        'subproblem',
        'and all(nx * x + ny * y >= c - tol_xy for nx, ny, c in halfplanes)',
        'ReplaceComparisonOperator_GtE_Gt',
        'differs only at a point exactly 1e-9 m outside a cut, a tolerance either way',
    ),
    (
        'subproblem',
        'and -tol_xy <= y <= self.area_y_m + tol_xy',
        'ReplaceComparisonOperator_LtE_Lt',
        '< differs from <= only at a point exactly 1e-9 m outside the area, a tolerance either way',
    ),
    (
        'subproblem',
        'if rho == 0.0:',
        'ReplaceComparisonOperator_Eq_Lt',
        'rho is a hypot, never negative, so < 0 is never met, and rho = 0 itself is never reached (q(lambda) = c exactly is a coincidence of round-off: none of 4000 slots)',
    ),
    (
        'subproblem',
        'if at_p < -1e-9 * (1.0 + abs(c)):',
        'ReplaceComparisonOperator_Lt_LtE',
        'differs only for a line exactly at the tolerance outside a cut parallel to it, a tolerance either way',
    ),
    (
        'subproblem',
        'lam = _root(secular, 0.0, math.inf, guess)',
        'NumberReplacer',
        "the multiplier's lower end at -1 for 0: 1/rho - 1/r is linear in lambda without Eve's term and nearly so with it (the trust-region secular equation), so Newton lands at the root from its start and never steps below 0, where the two ends differ (none moved over 4000 slots, nor over 4500 at alpha from 1e-6 to 1e-2)",
    ),
    (
        'subproblem',
        'if g_sq > 0.0:',
        'NumberReplacer',
        'g_sq > -1 for > 0 in the feasible segment: with g = 0 (Eve at q^r) at_p = l_0 = 0 and the block cuts nothing; the same line in step 3 divides by |g| = 0 there, and that mutant is killed',
    ),
    (
        'subproblem',
        'elif a == 0.0:',
        'ReplaceComparisonOperator_Eq_Lt',
        'a < 0 is never met, so a = 0 (alpha = 0) goes to the disk maximiser, which finds the same point along g (to 1.6e-13 m over 4000 slots with the mutant)',
    ),
    (
        'subproblem',
        'elif at_p < -tol_l:',
        'ReplaceComparisonOperator_Lt_LtE',
        'differs only for a line exactly at the allowance below L = 0, a tolerance either way',
    ),
    (
        'subproblem',
        'if value <= 0.0:',
        'ReplaceComparisonOperator_LtE_Eq',
        'a value round-off took below 0: with == it takes one more Newton step, a negative one, which the step test then returns, the same z to round-off (to 3.4e-13 m over 4000 slots with the mutant)',
    ),
    (
        'subproblem',
        'if z_0 > 0.0:',
        'ReplaceComparisonOperator_Gt_Lt',
        'z_0 < 0 is never met, so the tighter of the two upper bounds is left out: Newton comes down from the cube-root bound to the same root (to 2.5e-13 m over 4000 slots with the mutant)',
    ),
    (
        'subproblem',
        'leaks = e > 0.0 and g_sq > 0.0',
        'ReplaceComparisonOperator_Gt_GtE',
        'e >= 0 takes alpha = 1 (e = 0) through the leaking path, whose Eve terms are then 0: the same points the long way (to 2.3e-13 m over 4000 slots with the mutant)',
    ),
    (
        'subproblem',
        'and (g_sq == 0.0 or l_0 + gx * x + gy * y >= -tol_l)',
        'ReplaceUnaryOperator_Delete_USub',
        'L >= +tol_l for L >= -tol_l: a point within the allowance of the line L = 0 that steps 1 and 2 then refuse is found on that line by step 3, the same point (none moved over 4000 slots with the mutant)',
    ),
    (
        'eve_source',
        "return self.params.source == 'tracked'",
        'ReplaceComparisonOperator_Eq_GtE',
        "eve.source is one of 'known_path' and 'tracked' (its spec's choices): 'known_path' < 'tracked' as strings, "
        'so >= and == agree on both',
    ),
    (
        'association',
        'if np.any(self.echoes > 0.0) else None',
        'ReplaceComparisonOperator_Gt_NotEq',
        'a weight is never negative (each is a ratio of a non-negative density to a positive total): '
        '> 0 and != 0 agree',
    ),
    (
        'ekf',
        'return slot % self.params.tracking_period_slots == 0',
        'ReplaceComparisonOperator_Eq_LtE',
        'a slot modulo a positive period is never negative: <= 0 and == 0 agree',
    ),
    (
        'ekf',
        "self.uses_doppler = self.params.measurement == 'range_doppler'",
        'ReplaceComparisonOperator_Eq_GtE',
        "tracker.measurement is 'range' or 'range_doppler' (its spec's choices): 'range' is a prefix of the "
        'other, so it orders before it, and >= and == agree on both',
    ),
    (
        'ekf',
        "self.uses_pda = self.params.association == 'pda'",
        'ReplaceComparisonOperator_Eq_GtE',
        "tracker.association is 'nearest' or 'pda' (its spec's choices): 'nearest' < 'pda', so >= and == agree on both",
    ),
    (
        'ekf',
        'elif range_m == math.inf:',
        'ReplaceComparisonOperator_Eq_GtE',
        'no float is above +inf: >= inf and == inf agree',
    ),
    (
        'ekf',
        'if self.params.gate_probability > 0 else 1.0',
        'ReplaceComparisonOperator_Gt_NotEq',
        'tracker.gate_probability is never negative (its spec: [0, 1)): > 0 and != 0 agree',
    ),
    (
        'ekf',
        'np.count_nonzero(~usable[1:])',
        'NumberReplacer',
        "row 0 is the slot's range_m, checked before the PDA runs (a bad one returns first): counting "
        'from row 0 adds nothing (from row 2 is killed)',
    ),
    (
        'ekf',
        '{0 if candidates is None else len(candidates)}',
        'NumberReplacer',
        'the PDA ran, so the candidates are there (association is set only by _update_pda, which is '
        'called only with candidates): the None branch of the message is never taken',
    ),
    (
        'ekf',
        'measured = candidates[:, :2] if rates_ok',
        'NumberReplacer',
        'the candidates are (K, 2), range and range rate: their first 3 columns are their first 2 '
        '(the first 1 is killed)',
    ),
    (
        'ekf',
        'residuals[~usable] = 0.0',
        'NumberReplacer',
        "an unusable candidate's residual is masked out of the PDA (no weight, so nothing of it reaches the "
        'combined innovation or its spread): any finite value gives the same update',
    ),
    (
        'slots',
        'if slot > self.newest.get(kind, slot - 1):',
        'ReplaceComparisonOperator_Gt_GtE',
        "with slot equal to the stream's newest, >= writes the value newest already holds",
    ),
    (
        'slots',
        'if slot < self.clock_slot:',
        'ReplaceComparisonOperator_Lt_NotEq',
        'reached only for a tick at or behind the clock (slot <= clock_slot): there < and != agree',
    ),
    (
        'slots',
        'if slot < oldest:',
        'ReplaceComparisonOperator_Lt_LtE',
        'the slot is not in the inbox and the oldest is: they are never equal, so < and <= agree',
    ),
    (
        'slots',
        'if slot > self.newest.get(kind, slot - 1):',
        'NumberReplacer',
        'the default stands for a stream with no input yet: any value below slot (slot - 2 as slot - 1) '
        'lets its first input set newest',
    ),
    (
        'gate',
        'if probability > 0.0 else math.inf',
        'ReplaceComparisonOperator_Gt_NotEq',
        'a gate probability is never negative (tracker.gate_probability lies in [0, 1)): > 0 and != 0 agree',
    ),
    (
        'sensing',
        'bad_delays: int = 0',
        'NumberReplacer',
        'every Pick the code makes names its bad_delays: the default is never taken',
    ),
    (
        'sensing',
        'np.isfinite(delays) & (delays > 0.0)',
        'ReplaceBinaryOperator_BitAnd_Mul',
        'the product of two boolean arrays is their logical and',
    ),
    (
        'model',
        '-1, 2',
        'NumberReplacer',
        'NumPy 2 takes any negative size in a reshape as its one unknown dimension: -2 shapes as -1',
    ),
    (
        'slots',
        'sim_slot <= max(ticks) and (self.witness_slot is None or sim_slot > self.witness_slot)',
        'ReplaceComparisonOperator_Gt_GtE',
        'the witness set to the slot it already holds changes nothing, and the settle it then runs is the one '
        "the node's release runs after every input anyway",
    ),
    (
        'updater',
        'if self.cov.shape == (1, 1):',
        'ReplaceComparisonOperator_Eq_LtE',
        'a joint innovation is 1 x 1 (PDA on ranges) or 2 x 2: (2, 2) <= (1, 1) is False as == is',
    ),
    (
        'updater',
        'return float(self.residual[0]) ** 2 / float(self.cov[0, 0])',
        'NumberReplacer',
        'on a one-element axis index -1 is index 0 (the 1-d case): the exponent mutants are killed, the '
        'indices the same element',
    ),
    (
        'slots',
        'if a is None or b is None:',
        'ReplaceOrWithAnd',
        'with one of the two None, the checks after (arrays, dataclasses, ==) all answer False, as `a is b` does',
    ),
    (
        'slots',
        'type(a) is type(b)',
        'ReplaceComparisonOperator_Is_Eq',
        'two classes are equal exactly when they are the same class',
    ),
    (
        'slots',
        'slot <= newest_complete',
        'ReplaceComparisonOperator_LtE_Lt',
        'the newest complete slot is released by is_complete in the same test: <= and < release the same slots',
    ),
    (
        'slots',
        'return newest is not None and newest > slot',
        'ReplaceComparisonOperator_Gt_GtE',
        "a kind whose stream's newest is the slot itself has its input in that slot (put stores what moves "
        'newest, unless the slot is already released or older than a full inbox: then it is not waiting), so a '
        'missing kind never has newest == slot',
    ),
    (
        'slots',
        'isinstance(b, np.ndarray) and (a.dtype.names or b.dtype.names)',
        'ReplaceOrWithAnd',
        'where only one of the two is a structured array, the dtype test (or) and np.array_equal (and: a '
        'TypeError it catches) both answer False',
    ),
    (
        'updater',
        ') + w',
        'ReplaceBinaryOperator_Add_Sub',
        'w = R K - (B P) H^T is zero in exact arithmetic for the Kalman gain (K S = P H^T): the Joseph '
        "form's + w K terms carry round-off alone, and their sign moves the covariance by about 1e-16 of "
        'its size, below any tolerance a test of the update can hold',
    ),
    (
        'slots',
        'len(self.pending) >= self.max_pending',
        'ReplaceComparisonOperator_GtE_Eq',
        'the inbox grows one slot at a time and is cut back at the bound: it never passes it',
    ),
    (
        'slots',
        'len(self.claims) >= self.max_claims',
        'ReplaceComparisonOperator_GtE_Eq',
        'the claims grow one at a time and are cut back at the bound: they never pass it',
    ),
    (
        'slots',
        'self.clock_slot > self.regain_give_up_after',
        'ReplaceComparisonOperator_Gt_NotEq',
        'the clock never goes back (an older tick is refused), so once it differs it is later',
    ),
    (
        'slots',
        'max(witnessed) > self.clock_slot',
        'ReplaceComparisonOperator_Gt_GtE',
        'a claim at the clock cannot stand: taking a tick drops every claim at or below it',
    ),
    (
        'slots',
        'any(c > self.clock_slot + 1 for c in self.claims)',
        'ReplaceComparisonOperator_Gt_NotEq',
        'a claim is only made above the clock: c > clock + 1 and c != clock + 1 agree on every claim',
    ),
    (
        'slots',
        'max(witnessed) > self.clock_slot',
        'ReplaceComparisonOperator_Gt_NotEq',
        'a claim is only made above the clock, and claims at or below it are dropped when it moves',
    ),
    (
        'slots',
        'slot > self.clock_slot + 1 and self.give_up_enabled',
        'ReplaceComparisonOperator_Gt_NotEq',
        'reached only for a tick above the clock (those at or below it returned before): > and != agree',
    ),
    (
        'slots',
        'window: int = 50',
        'NumberReplacer',
        'a default no caller in the product uses: slot_node passes the window from InboxParams',
    ),
    (
        'slots',
        'max_pending: int = 200',
        'NumberReplacer',
        'a default no caller in the product uses: slot_node passes the bound from the QoS depth and the window',
    ),
]


# What the table alone does not say, by module.
NOTES = {
    'sca': (
        'Run in full on 2026-12-22 (its first session of 2026-12-21 went with that machine): 420 of 551 killed '
        '(76.2 %), 6530 s in a clone of its own beside other work. Against the guard tests of the stop before '
        "(f0a2dde); tests/conftest.py has changed since only by building matplotlib's font cache before the "
        'tiers are held, which no outcome depends on, so the record carries the fingerprint of the files as '
        'they are now. The 131 survivors cluster in the CasADi subproblem (its units, solver options and '
        "tolerances, the bounding square, the sqpmethod start), the SCA loop, the plan's record and the "
        'global check. tests/test_sca_loop.py and tests/test_sca_plan.py were written against the first '
        "of them, each test seen to fail on a survivor (the loop's breaks, its loss and convergence "
        "comparisons, the flag, the horizon's tolerance; the certified and restarted defaults, the check with "
        "one box, closing in, a non-finite point in either coordinate, IPOPT's tolerance), and joined the "
        'guard list after this run. Run again on 2026-12-22 in a clone of its own (4653 s beside other work): '
        'the 420 killed taken over from the record (the module and the earlier guard files unchanged), the '
        '131 survivors run against the guard list with those two files: 33 more killed, 453 of 551 (82.2 %), '
        'short of 85 %. Six of the 98 left were held equivalent; the rest analysed on 2026-12-22: '
        'tests/test_sca_solvers.py was written against them (the NLP at 80 m, where H^2 in solver units is '
        'no longer 0.5 ** 2 = 0.5 / 2, in a 1000 m x 600 m area, where L_x and L_y are no longer '
        'interchangeable, and in a 10 m area, where the bound on the slack could cut it; what each '
        'subproblem is given, its bounds and start; when a stop is trusted; what the solvers print; IPOPT '
        "and sqpmethod ending on their own tolerances; the NLP's objective below s = 0; _sqp_start at a "
        "zero, tiny and NaN ascent and at the area's edge; the plan's gap, time and restart at a tie; the "
        "loop's tolerance and loss; keyword-only options), each test seen to fail on the mutants it names, "
        'and joined the guard list (first). Run again the same day in a clone of its own (2553 s beside '
        "two other modules' runs): the 453 killed taken over from the record, the 98 survivors run again: "
        '73 more killed, 526 of 551 (95.5 %). The 25 left are equivalent, each with why (below): units '
        "and scales of the NLP's objective, choices of the spec that string comparisons order alike, "
        'bounds never active, a placeholder overwritten, solver options measured to change iterations '
        'and not points. Measured on the way, not changed (it would void the record): sqpmethod without '
        'the bounding square of the disk flagged 4 of 1000 hard slots where it flags 10, and its worst '
        'unflagged point was 1.4e-7 m from the exact one where it is 5 mm: the Maximum_Iterations_Exceeded '
        'on 0.3 % of hard slots that its comment gives as the reason for it is not what this measures now, '
        'with the start off the centre (_sqp_start).'
    ),
    'subproblem': (
        'Started on 2026-12-22 in a clone of its own and stopped after 255 of 1036 (188 killed, 67 survived), '
        'to be gone on with: the record seeds the next session (module and tests unchanged). A first run on '
        "2026-12-21 was thrown away: sca ran in the same checkout for its first 20 minutes, and subproblem's "
        "tests import sca. Its survivors clustered in the safeguarded Newton root (_root), Eve's cubic "
        "(_eve_root) and a line's feasible segment: tests/test_subproblem.py was written against them and "
        'joined the guard list. Gone on with on 2026-12-22 in another clone (the 255 taken over from the '
        'record) and stopped again at 654 of 1036 (487 killed, 167 survived, 74.5 %; 382 not yet run). '
        "tests/test_subproblem_parts.py was written against the first 117 survivors (_root's bracket, "
        "Eve's cubic against numpy's roots from k = 1e-9 to 1e15, L's rate along a line, Newton on the "
        "secular equation's exact slope, a reach the point is within) and kills 33 of them, each checked "
        'with the mutant applied; it joined the guard list (first). Run again with it the same day (from the '
        'record: the 487 killed taken over, about 2000 s) and stopped at 658 of 1036: 597 killed (90.7 % of those '
        'run), 61 survived, 378 not yet run. Gone on with the same day and stopped at 731 of 1036 (641 killed, '
        "90 survived). tests/test_subproblem_bounds.py was written against those survivors: the disk's maximiser "
        "held to the optimality condition on its circle and its multiplier to the secular equation's (3537 slots, 12 "
        "of them with a multiplier below 1); Newton's start within 15 % of its root on 90 % of slots; Bob just beyond "
        'a short step met on the circle; a point of C 5e-10 m inside a cut returned bit for bit; cuts beyond the area '
        'and cuts parallel to an edge or another cut giving no point outside C; a binding reach ending on its circle '
        'to REACH_TOL_M, in at most 40 solves, its bisection stopping at its first point within tolerance; phi at the '
        'answer at least phi at every point of C sampled densely (a polar grid and rows along each line that can bound '
        'C) on 303 slots, three of them found by a search over 20000 where the choice between lines is closest. '
        "tests/test_subproblem_limits.py was written against what that left (Eve's cubic to 8 ulps by its exact "
        "rational residual; q^r kept within a reach where phi is constant; C's point nearest Bob to 1e-9 m where none "
        "is within reach; L's bound along an edge with Eve 0.2 m from q^r; Bob at the area's edge returned as he is). "
        'Each test was seen to fail on the mutants it names (cosmic-ray apply, then pytest on the file); both joined '
        "the guard list (first). The reach shortcut's == had been held equivalent at the stop before, wrongly: with "
        'alpha = 0 and Eve at q^r phi is constant, and the bisection it sends a point within reach to returns the point '
        'nearest Bob, not q^r (both optima, but q^r is the one chosen): test_subproblem_limits.py kills it and the '
        "entry is gone. The equivalences' figures ('over 4000 slots with the mutant') are measured by "
        'scripts/compare_mutants.py, which applies a survivor to a copy of the module and compares the answers over '
        '4000 random slots. The record now also hashes each guard file by its code (docstrings and comments aside), '
        'so that prose can be corrected without voiding outcomes; the docstrings of test_subproblem_bounds.py were '
        'corrected so. Run to its end on 2026-12-22 in a clone of its own (5137 s; the 670 killed taken over from the '
        'record, the survivors and the 305 not yet run against the guard list with the two files): every mutant run, '
        '899 of 1036 killed (86.8 %), 137 survived. 129 of them are held equivalent (below), each with why; the other '
        "8 (the disk's shortcut for an unconstrained point inside it, Eve's cubic started at z_0 + k + 1/3, an edge "
        "wholly beyond L's bound, a segment with lo != hi, the reach's bracket from -1, the direction of alpha = 0) are "
        "killed by tests/test_subproblem_alpha.py, written against the run's survivors as it went (alpha = 0: C's "
        'point farthest along g; a binding reach at alpha from 1e-4 to 1e-2; an edge wholly beyond the bound on L; '
        "Bob in the step's disk but cut off, met at his foot on the cut; Eve's cubic from above for products below 1; "
        'every answer of 2000 random slots in C and its cuts), each seen to fail on its mutants; it joined the guard '
        'list after the run (first), and the survivors are to run against it next. Noticed, not changed (it would '
        "void the record): _root's fall-back with no upper end doubles nothing (lo has just been set to x, so "
        'x + 2 (x - lo) = x, and the root returns x): it is reached only where a slope is not positive at a negative '
        "value, which the secular equation's positive slope never gives, so its mutants are held equivalent as "
        'unreachable; it is to be fixed with the next change to subproblem.py, which runs the module again in full.'
    ),
    'eve_source': (
        'First run: 35 of 50 killed. The survivors: the branch before any usable track (the mean of a '
        'track too uncertain, the area centre for none or a NaN one, the clip to the area), a track '
        "exactly at its std bound, and the refusals' texts: killed by the tests after "
        'test_the_planner_takes_the_track... in tests/test_eve.py, in the run below; one is equivalent.'
    ),
    'predictor': 'All 29 killed in the first run.',
    'state': (
        'First run: 34 of 50 killed; tests/test_tracker_parts.py was written against its survivors (the '
        'process noise squared with unit stds, 1^2 = 1^3, a frozen Belief, covariances of the wrong size, not '
        'finite or a rounding error from symmetric). Run again from a fresh session on 2026-12-21: all 50 killed.'
    ),
    'initiator': (
        'First run: 14 of 41 killed: 24 of the survivors squared unit default stds (1^2 = 1^3), the rest a '
        'frozen report and a feedback of the wrong size; tests/test_tracker_parts.py was written against them '
        '(its initial velocity std at 0.4, since 0.5^2 = 0.5 / 2). Run again from a fresh session on '
        '2026-12-21: all 41 killed.'
    ),
    'association': (
        'First run: 55 of 59 killed. Run again from a fresh session on 2026-12-21: 54 killed, 5 survivors: '
        "the density's normalisation (2 pi)^m as (2 pi) * m and (2 pi) / m (equal in one dimension: the "
        'PDA test was 1-d), a PdaWeights that could be changed, the figures of pda_update passable by '
        'position, and no best for weights != 0 (equivalent, below). The first four were killed by the tests '
        'after test_a_candidate_exactly_at_the_gate... in tests/test_tracker_parts.py (a 2-d PDA against '
        "scipy's multivariate normal, a frozen record, a call by position refused), each checked against "
        'its mutant; the survivors were then run again against them (the run below).'
    ),
    'sensing': (
        'Against tests/test_sensing.py, 32 of 45 were killed at first (71.1 %). The 13 survivors: a Pick '
        'that could be changed, the others of a pick in the middle, a zero delay, a NaN SNR against a '
        "negative one, an echo exactly at the gate's edge, the range of the nearest of several in the gate, "
        'no prediction: killed by the tests after the line "against the mutants that survived" in '
        'test_sensing.py, in the run below; three are equivalent (two of them mutants of one default). '
        'Then range_variance joined the module (issue 26: the Range variance of the waveform model): its '
        '10 new mutants survived the unit tests (the node test that covers it is of the ros tier) until '
        'test_the_range_variance_is_sigma_d_squared_or_the_measured_one_of_the_echo_taken, at a sigma_d of '
        '3 m (at 2 m, sigma ** 2, sigma * 2 and sigma + 2 agree).'
    ),
    'model': (
        'Against tests/test_model.py alone, 75 of the 142 mutants were killed (52.8 %): the models are '
        "exercised mostly through the tracker's Jacobians and Doppler, so test_doppler.py and test_ekf.py "
        'joined its guard list: 112 killed (78.9 %). The 30 survivors (the weighted objective of (17), '
        'without_cross_covariance, position_std_m, the broadcast over UAV positions, echo_measurements of '
        'several echoes, the SI speed of light, the echo caps the topic contract states, the keyword-only '
        'suspend flag) were killed by the tests after test_secrecy_zero_where_eve_is_closer_and_noise_equal '
        'in test_model.py: 141 killed in the run below; the last is equivalent.'
    ),
    'slots': (
        'The first runs (to 2026-12-18) had tests written against their survivors (tests/test_slots.py, after '
        'test_before_its_first_clock... and after "Against the mutants that survived the run of 2026-12-18"). '
        'Run again from a fresh session on 2026-12-21, every mutant: 382 of 404 killed. Of the 22 survivors, '
        'one was a claim at exactly its time to live (> as >=), killed by '
        'test_a_claim_is_believed_for_its_time_to_live_and_not_a_moment_more and the survivors run again (the '
        'run below); the others are equivalent, each with why (below). None of them is in the give-up rules '
        "or counters as behaviour: the counters' and bounds' survivors are comparisons that the inbox's own "
        'invariants (it grows one slot at a time, a claim only above the clock) make equal. Since that run '
        "the module gained one entry, jammer_node's lead in DIAGNOSTICS_LEAD (issue 28), its lines where they "
        'were: the record no longer carries its fingerprint. Run again on 2026-12-22, every mutant (4918 s '
        "beside two other modules' runs): 383 of 406 killed; 21 of the 23 survivors the equivalents of "
        "before, the two others jammer_node's lead of 1 as 2 and as 0, which only the nodes' tests "
        '(ros tier) exercised: tests/test_slots_leads.py was written against them (seen to fail on each) '
        'and joined the guard list. The survivors run again against it the same day (212 s): both killed, 385 '
        'of 406 (94.8 %), the 21 left equivalent.'
    ),
    'gate': (
        'First run: 40 of 54 killed. The survivors were the exact edges (a range rate of 1000 m/s, an innovation '
        'at its quantile, a range at either bound, zero) and the 6-sigma slack: killed by tests/test_tracker_parts.py. '
        'Run again on 2026-12-18 (its lines had moved: the quantile now from scipy.special): 60 mutants, one new '
        'survivor, 0.5 * dof as 0.5 / dof (equal at 1 dof), killed by '
        'test_the_gate_threshold_is_chi_squares_quantile_at_each_dimension; the last is equivalent.'
    ),
    'ekf': (
        'First run (2026-12-21, every mutant of the tracker, BobTracker and PoseVelocity): 158 of 209 killed. '
        "The 51 survivors were the tracker's own bookkeeping and branches that its components' tests did not "
        "reach: the identity check's P + R and its 2-dof quantile, the restart, slot and gated counters, the "
        "gates' degrees of freedom, the joint gate named in a gated Doppler update, the PDA on range and "
        "range rate (its clutter per m and per m/s, its residual's range-rate row, range rates taken only "
        "when every candidate's is possible, P_G of the missed detection, bad candidate ranges counted), "
        'sigma_d^2 for a Range without variance (at 3 m), the range Jacobian of the range-only PDA, the '
        "UAV's velocity from the slot just before only, and the reason text's candidate count. Tests after "
        '"Against the tracker\'s (ekf.py) mutants" in tests/test_tracker_parts.py kill them, each checked '
        'against its mutant; the survivors were run again against them (the run below), and the rest are '
        'equivalent (below).'
    ),
    'updater': (
        "First run (2026-12-18, every mutant): its survivors are the Joseph form's + w K terms, zero in "
        'exact arithmetic for the Kalman gain and held equivalent (below), and the frozen innovation record, '
        "the NIS, the index of innovation()'s result, a frozen JointInnovation and its range part and 1-d NIS: "
        'killed by the '
        'tests after "Against the updater\'s mutants" in tests/test_tracker_parts.py, each checked against '
        'its mutant.'
    ),
}


def equivalence(module: str, line: int, operator: str) -> str | None:
    package = MODULES[module][0]
    text = (ROOT / 'ros_ws' / 'src' / package / package / f'{module}.py').read_text().split('\n')
    source = text[line - 1] if 0 < line <= len(text) else ''
    for name, piece, op, reason in EQUIVALENT:
        if name == module and piece in source and operator.endswith(op):
            return reason
    return None


def config_text(module: str) -> str:
    package, tests = MODULES[module]
    path = ROOT / 'ros_ws' / 'install' / package / SITE / package / f'{module}.py'
    if not path.is_file():
        raise SystemExit(f'error: {path} is not installed: run make setup first')
    command = (
        f'{ROOT}/scripts/isac-env python -m pytest -x -q -p no:cacheprovider -p mutate_order --tier unit '
        + ' '.join(str(ROOT / t) for t in tests)
    )
    excluded = ', '.join(json.dumps(pattern) for pattern in EXCLUDED_OPERATORS)
    return (
        '[cosmic-ray]\n'
        f'module-path = {json.dumps(str(path))}\n'
        'timeout = 300.0\n'
        'excluded-modules = []\n'
        f'test-command = {json.dumps(command)}\n\n'
        '[cosmic-ray.distributor]\nname = "local"\n\n'
        f'[cosmic-ray.filters.operators-filter]\nexclude-operators = [{excluded}]\n'
    )


def test_env(module: str) -> dict[str, str]:
    """The environment of a module's test runs: scripts/ importable for the ordering plugin."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(p for p in (str(ROOT / 'scripts'), env.get('PYTHONPATH', '')) if p)
    env['ISAC_MUTATE_RUN_LAST'] = ','.join(RUN_LAST.get(module, []))
    return env


def tool(name: str) -> str:
    return str(pathlib.Path(sys.executable).parent / name)


def installed_and_source(module: str) -> tuple[pathlib.Path, pathlib.Path]:
    package = MODULES[module][0]
    return (
        ROOT / 'ros_ws' / 'install' / package / SITE / package / f'{module}.py',
        ROOT / 'ros_ws' / 'src' / package / package / f'{module}.py',
    )


def restore(module: str) -> None:
    """The installed copy as the source has it: cosmic-ray restores each mutant itself, but not one
    it was applying when it was stopped (and colcon does not copy a file again whose source it
    thinks unchanged, so `make setup` would keep the mutant)."""
    installed, source = installed_and_source(module)
    if installed.read_bytes() != source.read_bytes():
        installed.write_bytes(source.read_bytes())
        print(f'mutate: {installed} restored from {source}', flush=True)


def run_module(module: str) -> dict:
    OUT.mkdir(parents=True, exist_ok=True)
    installed, source = installed_and_source(module)
    if installed.read_bytes() != source.read_bytes():
        raise SystemExit(
            f'error: {installed} differs from {source} (a mutant left behind, or a build older than the '
            'source): make setup, or copy the source over it, before mutating'
        )
    config = OUT / f'{module}.toml'
    session = OUT / f'{module}.sqlite'
    config.write_text(config_text(module))
    if not session.exists():
        subprocess.run([tool('cosmic-ray'), 'init', str(config), str(session)], check=True)
        subprocess.run([tool('cr-filter-operators'), str(session), str(config)], check=True)
        baseline = subprocess.run([tool('cosmic-ray'), 'baseline', str(config)], env=test_env(module))
        if baseline.returncode != 0:
            session.unlink()
            raise SystemExit(f'error: the unit tests of {module} fail without any mutant: nothing to measure')
        (OUT / f'{module}.fingerprint.json').write_text(json.dumps(fingerprint(module)))
        seeded = seed_from_record(module, session)
        if seeded:
            print(
                f'mutate: {module}: {seeded} mutants taken from {RECORD.name} (the module unchanged, and the test files that gave each outcome)'
            )
    started = time.monotonic()
    try:
        subprocess.run([tool('cosmic-ray'), 'exec', str(config), str(session)], check=True, env=test_env(module))
    finally:
        restore(module)
    return dict(results_of(module), seconds=time.monotonic() - started)


def fingerprint(module: str) -> dict:
    """What a mutant's outcome depends on: the module's source and the test files that guard it
    (with the conftest that holds them to their tier), together and file by file, each file also
    by its code alone (:func:`code_sha256`)."""
    source = installed_and_source(module)[1]
    tests = [ROOT / t for t in MODULES[module][1]] + [ROOT / 'tests' / 'conftest.py']
    return {
        'source_sha256': hashlib.sha256(source.read_bytes()).hexdigest(),
        'tests_sha256': hashlib.sha256(b''.join(t.read_bytes() for t in tests)).hexdigest(),
        'test_files_sha256': {str(t.relative_to(ROOT)): hashlib.sha256(t.read_bytes()).hexdigest() for t in tests},
        'test_files_code_sha256': {str(t.relative_to(ROOT)): code_sha256(t) for t in tests},
    }


def code_sha256(path: pathlib.Path) -> str:
    """The hash of a test file's code: its syntax tree without docstrings, comments or positions,
    so that a test's prose corrected (or a line moved) leaves the outcomes the file gave standing.
    The module's own source is hashed byte for byte: its mutants are named by its text."""
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            first = node.body[0] if node.body else None
            if (
                isinstance(first, ast.Expr)
                and isinstance(first.value, ast.Constant)
                and isinstance(first.value.value, str)
            ):
                node.body = node.body[1:] or [ast.Pass()]
    return hashlib.sha256(ast.dump(tree).encode()).hexdigest()


def seedable(recorded: dict | None, now: dict) -> str | None:
    """Which of a recorded run's outcomes still hold: 'all' where the module and its tests are
    unchanged (the same files, each the same or with the same code); 'killed' where the module is
    unchanged and so is every test file the run had, new files having joined the guard list (a
    mutant one of the old files failed fails it still; a survivor may now be killed, so it runs
    again); None otherwise (a record without file-by-file hashes included). A file is compared by
    its code where the record has that hash, else byte for byte."""
    if not recorded or recorded.get('source_sha256') != now['source_sha256']:
        return None
    if recorded.get('tests_sha256') == now['tests_sha256']:
        return 'all'
    files = recorded.get('test_files_sha256')
    if not files:
        return None
    code, code_now = recorded.get('test_files_code_sha256') or {}, now.get('test_files_code_sha256') or {}

    def unchanged(path: str, digest: str) -> bool:
        if path in code:
            return code_now.get(path) == code[path]
        return now['test_files_sha256'].get(path) == digest

    if not all(unchanged(path, digest) for path, digest in files.items()):
        return None
    return 'all' if set(files) == set(now['test_files_sha256']) else 'killed'


def _key(mutation: dict) -> str:
    return f'{mutation["operator_name"]}#{mutation["occurrence"]}'


def seed_from_record(module: str, session: pathlib.Path) -> int:
    """A new session's mutants that the record holds an outcome of, set to that outcome where it
    still holds (:func:`seedable`): a mutant of unchanged code against unchanged tests fares as it
    did, and one that unchanged tests killed is killed still."""
    entry = load_record().get(module)
    holds = seedable(entry.get('fingerprint') if entry else None, fingerprint(module))
    if holds is None or not entry.get('outcomes'):
        return 0
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome, WorkResult

    seeded = 0
    with use_db(str(session), WorkDB.Mode.open) as db:
        for item in list(db.pending_work_items):
            keys = {f'{m.operator_name}#{m.occurrence}' for m in item.mutations}
            outcomes = {entry['outcomes'].get(k) for k in keys}
            if holds == 'killed' and outcomes != {'killed'}:
                continue  # a survivor (or a mutant the record lacks) runs against the new tests
            if len(outcomes) == 1 and None not in outcomes:
                result = WorkResult(
                    worker_outcome=WorkerOutcome.NORMAL,
                    test_outcome=TestOutcome(outcomes.pop()),
                    output=f'taken from {RECORD.name}: '
                    + (
                        'the same outcome under the same module and tests'
                        if holds == 'all'
                        else 'killed by test files unchanged since, the module unchanged'
                    ),
                )
                db.set_result(item.job_id, result)
                seeded += 1
    return seeded


def results_of(module: str) -> dict:
    """What a module's session holds so far (a stopped run counts its mutants not yet run as
    pending), with each mutant's outcome and the fingerprint the session was made under."""
    session = OUT / f'{module}.sqlite'
    dump = subprocess.run([tool('cosmic-ray'), 'dump', str(session)], check=True, capture_output=True, text=True)
    counts = {'killed': 0, 'survived': 0, 'incompetent': 0, 'skipped': 0, 'pending': 0}
    survivors, outcomes = [], {}
    for line in dump.stdout.splitlines():
        item, result = json.loads(line)
        if result is None:
            counts['pending'] += 1
            continue
        if result['worker_outcome'] == 'skipped':
            counts['skipped'] += 1
            continue
        outcome = str(result['test_outcome']).lower()  # the sqlite holds the enum's name or value
        counts[outcome] = counts.get(outcome, 0) + 1
        for mutation in item['mutations']:
            outcomes[_key(mutation)] = outcome
            if outcome == 'survived':
                survivors.append((mutation['start_pos'][0], mutation['operator_name'], mutation['occurrence']))
    tested = counts['killed'] + counts['survived']
    made_under = OUT / f'{module}.fingerprint.json'
    return {
        'module': module,
        'measured': datetime.date.fromtimestamp(session.stat().st_mtime).isoformat(),
        'counts': counts,
        'killed_fraction': counts['killed'] / tested if tested else None,
        'survivors': sorted(survivors),
        'fingerprint': json.loads(made_under.read_text()) if made_under.exists() else None,
        'outcomes': dict(sorted(outcomes.items())),
    }


def load_record() -> dict[str, dict]:
    return json.loads(RECORD.read_text()) if RECORD.exists() else {}


def write_report(results: list[dict]) -> None:
    old = load_record()
    old.update({r['module']: {k: v for k, v in r.items() if k not in ('module', 'seconds')} for r in results})
    old = {m: old[m] for m in MODULES if m in old}
    RECORD.write_text(json.dumps(old, indent=1) + '\n')
    old = {m: dict(r, module=m) for m, r in old.items()}
    lines = [
        '# Mutation testing',
        '',
        'What `make mutate` measured (cosmic-ray 8.7.0, `scripts/mutate.py`): each mutant one change',
        "to one line of a core module, run against that module's unit tests. Survivors are listed by",
        'line with the operator that made them; each is either to be killed by a new test or named',
        'below as equivalent (a change no test could see, because the behaviour is the same).',
        '',
        '| module | measured | mutants tested | killed | survived | killed % | equivalent survivors | not yet run | '
        'timeout or error |',
        '|---|---|---|---|---|---|---|---|---|',
    ]
    for module in MODULES:
        r = old.get(module)
        if r is None:
            lines.append(f'| {module} | not run yet | | | | | | | |')
            continue
        c = r['counts']
        fraction = '' if r['killed_fraction'] is None else f'{100 * r["killed_fraction"]:.1f}'
        equivalent = sum(1 for line, op, _ in r['survivors'] if equivalence(module, line, op))
        lines.append(
            f'| {module} | {r.get("measured", "")} | {c["killed"] + c["survived"]} | {c["killed"]} | {c["survived"]} | {fraction} | '
            f'{equivalent} | {c.get("pending", 0)} | {c.get("incompetent", 0)} |'
        )
    notes = [(module, NOTES[module]) for module in MODULES if module in NOTES and module in old]
    if notes:
        lines += ['']
        lines += [f'**{module}.** {text}' for module, text in notes]
    known = [(module, piece, op, reason) for module, piece, op, reason in EQUIVALENT if module in old]
    if known:
        lines += ['', '## Held equivalent', '']
        lines += [f'- {module}.py, `{piece}`, `{op}`: {reason}' for module, piece, op, reason in known]
    for module in MODULES:
        r = old.get(module)
        if r is None or not r['survivors']:
            continue
        lines += ['', f'## Survivors in {module}.py', '']
        for line, operator, occurrence in r['survivors']:
            reason = equivalence(module, line, operator)
            lines.append(
                f'- line {line}: `{operator}` (occurrence {occurrence})'
                + (f': equivalent, {reason}' if reason else ': to be killed by a test')
            )
    REPORT.write_text('\n'.join(lines) + '\n')


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('modules', nargs='*', metavar='MODULE', help=f'any of {", ".join(MODULES)} (default: all)')
    parser.add_argument(
        '--report-only',
        action='store_true',
        help='write docs/mutation.json and docs/mutation.md from the sessions in build/mutate as they are '
        '(the record alone where there is none), running nothing',
    )
    args = parser.parse_args(argv)
    unknown = sorted(set(args.modules) - set(MODULES))
    if unknown:
        parser.error(f'no such core module: {", ".join(unknown)} (choose from {", ".join(MODULES)})')
    results = []
    if args.report_only:
        chosen = args.modules or [m for m in MODULES if (OUT / f'{m}.sqlite').exists()]
        write_report([results_of(module) for module in chosen])
        print(f'wrote {REPORT}')
        return 0
    for module in args.modules or list(MODULES):
        print(f'mutate: {module}', flush=True)
        results.append(run_module(module))
        r = results[-1]
        print(f'mutate: {module}: {r["counts"]} in {r.get("seconds", 0):.0f} s', flush=True)
        write_report(results)
    print(f'wrote {REPORT}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
