"""Tracking-aware planning (planner.sensing: bob): the radar's information model against its
formula, the covariance bound against the Kalman update it stands for, the restricted subproblem
against a dense grid of its feasible set, and the planner's plans against their restriction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isac_common import ofdm_radar
from isac_common.params import ParameterError, PlannerParams, RadarParams, SensingParams, SystemParams
from isac_planner.geometry import is_feasible
from isac_planner.keep_sensing import restriction
from isac_planner.sca import ScaPlanner
from isac_planner.subproblem import ExactSubproblem
from isac_sensing.frontend import front_end_for
from isac_sensing.information import PEAK_SHARE, RangeInformation, required_kappa
from test_sca import surrogate

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
H = SYSTEM.altitude_m
STEP = SYSTEM.step_m
WAVEFORM = RadarParams(model='waveform')
SENSING = SensingParams()


@pytest.fixture(scope='module')
def waveform_information():
    return RangeInformation(SYSTEM, WAVEFORM, SENSING)


def test_the_information_is_its_formula_in_both_models(waveform_information):
    rho = np.array([0.0, 3.0, 35.0, 120.0, 260.0, 333.3, 480.0])
    d2 = H**2 + rho**2
    measured = RangeInformation(SYSTEM, RadarParams(), SensingParams(sigma_range_m=3.0))
    np.testing.assert_allclose(measured.at(rho), rho**2 / d2 / 9.0, rtol=1e-3, atol=1e-9)
    fe = front_end_for(SYSTEM, WAVEFORM)
    snr = ofdm_radar.echo_snr(SYSTEM, WAVEFORM, np.sqrt(d2), WAVEFORM.bob_rcs_dbsm) * fe.num.processing_gain
    want = fe.detection_probability(snr) * rho**2 / d2 / ofdm_radar.range_crb_m2(snr, fe.num)
    np.testing.assert_allclose(waveform_information.at(rho), want, rtol=2e-3, atol=1e-12)
    # Straight above Bob a range says nothing of his ground position; the waveform's peaks where
    # rho^2 / d^6 does (rho = H / sqrt 2, P_d = 1 there), and far away he is not seen.
    assert waveform_information.at(0.0) == 0.0
    assert waveform_information.rho_m[waveform_information.peak_index] == pytest.approx(H / math.sqrt(2), abs=0.5)
    assert waveform_information.at(600.0) < 1e-4 * waveform_information.peak


def test_the_interval_is_where_the_information_reaches_the_need(waveform_information):
    info = waveform_information
    for need in (1e-3, 0.05, 1.0, 0.5 * info.peak):
        rho_min, rho_max = info.interval(need)
        assert rho_min < info.rho_m[info.peak_index] < rho_max
        inside = np.linspace(rho_min + 0.01, rho_max - 0.01, 200)
        assert np.all(info.at(inside) >= need * (1 - 1e-9))
        assert info.at(rho_min - 0.6) < need and info.at(rho_max + 0.6) < need
    assert info.interval(0.0) == (0.0, math.inf)
    # More than the peak gives is not to be had from one measurement: close in on the peak.
    rho_min, rho_max = info.interval(math.inf)
    assert info.at(rho_min) == pytest.approx(PEAK_SHARE * info.peak, rel=1e-6)
    assert info.at(rho_max) == pytest.approx(PEAK_SHARE * info.peak, rel=1e-6)
    # The paper's measurement model: more information the more horizontal the range, to the end.
    measured = RangeInformation(SYSTEM, RadarParams(), SENSING)
    rho_min, rho_max = measured.interval(0.1 / SENSING.sigma_range_m**2)
    assert rho_max == math.inf and rho_min == pytest.approx(H / 3.0, rel=1e-3)  # rho^2 / d^2 = 0.1


def posterior_trace(cov, kappa, u):
    """The Kalman update of a position measurement of information kappa along the unit u."""
    info = kappa * np.outer(u, u)
    return float(np.trace(np.linalg.inv(np.linalg.inv(cov) + info)))


def test_the_required_information_holds_the_error_from_every_direction_and_is_tight():
    rng = np.random.default_rng(5)
    s = 3.0
    checked = 0
    for _ in range(500):
        turn = rng.uniform(0, math.pi)
        rot = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])
        cov = rot @ np.diag(rng.uniform(0.5, 9.0, 2)) @ rot.T
        need = required_kappa(cov, s)
        lam, vec = np.linalg.eigh(cov)
        if np.trace(cov) <= s**2:
            assert need == 0.0
            continue
        if lam[0] <= np.trace(cov) - s**2:
            assert need == math.inf
            # Indeed: even a perfect measurement along the least favourable axis leaves lam_max.
            assert posterior_trace(cov, 1e12, vec[:, 0]) > s**2
            continue
        checked += 1
        for theta in rng.uniform(0, 2 * math.pi, 20):
            u = np.array([math.cos(theta), math.sin(theta)])
            assert posterior_trace(cov, need, u) <= s**2 * (1 + 1e-9)
        assert posterior_trace(cov, need, vec[:, 0]) == pytest.approx(s**2, rel=1e-9)
        assert posterior_trace(cov, 0.99 * need, vec[:, 0]) > s**2
    assert checked > 50
    # The edge: the largest axis alone is the bound (lam = D), which only an infinite information
    # along the least favourable axis would meet.
    assert required_kappa(np.diag([4.0, 9.0]), 3.0) == math.inf


def restricted_grid_best(q_r, b, w, c, alpha, halfplanes, reach, rings=120, spokes=360):
    """The best surrogate (30) over a dense polar grid of the step's disk about c, kept to the area,
    the slack's bound, the half-planes and the reach about Bob; None if no grid point is feasible."""
    radii = np.linspace(0, STEP, rings + 1)
    angles = np.linspace(0, 2 * math.pi, spokes, endpoint=False)
    pts = c + np.stack([np.outer(radii, np.cos(angles)).ravel(), np.outer(radii, np.sin(angles)).ravel()], -1)
    ok = np.all((pts >= 0.0) & (pts <= 1000.0), axis=1)
    ok &= np.sum((q_r - w) ** 2) + 2 * (pts - q_r) @ (q_r - w) >= 0.0
    ok &= np.hypot(*(pts - b).T) <= reach
    for nx, ny, cut in halfplanes:
        ok &= pts @ np.array([nx, ny]) >= cut
    if not ok.any():
        return None
    return float(np.max(surrogate(pts[ok], q_r, b, w, alpha)))


