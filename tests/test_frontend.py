"""The OFDM radar (isac_common.ofdm_radar) and its front end (isac_sensing.frontend) held to what
the theory gives: the Cramer-Rao bounds of range and Doppler, the detection probability of a
non-fluctuating target under CA-CFAR, the design false-alarm probability, the range resolution."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isac_common import ofdm_radar
from isac_common.model import SPEED_OF_LIGHT_MPS
from isac_common.params import ParameterError, RadarParams, SystemParams
from isac_sensing.frontend import FrontEnd, cfar_factor

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
RADAR = RadarParams()
NUM = ofdm_radar.numerology(SYSTEM, RADAR)


def front_end(pfa: float = RADAR.cfar_pfa, num: ofdm_radar.Numerology = NUM) -> FrontEnd:
    return FrontEnd(num, pfa, RADAR.cfar_guard_cells, RADAR.cfar_training_cells, RADAR.max_detections)


def one_target_frame(range_m, doppler_hz, integrated_snr, rng, symbols, num=NUM):
    return ofdm_radar.one_target_frame(symbols, range_m, doppler_hz, integrated_snr, num, rng)


def test_the_synthesis_is_eq_1_cell_by_cell():
    rng = np.random.default_rng(0)
    symbols = ofdm_radar.transmit_symbols(3, 17, NUM)
    delays = np.array([1.1e-6, 2.5e-6, 7.0e-6])
    dopplers = np.array([-300.0, 12.5, 900.0])
    amplitudes = np.array([0.3 + 0.1j, -0.05j, 1.2])
    frame = ofdm_radar.synthesise(symbols, delays, dopplers, amplitudes, NUM, None)
    for k, m in [(0, 0), (5, 3), (255, 55), (128, 20)]:
        want = sum(
            a
            * symbols[k, m]
            * np.exp(-2j * np.pi * k * NUM.spacing_hz * tau)
            * np.exp(2j * np.pi * f * m * NUM.symbol_s)
            for a, tau, f in zip(amplitudes, delays, dopplers)
        )
        assert frame[k, m] == pytest.approx(want, rel=1e-5, abs=1e-6)
    noisy = ofdm_radar.synthesise(symbols, delays, dopplers, amplitudes, NUM, rng) - frame
    assert np.mean(np.abs(noisy) ** 2) == pytest.approx(1.0, rel=0.05)  # CN(0, 1) per cell
    # The same seed and slot give the same symbols (the receiver knows what was sent), QPSK of unit power.
    assert np.array_equal(symbols, ofdm_radar.transmit_symbols(3, 17, NUM))
    assert not np.array_equal(symbols, ofdm_radar.transmit_symbols(3, 18, NUM))
    np.testing.assert_allclose(np.abs(symbols), 1.0, rtol=1e-6)


def test_the_radar_equation_falls_with_the_fourth_power_of_range_and_follows_the_noise_bandwidth():
    near, far = ofdm_radar.echo_snr(SYSTEM, RADAR, [100.0, 200.0], 0.0)
    assert near / far == pytest.approx(16.0)
    wide = SystemParams(bandwidth_hz=20e6)
    assert ofdm_radar.echo_snr(SYSTEM, RADAR, 100.0, 0.0) / ofdm_radar.echo_snr(wide, RADAR, 100.0, 0.0) == (
        pytest.approx(20.0)
    )
    # By hand at 100 m: 0.1 W, 0 dBi, lambda = c / 2.4 GHz, 1 m^2, over k 290 K 1 MHz 7 dB.
    wavelength = SPEED_OF_LIGHT_MPS / 2.4e9
    received = 0.1 * wavelength**2 / ((4 * math.pi) ** 3 * 100.0**4)
    noise = 1.380649e-23 * 290.0 * 1e6 * 10**0.7
    assert near == pytest.approx(received / noise)


def test_the_default_numerology_is_unambiguous_over_the_area_at_1_and_20_mhz():
    for system in (SYSTEM, SystemParams(bandwidth_hz=20e6)):
        num = ofdm_radar.numerology(system, RADAR)
        ofdm_radar.check_numerology(num, system.max_range_m, system.v_max_mps + 20.0)
        assert num.frame_bytes <= 128_000  # a 300-slot bag of frames stays under 50 MB
    wide = ofdm_radar.numerology(SystemParams(bandwidth_hz=20e6), RADAR)
    assert wide.range_bin_m == pytest.approx(7.49, abs=0.01) and NUM.range_bin_m == pytest.approx(149.9, abs=0.1)


@pytest.mark.parametrize(
    'radar, text',
    [
        (RadarParams(subcarriers=64), 'radar.subcarriers = 64: the unambiguous range'),
        (RadarParams(cyclic_prefix_s=5e-6), 'radar.cyclic_prefix_s = 5e-06: shorter than the longest round trip'),
    ],
)
def test_a_numerology_that_folds_an_echo_of_the_area_is_refused_by_name(radar, text):
    system = SystemParams(bandwidth_hz=20e6)
    with pytest.raises(ParameterError, match=text):
        ofdm_radar.check_numerology(ofdm_radar.numerology(system, radar), system.max_range_m, 70.0)
    slow = ofdm_radar.numerology(SystemParams(), RadarParams(subcarriers=4096))  # T_s 4.1 ms: +-122 Hz
    with pytest.raises(ParameterError, match='radar.subcarriers = 4096.*unambiguous Doppler'):
        ofdm_radar.check_numerology(slow, SYSTEM.max_range_m, 70.0)


@pytest.mark.parametrize('snr_db', [25.0, 32.0, 40.0])
def test_range_and_doppler_errors_are_at_the_cramer_rao_bound_above_the_threshold(snr_db):
    """300 frames of one target off the cell grid: the RMSE within 1.5 times the bound's std (and,
    as no unbiased estimator beats the bound, not far under it: 300 draws put the RMSE within 10 %).
    From 25 dB on, a target between cells (Hann's scalloping costs at most 2.8 dB) is still above
    20 dB at its peak, where P_d is 0.99996 or more (the curve below): every frame has it."""
    rng = np.random.default_rng(int(snr_db))
    fe = front_end()
    snr = 10 ** (snr_db / 10)
    errors, measured = [], []
    for trial in range(300):
        symbols = ofdm_radar.transmit_symbols(1, trial, NUM)
        range_m, doppler_hz = rng.uniform(60.0, 1400.0), rng.uniform(-1200.0, 1200.0)
        result = fe.process(one_target_frame(range_m, doppler_hz, snr, rng, symbols), symbols)
        assert result.detections, f'no detection at {snr_db} dB'
        best = max(result.detections, key=lambda d: d.integrated_snr)
        errors.append((best.range_m - range_m, best.doppler_hz - doppler_hz))
        measured.append(best)
    rmse = np.sqrt(np.mean(np.square(errors), axis=0))
    bound = np.sqrt([ofdm_radar.range_crb_m2(snr, NUM), ofdm_radar.doppler_crb_hz2(snr, NUM)])
    assert np.all(rmse <= 1.5 * bound), (rmse, bound)
    assert np.all(rmse >= 0.85 * bound), (rmse, bound)
    # Each detection's variances are the bound at its measured SNR, which is the true one on average.
    snrs = np.array([d.integrated_snr for d in measured])
    assert 10 * np.log10(np.mean(snrs)) == pytest.approx(snr_db, abs=0.3)
    d = measured[0]
    assert d.range_var_m2 == pytest.approx(float(ofdm_radar.range_crb_m2(d.integrated_snr, NUM)))
    assert d.doppler_var_hz2 == pytest.approx(float(ofdm_radar.doppler_crb_hz2(d.integrated_snr, NUM)))


def test_the_detection_probability_follows_the_theoretical_curve():
    """A target at a cell's centre, 2000 frames a point from P_d near 0.1 to near 1: the share of
    frames whose target cell crosses the threshold within 0.05 of the curve (the binomial std of
    the share is at most 0.011)."""
    fe = front_end()
    rng = np.random.default_rng(11)
    # On the cell grid: range cell 4, Doppler cell 5.
    range_m, doppler_hz = 4 * NUM.range_bin_m, 5 * NUM.doppler_bin_hz
    # The Hann windows keep (sum w)^2 / (N sum w^2) = 2/3 of the SNR in each dimension at the peak.
    assert fe.window_loss == pytest.approx(4.0 / 9.0)
    symbols = ofdm_radar.transmit_symbols(2, 0, NUM)
    for snr_db in (14.0, 17.0, 20.0):
        snr = 10 ** (snr_db / 10)
        hits = 0
        for _ in range(2000):
            _, power = fe.range_doppler_map(one_target_frame(range_m, doppler_hz, snr, rng, symbols), symbols)
            threshold, _ = fe.threshold(power)
            hits += bool(power[4, 5] > threshold[4, 5])
        want = fe.detection_probability(snr)
        assert abs(hits / 2000 - want) <= 0.05, (snr_db, hits / 2000, want)


def test_the_detection_probability_quadrature_is_scipys_adaptive_one():
    """The Gauss-Laguerre quadrature of P_d over the ring's Gamma mean against scipy's adaptive
    quadrature of the same integral, from 5 to 25 dB and at both false-alarm rates the tests use;
    an array in, an array out."""
    import scipy.integrate
    import scipy.stats

    for pfa in (1e-4, 1e-6):
        fe = front_end(pfa)
        n = fe.training_effective
        mean = scipy.stats.gamma(n, scale=1.0 / n)
        snrs = 10.0 ** (np.arange(5.0, 26.0, 2.5) / 10.0)
        for snr, fast in zip(snrs, fe.detection_probability(snrs), strict=True):
            peak = snr * fe.window_loss
            want, _ = scipy.integrate.quad(
                lambda x, peak=peak: scipy.stats.ncx2.sf(2.0 * fe.alpha * x, 2, 2.0 * peak) * mean.pdf(x),
                0.0,
                mean.ppf(1.0 - 1e-12),
                limit=200,
            )
            assert fast == pytest.approx(want, abs=1e-9), (pfa, snr)
            assert fe.detection_probability(float(snr)) == pytest.approx(fast, abs=1e-15)


@pytest.mark.parametrize('pfa', [1e-4, 1e-5])
def test_false_alarms_over_ten_million_noise_cells_are_the_design_rate(pfa):
    """Noise alone, at least 10^7 cells: the share above the threshold within a factor 2 of the
    design (the Poisson std of the count is 3 % and 10 % of it)."""
    fe = front_end(pfa)
    rng = np.random.default_rng(int(-math.log10(pfa)))
    symbols = ofdm_radar.transmit_symbols(4, 0, NUM)
    count = cells = 0
    while cells < 10_000_000:
        _, power = fe.range_doppler_map(ofdm_radar.synthesise(symbols, [], [], [], NUM, rng), symbols)
        threshold, _ = fe.threshold(power)
        count += int(np.count_nonzero(power > threshold))
        cells += power.size
    assert pfa / 2 <= count / cells <= 2 * pfa, (count, cells)
    # The independent-cell factor would be too low: the window's correlation is what it corrects.
    assert fe.alpha > cfar_factor(fe.training_count, pfa)


def test_two_targets_closer_than_a_range_cell_merge_and_farther_ones_do_not():
    fe = front_end()
    rng = np.random.default_rng(3)
    symbols = ofdm_radar.transmit_symbols(5, 0, NUM)
    snr = 10 ** (30 / 10)
    amplitude = math.sqrt(snr / NUM.processing_gain)

    def detections(separation_cells: float) -> int:
        ranges = np.array([600.0, 600.0 + separation_cells * NUM.range_bin_m])
        frame = ofdm_radar.synthesise(
            symbols, 2.0 * ranges / SPEED_OF_LIGHT_MPS, [100.0, 100.0], [amplitude, 1j * amplitude], NUM, rng
        )
        return len(fe.process(frame, symbols).detections)

    assert detections(0.4) == 1  # 60 m apart at 150 m cells: one echo
    assert detections(4.0) == 2


def test_more_detections_than_the_cap_are_cut_and_counted():
    fe = FrontEnd(NUM, RADAR.cfar_pfa, RADAR.cfar_guard_cells, RADAR.cfar_training_cells, 3)
    rng = np.random.default_rng(4)
    symbols = ofdm_radar.transmit_symbols(6, 0, NUM)
    ranges = 200.0 + NUM.range_bin_m * np.array([0, 20, 40, 60, 80])
    amplitudes = math.sqrt(10**3.0 / NUM.processing_gain) * np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    frame = ofdm_radar.synthesise(symbols, 2.0 * ranges / SPEED_OF_LIGHT_MPS, np.zeros(5), amplitudes, NUM, rng)
    result = fe.process(frame, symbols)
    assert result.cut == 2
    kept = sorted(round(d.range_m / NUM.range_bin_m) for d in result.detections)
    assert kept == [41, 61, 81]  # the three strongest


def test_a_frame_crosses_its_topic_whole_and_a_bad_one_is_refused_by_its_reason():
    from isac_common.cdr import image_cdr

    rng = np.random.default_rng(8)
    symbols = ofdm_radar.transmit_symbols(7, 2, NUM)
    frame = one_target_frame(500.0, 100.0, 1e3, rng, symbols)
    data = ofdm_radar.frame_message(frame, 1_234_500_000, 'uav')
    assert len(data) < NUM.frame_bytes + 100
    read = ofdm_radar.frame_from_message(data, NUM)
    assert read.stamp == (1, 234_500_000) and read.refused == '' and np.array_equal(read.frame, frame)
    big_endian = bytearray(
        image_cdr(0, 'uav', NUM.subcarriers, NUM.symbols, '32FC2', NUM.symbols * 8, frame.astype('>c8').tobytes())
    )
    big_endian[big_endian.index(b'32FC2') + 6] = 1  # is_bigendian, after the string's NUL
    assert np.array_equal(ofdm_radar.frame_from_message(bytes(big_endian), NUM).frame, frame)

    def image(height=NUM.subcarriers, width=NUM.symbols, encoding='32FC2', step=NUM.symbols * 8, pixels=None):
        pixels = frame.astype('<c8').tobytes() if pixels is None else pixels
        return image_cdr(2_500_000_000, 'uav', height, width, encoding, step, pixels)

    nan = frame.copy()
    nan[3, 4] = np.nan
    inf = frame.copy()
    inf[0, 0] = np.inf
    cases = {
        # Cut short, even by one cell: the byte count says more than the message holds.
        'malformed': [b'', b'\x00\x01\x00\x00' + bytes(10), data[:40], data[:-8]],
        'wrong_layout': [
            image(encoding='mono8'),
            image(height=NUM.subcarriers + 1),
            image(width=NUM.symbols - 1),
            image(step=NUM.symbols * 8 + 4),
            image(pixels=frame.astype('<c8').tobytes()[:-8]),  # a cell short of its rows times its step
            image(height=2**31, width=2**31, step=2**31),  # claims exabytes: refused, nothing allocated
        ],
        'not_finite': [ofdm_radar.frame_message(x, 2_500_000_000, 'uav') for x in (nan, inf)],
    }
    for reason, messages in cases.items():
        for message in messages:
            read = ofdm_radar.frame_from_message(message, NUM)
            assert (read.refused, read.frame) == (reason, None), (reason, len(message))
            # The slot of a refused Image is kept, for it to go on as "no detection"; bytes that
            # are no Image have none.
            assert read.stamp == (None if reason == 'malformed' else (2, 500_000_000)), (reason, len(message))


def test_a_numerology_beyond_the_frame_cap_is_refused_by_name():
    big = ofdm_radar.numerology(SystemParams(bandwidth_hz=20e6), RadarParams(subcarriers=4096, symbols=128))
    with pytest.raises(ParameterError, match='radar.subcarriers = 4096, radar.symbols = 128: 524288 cells'):
        ofdm_radar.check_numerology(big, 1415.0, 70.0)


# -- in the closed loop (radar.model: waveform, the batch loop) --------------------------------


def waveform_scenario(**overrides):
    from isac_sim.world import load_scenario

    return load_scenario(None, {'radar.model': 'waveform', **overrides})


def test_each_detection_s_variance_is_what_its_range_error_shows():
    """The world's frame at the radar equation's SNR, through the front end: Bob's range error over
    the variance the detection states (the bound at its measured SNR) has a mean square of 1, as an
    efficient estimator's does (200 slots put it within 0.25 of 1), the UAV following him at a ground
    offset that grows from 40 to 150 m (a slant range of 64 to 158 m: 28 to 44 dB)."""
    from isac_common import model
    from isac_sim.world import World
    from isac_sensing.frontend import echoes_of, front_end_for

    scenario = waveform_scenario(**{'run.slots': 200, 'uav_start_xy': [390.0, 470.0]})
    world, fe = World(scenario), front_end_for(scenario.system, scenario.radar)
    normalised = []
    for n in range(200):
        obs = world.observe()
        echoes = echoes_of(
            fe.process(obs.radar_frame, ofdm_radar.transmit_symbols(scenario.radar.symbol_seed, n, fe.num))
        )
        truth = float(
            model.slant_range_m(obs.uav_xy, model.state_position_xy(obs.bob_state), scenario.system.altitude_m)
        )
        assert 50.0 < truth < 175.0, (n, truth)
        misses = model.range_from_delay_m(echoes.delay_s) - truth
        k = int(np.argmin(np.abs(misses)))
        normalised.append(misses[k] ** 2 / echoes.range_var_m2[k])
        world.advance(model.state_position_xy(obs.bob_state) + [40.0 + 110.0 * n / 200, 0.0])
    assert abs(np.mean(normalised) - 1.0) <= 0.25, np.mean(normalised)


def test_the_closed_loop_flies_on_the_waveform_model_and_tracks_bob_near_him():
    """At alpha = 0.5 the UAV stays near Bob (within about 100 m: 37 dB and more, a range error
    under 0.7 m by the bound): his echo is taken in nearly every slot and the tracking is better
    than with the paper's 2 m range error on the same seed."""
    from isac_sim.loop import run_closed_loop

    waveform = run_closed_loop(waveform_scenario(**{'run.slots': 150}))
    paper = run_closed_loop(waveform_scenario(**{'run.slots': 150, 'radar.model': 'measurement'}))
    assert np.mean(waveform.bob_echo_chosen == 1.0) >= 0.95
    rmse = {name: float(np.sqrt(np.nanmean(r.tracking_error_m**2))) for name, r in (('w', waveform), ('p', paper))}
    assert rmse['w'] < rmse['p'], rmse


def test_a_waveform_scenario_whose_numerology_folds_the_area_is_refused_at_load():
    with pytest.raises(ParameterError, match='radar.subcarriers = 64: the unambiguous range'):
        waveform_scenario(**{'system.bandwidth_hz': 20e6, 'radar.subcarriers': 64})


def test_a_cfar_window_wider_than_the_map_is_refused_at_load_by_name():
    # 2 (2 + 30) + 1 = 65 cells against 56 symbols: refused with the scenario, not at its first slot.
    with pytest.raises(ParameterError, match='radar.cfar_training_cells = 30: the CFAR window of 65 cells'):
        waveform_scenario(**{'radar.cfar_training_cells': 30})
    with pytest.raises(ParameterError, match='wider than the map'):
        FrontEnd(NUM, 1e-6, 2, 30, 16)
