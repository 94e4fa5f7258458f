"""The friendly jammer (issue 28): its noise in both SINRs against the formulas, the paper's system
with the jamming as noise, the exact power against a dense grid, the jammer's SCA step against its
own minorant on a grid, and the joint plan against a dense grid over both UAVs' positions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isac_common import jamming, model
from isac_common.params import JammerParams, ParameterError, PlannerParams, SystemParams
from isac_planner.geometry import is_feasible
from isac_planner.jammer_plan import JointPlanner, best_power_w

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
JAMMER = JammerParams(enabled=1)


def test_the_jamming_is_noise_through_the_papers_path_loss_in_both_sinrs():
    rng = np.random.default_rng(1)
    q, b, w, j = (rng.uniform(0, 1000, (50, 2)) for _ in range(4))
    power = rng.uniform(0, 0.01, 50)
    rate_b, rate_w, secrecy = jamming.link_rates_bps(SYSTEM, JAMMER, q, b, w, j, power)
    s = SYSTEM
    at_b = power * s.rho0 / (JAMMER.altitude_m**2 + np.sum((j - b) ** 2, axis=1))
    at_w = power * s.rho0 / (JAMMER.altitude_m**2 + np.sum((j - w) ** 2, axis=1))
    sig_b = s.tx_power_w * s.rho0 / (s.altitude_m**2 + np.sum((q - b) ** 2, axis=1))
    sig_w = s.tx_power_w * s.rho0 / (s.altitude_m**2 + np.sum((q - w) ** 2, axis=1))
    np.testing.assert_allclose(rate_b, s.bandwidth_hz * np.log2(1 + sig_b / (s.noise_bob_w + at_b)), rtol=1e-12)
    np.testing.assert_allclose(rate_w, s.bandwidth_hz * np.log2(1 + sig_w / (s.noise_eve_w + at_w)), rtol=1e-12)
    np.testing.assert_allclose(secrecy, np.maximum(rate_b - rate_w, 0.0), rtol=1e-12)
    # A silent jammer is the paper; Bob who cancels the noise hears none of it.
    silent = jamming.link_rates_bps(SYSTEM, JAMMER, q, b, w, j, 0.0)
    for got, want in zip(silent, model.link_rates_bps(SYSTEM, q, b, w)):
        np.testing.assert_allclose(got, want, rtol=1e-12)
    cancelled = jamming.link_rates_bps(SYSTEM, JammerParams(enabled=1, bob_cancels=1), q, b, w, j, power)
    np.testing.assert_allclose(cancelled[0], silent[0], rtol=1e-12)
    np.testing.assert_allclose(cancelled[1], rate_w, rtol=1e-12)
    # The paper's system with the jamming as its noise gives the same rates, one slot at a time.
    for k in range(10):
        jammed = jamming.jammed_system(SYSTEM, JAMMER, j[k], power[k], b[k], w[k])
        got = model.link_rates_bps(jammed, q[k], b[k], w[k])
        np.testing.assert_allclose([float(g) for g in got], [rate_b[k], rate_w[k], secrecy[k]], rtol=1e-9)


def test_the_jammer_section_refuses_what_it_cannot_be():
    for bad in ({'enabled': 2}, {'power': 'sometimes'}, {'altitude_m': 0.0}, {'power_dbm': 80.0}):
        with pytest.raises(ParameterError) as err:
            JammerParams.from_mapping(bad, where='jammer')
        assert next(iter(bad)) in str(err.value)


def test_the_best_power_is_the_best_of_a_dense_grid_of_powers():
    rng = np.random.default_rng(2)
    p_max = jamming.max_power_w(JAMMER)
    grid = np.linspace(0.0, p_max, 20001)
    interior = 0
    for _ in range(300):
        alpha = float(rng.uniform(0, 1))
        s_b, s_w = 10 ** rng.uniform(-14, -8, 2)
        g_b, g_w = 10 ** rng.uniform(-12, -6.4, 2)
        if rng.random() < 0.2:
            g_b = 0.0  # Bob cancels
        power, value = best_power_w(
            alpha, s_b, SYSTEM.noise_bob_w, g_b, s_w, SYSTEM.noise_eve_w, g_w, p_max, SYSTEM.bandwidth_hz
        )
        on_grid = SYSTEM.bandwidth_hz * (
            alpha * np.log2(1 + s_b / (SYSTEM.noise_bob_w + g_b * grid))
            - (1 - alpha) * np.log2(1 + s_w / (SYSTEM.noise_eve_w + g_w * grid))
        )
        assert 0.0 <= float(power) <= p_max
        assert float(value) >= on_grid.max() - 1e-6 * max(1.0, abs(on_grid.max()))
        want = SYSTEM.bandwidth_hz * (
            alpha * np.log2(1 + s_b / (SYSTEM.noise_bob_w + g_b * power))
            - (1 - alpha) * np.log2(1 + s_w / (SYSTEM.noise_eve_w + g_w * power))
        )
        assert float(value) == pytest.approx(float(want), rel=1e-9, abs=1e-6)
        interior += 0.0 < float(power) < p_max
    assert interior >= 5  # the quadratic's roots, not only the two ends, are the answer somewhere


def disk_points(centre, radius, n):
    xs = np.linspace(-radius, radius, n)
    x, y = np.meshgrid(xs, xs)
    inside = x**2 + y**2 <= radius**2
    points = np.column_stack([x[inside], y[inside]]) + centre
    keep = (
        (points[:, 0] >= 0)
        & (points[:, 0] <= SYSTEM.area_x_m)
        & (points[:, 1] >= 0)
        & (points[:, 1] <= SYSTEM.area_y_m)
    )
    return points[keep]


def grid_best(planner, q, j, b, w, alpha, n=25):
    """The best of (17) with the jamming over a grid of both UAVs' step disks, the power exact for each pair."""
    s, jam = SYSTEM, planner.jammer
    qs = disk_points(q, s.step_m, n)[:, None, :]
    js = disk_points(j, planner.jammer_step_m, n)[None, :, :]
    sig_b = s.tx_power_w * s.rho0 / (s.altitude_m**2 + np.sum((qs - b) ** 2, axis=-1))
    sig_w = s.tx_power_w * s.rho0 / (s.altitude_m**2 + np.sum((qs - w) ** 2, axis=-1))
    g_b = 0.0 if jam.bob_cancels else s.rho0 / (jam.altitude_m**2 + np.sum((js - b) ** 2, axis=-1))
    g_w = s.rho0 / (jam.altitude_m**2 + np.sum((js - w) ** 2, axis=-1))
    return float(np.max(jammed_objective(planner, sig_b, sig_w, g_b, g_w, alpha)))


