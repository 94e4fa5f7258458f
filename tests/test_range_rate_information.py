"""planner.sensing: bob with the Doppler (tracker.measurement: range_doppler): the planner's
expected update against the tracker's own, information that only adds, and the second plan that
counts the range rate against the bound it must hold and the plan it must not fall below."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isac_common import model
from isac_common.params import PlannerParams, RadarParams, SensingParams, SystemParams, TrackerParams
from isac_planner.horizon import plan_next
from isac_planner.keep_sensing import bob_state_vector, count_range_rate, holds_bound
from isac_planner.sca import ScaPlanner
from isac_sensing.information import RangeInformation, expected_posterior_cov
from isac_tracker.state import Belief
from isac_tracker.updater import RangeDopplerUpdater, RangeUpdater

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
DT = SYSTEM.slot_s
DOPPLER = TrackerParams(measurement='range_doppler')
WAVEFORM = RadarParams(model='waveform')


def random_cov(rng, position_std_m, velocity_std_mps):
    """A 4 x 4 covariance over [x, v_x, y, v_y] without position-velocity terms (as the planner
    gets it off an Odometry), its blocks random and positive definite."""
    cov = np.zeros((4, 4))
    for idx, std in ((list(model.POSITION_INDICES), position_std_m), (list(model.VELOCITY_INDICES), velocity_std_mps)):
        a = rng.normal(size=(2, 2))
        cov[np.ix_(idx, idx)] = std**2 * (a @ a.T / 2.0 + 0.3 * np.eye(2))
    return cov


def test_the_expected_update_is_the_trackers_own_where_every_echo_is_seen():
    """On the paper's measurement model (P_d = 1, sigma_d) the planner's prediction of the next
    covariance is the tracker's update itself, ranges alone and with the range rate."""
    sensing = SensingParams(sigma_range_m=2.5)
    information = RangeInformation(SYSTEM, RadarParams(), sensing, DOPPLER)
    rate_var = model.range_rate_variance_m2ps2(DOPPLER.sigma_doppler_hz, SYSTEM.carrier_hz)
    assert information.range_rate_variance_m2ps2 == pytest.approx(rate_var)
    rng = np.random.default_rng(11)
    for _ in range(50):
        state = bob_state_vector(rng.uniform(0, 500, 2), rng.normal(0, 3, 2))
        cov = random_cov(rng, rng.uniform(0.5, 6.0), rng.uniform(0.2, 3.0))
        uav, velocity = rng.uniform(0, 500, 2), rng.normal(0, 20, 2)
        prior = Belief(state, cov)
        noise = np.diag([sensing.sigma_range_m**2, rate_var])
        doppler = RangeDopplerUpdater(SYSTEM.altitude_m)
        measured = doppler.predict_measurement(state, uav, velocity)
        innov, jac = doppler.innovation(prior, measured, uav, velocity, noise)
        want = doppler.update_with(prior, innov, jac, noise).cov
        got = expected_posterior_cov(information, cov, state, tuple(uav), tuple(velocity))
        np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-10)
        range_only = RangeUpdater(SYSTEM.altitude_m).update(
            prior, float(model.measurement_range_m(state, uav, SYSTEM.altitude_m)), uav, sensing.sigma_range_m**2
        )
        got = expected_posterior_cov(information, cov, state, tuple(uav), tuple(velocity), with_range_rate=False)
        np.testing.assert_allclose(got, range_only.cov, rtol=1e-7, atol=1e-10)


