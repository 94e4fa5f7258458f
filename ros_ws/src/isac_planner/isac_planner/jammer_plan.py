"""Planning the ISAC UAV and a friendly jammer UAV together (issue 28, part 2).

Each slot, the ISAC UAV's waypoint q, the jammer's waypoint j and (``jammer.power: planned``) its
power p_j in [0, p_max] maximise problem (17) with the jamming in both SINRs
(isac_common.jamming), each UAV within its own step of where it is and inside the area. The
problem is not jointly concave; it is solved by block coordinate descent over three blocks, each of
which never lowers the true objective, so that the trace over the rounds is monotone as the
paper's SCA is:

- **q, given j and p_j**: the paper's problem with the noise powers sigma^2 + I_b and
  sigma_e^2 + I_w (isac_common.jamming.jammed_system), solved by the paper's planner
  (isac_planner.sca, with its sensing restrictions if set); taken only where it does not fall
  below the round's q.
- **j, given q and p_j**: one SCA step. As a function of the squared horizontal distance u from the
  jammer to a ground node, R(u) = B log2(1 + S / (sigma^2 + p_j rho_0 / (H_j^2 + u))) is increasing
  and concave (R'' <= 0: with A = sigma^2 + S, the condition is A / (A t + K) >= sigma^2 /
  (sigma^2 t + K), which holds as A >= sigma^2). So Bob's term alpha R_b(u_b) is bounded below by
  R_b at the linearisation of u_b (an affine minorant of the convex u_b, into an increasing
  concave R_b), and Eve's -(1 - alpha) R_w(u_w) by the tangent of R_w (above the concave R_w) in
  u_w = ||j - w||^2: a concave minorant touching the objective at j^r. Its maximiser over the
  jammer's step disk and the area is found along the direction of the linearisation's gradient: for
  each value s of that coordinate, Eve's term is best at the point of the feasible chord nearest
  her, and the best over s is the maximum of a concave function of one variable (golden section).
- **p_j, given q and j**: exactly. The objective's derivative in p_j vanishes where a quadratic
  does; its roots in [0, p_max] and the two ends are the candidates.

A jammer the plan leaves silent (p_j = 0) ties at every position: it flies its step towards Eve.

No rclpy.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from isac_common import jamming
from isac_common.link import SharedPlan
from isac_common.params import JammerParams, PlannerParams, SystemParams
from isac_sensing.information import RangeInformation

from .geometry import project_feasible_xy
from .sca import LN2, ScaPlanner

# BCD stops when a round raises the objective by less than this, or after MAX_ROUNDS rounds.
ROUND_TOL_BPS = 1.0
MAX_ROUNDS = 20
# Golden-section steps on the jammer block's one variable: the interval shrinks by 0.618 each,
# to 1e-10 of the step's width after 48.
GOLDEN_STEPS = 48
# The linearised squared distance to Bob is kept above this share of -H_j^2 (where R_b's argument
# H_j^2 + u would reach 0): the true value is never below 0, so the minorant's point is inside.
T_FLOOR_SHARE = 1e-9
_INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class JammerDecision:
    """The jammer's waypoint and power for the next slot, and how it came to them: 'proposal' (the
    joint plan's, flyable from where it is), 'replanned' (its own blocks against the ISAC UAV's
    plan) or 'alone' (no fresh shared plan: silent, towards Eve's last shared estimate)."""

    jammer_xy: np.ndarray
    power_w: float
    how: str


@dataclass
class JointPlan:
    """One slot's plan of both UAVs. ``objective_trace_bps[k]`` is (17) with the jamming after
    round k (0: at the start, the jammer's power already the best for it)."""

    uav_xy: np.ndarray
    jammer_xy: np.ndarray
    power_w: float
    objective_trace_bps: list[float]
    rounds: int
    solve_time_s: float
    flagged: list[str] = field(default_factory=list)

    @property
    def objective_bps(self) -> float:
        return self.objective_trace_bps[-1]


def _power_quadratic(alpha, s_b, n_b, a_b, s_w, n_w, a_w, max_power_w):
    """best_power_w's quantities in units of Bob's noise and of p_max (x = p / p_max in [0, 1], so
    that the coefficients are of order 1), and its quadratic's (c2, c1, c0): on floats or arrays."""
    unit = n_b
    nb, nw = 1.0, n_w / unit
    sb, sw = s_b / unit, s_w / unit
    ab, aw = a_b * max_power_w / unit, a_w * max_power_w / unit
    left, right = alpha * ab * sb, (1.0 - alpha) * aw * sw
    c2 = left * aw * aw - right * ab * ab
    c1 = left * aw * (nw + sw + nw) - right * ab * (nb + sb + nb)
    c0 = left * (nw + sw) * nw - right * (nb + sb) * nb
    return (nb, sb, ab, nw, sw, aw), (c2, c1, c0)


def best_power_w(
    alpha: float,
    signal_bob_w,
    noise_bob_w: float,
    gain_bob,
    signal_eve_w,
    noise_eve_w: float,
    gain_eve,
    max_power_w: float,
    bandwidth_hz: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The power in [0, p_max] that maximises alpha R_b - (1 - alpha) R_w for fixed positions, and
    that objective (both arrays over any leading axes). R_g = B log2(1 + S_g / (N_g + a_g p)):
    S_g the ISAC UAV's received signal, N_g the noise, a_g the jammer's path gain (0 at Bob where he
    cancels it). d/dp R_g = -(B / ln 2) a_g S_g / ((N_g + S_g + a_g p)(N_g + a_g p)), so the
    derivative of the objective vanishes where
    alpha a_b S_b (A_w + a_w p)(N_w + a_w p) = (1 - alpha) a_w S_w (A_b + a_b p)(N_b + a_b p),
    A = N + S: a quadratic c2 p^2 + c1 p + c0 = 0."""
    s_b, a_b = np.asarray(signal_bob_w, dtype=float), np.asarray(gain_bob, dtype=float)
    s_w, a_w = np.asarray(signal_eve_w, dtype=float), np.asarray(gain_eve, dtype=float)
    s_b, a_b, s_w, a_w = np.broadcast_arrays(s_b, a_b, s_w, a_w)
    (nb, sb, ab, nw, sw, aw), (c2, c1, c0) = _power_quadratic(
        alpha, s_b, noise_bob_w, a_b, s_w, noise_eve_w, a_w, max_power_w
    )

    def value(x):
        rate_b = np.log1p(sb / (nb + ab * x))
        rate_w = np.log1p(sw / (nw + aw * x))
        return bandwidth_hz / LN2 * (alpha * rate_b - (1.0 - alpha) * rate_w)

    candidates = [np.zeros_like(sb), np.ones_like(sb)]
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        disc = c1 * c1 - 4.0 * c2 * c0
        root = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
        # The stable pair: q = -(c1 + sign(c1) root) / 2, x = q / c2 and c0 / q; a linear one where c2 = 0.
        q = -0.5 * (c1 + np.where(c1 >= 0.0, 1.0, -1.0) * root)
        linear = np.where(c1 != 0.0, -c0 / c1, np.nan)
        candidates += [np.where(c2 != 0.0, q / c2, linear), np.where(q != 0.0, c0 / q, np.nan)]
    best_x, best_value = np.zeros_like(sb), value(np.zeros_like(sb))
    for x in candidates[1:]:
        usable = np.isfinite(x) & (x >= 0.0) & (x <= 1.0)
        v = np.where(usable, value(np.where(usable, x, 0.0)), -np.inf)
        better = v > best_value
        best_x, best_value = np.where(better, x, best_x), np.where(better, v, best_value)
    return best_x * max_power_w, best_value


def _extent(e, centre, radius: float, area_x: float, area_y: float) -> tuple[float, float]:
    """min and max of e . j over the disk about ``centre`` (inside the area) cut by the area: each
    is reached at the disk's own extreme point where the area holds it, else at a corner of the
    area inside the disk or where the circle crosses an edge of the area."""
    points = [(centre[0] + sign * radius * e[0], centre[1] + sign * radius * e[1]) for sign in (-1.0, 1.0)]
    points += [(x, y) for x in (0.0, area_x) for y in (0.0, area_y)]
    for axis, size in ((0, area_x), (0, 0.0), (1, area_y), (1, 0.0)):
        other = 1 - axis
        gap = size - centre[axis]
        half = radius * radius - gap * gap
        if half >= 0.0:
            for sign in (-1.0, 1.0):
                point = [0.0, 0.0]
                point[axis], point[other] = size, centre[other] + sign * math.sqrt(half)
                points.append((point[0], point[1]))
    tol = 1e-9 * max(radius, 1.0)
    feasible = [
        e[0] * x + e[1] * y
        for x, y in points
        if -tol <= x <= area_x + tol
        and -tol <= y <= area_y + tol
        and (x - centre[0]) ** 2 + (y - centre[1]) ** 2 <= (radius + tol) ** 2
    ]
    return min(feasible), max(feasible)


class JointPlanner:
    """Plans q[n] and the jammer's j[n] and p_j[n] from q[n-1], j[n-1], Bob's predicted position
    and Eve's (module docstring)."""

    def __init__(
        self,
        system: SystemParams,
        params: PlannerParams,
        jammer: JammerParams,
        information: RangeInformation | None = None,
    ) -> None:
        self.system, self.params, self.jammer = system, params, jammer
        self.information = information
        self.max_power_w = jamming.max_power_w(jammer)
        self.jammer_step_m = float(jammer.v_max_mps * system.slot_s)
        self.h2_jammer = float(jammer.altitude_m) ** 2
        self._area = (float(system.area_x_m), float(system.area_y_m))
        # The system's figures as floats, once (its properties convert from dB at every access).
        self._h2 = float(system.altitude_m) ** 2
        self._p0_rho0 = float(system.tx_power_w * system.rho0)
        self._rho0 = float(system.rho0)
        self._noise_bob_w, self._noise_eve_w = float(system.noise_bob_w), float(system.noise_eve_w)
        self._bits = float(system.bandwidth_hz) / LN2

    def _signals(self, q, bob, eve) -> tuple[float, float]:
        """The ISAC UAV's received signal at Bob and at Eve from q, in W."""
        to_bob = self._p0_rho0 / (self._h2 + (q[0] - bob[0]) ** 2 + (q[1] - bob[1]) ** 2)
        to_eve = self._p0_rho0 / (self._h2 + (q[0] - eve[0]) ** 2 + (q[1] - eve[1]) ** 2)
        return to_bob, to_eve

    def _gains(self, j, bob, eve) -> tuple[float, float]:
        """The jammer's path gain to Bob (0 where he cancels it) and to Eve."""
        rho0 = self._rho0
        to_bob = (
            0.0 if self.jammer.bob_cancels else rho0 / (self.h2_jammer + (j[0] - bob[0]) ** 2 + (j[1] - bob[1]) ** 2)
        )
        to_eve = rho0 / (self.h2_jammer + (j[0] - eve[0]) ** 2 + (j[1] - eve[1]) ** 2)
        return to_bob, to_eve

    def objective(self, q, j, power_w: float, bob, eve, alpha: float) -> float:
        """(17) with the jamming, in bit/s (isac_common.jamming.weighted_objective_bps, on floats)."""
        sig_b, sig_w = self._signals(q, bob, eve)
        g_b, g_w = self._gains(j, bob, eve)
        rate_b = math.log1p(sig_b / (self._noise_bob_w + power_w * g_b))
        rate_w = math.log1p(sig_w / (self._noise_eve_w + power_w * g_w))
        return self._bits * (alpha * rate_b - (1.0 - alpha) * rate_w)

    def _power(self, q, j, bob, eve, alpha: float) -> float:
        if self.jammer.power == 'fixed':
            return self.max_power_w
        sig_b, sig_w = self._signals(q, bob, eve)
        g_b, g_w = self._gains(j, bob, eve)
        # best_power_w on floats (once a round: numpy's per-call overhead would cost more than the arithmetic).
        (nb, sb, ab, nw, sw, aw), (c2, c1, c0) = _power_quadratic(
            alpha, sig_b, self._noise_bob_w, g_b, sig_w, self._noise_eve_w, g_w, self.max_power_w
        )
        candidates = [1.0]
        if c2 != 0.0:
            disc = c1 * c1 - 4.0 * c2 * c0
            if disc >= 0.0:
                half = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))
                candidates += [half / c2] + ([c0 / half] if half != 0.0 else [])
        elif c1 != 0.0:
            candidates.append(-c0 / c1)

        def value(x: float) -> float:
            return alpha * math.log1p(sb / (nb + ab * x)) - (1.0 - alpha) * math.log1p(sw / (nw + aw * x))

        best_x, best = 0.0, value(0.0)
        for x in candidates:
            if 0.0 <= x <= 1.0 and value(x) > best:
                best_x, best = x, value(x)
        return best_x * self.max_power_w

    def _uav_block(self, uav_prev, q, j, power_w, bob, eve, alpha, bob_position_cov):
        jammed = jamming.jammed_system(self.system, self.jammer, j, power_w, bob, eve)
        planner = ScaPlanner(jammed, self.params, information=self.information)
        result = planner.plan(np.asarray(uav_prev), np.asarray(bob), np.asarray(eve), alpha, bob_position_cov)
        return (float(result.uav_xy[0]), float(result.uav_xy[1])), result.flagged

    def _jammer_block(self, jammer_start, j_r, q, power_w, bob, eve, alpha):
        """One SCA step of the jammer's position (module docstring): the maximiser of the concave
        minorant at j_r over the jammer's step disk about ``jammer_start`` and the area."""
        big_b = self._bits
        sig_b, sig_w = self._signals(q, bob, eve)
        k = power_w * self._rho0
        if k <= 0.0:
            return j_r  # a silent jammer: where it is does not matter this slot
        # Eve's term: -(1 - alpha) R_w'(t_w^r) ||j - w||^2 + const, t = H_j^2 + u.
        t_w = self.h2_jammer + (j_r[0] - eve[0]) ** 2 + (j_r[1] - eve[1]) ** 2
        n_w = self._noise_eve_w
        slope_w = big_b * ((n_w + sig_w) / ((n_w + sig_w) * t_w + k) - n_w / (n_w * t_w + k))
        c = (1.0 - alpha) * slope_w
        # Bob's term: alpha R_b(t_0 + g . j), the linearisation of t_b at j_r.
        bob_counts = not self.jammer.bob_cancels and alpha > 0.0
        g = (2.0 * (j_r[0] - bob[0]), 2.0 * (j_r[1] - bob[1]))
        norm = math.hypot(*g)
        e = (g[0] / norm, g[1] / norm) if bob_counts and norm > 0.0 else (1.0, 0.0)
        p = (-e[1], e[0])
        t_b_r = self.h2_jammer + (j_r[0] - bob[0]) ** 2 + (j_r[1] - bob[1]) ** 2
        n_b = self._noise_bob_w

        def bob_term(s_value: float) -> float:
            if not (bob_counts and norm > 0.0):
                return 0.0
            t = t_b_r + norm * (s_value - (e[0] * j_r[0] + e[1] * j_r[1]))
            return alpha * big_b * (math.log((n_b + sig_b) * t + k) - math.log(n_b * t + k))

        centre, radius = jammer_start, self.jammer_step_m
        area_x, area_y = self._area
        c_e, c_p = e[0] * centre[0] + e[1] * centre[1], p[0] * centre[0] + p[1] * centre[1]

        def chord(s_value: float) -> tuple[float, float] | None:
            half = radius * radius - (s_value - c_e) ** 2
            if half < 0.0:
                return None
            lo, hi = c_p - math.sqrt(half), c_p + math.sqrt(half)
            # The area: 0 <= s e_i + tau p_i <= size_i for i = x, y.
            for e_i, p_i, size in ((e[0], p[0], area_x), (e[1], p[1], area_y)):
                base = s_value * e_i
                if abs(p_i) < 1e-15:
                    if base < -1e-9 or base > size + 1e-9:
                        return None
                    continue
                a, b = (0.0 - base) / p_i, (size - base) / p_i
                lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
            return (lo, hi) if lo <= hi else None

        w_e, w_p = e[0] * eve[0] + e[1] * eve[1], p[0] * eve[0] + p[1] * eve[1]

        def surrogate(s_value: float) -> tuple[float, float]:
            span = chord(s_value)
            if span is None:
                return -math.inf, math.nan
            tau = min(max(w_p, span[0]), span[1])
            return bob_term(s_value) - c * ((s_value - w_e) ** 2 + (tau - w_p) ** 2), tau

        # The extent of the feasible set along e. The floor on t_b bounds s below where Bob counts.
        s_lo, s_hi = _extent(e, centre, radius, area_x, area_y)
        if bob_counts and norm > 0.0:
            s_floor = (e[0] * j_r[0] + e[1] * j_r[1]) + (T_FLOOR_SHARE * self.h2_jammer - t_b_r) / norm
            s_lo = min(max(s_lo, s_floor), s_hi)
        a, b = s_lo, s_hi
        x1, x2 = b - _INV_PHI * (b - a), a + _INV_PHI * (b - a)
        f1, f2 = surrogate(x1)[0], surrogate(x2)[0]
        for _ in range(GOLDEN_STEPS):
            if f1 < f2:
                a, x1, f1 = x1, x2, f2
                x2 = a + _INV_PHI * (b - a)
                f2 = surrogate(x2)[0]
            else:
                b, x2, f2 = x2, x1, f1
                x1 = b - _INV_PHI * (b - a)
                f1 = surrogate(x1)[0]
        s_best = 0.5 * (a + b)
        value, tau = surrogate(s_best)
        if not math.isfinite(value):
            return j_r
        point = (s_best * e[0] + tau * p[0], s_best * e[1] + tau * p[1])
        # Round-off may leave the point a hair outside the disk or the area: back onto them.
        return project_feasible_xy(point, centre, radius, area_x, area_y)

    def _jammer_blocks(self, jammer_start, j, q, power_w: float, value: float, bob, eve, alpha: float):
        """One round's jammer blocks given q: j by one SCA step on its minorant, then p_j exactly;
        each kept only where the objective does not fall. Returns (j, p_j, objective)."""
        j_new = self._jammer_block(jammer_start, j, q, power_w, bob, eve, alpha)
        v = self.objective(q, j_new, power_w, bob, eve, alpha)
        if v >= value:
            j, value = j_new, v
        p_new = self._power(q, j, bob, eve, alpha)
        v = self.objective(q, j, p_new, bob, eve, alpha)
        if v >= value:
            power_w, value = p_new, v
        return j, power_w, value

    def _where_silent(self, j, power_w: float, eve, jammer_start):
        """A silent jammer's position does not enter this slot's objective: of all the points that
        tie, the one nearest Eve, so that it is ready where its noise will count (measured: +1.0
        Mbit/s at alpha 0.75 over holding where it is, docs/jammer.md)."""
        if power_w != 0.0:
            return j
        return project_feasible_xy(eve, jammer_start, self.jammer_step_m, *self._area)

    def _clipped(self, xy) -> tuple[float, float]:
        area_x, area_y = self._area
        return (min(max(float(xy[0]), 0.0), area_x), min(max(float(xy[1]), 0.0), area_y))

    def reply(self, jammer_now_xy, shared: SharedPlan) -> JammerDecision:
        """The jammer's own decision from the ISAC UAV's shared plan (on the graph, jammer_node's; in
        the batch loop the same call). The proposal is taken where the jammer can fly it from where
        it is (the ISAC UAV planned from the jammer's state it had: in lockstep the same). Else (no
        proposal: the ISAC UAV planned alone; or the jammer is not where the ISAC UAV thought) the
        jammer plans its own blocks, position and power, against the ISAC UAV's planned q by the
        rounds of :meth:`plan` with q fixed: a monotone trace from where it is."""
        start = self._clipped(jammer_now_xy)
        if shared.proposes:
            gap = math.hypot(shared.jammer_xy[0] - start[0], shared.jammer_xy[1] - start[1])
            if gap <= self.jammer_step_m * (1.0 + 1e-9) + 1e-9:
                return JammerDecision(np.array(shared.jammer_xy, dtype=float), float(shared.jammer_power_w), 'proposal')
        q = self._clipped(shared.uav_xy)
        bob, eve = self._clipped(shared.bob_xy), self._clipped(shared.eve_xy)
        alpha = float(shared.alpha)
        j = start
        power = self._power(q, j, bob, eve, alpha)
        value = self.objective(q, j, power, bob, eve, alpha)
        for _ in range(MAX_ROUNDS):
            before = value
            j, power, value = self._jammer_blocks(start, j, q, power, value, bob, eve, alpha)
            if value - before < ROUND_TOL_BPS:
                break
        j = self._where_silent(j, power, eve, start)
        return JammerDecision(np.array(j, dtype=float), float(power), 'replanned')

    def alone(self, jammer_now_xy, eve_xy) -> JammerDecision:
        """The jammer without a fresh shared plan: silent (its noise would fall on a Bob it no longer
        knows), flying its step towards Eve's last shared estimate, or holding with none."""
        start = self._clipped(jammer_now_xy)
        if eve_xy is None or not np.all(np.isfinite(eve_xy)):
            return JammerDecision(np.array(start), 0.0, 'alone')
        return JammerDecision(np.array(self._where_silent(start, 0.0, self._clipped(eve_xy), start)), 0.0, 'alone')

    def plan(
        self,
        uav_prev_xy,
        jammer_prev_xy,
        bob_xy,
        eve_xy,
        alpha: float | None = None,
        bob_position_cov: np.ndarray | None = None,
    ) -> JointPlan:
        started = time.perf_counter()
        alpha = float(self.params.alpha if alpha is None else alpha)
        bob = (float(bob_xy[0]), float(bob_xy[1]))
        eve = (float(eve_xy[0]), float(eve_xy[1]))
        uav_prev, jammer_start = self._clipped(uav_prev_xy), self._clipped(jammer_prev_xy)
        q, j = uav_prev, jammer_start
        power = self._power(q, j, bob, eve, alpha)
        value = self.objective(q, j, power, bob, eve, alpha)
        trace, flagged = [value], []
        rounds = 0
        while rounds < MAX_ROUNDS:
            rounds += 1
            before = value
            # q, given j and p_j: kept only if it does not fall below the round's q.
            q_new, q_flags = self._uav_block(uav_prev, q, j, power, bob, eve, alpha, bob_position_cov)
            flagged += q_flags
            v = self.objective(q_new, j, power, bob, eve, alpha)
            if v >= value:
                q, value = q_new, v
            j, power, value = self._jammer_blocks(jammer_start, j, q, power, value, bob, eve, alpha)
            trace.append(value)
            if value - before < ROUND_TOL_BPS:
                break
        j = self._where_silent(j, power, eve, jammer_start)
        return JointPlan(
            uav_xy=np.array(q),
            jammer_xy=np.array(j),
            power_w=float(power),
            objective_trace_bps=trace,
            rounds=rounds,
            solve_time_s=time.perf_counter() - started,
            flagged=flagged,
        )
