"""isac-reproduce --doppler-study: the Doppler-aided EKF against ranges alone, each with its
posterior Cramer-Rao bound on the closed-loop geometry of the same run (issue 13, part 2).

Settings, on the same seeds: ``tracker.measurement: range`` (the paper), and ``range_doppler`` at
each Doppler std in DOPPLER_STDS_HZ (the world's noise and the filter's assumption set alike). Each
run keeps its tracking error, NEES and the bound of :func:`isac_tracker.pcrb.posterior_crb` on its
own flown trajectory and Bob's true one (a bound on what the closed loop measured, not on an
average geometry).

Writes doppler_study.md, doppler_study.json and fig6_doppler_rmse.png.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

from isac_common.params import DOPPLER_STD_ONE_SLOT_HZ
from isac_common.model import range_rate_variance_m2ps2
from isac_tracker.pcrb import position_mse_bound_m2, posterior_crb

from .batch import Job, run_job
from isac_sim.loop import RunRecord
from .plots import plt
from .studies import setting_line
from .sweep import mean_ci95

DOPPLER_STDS_HZ = (0.5, 1.0, 2.0, DOPPLER_STD_ONE_SLOT_HZ, 5.0)
FIGURE_STD_HZ = 2.0  # issue 13's setting: the per-slot panel shows it
# What the study sets per run (refused in --set).
NAME, FIGURE = 'doppler', 'fig6_doppler_rmse.png'
PARAMETERS = ('tracker.measurement', 'tracker.sigma_doppler_hz', 'run.echo_doppler_std_hz', 'run.seed', 'run.slots')
TARGET_RATIO = 1.2  # issue 13: each EKF within 1.2x of its bound
TARGET_REDUCTION = 0.25  # and the Doppler-aided one at least 25 % below ranges alone at 2 Hz


def position_bound_m2(record: RunRecord) -> np.ndarray:
    """The PCRB on the position MSE of each slot of a run, for the measurement model it ran with,
    from the truth's own noise (the run's section), not the filter's assumptions."""
    sc = record.scenario
    truth = sc.run
    pos_var = truth.bob_position_noise_std_m**2 if truth.bob_process_noise else 0.0
    vel_var = truth.bob_velocity_noise_std_mps**2 if truth.bob_process_noise else 0.0
    feedback = np.diag([truth.feedback_position_std_m**2, truth.feedback_velocity_std_mps**2] * 2)
    doppler = sc.tracker.measurement == 'range_doppler' and truth.echo_doppler_std_hz > 0
    bounds = posterior_crb(
        record.uav_xy,
        record.bob_state,
        slot_s=sc.system.slot_s,
        altitude_m=sc.system.altitude_m,
        process_noise=np.diag([pos_var, vel_var, pos_var, vel_var]),
        feedback_cov=feedback,
        tracking_period_slots=sc.tracker.tracking_period_slots,
        range_variance_m2=truth.echo_noise_std_m**2,
        range_rate_variance_m2ps2=range_rate_variance_m2ps2(truth.echo_doppler_std_hz, sc.system.carrier_hz)
        if doppler
        else None,
    )
    return position_mse_bound_m2(bounds)


def study_keep(record: RunRecord) -> dict:
    return {
        'squared_error_m2': record.tracking_error_m**2,
        'bound_m2': position_bound_m2(record),
        'nees': record.nees,
        'secrecy_bps': record.secrecy_bps,
    }


def study_task(job: Job) -> tuple[dict, float]:
    """Worker body (module level, so that Dask workers import it)."""
    return run_job(job, keep=study_keep)


def settings() -> list[tuple]:
    return [('range',)] + [('range_doppler', std) for std in DOPPLER_STDS_HZ]


def build_jobs(
    runs: int, slots: int, seed: int, extra: dict | None = None, scenario_path: str | None = None
) -> list[Job]:
    jobs = []
    for key in settings():
        # Ranges alone see the same world as the 2 Hz setting (the Doppler is drawn, and unused).
        std = key[1] if len(key) > 1 else FIGURE_STD_HZ
        overrides = {'tracker.measurement': key[0], 'run.echo_doppler_std_hz': std, 'tracker.sigma_doppler_hz': std}
        for k in range(runs):
            jobs.append(
                Job(key + (k,), scenario_path, {**(extra or {}), **overrides, 'run.seed': seed + k, 'run.slots': slots})
            )
    return jobs


def _summary(runs_of: list[dict], reference: list[dict] | None) -> dict:
    err = np.array([r['squared_error_m2'] for r in runs_of])
    bound = np.array([r['bound_m2'] for r in runs_of])
    rmse, rbound = math.sqrt(float(np.mean(err))), math.sqrt(float(np.mean(bound)))
    per_run = np.sqrt(np.mean(err, axis=1))
    out = {
        'rmse_m': rmse,
        'bound_m': rbound,
        'ratio_to_bound': rmse / rbound,
        'rmse_m_per_run_ci95': list(mean_ci95(per_run)),
        'ratio_per_slot_max': float(np.max(np.sqrt(np.mean(err, axis=0) / np.mean(bound, axis=0)))),
        'rmse_per_slot_m': np.sqrt(np.mean(err, axis=0)).tolist(),
        'bound_per_slot_m': np.sqrt(np.mean(bound, axis=0)).tolist(),
        'mean_nees': float(np.nanmean([r['nees'] for r in runs_of])),
        'mean_secrecy_bps': float(np.mean([r['secrecy_bps'] for r in runs_of])),
    }
    if reference is not None:
        ref = np.sqrt(np.mean([r['squared_error_m2'] for r in reference], axis=1))
        out['reduction_vs_range'] = 1.0 - rmse / math.sqrt(float(np.mean([r['squared_error_m2'] for r in reference])))
        out['reduction_per_run_ci95'] = list(mean_ci95(1.0 - per_run / ref))  # paired, seed by seed
    return out


