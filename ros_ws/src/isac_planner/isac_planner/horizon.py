"""Planning beyond the greedy slot (issue 14): a receding horizon and uncertainty-aware objectives.

Over H slots ahead the planner maximises the sum of the slots' objectives,

    max over q_1..q_H   sum_h  alpha E[R_b(q_h, b_h)] - (1 - alpha) L_h(q_h)
    s.t. ||q_1 - q[n]|| <= V_max dt,  ||q_h - q_{h-1}|| <= V_max dt,  q_h in the area,

with Bob's b_h from the tracker's prediction at constant velocity (eq. (19)) and Eve's w_h from her
path. ``objective: mean`` takes R_b at Bob's predicted mean (the paper), ``expected`` its average
over the 5 unscented points of his predicted position's Gaussian. Eve's leakage L_h is R_w at her
path when ``eve_position_std_m`` is 0; otherwise its average over her 5 unscented points
(``eve_model: expected``) or its largest value over her 95 % confidence disk of radius rho
(``worst_case``): R_w at the squared distance [||q_h - w_h|| - rho]_+^2 to the disk's nearest point.

SCA as in the paper, term by term: each R_b(q_h, b) is replaced by its first-order lower bound
(26) in ||q_h - b||^2, each squared Eve distance by a slack below an affine minorant of it at the
current plan: the linearisation (27)-(29) of ||q_h - w||^2, or for the worst case the tangent of
t -> [t]_+^2 at t^r = ||q^r_h - w|| - rho, taken at the linearisation of ||q_h - w|| - rho (which
lies below it, ||.|| being convex; 0 while q^r_h is inside the disk). With the unscented weights
all positive, the sum of minorants is a minorant of the whole, touching it at the current plan, so
the true objective never decreases over iterations (checked, as in :mod:`isac_planner.sca`). One
CasADi NLP per (H, mode), built once and solved with IPOPT: 2H positions and a slack per Eve point
and slot, the affine minorants its parameters.

The UAV flies the plan's first waypoint; the next slot starts from the previous plan shifted by
one slot (or from hovering, whichever is better), so that SCA goes on where the last slot left it:
with H > 1 at most ``horizon_sca_max_iterations`` (5) iterations a slot. On eve_crossing.yaml at
H = 20 (3 seeds): r_max 20, 10, 5 gave p99 solve times of 99, 58, 32 ms and mean secrecy 2.789147,
2.789166, 2.789230 Mbit/s: the iterations cut short in one slot are made up in the next (over
20 seeds the planner study's gain at H = 20 was +2.97 kbit/s with 20, +2.78 with 5, the
difference well inside either's interval). Core code: no rclpy.
"""

from __future__ import annotations

import math
import time
from typing import Any

import casadi as ca
import numpy as np

from isac_common import model
from isac_common.eve_cloud import EveCloud
from isac_common.params import PlannerParams, SystemParams
from isac_sensing.information import RangeInformation

from .geometry import is_feasible, project_feasible_xy, rounded
from .keep_sensing import count_range_rate
from .sca import LENGTH_UNIT_M, LN2, RATE_UNIT_BPS, PlanResult, ScaPlanner, sca_iterations, solver_rate

# An isotropic 2-D Gaussian puts 95 % of its mass within sqrt(-2 ln 0.05) = 2.448 std of its mean.
CONFIDENCE_RADIUS_STD = math.sqrt(-2.0 * math.log(0.05))
# The unscented transform of a 2-D Gaussian with kappa = 1: the mean and +-sqrt(3) along each
# axis of a square root of the covariance; all weights positive (so that sums of minorants stay
# minorants), and exact for the Gaussian's moments up to the fourth along each axis.
UNSCENTED_WEIGHTS = np.array([1.0 / 3.0] + [1.0 / 6.0] * 4)
_UNSCENTED_SCALE = math.sqrt(3.0)