def test_the_range_rate_only_adds_information_and_is_weighed_by_the_detection_probability():
    rng = np.random.default_rng(3)
    information = RangeInformation(SYSTEM, WAVEFORM, SensingParams(), DOPPLER)
    ranges_alone = RangeInformation(SYSTEM, WAVEFORM, SensingParams())
    assert ranges_alone.range_rate_variance_m2ps2 is None
    gained = 0
    for _ in range(200):
        bob = rng.uniform(100, 400, 2)
        state = bob_state_vector(bob, rng.normal(0, 3, 2))
        cov = random_cov(rng, 3.0, 1.0)
        uav = bob + rng.uniform(-150, 150, 2)
        velocity = tuple(rng.normal(0, 15, 2))
        both = expected_posterior_cov(information, cov, state, tuple(uav), velocity)
        alone = expected_posterior_cov(information, cov, state, tuple(uav), velocity, with_range_rate=False)
        # The counted information never raises the covariance (alone - both is positive semidefinite).
        assert np.linalg.eigvalsh(alone - both).min() >= -1e-9 * np.trace(cov)
        assert np.linalg.eigvalsh(cov - alone).min() >= -1e-9 * np.trace(cov)
        np.testing.assert_allclose(
            expected_posterior_cov(ranges_alone, cov, state, tuple(uav), velocity), alone, rtol=1e-12, atol=1e-12
        )
        gained += np.trace(model.position_cov(both)) < np.trace(model.position_cov(alone)) * (1 - 1e-3)
    assert gained > 100
    # Where the radar hardly sees him the expected measurement tells next to nothing of where he is.
    far = (float(state[model.IX]) + 650.0, float(state[model.IY]))
    assert float(np.interp(650.0, information.rho_m, information.detection_probability)) < 1e-3
    after = expected_posterior_cov(information, cov, state, far, (0.0, 0.0))
    np.testing.assert_allclose(model.position_cov(after), model.position_cov(cov), rtol=1e-4)
    # P_d weighs the information: half the detection probability is twice the noise.
    rho = 330.0
    p_d = float(np.interp(rho, information.rho_m, information.detection_probability))
    assert 0.05 < p_d < 0.95
    uav = (float(state[model.IX]) + rho, float(state[model.IY]))
    got = expected_posterior_cov(information, cov, state, uav, (5.0, 12.0))
    jac = np.vstack(
        [
            model.measurement_jacobian(state, np.array(uav), SYSTEM.altitude_m),
            model.range_rate_jacobian(state, np.array(uav), np.array([5.0, 12.0]), SYSTEM.altitude_m),
        ]
    )
    range_var = float(np.interp(rho, information.rho_m, information.range_variance_m2))
    info = jac.T @ np.diag([1 / range_var, 1 / information.range_rate_variance_m2ps2]) @ jac
    np.testing.assert_allclose(got, np.linalg.inv(np.linalg.inv(cov) + p_d * info), rtol=1e-6)