def jammed_objective(planner, sig_b, sig_w, g_b, g_w, alpha):
    """(17) with the jamming on arrays of received signals and jammer gains, in bit/s: the power
    exact for each (or p_max where it is fixed)."""
    s = SYSTEM
    if planner.jammer.power == 'fixed':
        p = planner.max_power_w
        return s.bandwidth_hz * (
            alpha * np.log2(1 + sig_b / (s.noise_bob_w + g_b * p))
            - (1 - alpha) * np.log2(1 + sig_w / (s.noise_eve_w + g_w * p))
        )
    _, value = best_power_w(
        alpha, sig_b, s.noise_bob_w, g_b, sig_w, s.noise_eve_w, g_w, planner.max_power_w, s.bandwidth_hz
    )
    return value


@pytest.mark.parametrize(
    'jammer',
    [JAMMER, JammerParams(enabled=1, power='fixed'), JammerParams(enabled=1, bob_cancels=1)],
    ids=['planned', 'fixed', 'bob-cancels'],
)
def test_the_joint_plan_reaches_the_dense_grid_on_hard_instances(jammer):
    """Block coordinate descent over the ISAC UAV's waypoint, the jammer's and its power: the trace
    never falls, both waypoints are feasible, the objective is (17) with the jamming, and the plan is
    within 1 kbit/s of the best of a dense grid over both UAVs' positions (the power exact for each)."""
    from bench.planner import hard_jammer_instances

    planner = JointPlanner(SYSTEM, PlannerParams(solver='exact'), jammer)
    shortfalls = []
    for q, j, b, w, alpha in hard_jammer_instances(100, seed=11):
        plan = planner.plan(q, j, b, w, alpha)
        trace = plan.objective_trace_bps
        assert all(t1 >= t0 for t0, t1 in zip(trace, trace[1:])), trace
        assert is_feasible(plan.uav_xy, q, SYSTEM.step_m, SYSTEM.area_x_m, SYSTEM.area_y_m)
        assert is_feasible(plan.jammer_xy, j, planner.jammer_step_m, SYSTEM.area_x_m, SYSTEM.area_y_m)
        assert 0.0 <= plan.power_w <= planner.max_power_w
        if jammer.power == 'fixed':
            assert plan.power_w == planner.max_power_w
        want = float(
            jamming.weighted_objective_bps(SYSTEM, jammer, alpha, plan.uav_xy, b, w, plan.jammer_xy, plan.power_w)
        )
        assert plan.objective_bps == pytest.approx(want, rel=1e-9, abs=1e-3)
        shortfalls.append(grid_best(planner, q, j, b, w, alpha) - plan.objective_bps)
    assert max(shortfalls) <= 1e3, sorted(shortfalls)[-5:]


