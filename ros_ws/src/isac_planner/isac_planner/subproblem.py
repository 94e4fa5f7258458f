"""The convex subproblem (30) of one SCA iteration, solved exactly from its optimality conditions.

With the slack eliminated, (30) is: maximise over q

    phi(q) = alpha (R_b(u^r) - k (||q - b||^2 - u^r)) - (1 - alpha) R_w(L(q))

over C = {||q - c|| <= r} ∩ [0, L_x] x [0, L_y] ∩ {L(q) >= 0}, where c = q[n-1], r = V_max dt,
R_w(s) = B log2(1 + gamma_w / (H^2 + s)) and L(q) = ||q^r - w||^2 + 2 (q^r - w)^T (q - q^r) is the
linear bound (29) on ||q - w||^2. R_w falls and is convex in s, so the slack sits on its bound at the
optimum, which makes L(q) >= 0 the slack's own bound s >= 0, and phi is concave: a strongly concave
quadratic (alpha > 0) plus a concave function of the one linear form g^T q, g = 2 (q^r - w).

The optimum is then found without an iterative NLP solver, in three exact steps:

1. The unconstrained maximiser lies on the line b + t g; its t is the root of a monotone scalar
   equation. If it lies in C it is the answer.
2. Otherwise, if the maximiser over the disk alone (the trust-region point q(lambda) with
   ||q(lambda) - c|| = r, lambda the multiplier: again monotone scalar equations) lies in C, it is
   the answer, because C is inside the disk.
3. Otherwise some line of C's boundary is active (an edge of the area or L(q) = 0): the answer is the
   best of the maxima of phi over C's segment on each such line, each a concave 1-D problem.

Steps 2 and 3 follow from concavity: a point where only the circle is active satisfies the disk-only
problem's optimality conditions, so it is the disk's maximiser, and step 2 would have returned it.
Every root is found by safeguarded Newton inside a bracket (bisection when Newton leaves it), so each
solve is exact to round-off and cannot stop short. Pure Python floats: for two variables, numpy's
per-call overhead would cost more than the arithmetic. No rclpy.
"""

from __future__ import annotations

import math

from isac_common.params import SystemParams

LN2 = math.log(2.0)
ROOT_ITERATIONS = 200  # a bracket halves at worst each iteration: far more than double precision needs
_REL_TOL = 1e-13  # Newton converges quadratically: a step this small leaves an error far below it
# The reach about Bob (solve's reach_m): its multiplier found to this distance from the circle,
# within this many halvings, and given up (the nearest point taken) this far above a's scale.
REACH_TOL_M = 1e-6
REACH_ITERATIONS = 100
MAX_REACH_MULTIPLIER = 1e12


def _root(f, lo: float, hi: float, x: float) -> float:
    """The root of an increasing f in (lo, hi), with f(lo) <= 0 <= f(hi) (hi may be inf); f returns
    (value, slope).

    Newton from x, falling back to bisection (or, with no upper end yet, to doubling the distance
    from lo) whenever a step leaves the bracket or a slope is not positive; the bracket shrinks on
    each evaluation, so this always ends at the root."""
    if not lo < x < hi:
        x = 0.5 * (lo + hi) if hi < math.inf else lo + 1.0 + abs(lo)
    for _ in range(ROOT_ITERATIONS):
        value, slope = f(x)
        if value == 0.0:
            return x
        if value < 0.0:
            lo = x
        else:
            hi = x
        nxt = x - value / slope if slope > 0.0 else math.inf
        if not lo < nxt < hi:
            nxt = 0.5 * (lo + hi) if hi < math.inf else x + 2.0 * (x - lo)
        if abs(nxt - x) <= _REL_TOL * (1.0 + abs(x)):
            return nxt
        x = nxt
    return x


