"""Real-time trajectory design of one slot: problem (17) by SCA through the convex problem (30).

Each SCA iteration r builds (30) around q^r: Bob's rate replaced by its first-order lower bound (26)
in u = ||q - b||^2, Eve's distance by the slack s bounded above by the linearisation of
||q - w||^2 (27)-(29). The surrogate is a minorant of (17) that touches it at q^r, so the true
objective never decreases from one iteration to the next (the paper's convergence argument); the
loop checks that rather than trusting it, and keeps the best point.

The subproblem is one CasADi NLP built once per planner, with q^r, b, w, q[n-1] and alpha as
parameters, and warm-started from q^r. IPOPT (or sqpmethod with qrqp) works in scaled units,
hundreds of metres and Mbit/s, so that the numbers it sees are of order one; this module converts
at its boundary. No rclpy.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from isac_common.eve_cloud import EveCloud
from isac_common.params import PlannerParams, SystemParams
from isac_sensing.information import RangeInformation

from .certificate import GlobalBound
from .find_eve import SearchResult, search
from .geometry import is_feasible, project_feasible_xy
from .keep_sensing import Restriction, restriction
from .subproblem import ExactSubproblem

LENGTH_UNIT_M = 100.0  # the solver's unit of length
RATE_UNIT_BPS = 1e6  # the solver's unit of rate (Mbit/s)
LN2 = math.log(2.0)

# Parameter vector layout of the subproblem (all in solver units).
_P_QR, _P_B, _P_W, _P_QPREV, _P_ALPHA = slice(0, 2), slice(2, 4), slice(4, 6), slice(6, 8), 8
_N_PARAMS = 9


@dataclass
class PlanResult:
    """What one slot's design produced. ``objective_trace_bps[0]`` is (17) at the start point."""

    uav_xy: np.ndarray
    objective_trace_bps: list[float]
    iterations: int
    status: str
    solve_time_s: float
    start_projected: bool = False
    flagged: list[str] = field(default_factory=list)
    # With the global check on (certificate_max_boxes > 0): no feasible point has a higher (17)
    # than upper_bound_bps; restarted: SCA ran again from the check's better point (the trace is
    # the paper's first pass, sca_objective_bps its end).
    upper_bound_bps: float = math.nan
    certified: bool = False
    restarted: bool = False
    sca_objective_bps: float = math.nan

    final_objective_bps: float = math.nan
    # The receding-horizon planner's whole plan q[n+1..n+H], (H, 2); the first row is uav_xy.
    plan_xy: np.ndarray | None = None
    # planner.sensing: bob: the slot's restriction to where the radar keeps Bob's track (None: off).
    sensing: Restriction | None = None
    # planner.sensing: eve or both, while Eve's track is not usable: the search that chose uav_xy
    # (None: the plan is SCA's); eve_cloud_problem: why a cloud given could not be weighed.
    eve_search: SearchResult | None = None
    eve_cloud_problem: str | None = None

    @property
    def objective_bps(self) -> float:
        """(17) at uav_xy."""
        return self.final_objective_bps if self.restarted else max(self.objective_trace_bps)

    @property
    def optimality_gap_bps(self) -> float:
        """How far the flown point may be below the global optimum (NaN with the check off)."""
        if math.isnan(self.upper_bound_bps):
            return math.nan
        return max(self.upper_bound_bps - self.objective_bps, 0.0)


def solver_rate(snr_ref: float, bandwidth_hz: float, altitude_m: float, dist_sq):
    """B log2(1 + snr_ref / (H^2 + d^2)), eqs. (7)-(8), as a CasADi expression in solver units:
    ``dist_sq`` in (hundreds of metres)^2, the result in Mbit/s."""
    h2 = (altitude_m / LENGTH_UNIT_M) ** 2
    return bandwidth_hz / RATE_UNIT_BPS * ca.log(1 + snr_ref / LENGTH_UNIT_M**2 / (h2 + dist_sq)) / LN2