def test_a_jammer_that_helps_is_used_and_one_that_only_hurts_stays_silent():
    """Against a dense grid's verdict: where Eve is near Bob and alpha is low the noise on her is
    worth its cost on Bob; where alpha is 1 only Bob's rate counts and the jammer keeps silent."""
    planner = JointPlanner(SYSTEM, PlannerParams(solver='exact'), JAMMER)
    b, w = np.array([500.0, 500.0]), np.array([540.0, 500.0])
    q = np.array([480.0, 500.0])
    loud = planner.plan(q, w + [0.0, 2.0], b, w, 0.1)
    assert loud.power_w > 0.0
    assert loud.objective_bps > planner.objective(loud.uav_xy, loud.jammer_xy, 0.0, b, w, 0.1) + 1e3
    silent = planner.plan(q, w + [0.0, 2.0], b, w, 1.0)
    assert silent.power_w == 0.0


@pytest.mark.parametrize('speed_mps', [50.0, 1000.0], ids=['paper-speed', 'fast'])
def test_the_jammers_step_maximises_its_minorant_and_never_lowers_the_objective(speed_mps):
    """One SCA step of the jammer's position, against a grid of its step disk: the minorant (written
    out here anew) is highest at the step's point, and the true objective there is no lower than at
    the step's start. A fast jammer's step (100 m, beyond H_j) reaches where the linearised squared
    distance to Bob would put him above the jammer (H_j^2 + u < 0): the minorant stops short of it."""
    jammer = JammerParams(enabled=1, v_max_mps=speed_mps)
    planner = JointPlanner(SYSTEM, PlannerParams(solver='exact'), jammer)
    s = SYSTEM
    big_b = s.bandwidth_hz / math.log(2.0)
    rng = np.random.default_rng(4)
    h2j = jammer.altitude_m**2
    floored = 0
    for _ in range(60):
        b = rng.uniform(100, 900, 2)
        w = b + rng.uniform(-100, 100, 2)
        q = b + rng.uniform(-50, 50, 2)
        j_start = np.clip(w + rng.uniform(-60, 60, 2), 0.0, 1000.0)  # plan() clips a start to the area
        j_r = tuple(j_start + rng.uniform(-2, 2, 2))
        alpha, power = float(rng.uniform(0, 1)), float(rng.uniform(1e-4, planner.max_power_w))
        k = power * s.rho0
        sig_b = s.tx_power_w * s.rho0 / (s.altitude_m**2 + np.sum((q - b) ** 2))
        sig_w = s.tx_power_w * s.rho0 / (s.altitude_m**2 + np.sum((q - w) ** 2))

        def rate(t, signal, noise):
            return big_b * (np.log((noise + signal) * t + k) - np.log(noise * t + k))

        t_b_r = h2j + np.sum((np.array(j_r) - b) ** 2)
        t_w_r = h2j + np.sum((np.array(j_r) - w) ** 2)
        n_w = s.noise_eve_w
        slope_w = big_b * ((n_w + sig_w) / ((n_w + sig_w) * t_w_r + k) - n_w / (n_w * t_w_r + k))

        def minorant(points):
            lin = t_b_r + (2.0 * (np.array(j_r) - b)) @ (points - np.array(j_r)).T
            bob = alpha * rate(np.maximum(lin, 1e-300), sig_b, s.noise_bob_w)
            eve = -(1 - alpha) * (rate(t_w_r, sig_w, n_w) + slope_w * (np.sum((points - w) ** 2, axis=1) + h2j - t_w_r))
            return np.where(lin > 0, bob + eve, -np.inf)

        got = planner._jammer_block(tuple(j_start), j_r, tuple(q), power, tuple(b), tuple(w), alpha)
        floored += bool(np.any(minorant(disk_points(j_start, planner.jammer_step_m, 41)) == -np.inf))
        assert is_feasible(got, j_start, planner.jammer_step_m, s.area_x_m, s.area_y_m)
        grid = disk_points(j_start, planner.jammer_step_m, 41)
        assert minorant(np.array([got]))[0] >= np.max(minorant(grid)) - 1e-6 * max(1.0, abs(np.max(minorant(grid))))
        # The minorant touches the objective at j_r and lies below it: the objective cannot fall.
        before = planner.objective(tuple(q), j_r, power, tuple(b), tuple(w), alpha)
        after = planner.objective(tuple(q), got, power, tuple(b), tuple(w), alpha)
        assert minorant(np.array([j_r]))[0] == pytest.approx(before, rel=1e-9, abs=1e-6)
        assert after >= before - 1e-6
    if speed_mps > jammer.altitude_m / SYSTEM.slot_s / 2:
        assert floored > 0  # the floor on the linearisation is reached in some of these steps
        # Eve between the jammer and Bob, alpha 0.05: her term pulls the jammer towards Bob, within
        # reach of where the linearisation H_j^2 + u_r + 2 (j_r - b) . (j - j_r) falls to 0 (x = 532 m
        # here), where the minorant has no value: the step stays beyond it.
        b, w, j_r = (500.0, 500.0), (515.0, 500.0), (600.0, 500.0)
        got = planner._jammer_block(j_r, j_r, (450.0, 500.0), planner.max_power_w, b, w, 0.05)
        edge = 600.0 - (jammer.altitude_m**2 + 100.0**2) / 200.0
        assert edge < got[0] < j_r[0] and got[1] == pytest.approx(500.0, abs=1e-6)
        q = (450.0, 500.0)
        assert planner.objective(q, got, planner.max_power_w, b, w, 0.05) >= planner.objective(
            q, j_r, planner.max_power_w, b, w, 0.05
        )


