"""An upper bound on the global optimum of the per-slot problem (17), by branch and bound.

(17) is non-convex, but its feasible set is small (the disk of radius V_max dt around q[n-1], cut
by the area), and each term is monotone in one distance: R_b falls with the UAV's distance to Bob,
R_w with its distance to Eve. Over a box, alpha R_b - (1 - alpha) R_w is therefore at most its
value with Bob's distance at its smallest over the box and Eve's at its largest (each also bounded
through the disk: |b - c| - r and |w - c| + r). Boxes are split in two along their longer side,
the one with the highest bound first; each box's centre, projected onto the feasible set, gives a
feasible value. The search stops when the best bound is within ``tolerance_bps`` of the best value
(a certificate: no feasible point beats the best by more) or after ``max_boxes`` boxes (then the
bound stands as it is, honestly larger). That bound is first order in the box's size and loose
where the two rates nearly cancel (Bob and Eve a few metres apart, alpha near 0.5), and near an
optimum on the circle. A second bound takes over there: the value and gradient at the box's centre
(the linear term maximised over the box and over the disk) plus a bound on the Hessian over the
box, second order in its size. Each box keeps the smaller of the two, and at most its parent's.

Plain floats (isac_planner.subproblem explains why). Core code: no rclpy.
"""

from __future__ import annotations

import functools
import heapq
import math
from dataclasses import dataclass

from .geometry import project_feasible_xy


@dataclass(frozen=True)
class Bound:
    upper_bps: float  # no feasible point has a higher (17)
    best_xy: tuple[float, float]  # the best feasible point seen
    best_bps: float
    boxes: int  # boxes bounded
    certified: bool  # upper_bps - best_bps <= tolerance_bps


def rate_slope(h2: float, gamma: float, s: float) -> float:
    """dR/ds of R(s) = log(1 + gamma / (H^2 + s)), per nat (R falls with s); ``h2`` is H^2."""
    a = h2 + s
    return -gamma / (a * (a + gamma))