def _subproblem(system: SystemParams, solver: str) -> ca.Function:
    """The convex problem (30) as a parametric CasADi NLP in solver units."""
    z = ca.SX.sym('z', 3)  # [q_x, q_y, s] in hundreds of metres and (hundreds of metres)^2
    p = ca.SX.sym('p', _N_PARAMS)
    q, s = z[0:2], z[2]
    q_r, b, w, q_prev, alpha = p[_P_QR], p[_P_B], p[_P_W], p[_P_QPREV], p[_P_ALPHA]
    h2 = (system.altitude_m / LENGTH_UNIT_M) ** 2
    g_bob = system.snr_ref_bob / LENGTH_UNIT_M**2  # p0 rho0 / sigma^2 in solver units
    bw = system.bandwidth_hz / RATE_UNIT_BPS
    u_r = ca.sumsqr(q_r - b)
    u = ca.sumsqr(q - b)
    snr_r = g_bob / (h2 + u_r)
    # (26): R_b(q^r) + dR_b/du at u^r times (u - u^r); dR_b/du < 0, so this is concave in q.
    rate_bob_lb = solver_rate(system.snr_ref_bob, system.bandwidth_hz, system.altitude_m, u_r) - bw * snr_r / (
        (1 + snr_r) * (h2 + u_r) * LN2
    ) * (u - u_r)
    # s >= 0 is a bound, but sqpmethod's line search may look outside it: keep the log defined there.
    rate_eve = solver_rate(system.snr_ref_eve, system.bandwidth_hz, system.altitude_m, ca.fmax(s, -(1 - 1e-6) * h2))
    objective = alpha * rate_bob_lb - (1 - alpha) * rate_eve
    slack_bound = ca.sumsqr(q_r - w) + 2 * ca.dot(q_r - w, q - q_r)  # (29), linear in q
    g = ca.vertcat(ca.sumsqr(q - q_prev), s - slack_bound)
    nlp = {'x': z, 'p': p, 'f': -objective, 'g': g}
    if solver == 'ipopt':
        # Warm-started from q^r, which is feasible and close to the answer: a small initial barrier
        # and bound push let IPOPT start there instead of in the middle of the set (about half the
        # interior-point iterations of the defaults; bench/planner.py measures it).
        opts: dict[str, Any] = {
            'ipopt.print_level': 0,
            'print_time': False,
            'ipopt.sb': 'yes',
            'ipopt.tol': 1e-10,
            'ipopt.acceptable_tol': 1e-8,
            'ipopt.mu_strategy': 'monotone',
            'ipopt.mu_init': 1e-5,
            'ipopt.bound_push': 1e-6,
            'ipopt.bound_frac': 1e-6,
            'error_on_fail': False,
        }
    else:
        opts = {
            'qpsol': 'qrqp',
            'print_header': False,
            'print_iteration': False,
            'print_time': False,
            'print_status': False,
            'error_on_fail': False,
            'max_iter': 100,
            'tol_pr': 1e-10,
            'tol_du': 1e-10,
            'qpsol_options': {'print_iter': False, 'print_header': False, 'print_info': False, 'error_on_fail': False},
        }
    return ca.nlpsol('sca_subproblem', solver, nlp, opts)


# sqpmethod's start in the first subproblem of a slot: this fraction of the step radius from the
# disk's centre (see ScaPlanner._sqp_start; 0.5 left 11 and 44 flagged, 0.9 6 and 7, 0.99 6 and 4).
SQP_START_FRACTION = 0.99