def test_the_jammed_system_leaves_bobs_noise_alone_where_he_cancels_the_jamming():
    j, b, w = np.array([500.0, 500.0]), np.array([505.0, 500.0]), np.array([600.0, 500.0])
    heard = jamming.jammed_system(SYSTEM, JAMMER, j, 0.01, b, w)
    cancelled = jamming.jammed_system(SYSTEM, JammerParams(enabled=1, bob_cancels=1), j, 0.01, b, w)
    assert heard.noise_bob_w > 10 * SYSTEM.noise_bob_w  # the jammer 5 m from Bob drowns him
    assert cancelled.noise_bob_w == pytest.approx(SYSTEM.noise_bob_w, rel=1e-12)
    assert cancelled.noise_eve_w == pytest.approx(heard.noise_eve_w, rel=1e-12)
    assert heard.noise_eve_w > SYSTEM.noise_eve_w


def test_the_batch_loop_flies_the_jammer_within_its_step_and_gains_where_eve_is_drowned():
    from isac_sim.loop import run_closed_loop
    from isac_sim.world import load_scenario

    slots = 120
    paper = run_closed_loop(load_scenario(None, {'run.slots': slots}))
    jammed = run_closed_loop(load_scenario(None, {'run.slots': slots, 'jammer.enabled': 1}))
    assert np.all(np.isnan(paper.jammer_xy)) and np.all(np.isnan(paper.jammer_power_w))
    steps = np.hypot(*np.diff(jammed.jammer_xy, axis=0).T)
    assert np.all(steps <= JAMMER.v_max_mps * SYSTEM.slot_s * (1 + 1e-9))
    assert np.all((jammed.jammer_xy >= 0) & (jammed.jammer_xy <= [SYSTEM.area_x_m, SYSTEM.area_y_m]))
    assert np.all((jammed.jammer_power_w >= 0) & (jammed.jammer_power_w <= jamming.max_power_w(JAMMER)))
    assert jammed.jammer_power_w[0] == 0.0  # silent until its first plan
    np.testing.assert_allclose(jammed.jammer_xy[0], load_scenario(None).uav_start)  # it starts with the ISAC UAV
    # The secrecy the loop reports is the SINR's, at the jammer's own position and power.
    want = jamming.link_rates_bps(
        SYSTEM, JAMMER, jammed.uav_xy, jammed.bob_xy, jammed.eve_xy, jammed.jammer_xy, jammed.jammer_power_w
    )[2]
    np.testing.assert_allclose(jammed.secrecy_bps, np.ravel(want), rtol=1e-12)
    # At the paper's alpha the jammer, flown over Eve, lifts the mean secrecy (measured: +2.1 Mbit/s
    # over 300 slots, docs/jammer.md); a jammer with next to no power flies the paper's trajectory.
    assert np.mean(jammed.secrecy_bps) > np.mean(paper.secrecy_bps) + 1e6
    whisper = run_closed_loop(
        load_scenario(None, {'run.slots': slots, 'jammer.enabled': 1, 'jammer.power_dbm': -100.0})
    )
    np.testing.assert_allclose(whisper.uav_xy, paper.uav_xy, atol=1e-6)
    np.testing.assert_allclose(whisper.secrecy_bps, paper.secrecy_bps, rtol=1e-6)