def instances(n, seed):
    """Slots where Bob's predicted error is above the 3 m bound, the UAV near enough to him that
    one step can hold it: (q[n-1], Bob's state and covariance, Eve, alpha)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        bob = rng.uniform(100, 400, 2)
        uav = bob + rng.uniform(-60, 60, 2)
        eve = rng.uniform(0, 500, 2)
        cov = random_cov(rng, rng.uniform(2.2, 3.2), rng.uniform(0.3, 1.5))
        out.append((uav, bob, rng.normal(0, 3, 2), cov, eve, float(rng.choice([0.0, 0.5, 1.0]))))
    return out


@pytest.fixture(scope='module')
def doppler_planner():
    params = PlannerParams(sensing='bob', solver='exact', max_bob_position_std_m=3.0)
    return ScaPlanner(SYSTEM, params, information=RangeInformation(SYSTEM, WAVEFORM, SensingParams(), DOPPLER))


def test_the_second_plan_holds_the_bound_and_never_falls_below_the_first(doppler_planner):
    planner = doppler_planner
    s = planner.params.max_bob_position_std_m
    counted = gained = 0
    for uav, bob, velocity, cov, eve, alpha in instances(150, 7):
        state = (bob, velocity, cov)
        first = planner.plan(uav, bob, eve, alpha, model.position_cov(cov))
        got = count_range_rate(planner, first, uav, state, eve, alpha, None)
        got_via_plan_next = plan_next(planner, uav, bob, state, lambda _k: eve, 1, DT, alpha=alpha)
        np.testing.assert_allclose(got_via_plan_next.uav_xy, got.uav_xy, atol=1e-9)
        x = bob_state_vector(bob, velocity)
        value = [float(model.weighted_objective_bps(SYSTEM, alpha, q, bob, eve)) for q in (first.uav_xy, got.uav_xy)]
        if got is first:
            assert not got.sensing.counted_range_rate
            continue
        counted += 1
        assert got.sensing.counted_range_rate
        assert holds_bound(planner.information, s, tuple(uav), tuple(got.uav_xy), x, cov)
        assert value[1] >= value[0]
        gained += value[1] > value[0] + 1.0
        assert math.hypot(*(np.asarray(got.uav_xy) - uav)) <= SYSTEM.step_m * (1 + 1e-9)
        assert got.solve_time_s > first.solve_time_s
    # The range rate changes some plans, and those for the better (the counts are this seed's).
    assert counted >= 10 and gained >= 5, (counted, gained)


def test_the_bound_check_is_the_trace_of_the_expected_update(doppler_planner):
    information = doppler_planner.information
    rng = np.random.default_rng(2)
    for _ in range(100):
        bob = rng.uniform(100, 400, 2)
        x = bob_state_vector(bob, rng.normal(0, 3, 2))
        cov = random_cov(rng, 3.0, 1.0)
        prev = bob + rng.uniform(-80, 80, 2)
        q = prev + rng.uniform(-3, 3, 2)
        after = expected_posterior_cov(information, cov, x, tuple(q), tuple((q - prev) / DT))
        std = math.sqrt(np.trace(model.position_cov(after)))
        assert holds_bound(information, std * 1.001, tuple(prev), tuple(q), x, cov)
        assert not holds_bound(information, std * 0.999, tuple(prev), tuple(q), x, cov)


def test_without_the_doppler_or_a_binding_bound_the_first_plan_stands():
    rng = np.random.default_rng(4)
    params = PlannerParams(sensing='bob', solver='exact', max_bob_position_std_m=3.0)
    ranges_alone = ScaPlanner(SYSTEM, params, information=RangeInformation(SYSTEM, WAVEFORM, SensingParams()))
    for uav, bob, velocity, cov, eve, alpha in instances(20, 5):
        first = ranges_alone.plan(uav, bob, eve, alpha, model.position_cov(cov))
        assert count_range_rate(ranges_alone, first, uav, (bob, velocity, cov), eve, alpha, None) is first
    # planner.bob_range_rate: 0 counts the range's alone, Doppler or not.
    counting_off = ScaPlanner(
        SYSTEM,
        PlannerParams(sensing='bob', solver='exact', max_bob_position_std_m=3.0, bob_range_rate=0),
        information=RangeInformation(SYSTEM, WAVEFORM, SensingParams(), DOPPLER),
    )
    counting_on = ScaPlanner(SYSTEM, params, information=counting_off.information)
    changed_if_on = 0
    for uav, bob, velocity, cov, eve, alpha in instances(40, 7):
        first = counting_off.plan(uav, bob, eve, alpha, model.position_cov(cov))
        assert count_range_rate(counting_off, first, uav, (bob, velocity, cov), eve, alpha, None) is first
        changed_if_on += count_range_rate(counting_on, first, uav, (bob, velocity, cov), eve, alpha, None) is not first
    assert changed_if_on > 0  # the switch has something to switch off here
    # A prediction already within the bound asks nothing of the radar: no second plan.
    planner = ScaPlanner(SYSTEM, params, information=RangeInformation(SYSTEM, WAVEFORM, SensingParams(), DOPPLER))
    small = random_cov(rng, 1.0, 0.5)
    uav, bob, eve = np.array([200.0, 200.0]), np.array([230.0, 210.0]), np.array([400.0, 50.0])
    first = planner.plan(uav, bob, eve, 0.5, model.position_cov(small))
    assert first.sensing.required_kappa == 0.0
    assert count_range_rate(planner, first, uav, (bob, np.zeros(2), small), eve, 0.5, None) is first


def test_run_gives_the_planner_the_trackers_group_and_only_names_it_declares(tmp_path):
    """What the planner counts depends on what the tracker measures: run's parameter file gives
    planner_node the scenario's tracker group (tracker_*), beside the radar's and sensing's, every
    name one the node declares."""
    import yaml

    from isac_bringup.run import node_params_file
    from isac_common import topics
    from isac_common.params import (
        EVE_PARAM_PREFIX,
        JAMMER_PARAM_PREFIX,
        RADAR_PARAM_PREFIX,
        SENSING_PARAM_PREFIX,
        TRACKER_PARAM_PREFIX,
        EveParams,
        JammerNodeParams,
        JammerParams,
        specs_of,
    )
    from isac_sim.world import load_scenario

    scenario = load_scenario(None, {'tracker.measurement': 'range_doppler', 'tracker.sigma_doppler_hz': 4.5})
    path = node_params_file(scenario, tmp_path / 'scenario.yaml', tmp_path)
    given = yaml.safe_load(path.read_text())[topics.PLANNER]['ros__parameters']
    assert given['tracker_measurement'] == 'range_doppler' and given['tracker_sigma_doppler_hz'] == 4.5
    declared = {'use_sim_time'} | {
        s.name
        for cls, prefix in (
            (PlannerParams, ''),
            (EveParams, EVE_PARAM_PREFIX),
            (RadarParams, RADAR_PARAM_PREFIX),
            (SensingParams, SENSING_PARAM_PREFIX),
            (TrackerParams, TRACKER_PARAM_PREFIX),
            (JammerParams, JAMMER_PARAM_PREFIX),
        )
        for s in specs_of(cls, prefix)
    }
    assert set(given) <= declared, sorted(set(given) - declared)
    # A jammer run: the planner takes the jammer's group, and the jammer vehicle's node its own, in its namespace.
    scenario = load_scenario(None, {'jammer.enabled': 1, 'jammer.power_dbm': 7.0})
    params = yaml.safe_load(
        node_params_file(scenario, tmp_path / 'scenario.yaml', tmp_path, namespace='/uav1').read_text()
    )
    assert params[f'/uav1/{topics.PLANNER}']['ros__parameters']['jammer_power_dbm'] == 7.0
    jammer = params[f'/uav2/{topics.JAMMER}']['ros__parameters']
    assert jammer['enabled'] == 1 and jammer['power_dbm'] == 7.0 and jammer['use_sim_time'] is True
    assert set(jammer) <= {'use_sim_time'} | {s.name for s in specs_of(JammerParams) + specs_of(JammerNodeParams)}
    assert jammer['last_slot'] == scenario.run.slots - 1  # a run of the jammer vehicle alone ends on it