def _eve_root(shift: float, k: float, gamma: float) -> float:
    """The z > max(shift, 0) with (z - shift) z (z + gamma) = k > 0: each stationarity condition of
    phi, written in z = H^2 + L, takes this form. The cubic is increasing and convex there, so
    Newton from an upper bound comes down to the root monotonically, in a few steps."""
    z_0 = max(shift, 0.0)
    z = z_0 + k ** (1.0 / 3.0)  # the product is at least (z - z_0)^3 above z_0
    if z_0 > 0.0:
        z = min(z, max(shift + k / (z_0 * (z_0 + gamma)), z_0))  # ... and at least (z - shift) z_0 (z_0 + gamma)
    for _ in range(ROOT_ITERATIONS):
        value = (z - shift) * z * (z + gamma) - k
        if value <= 0.0:
            return z
        step = value / (z * (z + gamma) + (z - shift) * (2.0 * z + gamma))
        z -= step
        if step <= _REL_TOL * z:
            return z
    return z


def _along(gx: float, gy: float, dx: float, dy: float, g_sq: float) -> float:
    """g.d, the rate of L along the unit direction d; 0 where d is perpendicular to g up to
    round-off, as on the line L(q) = 0 itself, whose L would otherwise drift by 1e-16 |g| a metre."""
    along = gx * dx + gy * dy
    return 0.0 if along * along <= 1e-24 * g_sq else along