class ScaPlanner:
    """Designs q[n] from q[n-1], the predicted b[n|n-1] and Eve's w[n] (Algorithm 1's inner loop)."""

    def __init__(
        self,
        system: SystemParams,
        params: PlannerParams,
        *,
        rebuild_every_iteration: bool = False,
        information: RangeInformation | None = None,
    ) -> None:
        self.system = system
        self.params = params
        # The radar's information on Bob by distance, for planner.sensing: bob (isac_planner.keep_sensing).
        self.information = information
        # Only the benchmark's baseline rebuilds; the planner builds the NLP once, here.
        self.rebuild_every_iteration = rebuild_every_iteration
        self._exact = ExactSubproblem(system)
        self._solver = None if params.solver == 'exact' else _subproblem(system, params.solver)
        area = np.array([system.area_x_m, system.area_y_m]) / LENGTH_UNIT_M
        big_s = float(np.sum(area**2)) * 4.0  # s is a squared distance: bounded by the area's diagonal
        self._ubx = [float(area[0]), float(area[1]), big_s]
        self._ubg = [(system.step_m / LENGTH_UNIT_M) ** 2, 0.0]
        self._lbg = [-ca.inf, -ca.inf]
        self._radius = float(system.step_m)
        self._area = (float(system.area_x_m), float(system.area_y_m))
        # (17) on plain floats, GlobalBound.value: the loop evaluates it once an iteration, where
        # numpy's per-call overhead would cost more than the arithmetic
        # (isac_common.model.weighted_objective_bps is the reference; tests/test_sca.py holds the two together).
        self._bound = GlobalBound(
            system.altitude_m,
            system.bandwidth_hz,
            system.snr_ref_bob,
            system.snr_ref_eve,
            system.step_m,
            system.area_x_m,
            system.area_y_m,
        )

    def _objective(self, x: float, y: float, bob: tuple[float, float], eve: tuple[float, float], alpha: float) -> float:
        """The true objective (17), alpha R_b - (1 - alpha) R_w, in bit/s."""
        return self._bound.value((x - bob[0]) ** 2 + (y - bob[1]) ** 2, (x - eve[0]) ** 2 + (y - eve[1]) ** 2, alpha)

    def _solve_casadi(self, q_r, bob, eve, start, alpha) -> tuple[tuple[float, float], str | None]:
        """(30) by the CasADi NLP: the point, and why the solve is not to be trusted (or None)."""
        solver = _subproblem(self.system, self.params.solver) if self.rebuild_every_iteration else self._solver
        assert solver is not None  # the exact solver (no CasADi solver) never comes here
        p = np.array([*q_r, *bob, *eve, *start, 0.0]) / LENGTH_UNIT_M
        p[_P_ALPHA] = alpha  # the one parameter without a unit
        s_r = ((q_r[0] - eve[0]) ** 2 + (q_r[1] - eve[1]) ** 2) / LENGTH_UNIT_M**2
        # The disk's bounding square as the bounds of q: an exact reformulation (the disk lies inside
        # it) that bounds each QP step of sqpmethod. Without it, near alpha = 0 the objective is
        # almost linear, the QP's only curvature is the disk's multiplier, which starts at 0, and
        # each QP step leaps to a corner of the area: the SQP loop then crawls back by line search
        # and runs out of iterations (Maximum_Iterations_Exceeded on about 0.3 % of hard slots).
        reach = self._radius / LENGTH_UNIT_M
        sc = (start[0] / LENGTH_UNIT_M, start[1] / LENGTH_UNIT_M)
        lbx = [max(sc[0] - reach, 0.0), max(sc[1] - reach, 0.0), 0.0]
        ubx = [min(sc[0] + reach, self._ubx[0]), min(sc[1] + reach, self._ubx[1]), self._ubx[2]]
        x0 = q_r
        if self.params.solver == 'sqpmethod' and q_r == start:
            x0 = self._sqp_start(start, bob, eve, alpha)
            s_r = ((x0[0] - eve[0]) ** 2 + (x0[1] - eve[1]) ** 2) / LENGTH_UNIT_M**2
        sol = solver(
            x0=[x0[0] / LENGTH_UNIT_M, x0[1] / LENGTH_UNIT_M, s_r], p=p, lbx=lbx, ubx=ubx, lbg=self._lbg, ubg=self._ubg
        )
        stats = solver.stats()
        x = np.asarray(sol['x']).ravel()
        xy = (float(x[0]) * LENGTH_UNIT_M, float(x[1]) * LENGTH_UNIT_M)
        # sqpmethod stops with Search_Direction_Becomes_Too_Small where it cannot improve: at the
        # optimum of this convex subproblem, but also stuck outside the disk (see _sqp_start).
        # Only a stop inside the disk counts.
        ok = bool(stats.get('success', False)) or (
            stats.get('return_status') == 'Search_Direction_Becomes_Too_Small'
            and math.hypot(xy[0] - start[0], xy[1] - start[1]) <= self._radius * (1.0 + 1e-6)
        )
        return xy, None if ok else stats.get('return_status', 'solver failed')

    def _sqp_start(self, start, bob, eve, alpha) -> tuple[float, float]:
        """Where sqpmethod starts the first subproblem of a slot, whose q^r is the disk's centre.

        From the centre itself the disk constraint's linearisation is void (its gradient is zero
        there): the first QP, with no curvature but the disk's multiplier (0 at the start), leapt
        to a corner of the bounds outside the disk, and the line search did not come back
        (Search_Direction_Becomes_Too_Small on 34 of the 1000 hard and 91 of the 1000 uniform
        instances of bench/planner.py). A start just inside the circle along the objective's
        ascent gives that linearisation its direction (6 and 4 left). The minorant is still taken
        at q^r: only the solver's start moves. (A start multiplier for the disk instead made
        sqpmethod report success at the start point.)"""
        gx, gy = self._bound.gradient(start[0], start[1], bob, eve, alpha)
        norm = math.hypot(gx, gy)
        if not norm > 0.0:
            return start
        reach = SQP_START_FRACTION * self._radius / norm
        area_x, area_y = self._area
        # Clipping a coordinate to the area only shortens the step: the start stays in the disk.
        return (min(max(start[0] + reach * gx, 0.0), area_x), min(max(start[1] + reach * gy, 0.0), area_y))

    def plan(
        self,
        uav_prev_xy: np.ndarray,
        bob_xy: np.ndarray,
        eve_xy: np.ndarray,
        alpha: float | None = None,
        bob_position_cov: np.ndarray | None = None,
        eve_cloud: EveCloud | None = None,
    ) -> PlanResult:
        """q[n] from q[n-1], Bob's predicted position and Eve's. With ``planner.sensing: bob``,
        Bob's 2 x 2 predicted position covariance restricts the plan to where the next measurement
        holds his track (without it, or without the radar's information, the paper's plan). With
        ``eve`` or ``both``, ``eve_cloud`` (given while her track is not usable) turns the plan into
        the search for her (isac_planner.find_eve); a cloud that cannot be weighed leaves SCA's plan."""
        started = time.perf_counter()
        alpha = float(self.params.alpha if alpha is None else alpha)
        area_x, area_y = self._area
        radius = self._radius
        prev = (float(uav_prev_xy[0]), float(uav_prev_xy[1]))
        start = (min(max(prev[0], 0.0), area_x), min(max(prev[1], 0.0), area_y))
        start_projected = start != prev
        bob = (float(bob_xy[0]), float(bob_xy[1]))
        eve = (float(eve_xy[0]), float(eve_xy[1]))
        kept = None
        # A covariance that is none (not finite) says nothing of how uncertain Bob is: the paper's plan.
        if (
            self.params.sensing in ('bob', 'both')
            and self.information is not None
            and bob_position_cov is not None
            and bool(np.all(np.isfinite(bob_position_cov)))
        ):
            kept = restriction(
                self.information, self._exact, self.params.max_bob_position_std_m, start, bob, bob_position_cov
            )
        if kept is not None and kept.closing_in:
            value = self._objective(*kept.initial, bob, eve, alpha)
            flagged: list[str] = []
            best, trace, iterations, status = kept.initial, [value], 0, 'closing_in'
        else:
            initial = start if kept is None else kept.initial
            best, trace, iterations, status, flagged = self._sca(start, initial, bob, eve, alpha, kept)
        sca_value = max(trace)
        upper, certified, restarted, final = math.nan, False, False, math.nan
        # The global check bounds the unrestricted problem (17): not the restricted one.
        if self.params.certificate_max_boxes > 0 and kept is None:
            tolerance = self.params.certificate_tolerance_bps
            bound = self._bound.bound(start, bob, eve, alpha, tolerance, self.params.certificate_max_boxes, known=best)
            upper, certified = bound.upper_bps, bound.certified
            if bound.best_bps > sca_value + tolerance:
                # The paper's SCA stopped at a local optimum: SCA again from the better point.
                again, again_trace, _, _, again_flagged = self._sca(start, bound.best_xy, bob, eve, alpha)
                flagged += [f'restart: {text}' for text in again_flagged]
                restarted, best, final = True, again, max(again_trace)
        found, cloud_problem = None, None
        if self.params.sensing in ('eve', 'both') and eve_cloud is not None:
            cloud_problem = eve_cloud.problem()
            if cloud_problem is None:
                found = search(
                    self.system,
                    alpha,
                    self.params.eve_search_share,
                    start,
                    best,
                    bob,
                    eve_cloud,
                    None if kept is None else (lambda points: kept.admits(points, bob)),
                )
                best = found.point
        best_xy = np.array(best)
        if not is_feasible(best_xy, start, radius, area_x, area_y):
            raise RuntimeError(f'planner produced an infeasible point {best_xy.tolist()}')  # a bug, never input
        return PlanResult(
            uav_xy=best_xy,
            objective_trace_bps=trace,
            iterations=iterations,
            status=status,
            solve_time_s=time.perf_counter() - started,
            start_projected=start_projected,
            flagged=flagged,
            upper_bound_bps=upper,
            certified=certified,
            restarted=restarted,
            sca_objective_bps=sca_value,
            final_objective_bps=final,
            sensing=kept,
            eve_search=found,
            eve_cloud_problem=cloud_problem,
        )

    def _sca(
        self,
        start: tuple[float, float],
        initial: tuple[float, float],
        bob: tuple[float, float],
        eve: tuple[float, float],
        alpha: float,
        kept: Restriction | None = None,
    ) -> tuple[tuple[float, float], list[float], int, str, list[str]]:
        """The paper's SCA over disk(start) ∩ area from the feasible point ``initial``: the best
        point, the objective trace, iterations, status and what was flagged. ``kept``: the sensing
        restriction, each iteration's subproblem cut to it (the exact solver only)."""
        area_x, area_y = self._area
        radius = self._radius
        exact = self._solver is None

        def step(q_r):
            if exact or kept is not None:
                cuts, reach = ((), math.inf) if kept is None else (kept.halfplanes(q_r, bob), kept.rho_max_m)
                candidate, problem = self._exact.solve(q_r, bob, eve, start, alpha, cuts, reach), None
            else:
                candidate, problem = self._solve_casadi(q_r, bob, eve, start, alpha)
            if not (math.isfinite(candidate[0]) and math.isfinite(candidate[1])):
                return None, problem
            # Solvers meet bounds to their own tolerance: make the point exactly feasible.
            return project_feasible_xy(candidate, start, radius, area_x, area_y), problem

        return sca_iterations(initial, step, lambda q: self._objective(q[0], q[1], bob, eve, alpha), self.params)