def unscented_points(mean_xy: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """(..., 5, 2) points of N(mean, cov) for the weights UNSCENTED_WEIGHTS; ``cov`` (..., 2, 2)."""
    mean_xy, cov = np.asarray(mean_xy, dtype=float), np.asarray(cov, dtype=float)
    values, vectors = np.linalg.eigh(0.5 * (cov + np.swapaxes(cov, -1, -2)))
    root = vectors * np.sqrt(np.maximum(values, 0.0))[..., None, :]  # columns: the square root's axes
    axes = _UNSCENTED_SCALE * np.swapaxes(root, -1, -2)  # (..., 2, 2), one axis per row
    return np.concatenate([mean_xy[..., None, :], mean_xy[..., None, :] + axes, mean_xy[..., None, :] - axes], axis=-2)


def eve_points(eve_xy: np.ndarray, std_m: float, eve_model: str) -> tuple[np.ndarray, np.ndarray]:
    """Eve's points per slot, (H, K, 2), and their weights: her path alone (std 0, or the worst
    case, which is about the disk around it), or her 5 unscented points."""
    eve_xy = np.asarray(eve_xy, dtype=float)
    if std_m == 0.0 or eve_model == 'worst_case':
        return eve_xy[:, None, :], np.ones(1)
    return unscented_points(eve_xy, np.broadcast_to(std_m**2 * np.eye(2), eve_xy.shape + (2,))), UNSCENTED_WEIGHTS


def worst_case_radius_m(params: PlannerParams) -> float:
    """rho, the radius of Eve's confidence disk the worst case is taken over (0: no worst case)."""
    if params.eve_model != 'worst_case':
        return 0.0
    return CONFIDENCE_RADIUS_STD * params.eve_position_std_m


def slack_minorants(q_r: np.ndarray, eve: np.ndarray, rho_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Affine minorants a.q + c of each squared Eve distance at the plan ``q_r`` (H, 2), Eve's
    points ``eve`` (H, K, 2): slopes (H, K, 2) and offsets (H, K), exact at q_r. rho 0: of
    ||q - w||^2, eq. (29); rho > 0: of [||q - w|| - rho]_+^2 (see the module's docstring)."""
    diff = q_r[:, None, :] - eve
    if rho_m == 0.0:
        slope = 2.0 * diff
        return slope, np.sum(diff * diff, axis=2) - np.sum(slope * q_r[:, None, :], axis=2)
    dist = np.hypot(diff[..., 0], diff[..., 1])
    t_r = dist - rho_m
    unit = diff / np.maximum(dist, 1e-12)[..., None]
    outside = (t_r > 0.0)[..., None]
    # t(q) = unit.(q - w) - rho <= ||q - w|| - rho; [t]_+^2 >= 2 t_r t - t_r^2 for t_r > 0.
    slope = np.where(outside, 2.0 * t_r[..., None] * unit, 0.0)
    offset = np.where(outside[..., 0], 2.0 * t_r * (-np.sum(unit * eve, axis=2) - rho_m) - t_r * t_r, 0.0)
    return slope, offset


def bob_forecast(
    position_xy: np.ndarray, velocity_xy: np.ndarray, cov: np.ndarray | None, horizon: int, slot_s: float
) -> tuple[np.ndarray, np.ndarray | None]:
    """Bob over the horizon from x[n+1|n] at constant velocity (eq. (19)): positions (H, 2) and
    their covariances (H, 2, 2) from the 4x4 ``cov`` over [x, v_x, y, v_y] (None: none known).
    Without the tracker's process noise: the planner does not know the filter's Q."""
    lead = slot_s * np.arange(horizon)
    xy = np.asarray(position_xy, dtype=float)[None, :] + lead[:, None] * np.asarray(velocity_xy, dtype=float)[None, :]
    if cov is None:
        return xy, None
    cov = np.asarray(cov, dtype=float)
    pos, vel = list(model.POSITION_INDICES), list(model.VELOCITY_INDICES)
    p_pp, p_pv, p_vv = model.position_cov(cov), cov[np.ix_(pos, vel)], cov[np.ix_(vel, vel)]
    k = lead[:, None, None]
    return xy, p_pp[None] + k * (p_pv + p_pv.T)[None] + k * k * p_vv[None]


# A predicted state from the wire is believed only within plausible sizes: a std of 10 km, a
# position 10 000 km out or a ground speed of 1 km/s is beyond any track of a ground user.
MAX_PREDICTED_VARIANCE = 1e8
MAX_PREDICTED_POSITION_M = 1e7
MAX_PREDICTED_SPEED_MPS = 1e3


def check_predicted_state(position_xy, velocity_xy, cov) -> str | None:
    """Why Bob's predicted state (from isac/bob/predicted_state) cannot be planned from, or None."""
    if not (np.all(np.isfinite(position_xy)) and np.all(np.isfinite(velocity_xy))):
        return 'position or velocity not finite'
    if np.max(np.abs(position_xy)) > MAX_PREDICTED_POSITION_M or np.hypot(*velocity_xy) > MAX_PREDICTED_SPEED_MPS:
        return (
            f'position {rounded(position_xy, 1)} m or speed {np.hypot(*velocity_xy):.3g} m/s beyond '
            f'{MAX_PREDICTED_POSITION_M:g} m, {MAX_PREDICTED_SPEED_MPS:g} m/s'
        )
    if cov is None:
        return 'no covariance'
    cov = np.asarray(cov, dtype=float)
    if not np.all(np.isfinite(cov)):
        return 'covariance not finite'
    if not np.allclose(cov, cov.T, rtol=1e-9, atol=1e-12 * (1.0 + np.max(np.abs(cov)))):
        return 'covariance not symmetric'
    values = np.linalg.eigvalsh(cov)
    if values[0] < -1e-9 * max(values[-1], 1.0) or values[-1] > MAX_PREDICTED_VARIANCE:
        return f'covariance eigenvalues {values.min():.3g}..{values.max():.3g} outside [0, {MAX_PREDICTED_VARIANCE:g}]'
    return None


def needs_forecast(params: PlannerParams) -> bool:
    """Whether the planner needs Bob's velocity and covariance (isac/bob/predicted_state), not his
    predicted position alone."""
    return params.horizon_slots > 1 or params.objective == 'expected' or params.sensing in ('bob', 'both')


def is_greedy_mean(params: PlannerParams) -> bool:
    """The paper's planner: one slot, Bob's mean, Eve exactly on her path."""
    return params.horizon_slots == 1 and params.objective == 'mean' and params.eve_position_std_m == 0.0


def mode_key(params: PlannerParams) -> tuple:
    """What the NLP's structure depends on: a change of any of these rebuilds it."""
    return (
        params.horizon_slots,
        params.objective,
        params.eve_position_std_m > 0.0,
        params.eve_model if params.eve_position_std_m > 0.0 else None,
    )


class HorizonPlanner:
    """Plans q[n+1..n+H] by SCA on one IPOPT NLP; ``plan`` flies the first waypoint."""

    def __init__(self, system: SystemParams, params: PlannerParams) -> None:
        self.system, self.params = system, params
        self.horizon = params.horizon_slots
        self.n_bob = len(UNSCENTED_WEIGHTS) if params.objective == 'expected' else 1
        self.bob_weights = UNSCENTED_WEIGHTS if self.n_bob > 1 else np.ones(1)
        probe, self.eve_weights = eve_points(np.zeros((1, 2)), params.eve_position_std_m, params.eve_model)
        self.n_eve = probe.shape[1]
        self._radius = float(system.step_m)
        self._area = (float(system.area_x_m), float(system.area_y_m))
        self._h2 = float(system.altitude_m) ** 2
        self._solver = self._build()
        self._previous_plan: np.ndarray | None = None

    # -- the NLP -----------------------------------------------------------------------------------
    def _build(self) -> ca.Function:
        sys_, horizon, n_bob, n_eve = self.system, self.horizon, self.n_bob, self.n_eve
        q = ca.SX.sym('q', 2, horizon)
        s = ca.SX.sym('s', n_eve, horizon)
        q_r = ca.SX.sym('q_r', 2, horizon)
        bob = ca.SX.sym('bob', 2, n_bob * horizon)
        slope = ca.SX.sym('slope', 2, n_eve * horizon)  # each slack's affine minorant, in solver units
        offset = ca.SX.sym('offset', n_eve * horizon)
        q_0 = ca.SX.sym('q_0', 2)
        alpha = ca.SX.sym('alpha')
        h2 = (sys_.altitude_m / LENGTH_UNIT_M) ** 2
        g_bob = sys_.snr_ref_bob / LENGTH_UNIT_M**2
        bw = sys_.bandwidth_hz / RATE_UNIT_BPS
        objective: Any = 0  # a CasADi expression once the first term is added
        g_move, g_slack = [], []
        for h in range(horizon):
            qh, qrh = q[:, h], q_r[:, h]
            bob_term = 0
            for i in range(n_bob):
                b = bob[:, h * n_bob + i]
                u_r, u = ca.sumsqr(qrh - b), ca.sumsqr(qh - b)
                snr_r = g_bob / (h2 + u_r)
                lower = solver_rate(sys_.snr_ref_bob, sys_.bandwidth_hz, sys_.altitude_m, u_r) - bw * snr_r / (
                    (1 + snr_r) * (h2 + u_r) * LN2
                ) * (u - u_r)  # (26)
                bob_term += float(self.bob_weights[i]) * lower
            eve_term = 0
            for j in range(n_eve):
                k = h * n_eve + j
                g_slack.append(s[j, h] - (ca.dot(slope[:, k], qh) + offset[k]))  # (29), or its worst case
                eve_term += float(self.eve_weights[j]) * solver_rate(
                    sys_.snr_ref_eve, sys_.bandwidth_hz, sys_.altitude_m, ca.fmax(s[j, h], -(1 - 1e-6) * h2)
                )
            objective += alpha * bob_term - (1 - alpha) * eve_term
            g_move.append(ca.sumsqr(qh - (q_0 if h == 0 else q[:, h - 1])))
        x = ca.vertcat(ca.vec(q), ca.vec(s))
        p = ca.vertcat(ca.vec(q_r), ca.vec(bob), ca.vec(slope), offset, q_0, alpha)
        g = ca.vertcat(*g_move, *g_slack)
        self._n_g_move, self._n_g_slack = len(g_move), len(g_slack)
        # As the greedy planner's IPOPT: warm-started from a feasible plan close to the answer.
        opts: dict[str, Any] = {
            'ipopt.print_level': 0,
            'print_time': False,
            'ipopt.sb': 'yes',
            'ipopt.tol': 1e-9,
            'ipopt.acceptable_tol': 1e-7,
            'ipopt.mu_strategy': 'monotone',
            'ipopt.mu_init': 1e-5,
            'ipopt.bound_push': 1e-6,
            'ipopt.bound_frac': 1e-6,
            'ipopt.max_iter': 200,
            'error_on_fail': False,
        }
        return ca.nlpsol(f'horizon_{horizon}', 'ipopt', {'x': x, 'p': p, 'f': -objective, 'g': g}, opts)

    def _solve(
        self, q_r: np.ndarray, bob: np.ndarray, eve: np.ndarray, rho_m: float, start: tuple[float, float], alpha: float
    ) -> tuple[np.ndarray | None, str | None]:
        """The convex surrogate around the plan ``q_r`` (H, 2): its maximiser (metres) and a problem or None."""
        unit = LENGTH_UNIT_M
        horizon = self.horizon
        slope, offset = slack_minorants(q_r, eve, rho_m)  # metres: s [m^2] <= slope . q [m] + offset [m^2]
        at_q_r = np.sum(slope * q_r[:, None, :], axis=2) + offset  # = each squared distance at q_r
        # CasADi's vec() is column-major: every (H, K, ...) array below goes slot by slot.
        x0 = np.concatenate([q_r.ravel() / unit, at_q_r.ravel() / unit**2])
        p = np.concatenate(
            [
                q_r.ravel() / unit,
                bob.reshape(-1) / unit,
                slope.reshape(-1) / unit,
                offset.ravel() / unit**2,
                np.asarray(start) / unit,
                [alpha],
            ]
        )
        area_x, area_y = self._area[0] / unit, self._area[1] / unit
        # The worst case's minorant may go below 0 (the disk's distance is clamped at 0): s stays
        # above -H^2, where R_w is defined.
        s_low = -(1.0 - 1e-6) * self._h2 / unit**2 if rho_m > 0.0 else 0.0
        n_s = self.n_eve * horizon
        lbx = [0.0] * (2 * horizon) + [s_low] * n_s
        ubx = [area_x, area_y] * horizon + [4.0 * (area_x**2 + area_y**2)] * n_s
        ubg = [(self._radius / unit) ** 2] * self._n_g_move + [0.0] * self._n_g_slack
        sol = self._solver(x0=np.maximum(x0, lbx), p=p, lbx=lbx, ubx=ubx, lbg=-ca.inf, ubg=ubg)
        stats = self._solver.stats()
        plan = np.asarray(sol['x']).ravel()[: 2 * horizon].reshape(horizon, 2) * unit
        if not np.all(np.isfinite(plan)):
            return None, stats.get('return_status', 'solver failed')
        return plan, None if stats.get('success', False) else stats.get('return_status', 'solver failed')

    # -- the true objective and feasibility --------------------------------------------------------
    def objective_bps(
        self, plan: np.ndarray, bob: np.ndarray, eve: np.ndarray, alpha: float, rho_m: float = 0.0
    ) -> float:
        """The horizon's true objective: bob (H, n_bob, 2), eve (H, n_eve, 2) points, Eve's
        worst case over the disk of radius ``rho_m`` about each (0: at the points), in bit/s."""
        sys_ = self.system
        d2_bob = np.sum((plan[:, None, :] - bob) ** 2, axis=2)
        d2_eve = np.sum((plan[:, None, :] - eve) ** 2, axis=2)
        if rho_m > 0.0:
            d2_eve = np.maximum(np.sqrt(d2_eve) - rho_m, 0.0) ** 2  # to the disk's nearest point
        # The rates of eqs. (5)-(8) from the squared ground distances (isac_common.model).
        rate_bob = model.rate_bps(sys_.rho0 / (self._h2 + d2_bob), sys_.tx_power_w, sys_.noise_bob_w, sys_.bandwidth_hz)
        rate_eve = model.rate_bps(sys_.rho0 / (self._h2 + d2_eve), sys_.tx_power_w, sys_.noise_eve_w, sys_.bandwidth_hz)
        return float(np.sum(alpha * (rate_bob @ self.bob_weights) - (1.0 - alpha) * (rate_eve @ self.eve_weights)))

    def feasible_chain(self, plan: np.ndarray, start: tuple[float, float]) -> np.ndarray:
        """Each waypoint projected onto the disk around the one before (the first around ``start``)
        and the area: a feasible plan near ``plan``."""
        out = np.empty_like(plan)
        prev = start
        for h in range(len(plan)):
            prev = project_feasible_xy((float(plan[h, 0]), float(plan[h, 1])), prev, self._radius, *self._area)
            out[h] = prev
        return out

    def is_feasible(self, plan: np.ndarray, start: tuple[float, float], tol_m: float = 1e-9) -> bool:
        """Every waypoint within V_max dt of the one before (the first of ``start``) and in the area."""
        previous = np.vstack([np.asarray(start, dtype=float)[None, :], plan[:-1]])
        return all(is_feasible(point, prev, self._radius, *self._area, tol_m) for point, prev in zip(plan, previous))

    # -- one slot ----------------------------------------------------------------------------------
    def plan(
        self,
        uav_prev_xy: np.ndarray,
        bob_xy: np.ndarray,
        bob_cov: np.ndarray | None,
        eve_xy: np.ndarray,
        alpha: float | None = None,
    ) -> PlanResult:
        """``bob_xy`` (H, 2) and ``bob_cov`` (H, 2, 2) (needed with objective 'expected'), ``eve_xy``
        (H, 2): Bob's and Eve's positions over the horizon, slot n+1 first."""
        started = time.perf_counter()
        alpha = float(self.params.alpha if alpha is None else alpha)
        horizon = self.horizon
        bob_xy, eve_xy = np.asarray(bob_xy, dtype=float), np.asarray(eve_xy, dtype=float)
        if bob_xy.shape != (horizon, 2) or eve_xy.shape != (horizon, 2):
            raise ValueError(
                f'a horizon of {horizon} slots needs Bob and Eve as ({horizon}, 2); got '
                f'{bob_xy.shape} and {eve_xy.shape}'
            )
        if self.n_bob > 1:
            if bob_cov is None:
                raise ValueError("objective 'expected' needs the covariance of Bob's prediction")
            bob = unscented_points(bob_xy, bob_cov)
        else:
            bob = bob_xy[:, None, :]
        eve, _ = eve_points(eve_xy, self.params.eve_position_std_m, self.params.eve_model)
        rho = worst_case_radius_m(self.params)
        prev = (float(uav_prev_xy[0]), float(uav_prev_xy[1]))
        start = (min(max(prev[0], 0.0), self._area[0]), min(max(prev[1], 0.0), self._area[1]))

        def value(plan: np.ndarray) -> float:
            return self.objective_bps(plan, bob, eve, alpha, rho)

        hover = np.tile(np.asarray(start), (horizon, 1))
        initial = hover
        if self._previous_plan is not None and len(self._previous_plan) == horizon:
            shifted = self.feasible_chain(np.vstack([self._previous_plan[1:], self._previous_plan[-1:]]), start)
            if value(shifted) > value(hover):
                initial = shifted

        def step(q_r: np.ndarray):
            plan, problem = self._solve(q_r, bob, eve, rho, start, alpha)
            return (None if plan is None else self.feasible_chain(plan, start)), problem

        best, trace, iterations, status, flagged = sca_iterations(
            initial, step, value, self.params, horizon, self.params.horizon_sca_max_iterations if horizon > 1 else None
        )
        if not self.is_feasible(best, start):
            raise RuntimeError(f'planner produced an infeasible plan {best.tolist()}')  # a bug, never input
        self._previous_plan = best
        return PlanResult(
            uav_xy=best[0].copy(),
            objective_trace_bps=trace,
            iterations=iterations,
            status=status,
            solve_time_s=time.perf_counter() - started,
            start_projected=start != prev,
            flagged=flagged,
            plan_xy=best,
        )

    def reset(self) -> None:
        """Forget the previous plan (a new run, or a jump of the UAV)."""
        self._previous_plan = None


def plan_next(
    planner: ScaPlanner | HorizonPlanner,
    uav_xy: np.ndarray,
    bob_xy: np.ndarray,
    bob_state: tuple[np.ndarray, np.ndarray, np.ndarray | None] | None,
    eve_at,
    slot: int,
    slot_s: float,
    alpha: float | None = None,
    eve_cloud: EveCloud | None = None,
) -> PlanResult:
    """Slot ``slot``'s waypoint from q[slot-1] by either planner: the greedy one from Bob's predicted
    position ``bob_xy``, the horizon one from his predicted state (position, velocity, 4x4 covariance
    over [x, v_x, y, v_y]; None: his position alone, at rest). ``eve_at(k)``: Eve's w[k];
    ``eve_cloud``: her particles while she is to be found (planner.sensing: eve or both, the greedy
    planner's only)."""
    if isinstance(planner, ScaPlanner):
        _, velocity, state_cov = bob_state if bob_state is not None else (bob_xy, np.zeros(2), None)
        if state_cov is None:
            return planner.plan(uav_xy, bob_xy, eve_at(slot), alpha, None, eve_cloud)
        result = planner.plan(uav_xy, bob_xy, eve_at(slot), alpha, model.position_cov(state_cov), eve_cloud)
        if bool(np.all(np.isfinite(state_cov)) and np.all(np.isfinite(velocity))):
            # With the Doppler, the range rate's information on Bob as well (keep_sensing), about
            # the same Bob as the first plan's.
            result = count_range_rate(
                planner, result, uav_xy, (bob_xy, velocity, state_cov), eve_at(slot), alpha, eve_cloud
            )
        return result
    position, velocity, cov = bob_state if bob_state is not None else (bob_xy, np.zeros(2), None)
    horizon_xy, horizon_cov = bob_forecast(position, velocity, cov, planner.horizon, slot_s)
    eve = np.array([eve_at(slot + h) for h in range(planner.horizon)], dtype=float)
    return planner.plan(uav_xy, horizon_xy, horizon_cov, eve, alpha)


def make_planner(
    system: SystemParams, params: PlannerParams, information: RangeInformation | None = None
) -> ScaPlanner | HorizonPlanner:
    """The paper's greedy planner for its own mode, the horizon planner for any other.
    ``information``: the radar's, for planner.sensing (the greedy planner's only)."""
    if is_greedy_mean(params):
        return ScaPlanner(system, params, information=information)
    return HorizonPlanner(system, params)
