"""isac-reproduce --sensing-study: ISAC with the radar at the signal level (issue 26, parts 3 and 4).

1. The front end against the theory, on frames of one target made by isac_common.ofdm_radar:
   range and Doppler RMSE against their Cramer-Rao bounds over the integrated SNR from below the
   detection threshold to 40 dB, the detection probability against the theoretical curve of CA-CFAR
   for a non-fluctuating target, the false-alarm rate over 10^7 noise cells against the design.
2. The closed loop on the same seeds with the paper's measurement model (eq. (4), a 2 m range
   error everywhere) and with the waveform model (the frame of eq. (1) and the front end), at the
   paper's B = 1 MHz and at 20 MHz (the noise power following the bandwidth), for alpha from 0 to 1:
   tracking RMSE, NEES, the share of slots whose echo taken as Bob's was his, and mean secrecy.

Writes sensing_study.md, sensing_study.json and fig10_sensing.png.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

from isac_sim.loop import RunRecord

from .batch import Job, run_job
from .plots import plt
from .studies import setting_line
from .sweep import mean_ci95

MODELS = ('measurement', 'waveform')
BANDWIDTHS_HZ = (1e6, 20e6)
ALPHAS = (0.0, 0.25, 0.5, 0.75, 1.0)
PARAMETERS = ('radar.model', 'system.bandwidth_hz', 'planner.alpha', 'run.seed', 'run.slots')
NAME, FIGURE = 'sensing', 'fig10_sensing.png'
# Part 1: integrated SNRs [dB] and frames per point.
ESTIMATION_SNR_DB = (-5.0, 0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0)
ESTIMATION_FRAMES = 200
DETECTION_SNR_DB = (8.0, 11.0, 14.0, 16.0, 18.0, 20.0, 22.0)
DETECTION_FRAMES = 1000
FALSE_ALARM_CELLS = 10_000_000
FALSE_ALARM_PFA = 1e-5  # the design rate measured (10^7 cells hold 100 false alarms at it)


def study_keep(record: RunRecord) -> dict:
    return {
        'squared_error_m2': record.tracking_error_m**2,
        'nees': record.nees,
        'bob_echo_chosen': record.bob_echo_chosen,
        'secrecy_bps': record.secrecy_bps,
    }


def study_task(job: Job) -> tuple[dict, float]:
    """Worker body (module level, so that Dask workers import it)."""
    return run_job(job, keep=study_keep)


def settings() -> list[tuple]:
    return [(m, b, a) for m in MODELS for b in BANDWIDTHS_HZ for a in ALPHAS]


def build_jobs(runs: int, slots: int, seed: int, extra: dict | None, scenario_path: str | None) -> list[Job]:
    return [
        Job(
            key + (k,),
            scenario_path,
            {
                **(extra or {}),
                'radar.model': key[0],
                'system.bandwidth_hz': key[1],
                'planner.alpha': key[2],
                'run.seed': seed + k,
                'run.slots': slots,
            },
        )
        for key in settings()
        for k in range(runs)
    ]


def front_end_against_theory(seed: int = 1) -> dict:
    """Part 1, on the default numerology at 1 MHz: one target between cells at each SNR."""
    from isac_common import ofdm_radar
    from isac_common.params import RadarParams, SystemParams
    from isac_sensing.frontend import front_end_for

    system, radar = SystemParams(), RadarParams()
    fe = front_end_for(system, radar)
    num = fe.num
    rng = np.random.default_rng(seed)

    def frame(range_m: float, doppler_hz: float, snr: float, symbols: np.ndarray) -> np.ndarray:
        return ofdm_radar.one_target_frame(symbols, range_m, doppler_hz, snr, num, rng)

    estimation = []
    for snr_db in ESTIMATION_SNR_DB:
        snr = 10 ** (snr_db / 10)
        range_errors, doppler_errors, missed = [], [], 0
        for trial in range(ESTIMATION_FRAMES):
            symbols = ofdm_radar.transmit_symbols(seed, trial, num)
            range_m, doppler_hz = rng.uniform(60.0, 1400.0), rng.uniform(-1200.0, 1200.0)
            detections = fe.process(frame(range_m, doppler_hz, snr, symbols), symbols).detections
            if not detections:
                missed += 1
                continue
            best = max(detections, key=lambda d: d.integrated_snr)
            range_errors.append(best.range_m - range_m)
            doppler_errors.append(best.doppler_hz - doppler_hz)
        estimation.append(
            {
                'snr_db': snr_db,
                'frames': ESTIMATION_FRAMES,
                'missed': missed,
                'range_rmse_m': float(np.sqrt(np.mean(np.square(range_errors)))) if range_errors else None,
                'range_crb_std_m': float(np.sqrt(ofdm_radar.range_crb_m2(snr, num))),
                'doppler_rmse_hz': float(np.sqrt(np.mean(np.square(doppler_errors)))) if doppler_errors else None,
                'doppler_crb_std_hz': float(np.sqrt(ofdm_radar.doppler_crb_hz2(snr, num))),
            }
        )
    # Detection on a cell's centre (range cell 4, Doppler cell 5), against CA-CFAR's curve.
    detection = []
    symbols = ofdm_radar.transmit_symbols(seed, 0, num)
    for snr_db in DETECTION_SNR_DB:
        snr = 10 ** (snr_db / 10)
        hits = 0
        for _ in range(DETECTION_FRAMES):
            _, power = fe.range_doppler_map(frame(4 * num.range_bin_m, 5 * num.doppler_bin_hz, snr, symbols), symbols)
            threshold, _ = fe.threshold(power)
            hits += bool(power[4, 5] > threshold[4, 5])
        detection.append(
            {'snr_db': snr_db, 'measured': hits / DETECTION_FRAMES, 'theory': fe.detection_probability(snr)}
        )
    from isac_sensing.frontend import FrontEnd

    alarms = FrontEnd(num, FALSE_ALARM_PFA, radar.cfar_guard_cells, radar.cfar_training_cells, radar.max_detections)
    count = cells = 0
    while cells < FALSE_ALARM_CELLS:
        _, power = alarms.range_doppler_map(ofdm_radar.synthesise(symbols, [], [], [], num, rng), symbols)
        threshold, _ = alarms.threshold(power)
        count += int(np.count_nonzero(power > threshold))
        cells += power.size
    return {
        'numerology': [[name, value, unit] for name, value, unit in num.table()],
        'estimation': estimation,
        'detection': detection,
        'false_alarms': {'design': FALSE_ALARM_PFA, 'cells': cells, 'count': count, 'rate': count / cells},
    }


def analyse(results: dict, runs: int) -> dict:
    loop: dict = {}
    for m, b, a in settings():
        these = [results[(m, b, a, k)] for k in range(runs)]
        secrecy = np.array([np.mean(r['secrecy_bps']) for r in these]) / 1e6
        taken = np.array([np.mean(r['bob_echo_chosen'] == 1.0) for r in these])
        loop.setdefault(m, {}).setdefault(f'{b / 1e6:g} MHz', {})[f'{a:g}'] = {
            'rmse_m': math.sqrt(float(np.mean([np.nanmean(r['squared_error_m2']) for r in these]))),
            'mean_nees': float(np.mean([np.nanmean(r['nees']) for r in these])),
            'bob_echo_taken_fraction': float(np.mean(taken)),
            'bob_echo_taken_per_run_ci95': list(mean_ci95(taken)),
            'mean_secrecy_mbps': float(np.mean(secrecy)),
            'mean_secrecy_per_run_ci95': list(mean_ci95(secrecy)),
        }
    best_alpha = {
        m: {b: max(by_a, key=lambda a: by_a[a]['mean_secrecy_mbps']) for b, by_a in by_b.items()}
        for m, by_b in loop.items()
    }
    return {'front_end': front_end_against_theory(), 'closed_loop': loop, 'best_alpha_for_secrecy': best_alpha}


def markdown(analysis: dict, meta: dict) -> str:
    fe = analysis['front_end']
    lines = [
        '# ISAC with the radar at the signal level (issue 26)',
        '',
        '## The front end against the theory',
        '',
        'The default numerology at 1 MHz (docs/radar.md), one target at a uniform range and Doppler a '
        'frame; the RMSE over the frames it was detected in.',
        '',
        '| integrated SNR [dB] | missed | range RMSE [m] | range CRB std [m] | ratio | Doppler RMSE [Hz] | '
        'Doppler CRB std [Hz] | ratio |',
        '|---|---|---|---|---|---|---|---|',
    ]
    for e in fe['estimation']:
        r, d = e['range_rmse_m'], e['doppler_rmse_hz']
        rr = (
            f'{r:.3g} | {e["range_crb_std_m"]:.3g} | {r / e["range_crb_std_m"]:.2f}'
            if r
            else f'- | {e["range_crb_std_m"]:.3g} | -'
        )
        dd = (
            f'{d:.3g} | {e["doppler_crb_std_hz"]:.3g} | {d / e["doppler_crb_std_hz"]:.2f}'
            if d
            else f'- | {e["doppler_crb_std_hz"]:.3g} | -'
        )
        lines.append(f'| {e["snr_db"]:g} | {e["missed"]}/{e["frames"]} | {rr} | {dd} |')
    lines += [
        '',
        f'Detection on a cell centre, {DETECTION_FRAMES} frames a point, against CA-CFAR for a non-fluctuating target:',
        '',
        '| integrated SNR [dB] | measured P_d | theory | difference |',
        '|---|---|---|---|',
    ]
    for d in fe['detection']:
        lines.append(
            f'| {d["snr_db"]:g} | {d["measured"]:.3f} | {d["theory"]:.3f} | {d["measured"] - d["theory"]:+.3f} |'
        )
    fa = fe['false_alarms']
    lines += [
        '',
        f'False alarms: {fa["count"]} in {fa["cells"]} noise cells, a rate of {fa["rate"]:.3g} against the design '
        f'{fa["design"]:g} ({fa["rate"] / fa["design"]:.2f} x).',
        '',
        '## The closed loop',
        '',
        setting_line(meta) + " Bob's echo taken: the slots whose echo taken as his was his (with the waveform "
        'model: the detection nearest his true range, within one range cell), of all slots. Secrecy: the mean '
        'over the slots, per run, 95 % CI.',
        '',
        "| model | B | alpha | Bob's echo taken (95 % CI) | RMSE [m] | mean NEES | mean secrecy [Mbit/s] (95 % CI) |",
        '|---|---|---|---|---|---|---|',
    ]
    for m, by_b in analysis['closed_loop'].items():
        for b, by_a in by_b.items():
            for a, v in by_a.items():
                _, lo, hi = v['bob_echo_taken_per_run_ci95']
                _, slo, shi = v['mean_secrecy_per_run_ci95']
                lines.append(
                    f'| {m} | {b} | {a} | {100 * v["bob_echo_taken_fraction"]:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] | '
                    f'{v["rmse_m"]:.2f} | {v["mean_nees"]:.2f} | {v["mean_secrecy_mbps"]:.3f} [{slo:.3f}, {shi:.3f}] |'
                )
    lines += ['', 'The alpha of the highest mean secrecy:', '']
    for m, by_b in analysis['best_alpha_for_secrecy'].items():
        lines.append(f'- {m}: ' + ', '.join(f'{b}: alpha = {a}' for b, a in by_b.items()))
    return '\n'.join(lines) + '\n'


def write_figure(path: pathlib.Path, analysis: dict, slot_s: float) -> None:
    fe = analysis['front_end']
    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    est = fe['estimation']
    snr = [e['snr_db'] for e in est]
    axes[0, 0].semilogy(snr, [e['range_rmse_m'] or np.nan for e in est], 'o-', label='front end RMSE')
    axes[0, 0].semilogy(snr, [e['range_crb_std_m'] for e in est], 'k--', label='Cramer-Rao bound')
    axes[0, 0].set(xlabel='integrated SNR [dB]', ylabel='range error [m]', title='(a) Range against its bound, 1 MHz')
    det = fe['detection']
    axes[0, 1].plot([d['snr_db'] for d in det], [d['measured'] for d in det], 'o', label='measured')
    axes[0, 1].plot([d['snr_db'] for d in det], [d['theory'] for d in det], 'k-', label='CA-CFAR, theory')
    axes[0, 1].set(xlabel='integrated SNR [dB]', ylabel='P_d', title='(b) Detection of a non-fluctuating target')
    for m, by_b in analysis['closed_loop'].items():
        for b, by_a in by_b.items():
            alphas = [float(a) for a in by_a]
            style = dict(marker='o', ls='-' if m == 'waveform' else '--', label=f'{m}, {b}')
            axes[1, 0].plot(alphas, [v['mean_secrecy_mbps'] for v in by_a.values()], **style)
            axes[1, 1].plot(alphas, [100 * v['bob_echo_taken_fraction'] for v in by_a.values()], **style)
    axes[1, 0].set(xlabel='alpha', ylabel='mean secrecy rate [Mbit/s]', yscale='log', title='(c) Secrecy')
    axes[1, 1].set(xlabel='alpha', ylabel="slots with Bob's echo taken [%]", title="(d) Bob's echo taken")
    for a in axes.flat:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
