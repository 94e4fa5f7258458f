"""isac-reproduce --sensing-planner-study: planning that keeps sensing (issue 27, parts 1 and 3).

On the waveform model (the radar at the signal level, radar.model: waveform, the paper's 1 MHz),
for alpha from 0 to 1 and the same seeds in every setting: the paper's planner (planner.sensing:
none) against the tracking-aware one (planner.sensing: bob) at each bound on Bob's position error
in MAX_STDS_M. Per setting: the share of slots whose echo taken as Bob's was his, the longest run
of slots without it (against the tracking period: the goal is that none is longer), the tracking
RMSE, the mean secrecy, and the secrecy's paired difference to the paper's planner with its 95 %
interval over the runs; and the planner's solve time.

Writes sensing_planner_study.md, sensing_planner_study.json and fig11_sensing_planner.png.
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

ALPHAS = (0.0, 0.25, 0.5, 0.75, 1.0)
MAX_STDS_M = (3.0, 2.0)  # planner.max_bob_position_std_m of the tracking-aware settings
# (planner.sensing, planner.max_bob_position_std_m): the paper's planner first, the reference.
MODES: tuple[tuple[str, float | None], ...] = (('none', None),) + tuple(('bob', s) for s in MAX_STDS_M)
PARAMETERS = (
    'radar.model',
    'planner.sensing',
    'planner.max_bob_position_std_m',
    'planner.alpha',
    'run.seed',
    'run.slots',
)
NAME, FIGURE = 'sensing_planner', 'fig11_sensing_planner.png'


def mode_label(mode: tuple[str, float | None]) -> str:
    sensing, std = mode
    return 'paper (none)' if std is None else f'bob, {std:g} m'


def study_keep(record: RunRecord) -> dict:
    return {
        'squared_error_m2': record.tracking_error_m**2,
        'bob_echo_chosen': record.bob_echo_chosen,
        'secrecy_bps': record.secrecy_bps,
        'solve_time_s': record.solve_time_s,
        'uav_xy': record.uav_xy,
        'bob_xy': record.bob_xy,
        'tracking_period_slots': np.array(record.scenario.tracker.tracking_period_slots),
    }


def study_task(job: Job) -> tuple[dict, float]:
    """Worker body (module level, so that Dask workers import it)."""
    return run_job(job, keep=study_keep)


def settings() -> list[tuple]:
    return [(mode, a) for mode in MODES for a in ALPHAS]


def build_jobs(runs: int, slots: int, seed: int, extra: dict | None, scenario_path: str | None) -> list[Job]:
    jobs = []
    for (sensing, std), alpha in settings():
        values = {**(extra or {}), 'radar.model': 'waveform', 'planner.sensing': sensing, 'planner.alpha': alpha}
        if std is not None:
            values['planner.max_bob_position_std_m'] = std
        for k in range(runs):
            jobs.append(
                Job(((sensing, std), alpha, k), scenario_path, {**values, 'run.seed': seed + k, 'run.slots': slots})
            )
    return jobs


def longest_gap_slots(taken: np.ndarray) -> int:
    """The longest run of consecutive slots whose echo taken as Bob's was not his (or none was)."""
    best = current = 0
    for value in taken:
        current = 0 if value == 1.0 else current + 1
        best = max(best, current)
    return best