def test_the_restricted_subproblem_reaches_the_grid_optimum_of_its_set():
    exact = ExactSubproblem(SYSTEM)
    rng = np.random.default_rng(17)
    bound = 0
    for _ in range(300):
        c = rng.uniform(20, 980, 2)
        b = c + rng.normal(0, 6, 2)  # Bob near, so that both cuts cross the step's disk
        w = rng.uniform(0, 1000, 2) if rng.random() < 0.7 else c + rng.normal(0, 20, 2)
        alpha = float(rng.choice([0.0, 1.0])) if rng.random() < 0.2 else float(rng.uniform())
        rho_c = float(np.hypot(*(c - b)))
        reach = rho_c + rng.uniform(-4.0, 3.0) if rng.random() < 0.8 else math.inf
        theta = rng.uniform(0, 2 * math.pi)
        n = np.array([math.cos(theta), math.sin(theta)])
        halfplanes = ((n[0], n[1], float(n @ c) + rng.uniform(-4.0, 1.0)),) if rng.random() < 0.6 else ()
        # q^r: a point of the restricted set (its grid's), as SCA always has one.
        radii = np.linspace(0, STEP, 40)
        pts = c + np.stack([np.outer(radii, np.cos(np.linspace(0, 6.28, 60))).ravel(),
                            np.outer(radii, np.sin(np.linspace(0, 6.28, 60))).ravel()], -1)  # fmt: skip
        ok = np.hypot(*(pts - b).T) <= reach
        for nx, ny, cut in halfplanes:
            ok &= pts @ np.array([nx, ny]) >= cut + 1e-6
        if not ok.any():
            continue
        q_r = pts[np.flatnonzero(ok)[rng.integers(ok.sum())]]
        got = np.array(exact.solve(tuple(q_r), tuple(b), tuple(w), tuple(c), alpha, halfplanes, reach))
        assert is_feasible(got, c, STEP, 1000.0, 1000.0, tol_m=1e-6)
        assert np.hypot(*(got - b)) <= reach + 1e-4
        for nx, ny, cut in halfplanes:
            assert got @ np.array([nx, ny]) >= cut - 1e-6
        grid = restricted_grid_best(q_r, b, w, c, alpha, halfplanes, reach)
        assert grid is not None
        # A grid point is feasible: the exact point is at least as good (1 bit/s: the SCA tolerance).
        assert surrogate(got, q_r, b, w, alpha) >= grid - 1.0, (q_r, b, w, c, alpha, halfplanes, reach)
        bound += int(np.hypot(*(got - b)) >= reach - 1e-3 or bool(halfplanes))
    assert bound > 100  # most instances had a cut active or in play