class GlobalBound:
    """Branch and bound of (17) over disk(center, radius) ∩ [0, L_x] x [0, L_y]."""

    def __init__(
        self,
        altitude_m: float,
        bandwidth_hz: float,
        snr_ref_bob: float,
        snr_ref_eve: float,
        radius_m: float,
        area_x_m: float,
        area_y_m: float,
    ) -> None:
        self._h2 = float(altitude_m) ** 2
        self._coef = float(bandwidth_hz) / math.log(2.0)
        self._gamma_bob, self._gamma_eve = float(snr_ref_bob), float(snr_ref_eve)
        self._radius = float(radius_m)
        self._area = (float(area_x_m), float(area_y_m))

    def value(self, d2_bob: float, d2_eve: float, alpha: float) -> float:
        """(17) from the squared ground distances to Bob and Eve, in bit/s."""
        h2 = self._h2
        return self._coef * (
            alpha * math.log1p(self._gamma_bob / (h2 + d2_bob))
            - (1.0 - alpha) * math.log1p(self._gamma_eve / (h2 + d2_eve))
        )

    def gradient(
        self, x: float, y: float, bob: tuple[float, float], eve: tuple[float, float], alpha: float
    ) -> tuple[float, float]:
        """The gradient of (17) in q at (x, y), in bit/s per metre."""
        slope = functools.partial(rate_slope, self._h2)
        dbx, dby, dex, dey = x - bob[0], y - bob[1], x - eve[0], y - eve[1]
        k_bob = 2.0 * self._coef * alpha * slope(self._gamma_bob, dbx * dbx + dby * dby)
        k_eve = -2.0 * self._coef * (1.0 - alpha) * slope(self._gamma_eve, dex * dex + dey * dey)
        return k_bob * dbx + k_eve * dex, k_bob * dby + k_eve * dey

    def bound(
        self,
        center: tuple[float, float],
        bob: tuple[float, float],
        eve: tuple[float, float],
        alpha: float,
        tolerance_bps: float,
        max_boxes: int,
        known: tuple[float, float] | None = None,
    ) -> Bound:
        """``known``: a feasible point already at hand (the SCA's), whose value prunes from the start."""
        cx, cy = center
        bx, by = bob
        ex, ey = eve
        radius = self._radius
        area_x, area_y = self._area
        # The disk's centre and radius bound both distances over every box.
        d_bob_c = math.hypot(bx - cx, by - cy)
        d_eve_c = math.hypot(ex - cx, ey - cy)
        d_bob_floor = max(d_bob_c - radius, 0.0) ** 2
        d_eve_ceiling = (d_eve_c + radius) ** 2

        h2, coef, g_bob, g_eve = self._h2, self._coef, self._gamma_bob, self._gamma_eve
        w_bob, w_eve = coef * alpha, coef * (1.0 - alpha)

        slope = functools.partial(rate_slope, h2)

        def curvature(gamma: float, s: float) -> float:
            """d2R/ds2 (> 0, falling with s)."""
            a = h2 + s
            return gamma * (2.0 * a + gamma) / (a * a * (a + gamma) ** 2)

        def upper(x0: float, x1: float, y0: float, y1: float) -> float:
            # First bound: each rate at its best distance over the box.
            near_x = bx - min(max(bx, x0), x1)
            near_y = by - min(max(by, y0), y1)
            far_x = max(ex - x0, x1 - ex)
            far_y = max(ey - y0, y1 - ey)
            s_bob_min = max(near_x * near_x + near_y * near_y, d_bob_floor)
            s_eve_max = min(far_x * far_x + far_y * far_y, d_eve_ceiling)
            monotone = self.value(s_bob_min, s_eve_max, alpha)
            # Second bound, for where the two rates nearly cancel (the first is loose there): the
            # value and gradient at the box's centre m plus the Hessian's largest eigenvalue over
            # the box, M: f(q) <= f(m) + grad f(m) . (q - m) + M+ rho^2 / 2 for |q - m| <= rho.
            # grad R(|q - p|^2) = 2 R'(s) (q - p); its Hessian's eigenvalues are 2 R'(s) and
            # 2 R'(s) + 4 R''(s) s. R' < 0 rises to 0 with s, R'' > 0 falls: over s in
            # [s_min, s_max], Bob's is at most 2 R'(s_max) + 4 R''(s_min) s_max, and minus Eve's
            # at most -2 R'(s_min).
            mx, my = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            ubx, uby, uex, uey = mx - bx, my - by, mx - ex, my - ey
            s_bob, s_eve = ubx * ubx + uby * uby, uex * uex + uey * uey
            kb, ke = 2.0 * w_bob * slope(g_bob, s_bob), 2.0 * w_eve * slope(g_eve, s_eve)
            gx, gy = kb * ubx - ke * uex, kb * uby - ke * uey
            # The linear term's largest value over the box, and over the disk (which holds every
            # feasible point): near an optimum on the circle the gradient points out of the disk,
            # and the disk's bound is then second order in the box's distance from the circle.
            linear = min(
                abs(gx) * 0.5 * (x1 - x0) + abs(gy) * 0.5 * (y1 - y0),
                gx * (cx - mx) + gy * (cy - my) + math.hypot(gx, gy) * radius,
            )
            # The Hessian is bounded over the whole box, not only its feasible part: the segment
            # from m to a feasible point may leave the disk.
            fx, fy = max(bx - x0, x1 - bx), max(by - y0, y1 - by)
            box_bob_max = fx * fx + fy * fy
            box_bob_min = near_x * near_x + near_y * near_y
            nx, ny = ex - min(max(ex, x0), x1), ey - min(max(ey, y0), y1)
            box_eve_min = nx * nx + ny * ny
            hessian = w_bob * (
                2.0 * slope(g_bob, box_bob_max) + 4.0 * curvature(g_bob, box_bob_min) * box_bob_max
            ) - w_eve * 2.0 * slope(g_eve, box_eve_min)
            rho_sq = 0.25 * ((x1 - x0) ** 2 + (y1 - y0) ** 2)
            second = self.value(s_bob, s_eve, alpha) + linear + 0.5 * max(hessian, 0.0) * rho_sq
            return min(monotone, second)

        def feasible_value(point: tuple[float, float]) -> tuple[tuple[float, float], float]:
            px, py = project_feasible_xy(point, center, radius, area_x, area_y)
            return (px, py), self.value((px - bx) ** 2 + (py - by) ** 2, (px - ex) ** 2 + (py - ey) ** 2, alpha)

        best_xy, best = feasible_value(known if known is not None else center)
        box = (max(cx - radius, 0.0), min(cx + radius, area_x), max(cy - radius, 0.0), min(cy + radius, area_y))
        heap = [(-upper(*box), box)]
        boxes = 1
        while heap:
            neg_upper, (x0, x1, y0, y1) = heap[0]
            if -neg_upper - best <= tolerance_bps or boxes >= max_boxes:
                break
            heapq.heappop(heap)
            if x1 - x0 >= y1 - y0:
                mid = 0.5 * (x0 + x1)
                halves = ((x0, mid, y0, y1), (mid, x1, y0, y1))
            else:
                mid = 0.5 * (y0 + y1)
                halves = ((x0, x1, y0, mid), (x0, x1, mid, y1))
            for half in halves:
                hx0, hx1, hy0, hy1 = half
                # Outside the disk: no feasible point in it.
                gap_x = max(hx0 - cx, 0.0, cx - hx1)
                gap_y = max(hy0 - cy, 0.0, cy - hy1)
                if gap_x * gap_x + gap_y * gap_y > radius * radius:
                    continue
                boxes += 1
                # A half lies in its parent: the parent's bound holds for it too (and keeps the
                # bound from growing as boxes split, the two bounds' centres moving).
                u = min(upper(*half), -neg_upper)
                if u <= best:
                    continue  # nothing in it beats the best: the bound below holds without it
                point, value = feasible_value((0.5 * (hx0 + hx1), 0.5 * (hy0 + hy1)))
                if value > best:
                    best_xy, best = point, value
                heapq.heappush(heap, (-u, half))
        # Every box dropped held nothing above the best; every box still open is at most its bound.
        upper_bps = max(-heap[0][0], best) if heap else best
        return Bound(
            upper_bps=upper_bps,
            best_xy=best_xy,
            best_bps=best,
            boxes=boxes,
            certified=upper_bps - best <= tolerance_bps,
        )
