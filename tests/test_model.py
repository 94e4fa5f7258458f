"""The Section II system model against values worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isac_common import model
from isac_common.params import SystemParams, db_to_linear, dbm_to_watt, linear_to_db, watt_to_dbm

pytestmark = pytest.mark.unit

C = 299_792_458.0


def test_db_conversions_by_hand():
    # -60 dB is 10^-6; 20 dBm is 10^(2) mW = 0.1 W; -100 dBm is 10^-10 mW = 1e-13 W.
    assert db_to_linear(-60.0) == pytest.approx(1e-6, rel=1e-15)
    assert dbm_to_watt(20.0) == pytest.approx(0.1, rel=1e-15)
    assert dbm_to_watt(-100.0) == pytest.approx(1e-13, rel=1e-15)
    assert watt_to_dbm(1.0) == pytest.approx(30.0)
    assert linear_to_db(100.0) == pytest.approx(20.0)
    np.testing.assert_allclose(db_to_linear([0.0, 10.0, 3.0]), [1.0, 10.0, 1.9952623149688795])


def test_distances_by_hand():
    # q = (0, 0) at H = 50, b = (30, 40): horizontal 50, slant sqrt(2500 + 2500) = 70.7107.
    assert model.slant_range_m([0.0, 0.0], [30.0, 40.0], 50.0) == pytest.approx(math.sqrt(5000.0))
    # A 3-4-5 triangle on the ground and H = 12: sqrt(144 + 25) = 13.
    assert model.slant_range_m([1.0, 1.0], [4.0, 5.0], 12.0) == pytest.approx(13.0)
    # Vectorised over slots: directly below (range H) and one 120 m away at H = 50 (130).
    np.testing.assert_allclose(model.slant_range_m([[0, 0], [0, 0]], [[0, 0], [120, 0]], 50.0), [50.0, 130.0])


def test_channel_gain_and_rate_by_hand():
    p = SystemParams()
    # Bob 120 m away on the ground, H = 50: H^2 + 120^2 = 16900; h = 1e-6 / 16900 = 5.917e-11.
    gain = model.channel_gain([0.0, 0.0], [120.0, 0.0], 50.0, p.rho0)
    assert gain == pytest.approx(1e-6 / 16900.0)
    # p0 h / sigma^2 = 0.1 * 5.917e-11 / 1e-13 = 59.17; R = 1e6 log2(60.17) = 5.9109 Mbit/s.
    rate = model.rate_bps(gain, p.tx_power_w, p.noise_bob_w, p.bandwidth_hz)
    assert rate == pytest.approx(1e6 * math.log2(1.0 + 0.1 * 1e-6 / 16900.0 / 1e-13))
    assert rate == pytest.approx(5.9109e6, rel=1e-4)
    # snr_ref is p0 rho0 / sigma^2 = 0.1 * 1e-6 / 1e-13 = 1e6.
    assert p.snr_ref_bob == pytest.approx(1e6)


def test_secrecy_rate_clips_at_zero():
    assert model.secrecy_rate_bps(5.0, 3.0) == 2.0
    assert model.secrecy_rate_bps(3.0, 5.0) == 0.0
    assert model.secrecy_rate_bps(3.0, 5.0, suspend_when_negative=False) == -2.0


def test_link_rates_secrecy_matches_difference():
    p = SystemParams()
    rb, rw, rs = model.link_rates_bps(p, [0.0, 0.0], [100.0, 0.0], [0.0, 300.0])
    assert rb > rw > 0
    assert rs == pytest.approx(rb - rw)


def test_delay_and_doppler_by_hand():
    # 1 microsecond of round trip is c * 1e-6 / 2 = 149.896229 m.
    assert model.range_from_delay_m(1e-6) == pytest.approx(149.896229)
    assert model.delay_from_range_s(149.896229) == pytest.approx(1e-6)
    np.testing.assert_allclose(model.delay_from_range_s(model.range_from_delay_m([2e-7, 3e-6])), [2e-7, 3e-6])
    # Closing at 10 m/s at 2.4 GHz: f_d = 2 * 2.4e9 * 10 / c = 160.11 Hz (positive while closing).
    fd = model.doppler_from_range_rate_hz(-10.0, 2.4e9)
    assert fd == pytest.approx(2 * 2.4e9 * 10 / C)
    assert fd == pytest.approx(160.1108, rel=1e-6)
    assert model.range_rate_from_doppler_mps(fd, 2.4e9) == pytest.approx(-10.0)


def test_range_rate_by_hand():
    # Bob at (30, 40), moving away along the line of sight at 5 m/s; UAV hovering above origin, H = 0
    # would give 5 m/s; at H = 50 the slant range is 70.71 and the rate is (50 * 5) / 70.71 = 3.5355.
    rate = model.range_rate_mps([0.0, 0.0], [0.0, 0.0], [30.0, 40.0], [3.0, 4.0], 50.0)
    assert rate == pytest.approx(250.0 / math.sqrt(5000.0))


def test_measurement_model_and_jacobian_by_hand():
    # x = [x_b, v_x, y_b, v_y] = [30, 1, 40, 2], q = (0, 0), H = 50: h = 70.7107,
    # dh/dx = [30/70.71, 0, 40/70.71, 0] = [0.42426, 0, 0.56569, 0].
    state = np.array([30.0, 1.0, 40.0, 2.0])
    assert model.measurement_range_m(state, [0.0, 0.0], 50.0) == pytest.approx(math.sqrt(5000.0))
    np.testing.assert_allclose(
        model.measurement_jacobian(state, [0.0, 0.0], 50.0), [0.42426406871, 0.0, 0.56568542495, 0.0], rtol=1e-10
    )


def test_jacobian_matches_finite_differences_at_random_states():
    rng = np.random.default_rng(2024)
    for _ in range(200):
        state = rng.uniform([-100, -20, -100, -20], [1100, 20, 1100, 20])
        uav_xy = rng.uniform(0, 1000, size=2)
        altitude = rng.uniform(10, 200)
        jac = model.measurement_jacobian(state, uav_xy, altitude)
        step = 1e-5
        fd = np.empty(4)
        for i in range(4):
            e = np.zeros(4)
            e[i] = step
            fd[i] = (
                model.measurement_range_m(state + e, uav_xy, altitude)
                - model.measurement_range_m(state - e, uav_xy, altitude)
            ) / (2 * step)
        np.testing.assert_allclose(jac, fd, atol=1e-8)


def test_jacobian_vectorised_over_slots_matches_single_calls():
    rng = np.random.default_rng(7)
    states = rng.uniform(0, 1000, size=(5, 4))
    uavs = rng.uniform(0, 1000, size=(5, 2))
    stacked = model.measurement_jacobian(states, uavs, 50.0)
    for k in range(5):
        np.testing.assert_array_equal(stacked[k], model.measurement_jacobian(states[k], uavs[k], 50.0))


def test_bob_rate_decreases_with_horizontal_distance():
    p = SystemParams()
    distances = np.linspace(0.0, 1400.0, 500)
    bob = np.stack([distances, np.zeros_like(distances)], axis=-1)
    rb, _, _ = model.link_rates_bps(p, np.zeros_like(bob), bob, np.full_like(bob, 500.0))
    assert np.all(np.diff(rb) < 0)


def test_secrecy_zero_where_eve_is_closer_and_noise_equal():
    p = SystemParams()  # sigma^2 == sigma_e^2 at the defaults
    assert p.noise_bob_dbm == p.noise_eve_dbm
    rng = np.random.default_rng(11)
    uav = rng.uniform(0, 1000, size=(1000, 2))
    eve = rng.uniform(0, 1000, size=(1000, 2))
    # Bob strictly farther from the UAV than Eve: same direction, scaled out.
    bob = uav + (eve - uav) * rng.uniform(1.01, 3.0, size=(1000, 1))
    _, _, rs = model.link_rates_bps(p, uav, bob, eve)
    np.testing.assert_array_equal(rs, 0.0)
    # And it is positive where Bob is the closer one.
    _, _, rs_swapped = model.link_rates_bps(p, uav, eve, bob)
    assert np.all(rs_swapped > 0)


def test_the_speed_of_light_is_the_si_value():
    assert model.SPEED_OF_LIGHT_MPS == 299_792_458.0  # exact by the definition of the metre


def test_suspending_a_negative_secrecy_is_asked_for_by_name():
    with pytest.raises(TypeError):
        model.secrecy_rate_bps(1.0, 2.0, False)  # a bare True/False would read as a third rate
    assert model.secrecy_rate_bps(1.0, 2.0, suspend_when_negative=False) == -1.0


def test_the_weighted_objective_is_alpha_r_b_minus_one_minus_alpha_r_w():
    params = SystemParams()
    uav, bob, eve = np.array([300.0, 400.0]), np.array([350.0, 470.0]), np.array([650.0, 300.0])
    rate_bob, rate_eve, _ = model.link_rates_bps(params, uav, bob, eve)
    for alpha in (0.0, 0.3, 1.0):
        want = alpha * float(rate_bob) - (1.0 - alpha) * float(rate_eve)
        assert float(model.weighted_objective_bps(params, alpha, uav, bob, eve)) == pytest.approx(want, rel=1e-12)


def test_echo_measurements_are_one_row_an_echo_for_any_count():
    assert model.echo_measurements([], [], 2.4e9).shape == (0, 2)
    delays = model.delay_from_range_s(np.array([100.0, 200.0, 300.0]))
    dopplers = np.array([0.0, 160.0, -320.0])
    rows = model.echo_measurements(delays, dopplers, 2.4e9)
    np.testing.assert_allclose(rows[:, 0], [100.0, 200.0, 300.0])
    np.testing.assert_allclose(rows[:, 1], model.range_rate_from_doppler_mps(dopplers, 2.4e9))


def test_the_range_rate_and_both_jacobians_broadcast_over_uav_positions():
    """One Bob state against several UAV positions (a planner's candidates): each row as the single
    call gives it."""
    rng = np.random.default_rng(3)
    state = np.array([400.0, 3.0, 500.0, -2.0])
    uavs, uav_velocities = rng.uniform(0, 1000, size=(4, 2)), rng.uniform(-20, 20, size=(4, 2))
    bob, bob_velocity = model.state_position_xy(state), model.state_velocity_xy(state)
    rates = model.range_rate_mps(uavs, uav_velocities, bob, bob_velocity, 50.0)
    range_jac = model.measurement_jacobian(state, uavs, 50.0)
    rate_jac = model.range_rate_jacobian(state, uavs, uav_velocities, 50.0)
    assert rates.shape == (4,) and range_jac.shape == (4, 4) and rate_jac.shape == (4, 4)
    for k in range(4):
        assert rates[k] == pytest.approx(
            float(model.range_rate_mps(uavs[k], uav_velocities[k], bob, bob_velocity, 50.0))
        )
        np.testing.assert_allclose(range_jac[k], model.measurement_jacobian(state, uavs[k], 50.0))
        np.testing.assert_allclose(rate_jac[k], model.range_rate_jacobian(state, uavs[k], uav_velocities[k], 50.0))


def test_without_cross_covariance_zeroes_the_position_velocity_terms_only():
    rng = np.random.default_rng(4)
    a = rng.standard_normal((4, 4))
    cov = a @ a.T
    out = model.without_cross_covariance(cov)
    pos, vel = list(model.POSITION_INDICES), list(model.VELOCITY_INDICES)
    assert np.all(out[np.ix_(pos, vel)] == 0.0) and np.all(out[np.ix_(vel, pos)] == 0.0)
    np.testing.assert_array_equal(out[np.ix_(pos, pos)], cov[np.ix_(pos, pos)])
    np.testing.assert_array_equal(out[np.ix_(vel, vel)], cov[np.ix_(vel, vel)])


def test_position_std_is_the_widest_axis_and_zero_for_a_rounding_negative():
    assert model.position_std_m(np.diag([0.25, 9.0, 0.09, 9.0])) == pytest.approx(0.5)
    # A covariance a hair from singular whose position block rounds to a negative eigenvalue: 0, not NaN.
    assert model.position_std_m(np.diag([-1e-15, 1.0, -2e-15, 1.0])) == 0.0


def test_the_echo_caps_are_the_ones_the_topic_contract_states():
    from isac_common import topics

    assert f'at most {model.MAX_CANDIDATE_ECHOES},' in topics.BOB_ECHO.meaning
    assert f'at most {model.MAX_OTHER_ECHOES})' in topics.OTHER_ECHOES.meaning