def test_sensing_plans_meet_their_restriction_and_the_trace_stays_monotone(waveform_information):
    params = PlannerParams(sensing='bob', max_bob_position_std_m=3.0)
    planner = ScaPlanner(SYSTEM, params, information=waveform_information)
    paper = ScaPlanner(SYSTEM, PlannerParams())
    rng = np.random.default_rng(23)
    closing, restricted = 0, 0
    for _ in range(400):
        q = rng.uniform(0, 1000, 2)
        away = rng.uniform(0, 2 * math.pi)  # Bob near, within reach, or beyond it
        b = np.clip(q + rng.uniform(0.0, 400.0) * np.array([math.cos(away), math.sin(away)]), 0, 1000)
        w = rng.uniform(0, 1000, 2)
        alpha = float(rng.uniform())
        turn = rng.uniform(0, math.pi)
        rot = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])
        cov = rot @ np.diag(rng.uniform(0.5, 7.0, 2)) @ rot.T
        result = planner.plan(q, b, w, alpha, cov)
        kept = result.sensing
        assert kept is not None
        assert is_feasible(result.uav_xy, q, STEP, 1000.0, 1000.0)
        rho = float(np.hypot(*(result.uav_xy - b)))
        assert kept.rho_min_m - 1e-6 <= rho <= kept.rho_max_m + 1e-4, (rho, kept)
        assert all(np.diff(result.objective_trace_bps) >= 0.0)
        assert not result.flagged, result.flagged
        need = required_kappa(cov, 3.0)
        rho_min, rho_max = waveform_information.interval(need)
        if kept.closing_in:
            closing += 1
            # Out of reach: the step straight at Bob, a full step unless a border stops it.
            assert rho == pytest.approx(np.hypot(*(q - b)) - STEP, abs=1e-6) or not is_feasible(
                q + STEP * (b - q) / np.hypot(*(b - q)), q, STEP, 1000.0, 1000.0
            )
        elif not kept.relaxed:
            assert (kept.rho_min_m, kept.rho_max_m) == (rho_min, rho_max)
            restricted += int(need > 0.0)
        # Where the paper's plan already meets the interval, the restriction changes nothing.
        free = paper.plan(q, b, w, alpha)
        if rho_min + 1e-3 <= np.hypot(*(free.uav_xy - b)) <= rho_max - 1e-3 and not kept.relaxed:
            np.testing.assert_allclose(result.uav_xy, free.uav_xy, atol=1e-3)
    assert closing > 20 and restricted > 50, (closing, restricted)


def test_a_track_within_its_bound_leaves_the_plan_the_papers(waveform_information):
    planner = ScaPlanner(
        SYSTEM, PlannerParams(sensing='bob', max_bob_position_std_m=3.0), information=waveform_information
    )
    paper = ScaPlanner(SYSTEM, PlannerParams())
    q, b, w = np.array([500.0, 500.0]), np.array([800.0, 800.0]), np.array([300.0, 300.0])
    small = np.diag([2.0, 2.0])  # trace 4 < 9: no measurement needed to stay within 3 m
    got = planner.plan(q, b, w, 0.0, small)
    assert got.sensing.required_kappa == 0.0
    np.testing.assert_array_equal(got.uav_xy, paper.plan(q, b, w, 0.0).uav_xy)
    # A covariance that is none: the paper's plan, no restriction (the node refuses it before this).
    nan = planner.plan(q, b, w, 0.0, np.full((2, 2), np.nan))
    assert nan.sensing is None
    np.testing.assert_array_equal(nan.uav_xy, paper.plan(q, b, w, 0.0).uav_xy)
    # The same slot with the track grown: Bob 424 m off, out of the radar's reach: straight at him.
    grown = planner.plan(q, b, w, 0.0, np.diag([8.0, 8.0]))
    assert grown.sensing.closing_in and grown.status == 'closing_in'
    np.testing.assert_allclose(grown.uav_xy, q + STEP * (b - q) / np.hypot(*(b - q)), atol=1e-9)