class ExactSubproblem:
    """Solves (30) for one planner's system parameters; ``solve`` returns the optimal (x, y) in metres."""

    def __init__(self, system: SystemParams) -> None:
        # float(): the parameters may be numpy scalars, whose arithmetic is several times slower.
        self.h2 = float(system.altitude_m) ** 2
        self.gamma_bob = float(system.snr_ref_bob)
        self.gamma_eve = float(system.snr_ref_eve)
        self.bandwidth_hz = float(system.bandwidth_hz)
        self.radius_m = float(system.step_m)
        self.area_x_m = float(system.area_x_m)
        self.area_y_m = float(system.area_y_m)

    def solve(
        self,
        q_r: tuple[float, float],
        bob: tuple[float, float],
        eve: tuple[float, float],
        centre: tuple[float, float],
        alpha: float,
        halfplanes: tuple[tuple[float, float, float], ...] = (),
        reach_m: float = math.inf,
    ) -> tuple[float, float]:
        """The maximiser of (30) over C, further cut by ``halfplanes`` (each (n_x, n_y, c): the
        points with n_x x + n_y y >= c) and by the disk ||q - b|| <= ``reach_m`` about Bob (the
        planner's sensing restrictions, isac_planner.sca; none in the paper's planner).

        The disk about Bob has the form of Bob's own term, -a ||q - b||^2: its Lagrangian is phi
        with a + mu for a, so the constrained maximiser is the solve at the least mu >= 0 that
        brings the point within reach. ||q(mu) - b|| falls with mu (the standard monotonicity of a
        single constraint's value along its multiplier), so mu is one monotone root. Where no point
        of C is within reach, the point as mu grows goes to the point of C nearest Bob, returned
        once mu is MAX_REACH_MULTIPLIER times a's scale."""
        qrx, qry, bx, by = float(q_r[0]), float(q_r[1]), float(bob[0]), float(bob[1])
        u_r = (qrx - bx) ** 2 + (qry - by) ** 2
        snr_r = self.gamma_bob / (self.h2 + u_r)
        slope_bob = self.bandwidth_hz * snr_r / ((1.0 + snr_r) * (self.h2 + u_r) * LN2)  # k = -dR_b/du at u^r
        a = float(alpha) * slope_bob  # phi = -a ||q - b||^2 - (e / gamma_w) ln(1 + gamma_w / z) + const
        args = (q_r, bob, eve, centre, alpha, halfplanes)
        point = self._solve(a, *args)
        if not math.isfinite(reach_m) or math.hypot(point[0] - bx, point[1] - by) <= reach_m:
            return point

        def excess(mu: float) -> tuple[float, tuple[float, float]]:
            x, y = self._solve(a + mu, *args)
            return math.hypot(x - bx, y - by) - reach_m, (x, y)

        # Bracket the root: mu doubles from the scale at which Bob's term matches Eve's pull.
        scale = max(a, self.bandwidth_hz * self.gamma_eve / LN2 / (self.h2 * (self.h2 + self.gamma_eve)), 1e-300)
        lo, hi = 0.0, scale
        value, point = excess(hi)
        while value > 0.0:
            if hi >= MAX_REACH_MULTIPLIER * scale:
                return point  # nothing of C within reach: the point nearest Bob
            lo, hi = hi, 4.0 * hi
            value, point = excess(hi)
        best = point
        # Bisection in the multiplier: the excess is monotone but may have kinks (a face of C
        # turning active), where a secant step would crawl.
        for _ in range(REACH_ITERATIONS):
            mid = 0.5 * (lo + hi)
            value, point = excess(mid)
            if value > 0.0:
                lo = mid
            else:
                hi, best = mid, point
                if value >= -REACH_TOL_M:
                    break
            if hi - lo <= 1e-15 * hi:
                break
        return best

    def nearest(self, target: tuple[float, float], centre: tuple[float, float]) -> tuple[float, float]:
        """The point of the step's disk about ``centre`` and the area nearest ``target``: (30) with
        Bob's term alone (alpha = 1) and no Eve (her point at q^r, so no bound (29))."""
        return self._solve(1.0, centre, target, centre, centre, 1.0, ())

    def _solve(
        self,
        a: float,
        q_r: tuple[float, float],
        bob: tuple[float, float],
        eve: tuple[float, float],
        centre: tuple[float, float],
        alpha: float,
        halfplanes: tuple[tuple[float, float, float], ...],
    ) -> tuple[float, float]:
        """(30) over C cut by ``halfplanes``, with the weight ``a`` of ||q - b||^2."""
        h2, gamma_e, radius = self.h2, self.gamma_eve, self.radius_m
        qrx, qry, bx, by = float(q_r[0]), float(q_r[1]), float(bob[0]), float(bob[1])
        cx, cy, wx, wy, alpha = float(centre[0]), float(centre[1]), float(eve[0]), float(eve[1]), float(alpha)
        e = (1.0 - alpha) * self.bandwidth_hz * gamma_e / LN2  # so that m(z) = e / (z (z + gamma_w))
        gx, gy = 2.0 * (qrx - wx), 2.0 * (qry - wy)
        g_sq = gx * gx + gy * gy
        l_0 = (qrx - wx) ** 2 + (qry - wy) ** 2 - gx * qrx - gy * qry  # L(q) = l_0 + g.q, z = H^2 + L
        leaks = e > 0.0 and g_sq > 0.0  # whether phi depends on Eve at all
        tol_l = 1e-12 * (1.0 + abs(l_0) + math.sqrt(g_sq) * (abs(cx) + abs(cy) + radius))
        tol_xy = 1e-9

        def feasible(x: float, y: float) -> bool:
            return (
                (x - cx) ** 2 + (y - cy) ** 2 <= radius * radius * (1.0 + 1e-10) + 1e-18
                and -tol_xy <= x <= self.area_x_m + tol_xy
                and -tol_xy <= y <= self.area_y_m + tol_xy
                and (g_sq == 0.0 or l_0 + gx * x + gy * y >= -tol_l)
                and all(nx * x + ny * y >= c - tol_xy for nx, ny, c in halfplanes)
            )

        if a == 0.0 and not leaks:
            return qrx, qry  # phi is constant on C: every point is optimal, q^r among them

        # 1. The unconstrained maximiser: grad phi = -2a (q - b) + m(z) g = 0, so q = b + t g with
        # 2a t = m(z) and z = H^2 + L(b) + t |g|^2.
        unconstrained = None
        if a > 0.0:
            if leaks:
                z_b = h2 + l_0 + gx * bx + gy * by
                t = (_eve_root(z_b, e * g_sq / (2.0 * a), gamma_e) - z_b) / g_sq
                unconstrained = (bx + t * gx, by + t * gy)
            else:
                unconstrained = (bx, by)
            if feasible(*unconstrained):
                return unconstrained

        # 2. The maximiser over the disk alone.
        if unconstrained is not None and (unconstrained[0] - cx) ** 2 + (unconstrained[1] - cy) ** 2 <= radius**2:
            disk = unconstrained  # inside the disk, so the disk's maximiser, and outside C: go to 3
        elif a == 0.0:
            norm = math.sqrt(g_sq)  # phi grows with g.q alone: straight along g
            disk = (cx + radius * gx / norm, cy + radius * gy / norm)
        elif not leaks:
            dx, dy = bx - cx, by - cy  # phi = -a ||q - b||^2 + const: b projected onto the disk
            norm = math.hypot(dx, dy)
            disk = (cx + radius * dx / norm, cy + radius * dy / norm)
        else:
            disk = self._disk_maximiser(a, e, bx, by, cx, cy, gx, gy, g_sq, l_0)
        if feasible(*disk):
            return disk

        # 3. An edge of the area or the line L(q) = 0 is active: the best of phi's maxima on them.
        lines = [
            ((0.0, 0.0), (0.0, 1.0)),
            ((self.area_x_m, 0.0), (0.0, 1.0)),
            ((0.0, 0.0), (1.0, 0.0)),
            ((0.0, self.area_y_m), (1.0, 0.0)),
        ]
        if g_sq > 0.0:
            norm = math.sqrt(g_sq)
            lines.append(((-l_0 * gx / g_sq, -l_0 * gy / g_sq), (-gy / norm, gx / norm)))
        for nx, ny, c in halfplanes:  # unit normals: the line's nearest point to the origin is c n
            lines.append(((c * nx, c * ny), (-ny, nx)))
        best, best_value = None, -math.inf
        for (px, py), (dx, dy) in lines:
            segment = self._feasible_segment(px, py, dx, dy, cx, cy, gx, gy, g_sq, l_0, tol_l, halfplanes)
            if segment is None:
                continue
            along = _along(gx, gy, dx, dy, g_sq)  # dL/dtau
            at_p = l_0 + gx * px + gy * py
            to_b = dx * (px - bx) + dy * (py - by)
            # phi is concave along the line: its maximiser over the segment is the line's own
            # maximiser, clamped. d phi / d tau = -2a (to_b + tau) + m(z) along.
            if a == 0.0:
                tau = segment[1] if along > 0.0 else segment[0]
            elif e == 0.0 or along == 0.0:
                tau = -to_b
            else:
                shift = h2 + at_p - to_b * along
                tau = (_eve_root(shift, e * along * along / (2.0 * a), gamma_e) - h2 - at_p) / along
            tau = min(max(tau, segment[0]), segment[1])
            x, y = px + tau * dx, py + tau * dy
            z = h2 + max(l_0 + gx * x + gy * y, 0.0)
            value = -a * ((x - bx) ** 2 + (y - by) ** 2) - (e / gamma_e) * math.log1p(gamma_e / z)
            if value > best_value:
                best, best_value = (x, y), value
        if best is None:  # C is {q^r} to round-off (r = 0, or a corner): nothing else to choose
            return qrx, qry
        return best

    def _disk_maximiser(self, a, e, bx, by, cx, cy, gx, gy, g_sq, l_0):
        """q(lambda) = argmax phi - lambda/2 ||q - c||^2 with ||q(lambda) - c|| = r (lambda > 0).

        Stationarity gives q = (2a b + lambda c + m(z) g) / (2a + lambda), with z = H^2 + l_0 + g.q
        the root of a cubic of _eve_root's form; ||q(lambda) - c|| falls with lambda, so
        1/||q - c|| - 1/r is an increasing function of lambda, nearly linear, whose root Newton
        finds in a few steps (the trust-region secular equation)."""
        h2, gamma_e, radius = self.h2, self.gamma_eve, self.radius_m
        gb, gc = gx * bx + gy * by, gx * cx + gy * cy

        def point(lam: float) -> tuple[float, float, float]:
            weight = 2.0 * a + lam
            z = _eve_root(h2 + l_0 + (2.0 * a * gb + lam * gc) / weight, e * g_sq / weight, gamma_e)
            m = e / (z * (z + gamma_e))
            return (2.0 * a * bx + lam * cx + m * gx) / weight, (2.0 * a * by + lam * cy + m * gy) / weight, z

        def secular(lam: float) -> tuple[float, float]:
            x, y, z = point(lam)
            ex, ey = x - cx, y - cy
            rho = math.hypot(ex, ey)
            if rho == 0.0:
                return math.inf, 1.0
            weight = 2.0 * a + lam
            # dq/dlambda = (Hess phi - lambda I)^-1 (q - c), Hess phi = -2a I + m'(z) g g^T:
            # Sherman-Morrison on the rank-one term.
            den = z * (z + gamma_e)
            beta = -e * (2.0 * z + gamma_e) / (den * den) / weight
            coef = beta * (gx * ex + gy * ey) / (1.0 - beta * g_sq)
            vx, vy = -(ex + coef * gx) / weight, -(ey + coef * gy) / weight
            return 1.0 / rho - 1.0 / radius, -(ex * vx + ey * vy) / (rho * rho * rho)

        # The pull of phi at the centre sets the multiplier's scale: rho ~ pull / (2a + lambda).
        z_c = h2 + l_0 + gc
        m_c = e / (z_c * (z_c + gamma_e)) if z_c > 0.0 else e / (h2 * (h2 + gamma_e))
        pull = math.hypot(2.0 * a * (bx - cx) + m_c * gx, 2.0 * a * (by - cy) + m_c * gy)
        guess = max(pull / radius - 2.0 * a, 1e-12 * (1.0 + a))
        lam = _root(secular, 0.0, math.inf, guess)
        x, y, _ = point(lam)
        # On the circle by construction: remove the root's last round-off in the radius.
        scale = radius / math.hypot(x - cx, y - cy)
        return cx + (x - cx) * scale, cy + (y - cy) * scale

    def _feasible_segment(self, px, py, dx, dy, cx, cy, gx, gy, g_sq, l_0, tol_l, halfplanes=()):
        """[tau_1, tau_2] of the line p + tau d (|d| = 1) inside C and ``halfplanes``, or None if it
        misses them."""
        ox, oy = px - cx, py - cy
        half_b = ox * dx + oy * dy
        disc = half_b * half_b - (ox * ox + oy * oy - self.radius_m**2)
        if disc < 0.0:
            return None
        root = math.sqrt(disc)
        lo, hi = -half_b - root, -half_b + root
        for value, slope, upper in ((px, dx, self.area_x_m), (py, dy, self.area_y_m)):
            if slope > 0.0:
                lo, hi = max(lo, -value / slope), min(hi, (upper - value) / slope)
            elif slope < 0.0:
                lo, hi = max(lo, (upper - value) / slope), min(hi, -value / slope)
            elif not -1e-9 <= value <= upper + 1e-9:
                return None
        if g_sq > 0.0:
            along = _along(gx, gy, dx, dy, g_sq)  # L(p + tau d) = L(p) + tau g.d >= 0
            at_p = l_0 + gx * px + gy * py
            if along > 0.0:
                lo = max(lo, -at_p / along)
            elif along < 0.0:
                hi = min(hi, -at_p / along)
            elif at_p < -tol_l:
                return None
        for nx, ny, c in halfplanes:  # n.(p + tau d) >= c; a line of its own is on its edge
            along = nx * dx + ny * dy
            at_p = nx * px + ny * py - c
            if abs(along) <= 1e-12:
                if at_p < -1e-9 * (1.0 + abs(c)):
                    return None
            elif along > 0.0:
                lo = max(lo, -at_p / along)
            else:
                hi = min(hi, -at_p / along)
        return (lo, hi) if lo <= hi else None