def sca_iterations(initial, step, objective, params: PlannerParams, slots: int = 1, max_iterations: int | None = None):
    """The SCA loop of Algorithm 1 around any minorant step: ``step(q_r)`` returns the surrogate's
    maximiser made exactly feasible (None when the solver returned a non-finite point) and why the
    solve is not to be trusted (or None); ``objective(q)`` is the true objective. Returns the best
    point, the objective trace, iterations, status and what was flagged. A minorant step cannot lose
    in exact arithmetic: the trace is kept non-decreasing, and a loss beyond round-off is flagged.
    ``slots``: how many slots' objectives the objective sums (a horizon's), each held to the paper's
    epsilon, so the sum to ``slots`` times it; ``max_iterations``: r_max (default the paper's)."""
    tolerance = params.sca_tolerance_bps * slots
    best = initial
    trace = [objective(initial)]
    flagged: list[str] = []
    status = 'max_iterations'
    iterations = 0
    for iterations in range(1, (max_iterations or params.sca_max_iterations) + 1):
        candidate, problem = step(best)
        if candidate is None:
            flagged.append(f'iteration {iterations}: solver returned a non-finite point')
            status = 'solver_failed'
            break
        value = objective(candidate)
        if problem is not None:
            flagged.append(f'iteration {iterations}: {problem}')
        if value < trace[-1]:
            # A loss within the tolerance is round-off at the optimum; a larger one means the solve
            # fell short: flag it.
            loss = trace[-1] - value
            if loss > tolerance or problem is not None:
                flagged.append(f'iteration {iterations}: objective fell by {loss:.3g} bit/s; kept the best')
                status = 'solver_failed'
            else:
                status = 'converged'
            break
        trace.append(value)
        best = candidate
        if abs(trace[-1] - trace[-2]) <= tolerance:
            status = 'converged'
            break
    return best, trace, iterations, status, flagged