def test_the_restriction_relaxes_to_what_one_step_reaches(waveform_information):
    exact = ExactSubproblem(SYSTEM)
    # Straight above Bob with a big error: the information's peak is 35 m out, beyond one 5 m step.
    kept = restriction(waveform_information, exact, 3.0, (500.0, 500.0), (500.0, 500.0), np.diag([30.0, 30.0]))
    assert kept.relaxed and kept.rho_min_m == pytest.approx(STEP, abs=1e-6)
    assert math.hypot(kept.initial[0] - 500.0, kept.initial[1] - 500.0) == pytest.approx(STEP, abs=1e-6)


def test_sensing_needs_the_greedy_exact_planner_and_says_what_is_wrong():
    with pytest.raises(ParameterError, match=r"solver = 'ipopt' \(needs 'exact'\)"):
        PlannerParams(sensing='bob', solver='ipopt')
    with pytest.raises(ParameterError, match=r'horizon_slots = 3 \(needs 1\)'):
        PlannerParams(sensing='bob', horizon_slots=3)
    with pytest.raises(ParameterError, match='max_bob_position_std_m'):
        PlannerParams(sensing='bob', max_bob_position_std_m=0.0)


class FixedInterval:
    """An information model whose interval is given: restriction()'s edges, one at a time."""

    def __init__(self, rho_min_m: float, rho_max_m: float) -> None:
        self.bounds = (rho_min_m, rho_max_m)

    def interval(self, kappa_required: float) -> tuple[float, float]:
        return self.bounds


def test_the_restrictions_edges_one_at_a_time():
    from isac_planner.keep_sensing import CLOSING_IN_TOL_M, Restriction

    exact = ExactSubproblem(SYSTEM)
    start, bob, cov = (500.0, 500.0), (600.0, 500.0), np.diag([30.0, 30.0])  # the nearest point: 95 m off
    # Within the closing-in tolerance of the reach: the full step at Bob, no sliver of a set.
    kept = restriction(FixedInterval(10.0, 95.0 + 0.5 * CLOSING_IN_TOL_M), exact, 3.0, start, bob, cov)
    assert kept.closing_in and kept.initial == pytest.approx((505.0, 500.0))
    kept = restriction(FixedInterval(10.0, 95.0 + 2.0 * CLOSING_IN_TOL_M), exact, 3.0, start, bob, cov)
    assert not kept.closing_in and not kept.relaxed
    # Moved into the reach: the first point lies just inside it, never outside.
    kept = restriction(FixedInterval(10.0, 97.5), exact, 3.0, start, bob, cov)
    rho = math.hypot(kept.initial[0] - bob[0], kept.initial[1] - bob[1])
    assert 97.5 - 1e-3 < rho <= 97.5 and not kept.relaxed
    # A reach that leaves no room above rho_min: the inner bound gives way to the point, said so.
    kept = restriction(FixedInterval(97.5, 97.5), exact, 3.0, start, bob, cov)
    assert kept.relaxed and kept.rho_min_m < 97.5
    # The inner bound as a half-plane even where it is small: beyond the tangent at q^r's nearest point.
    small = Restriction(0.0, 0.5, math.inf, start, False, False)
    [(nx, ny, c)] = small.halfplanes((503.0, 504.0), (500.0, 500.0))
    assert (nx, ny) == pytest.approx((0.6, 0.8)) and c == pytest.approx(0.6 * 500.0 + 0.8 * 500.0 + 0.5)
    assert Restriction(0.0, 0.0, math.inf, start, False, False).halfplanes((503.0, 504.0), (500.0, 500.0)) == ()