def test_a_jammer_is_refused_where_its_planner_cannot_fly_it():
    from isac_sim.world import load_scenario

    for bad in (
        {'planner.horizon_slots': 3},
        {'planner.solver': 'ipopt'},
        {'planner.sensing': 'eve', 'eve.source': 'tracked'},
    ):
        with pytest.raises(ParameterError) as err:
            load_scenario(None, {'jammer.enabled': 1, **bad})
        assert 'jammer.enabled = 1' in str(err.value) and next(iter(bad)) in str(err.value)
    load_scenario(None, {'jammer.enabled': 1, 'planner.sensing': 'bob'})  # kept: the track restriction


def test_a_silent_jammer_flies_towards_eve_at_no_cost_to_the_slot():
    """At alpha 1 only Bob's rate counts: the jammer keeps silent, its position ties, and it flies its
    full step straight at Eve (ready where its noise will count), the slot's objective unchanged."""
    planner = JointPlanner(SYSTEM, PlannerParams(solver='exact'), JAMMER)
    q, b, w = np.array([400.0, 400.0]), np.array([420.0, 410.0]), np.array([700.0, 300.0])
    j = np.array([500.0, 500.0])
    plan = planner.plan(q, j, b, w, 1.0)
    assert plan.power_w == 0.0
    towards = (w - j) / np.hypot(*(w - j))
    np.testing.assert_allclose(plan.jammer_xy, j + planner.jammer_step_m * towards, atol=1e-9)
    assert plan.objective_bps == pytest.approx(planner.objective(plan.uav_xy, j, 0.0, b, w, 1.0), rel=1e-12)


def test_the_jammers_noise_at_the_isac_radar_lowers_each_echo_snr_by_n_over_n_plus_i():
    """The waveform model's frame with the jammer's noise at the UAV's own receiver: Bob's detected
    SNR falls by 10 log10((N + I) / N), here I = 9 N (10 dB), the same seeds otherwise."""
    from isac_common import ofdm_radar
    from isac_sensing.frontend import echoes_of, front_end_for
    from isac_sim.world import World, load_scenario

    scenario = load_scenario(None, {'radar.model': 'waveform', 'run.seed': 5})
    receiver_w = ofdm_radar.noise_power_w(scenario.system.bandwidth_hz, scenario.radar.noise_figure_db)
    front_end = front_end_for(scenario.system, scenario.radar)
    drops = []
    for slot in range(5):
        snr = []
        for interference in (0.0, 9.0 * receiver_w):
            world = World(scenario)
            world.slot = slot
            obs = world.observe(radar_interference_w=interference)
            symbols = ofdm_radar.transmit_symbols(scenario.radar.symbol_seed, slot, front_end.num)
            echoes = echoes_of(front_end.process(obs.radar_frame, symbols))
            true_range = float(
                model.slant_range_m(obs.uav_xy, model.state_position_xy(obs.bob_state), SYSTEM.altitude_m)
            )
            nearest = int(np.argmin(np.abs(model.range_from_delay_m(echoes.delay_s) - true_range)))
            snr.append(float(echoes.snr_db[nearest]))
        drops.append(snr[0] - snr[1])
    assert np.median(drops) == pytest.approx(10.0, abs=1.0), drops
    # A jammer 10 m above the UAV at 10 dBm is 37 dB above this receiver's noise: it blinds the radar.
    at = jamming.at_radar_w(SYSTEM, JAMMER, [500.0, 500.0], [500.0, 500.0], jamming.max_power_w(JAMMER))
    assert 10 * math.log10(at / receiver_w) == pytest.approx(37.0, abs=1.0)


def test_a_jammer_right_above_the_isac_uav_blinds_its_radar_in_the_batch_loop():
    """The loop hands the jammer's noise at the UAV to the waveform model's frame: a jammer that
    stays 10 m above the ISAC UAV at 20 dBm (47 dB above the receiver's noise) leaves Bob's echo
    undetected in most slots, where without a jammer it is taken in every one."""
    from isac_sim.loop import run_closed_loop
    from isac_sim.world import load_scenario

    common = {'radar.model': 'waveform', 'run.slots': 40}
    alone = run_closed_loop(load_scenario(None, common))
    blinded = run_closed_loop(
        load_scenario(
            None,
            {
                **common,
                'jammer.enabled': 1,
                'jammer.power': 'fixed',
                'jammer.power_dbm': 20.0,
                'jammer.v_max_mps': 0.001,
            },
        )
    )
    assert np.mean(alone.bob_echo_chosen == 1.0) == 1.0
    assert np.mean(blinded.bob_echo_chosen == 1.0) < 0.5