def analyse(results: dict, runs: int) -> dict:
    table: dict = {}
    paper = MODES[0]
    tracking_period_slots = int(next(iter(results.values()))['tracking_period_slots'])
    for mode, alpha in settings():
        these = [results[(mode, alpha, k)] for k in range(runs)]
        secrecy = np.array([np.mean(r['secrecy_bps']) for r in these]) / 1e6
        reference = np.array([np.mean(results[(paper, alpha, k)]['secrecy_bps']) for k in range(runs)]) / 1e6
        taken = np.array([np.mean(r['bob_echo_chosen'] == 1.0) for r in these])
        gaps = np.array([longest_gap_slots(r['bob_echo_chosen']) for r in these])
        solve_ms = np.concatenate([r['solve_time_s'] for r in these]) * 1e3
        distance = np.concatenate([np.hypot(*(r['uav_xy'] - r['bob_xy']).T) for r in these])
        table.setdefault(mode_label(mode), {})[f'{alpha:g}'] = {
            'bob_echo_taken_fraction': float(np.mean(taken)),
            'bob_echo_taken_per_run_ci95': list(mean_ci95(taken)),
            'longest_gap_slots': int(gaps.max()),
            'runs_within_a_tracking_period': int(np.sum(gaps <= tracking_period_slots)),
            'rmse_m': math.sqrt(float(np.mean([np.nanmean(r['squared_error_m2']) for r in these]))),
            'mean_secrecy_mbps': float(np.mean(secrecy)),
            'mean_secrecy_per_run_ci95': list(mean_ci95(secrecy)),
            'secrecy_minus_paper_mbps_ci95': list(mean_ci95(secrecy - reference)),
            'median_distance_to_bob_m': float(np.median(distance)),
            'solve_time_median_ms': float(np.median(solve_ms)),
            'solve_time_p99_ms': float(np.percentile(solve_ms, 99)),
        }
    return {'tracking_period_slots': tracking_period_slots, 'runs': runs, 'by_mode': table}


def markdown(analysis: dict, meta: dict) -> str:
    period = analysis['tracking_period_slots']
    lines = [
        '# Planning that keeps sensing (issue 27)',
        '',
        setting_line(meta) + " The waveform model (radar.model: waveform) at the paper's 1 MHz. "
        "Bob's echo taken: the slots whose echo taken as Bob's was his (the detection nearest his true "
        f'range, within one range cell). Longest gap: the longest run of slots without it, over all runs '
        f'(the tracking period is {period} slots: Bob feeds back once in each). Secrecy: the mean over the '
        "slots, per run; its difference to the paper's planner paired by seed, 95 % CI over the runs.",
        '',
        "| planner | alpha | Bob's echo taken | longest gap [slots] | runs with no gap over a period | RMSE [m] | "
        "mean secrecy [Mbit/s] | minus the paper's (95 % CI) | median distance to Bob [m] | solve p99 [ms] |",
        '|---|---|---|---|---|---|---|---|---|---|',
    ]
    runs = analysis['runs']
    for label, by_a in analysis['by_mode'].items():
        for a, v in by_a.items():
            d, dlo, dhi = v['secrecy_minus_paper_mbps_ci95']
            lines.append(
                f'| {label} | {a} | {100 * v["bob_echo_taken_fraction"]:.1f} % | {v["longest_gap_slots"]} | '
                f'{v["runs_within_a_tracking_period"]}/{runs} | {v["rmse_m"]:.2f} | {v["mean_secrecy_mbps"]:.3f} | '
                f'{d:+.3f} [{dlo:+.3f}, {dhi:+.3f}] | {v["median_distance_to_bob_m"]:.0f} | '
                f'{v["solve_time_p99_ms"]:.2f} |'
            )
    return '\n'.join(lines) + '\n'


def write_figure(path: pathlib.Path, analysis: dict, slot_s: float) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.8))
    for label, by_a in analysis['by_mode'].items():
        alphas = [float(a) for a in by_a]
        style = dict(marker='o', ls='--' if label.startswith('paper') else '-', label=label)
        axes[0].plot(alphas, [100 * v['bob_echo_taken_fraction'] for v in by_a.values()], **style)
        axes[1].plot(alphas, [v['longest_gap_slots'] for v in by_a.values()], **style)
        axes[2].plot(alphas, [v['mean_secrecy_mbps'] for v in by_a.values()], **style)
    axes[1].axhline(analysis['tracking_period_slots'], color='k', lw=0.8, ls=':', label='tracking period')
    axes[0].set(xlabel='alpha', ylabel="slots with Bob's echo taken [%]", title="(a) Bob's echo taken")
    axes[1].set(xlabel='alpha', ylabel='slots', yscale='symlog', title='(b) Longest run without it, over the runs')
    axes[1].set_ylim(bottom=0.0)
    axes[2].set(xlabel='alpha', ylabel='mean secrecy rate [Mbit/s]', title='(c) Secrecy')
    for a in axes:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