def analyse(results: dict, runs: int) -> dict:
    of = {key: [results[key + (k,)] for k in range(runs)] for key in settings()}
    ranges = _summary(of[('range',)], None)
    doppler = {f'{key[1]:g}': _summary(of[key], of[('range',)]) for key in settings()[1:]}
    at_target = doppler[f'{FIGURE_STD_HZ:g}']
    targets = {
        'range_within_1.2x_bound': ranges['ratio_to_bound'] <= TARGET_RATIO,
        'range_doppler_within_1.2x_bound': at_target['ratio_to_bound'] <= TARGET_RATIO,
        'range_doppler_25pct_below_range': at_target['reduction_vs_range'] >= TARGET_REDUCTION,
    }
    return {'range': ranges, 'range_doppler': doppler, 'targets_at_2hz': targets}


def markdown(analysis: dict, meta: dict) -> str:
    r = analysis['range']
    lines = [
        '# Doppler-aided tracking (issue 13, part 2)',
        '',
        setting_line(meta) + " RMSE: of Bob's filtered position over every slot and run; bound: the "
        "posterior Cramer-Rao bound (isac_tracker.pcrb) on each run's own closed-loop geometry, averaged as "
        "the MSE is. The world's Doppler noise and the filter's assumed one are set alike.",
        '',
        '| measurement | Doppler std [Hz] | RMSE [m] (per-run 95 % CI) | bound [m] | RMSE / bound | '
        'worst slot RMSE / bound | RMSE reduction vs range (paired 95 % CI) | mean NEES (4-d) | '
        'mean secrecy [Mbit/s] |',
        '|---|---|---|---|---|---|---|---|---|',
    ]

    def row(label, std, s):
        _, lo, hi = s['rmse_m_per_run_ci95']
        red = (
            ''
            if 'reduction_vs_range' not in s
            else (
                f'{100 * s["reduction_vs_range"]:.1f} % [{100 * s["reduction_per_run_ci95"][1]:.1f}, '
                f'{100 * s["reduction_per_run_ci95"][2]:.1f}]'
            )
        )
        return (
            f'| {label} | {std} | {s["rmse_m"]:.3f} [{lo:.3f}, {hi:.3f}] | {s["bound_m"]:.3f} | '
            f'{s["ratio_to_bound"]:.3f} | {s["ratio_per_slot_max"]:.2f} | {red} | {s["mean_nees"]:.2f} | '
            f'{s["mean_secrecy_bps"] / 1e6:.4f} |'
        )

    lines.append(row('range', '-', r))
    for std, s in analysis['range_doppler'].items():
        lines.append(row('range_doppler', std, s))
    t = analysis['targets_at_2hz']
    lines += [
        '',
        f'Targets at {FIGURE_STD_HZ:g} Hz: range-only within {TARGET_RATIO}x of its bound: '
        f'{"met" if t["range_within_1.2x_bound"] else "**missed**"}; range+Doppler within {TARGET_RATIO}x of '
        f'its own: {"met" if t["range_doppler_within_1.2x_bound"] else "**missed**"}; range+Doppler at least '
        f'{100 * TARGET_REDUCTION:.0f} % below range-only: '
        f'{"met" if t["range_doppler_25pct_below_range"] else "**missed**"}.',
        '',
    ]
    return '\n'.join(lines)


def write_figure(path: pathlib.Path, analysis: dict, slot_s: float) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8), gridspec_kw={'width_ratios': [2, 1]})
    ax = axes[0]
    at = analysis['range_doppler'][f'{FIGURE_STD_HZ:g}']
    for label, s, colour in (
        ('range only', analysis['range'], 'C0'),
        (f'range + Doppler ({FIGURE_STD_HZ:g} Hz)', at, 'C1'),
    ):
        t = np.arange(len(s['rmse_per_slot_m'])) * slot_s
        ax.plot(t, s['rmse_per_slot_m'], color=colour, lw=1.2, label=f'{label}: EKF RMSE')
        ax.plot(t, s['bound_per_slot_m'], color=colour, lw=1.2, ls='--', label=f'{label}: PCRB')
    ax.set(xlabel='time [s]', ylabel="RMSE of Bob's position [m]", title='(a) RMSE per slot and its bound')
    ax = axes[1]
    stds = [float(s) for s in analysis['range_doppler']]
    ax.plot(
        stds, [v['rmse_m'] for v in analysis['range_doppler'].values()], 'o-', color='C1', label='range + Doppler: EKF'
    )
    ax.plot(
        stds,
        [v['bound_m'] for v in analysis['range_doppler'].values()],
        's--',
        color='C1',
        label='range + Doppler: PCRB',
    )
    ax.axhline(analysis['range']['rmse_m'], color='C0', label='range only: EKF')
    ax.axhline(analysis['range']['bound_m'], color='C0', ls='--', label='range only: PCRB')
    ax.set(xlabel='Doppler noise std [Hz]', ylabel='RMSE over the run [m]', title='(b) Against the Doppler noise')
    for a in axes:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
