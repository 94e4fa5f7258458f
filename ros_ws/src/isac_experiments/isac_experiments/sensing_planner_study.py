"""isac-reproduce --sensing-planner-study: planning that keeps sensing (issue 27, parts 1 to 3).

Keeping Bob: on the waveform model (the radar at the signal level, radar.model: waveform, the paper's 1 MHz),
for alpha from 0 to 1 and the same seeds in every setting: the paper's planner (planner.sensing:
none) against the tracking-aware one (planner.sensing: bob) at each bound on Bob's position error
in MAX_STDS_M; and with the Doppler (tracker.measurement: range_doppler), the paper's planner against
the tracking-aware one at 3 m counting the range's information alone (planner.bob_range_rate: 0)
and the range rate's too (1). Per setting: the share of slots whose echo taken as Bob's was his, the longest run
of slots without it (against the tracking period: the goal is that none is longer), the tracking
RMSE, the mean secrecy, and the secrecy's paired difference to the paper's planner with its 95 %
interval over the runs; and the planner's solve time.

Finding Eve: on the paper's scenario, Eve tracked from her echoes with no prior (eve.source: tracked,
no fallback to her path), for ranges alone and with the Doppler, the same seeds in every setting:
her known path (the reference), the paper's planner against her track (planner.sensing: none),
and the search for her (eve, and both with Bob's restriction). Per setting: the runs whose error
on her falls below 10 m for good and the slot it does, her median error over the run's second
half, the share of slots the planner searched, the mean secrecy and its difference to the known
path, paired by seed (95 % CI), and the solve time.

Writes sensing_planner_study.md, sensing_planner_study.json and fig11_sensing_planner.png.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

from isac_sim.loop import RunRecord

from .batch import Job, run_job
from .plots import plt
from .studies import ci_text, setting_line
from .sweep import mean_ci95

ALPHAS = (0.0, 0.25, 0.5, 0.75, 1.0)
MAX_STDS_M = (3.0, 2.0)  # planner.max_bob_position_std_m of the tracking-aware settings
# (planner.sensing, planner.max_bob_position_std_m, tracker.measurement, planner.bob_range_rate):
# for each measurement the paper's planner first, the reference of the others.
Mode = tuple[str, float | None, str, int]
MODES: tuple[Mode, ...] = (
    (('none', None, 'range', 1),)
    + tuple(('bob', s, 'range', 1) for s in MAX_STDS_M)
    + (('none', None, 'range_doppler', 1), ('bob', 3.0, 'range_doppler', 0), ('bob', 3.0, 'range_doppler', 1))
)
PARAMETERS = (
    'radar.model',
    'planner.sensing',
    'planner.max_bob_position_std_m',
    'planner.bob_range_rate',
    'planner.alpha',
    'eve.source',
    'eve.path_fallback',
    'tracker.measurement',
    'run.seed',
    'run.slots',
)
NAME, FIGURE = 'sensing_planner', 'fig11_sensing_planner.png'
# Finding Eve: (tracker.measurement, setting); the known path first, the reference of each.
FIND_EVE = 'find_eve'
EVE_MEASUREMENTS = ('range', 'range_doppler')
EVE_SETTINGS = ('known_path', 'none', 'bob', 'eve', 'both')
EVE_FOUND_M = 10.0  # the bar: her error below 10 m for good


def mode_label(mode: Mode) -> str:
    sensing, std, measurement, range_rate = mode
    if measurement == 'range':
        return 'paper (none)' if std is None else f'bob, {std:g} m'
    if std is None:
        return '+Doppler: paper (none)'
    return f'+Doppler: bob, {std:g} m, ' + ('with the range rate' if range_rate else "the range's alone")


def reference_of(mode: Mode) -> Mode:
    """The paper's planner with the same measurement: what a mode is paired with."""
    return next(m for m in MODES if m[0] == 'none' and m[2] == mode[2])


def study_keep(record: RunRecord) -> dict:
    return {
        'squared_error_m2': record.tracking_error_m**2,
        'bob_echo_chosen': record.bob_echo_chosen,
        'secrecy_bps': record.secrecy_bps,
        'solve_time_s': record.solve_time_s,
        'uav_xy': record.uav_xy,
        'bob_xy': record.bob_xy,
        'tracking_period_slots': np.array(record.scenario.tracker.tracking_period_slots),
        'eve_error_m': np.hypot(*(record.eve_estimate_xy - record.eve_xy).T),
        'eve_searching': record.eve_searching,
    }


def study_task(job: Job) -> tuple[dict, float]:
    """Worker body (module level, so that Dask workers import it)."""
    return run_job(job, keep=study_keep)


def keep_bob_settings() -> list[tuple]:
    return [(mode, a) for mode in MODES for a in ALPHAS]


def find_eve_settings() -> list[tuple]:
    return [(FIND_EVE, m, setting) for m in EVE_MEASUREMENTS for setting in EVE_SETTINGS]


def settings() -> list[tuple]:
    return keep_bob_settings() + find_eve_settings()


def build_jobs(runs: int, slots: int, seed: int, extra: dict | None, scenario_path: str | None) -> list[Job]:
    jobs = []
    for mode, alpha in keep_bob_settings():
        sensing, std, measurement, range_rate = mode
        values = {
            **(extra or {}),
            'radar.model': 'waveform',
            'planner.sensing': sensing,
            'planner.alpha': alpha,
            'tracker.measurement': measurement,
            'planner.bob_range_rate': range_rate,
        }
        if std is not None:
            values['planner.max_bob_position_std_m'] = std
        for k in range(runs):
            jobs.append(Job((mode, alpha, k), scenario_path, {**values, 'run.seed': seed + k, 'run.slots': slots}))
    for key in find_eve_settings():
        _, measurement, setting = key
        values = {**(extra or {}), 'tracker.measurement': measurement}
        if setting != 'known_path':
            values.update({'eve.source': 'tracked', 'eve.path_fallback': 0, 'planner.sensing': setting})
        for k in range(runs):
            jobs.append(Job(key + (k,), scenario_path, {**values, 'run.seed': seed + k, 'run.slots': slots}))
    return jobs


def longest_gap_slots(taken: np.ndarray) -> int:
    """The longest run of consecutive slots whose echo taken as Bob's was not his (or none was)."""
    best = current = 0
    for value in taken:
        current = 0 if value == 1.0 else current + 1
        best = max(best, current)
    return best


def found_from_slot(error: np.ndarray, level: float = EVE_FOUND_M) -> float:
    """The first slot from which her error stays below ``level`` to the end of the run (NaN: never)."""
    above = np.flatnonzero(~(error < level))
    if not len(above):
        return 0.0
    return float(above[-1] + 1) if above[-1] + 1 < len(error) else math.nan


def analyse_find_eve(results: dict, runs: int) -> dict:
    table: dict = {}
    for key in find_eve_settings():
        _, measurement, setting = key
        these = [results[key + (k,)] for k in range(runs)]
        known = [results[(FIND_EVE, measurement, 'known_path', k)] for k in range(runs)]
        untracked = [results[(FIND_EVE, measurement, 'none', k)] for k in range(runs)]
        secrecy = np.array([np.mean(r['secrecy_bps']) for r in these]) / 1e3
        known_secrecy = np.array([np.mean(r['secrecy_bps']) for r in known]) / 1e3
        none_secrecy = np.array([np.mean(r['secrecy_bps']) for r in untracked]) / 1e3
        solve_ms = np.concatenate([r['solve_time_s'] for r in these]) * 1e3
        entry = {
            'mean_secrecy_kbps': float(np.mean(secrecy)),
            'secrecy_minus_known_path_kbps_ci95': list(mean_ci95(secrecy - known_secrecy)),
            'secrecy_minus_none_kbps_ci95': list(mean_ci95(secrecy - none_secrecy)),
            'solve_time_median_ms': float(np.median(solve_ms)),
            'solve_time_p99_ms': float(np.percentile(solve_ms, 99)),
        }
        if setting != 'known_path':
            found = np.array([found_from_slot(r['eve_error_m']) for r in these])
            half = len(these[0]['eve_error_m']) // 2
            entry.update(
                runs_found=int(np.sum(np.isfinite(found))),
                found_from_slot_median=float(np.nanmedian(found)) if np.any(np.isfinite(found)) else math.nan,
                eve_error_second_half_median_m=float(np.median([np.median(r['eve_error_m'][half:]) for r in these])),
                searching_fraction=float(np.mean([np.mean(r['eve_searching']) for r in these])),
                eve_error_median_per_slot_m=np.median([r['eve_error_m'] for r in these], axis=0).tolist(),
            )
        table.setdefault(measurement, {})[setting] = entry
    return table


def analyse(results: dict, runs: int) -> dict:
    table: dict = {}
    tracking_period_slots = int(next(iter(results.values()))['tracking_period_slots'])
    for mode, alpha in keep_bob_settings():
        these = [results[(mode, alpha, k)] for k in range(runs)]
        secrecy = np.array([np.mean(r['secrecy_bps']) for r in these]) / 1e6
        reference = (
            np.array([np.mean(results[(reference_of(mode), alpha, k)]['secrecy_bps']) for k in range(runs)]) / 1e6
        )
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
        if mode[2] == 'range_doppler' and mode[0] != 'none' and mode[3] == 1:
            # What counting the range rate gives: against the range's alone, at the same bound.
            alone = (mode[0], mode[1], mode[2], 0)
            without = np.array([np.mean(results[(alone, alpha, k)]['secrecy_bps']) for k in range(runs)]) / 1e6
            table[mode_label(mode)][f'{alpha:g}']['secrecy_minus_range_alone_mbps_ci95'] = list(
                mean_ci95(secrecy - without)
            )
    return {
        'tracking_period_slots': tracking_period_slots,
        'runs': runs,
        'by_mode': table,
        'find_eve': analyse_find_eve(results, runs),
    }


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
    counted = [(label, a, v) for label, by_a in analysis['by_mode'].items() for a, v in by_a.items()]
    counted = [
        (label, a, v['secrecy_minus_range_alone_mbps_ci95'])
        for label, a, v in counted
        if 'secrecy_minus_range_alone_mbps_ci95' in v
    ]
    if counted:
        lines += [
            '',
            '## Counting the range rate',
            '',
            "With the Doppler: the secrecy of the tracking-aware planner counting the range rate's information "
            "(planner.bob_range_rate: 1) minus that of the same planner counting the range's alone (0), paired by "
            'seed, 95 % CI over the runs.',
            '',
            '| planner | alpha | secrecy difference [Mbit/s] (95 % CI) |',
            '|---|---|---|',
        ]
        for label, a, ci in counted:
            lines.append(f'| {label} | {a} | {ci_text(ci, 4)} |')
    lines += [
        '',
        '## Finding Eve',
        '',
        "The paper's scenario, Eve tracked from her echoes with no prior and no fallback to her path. Found: "
        f'her error below {EVE_FOUND_M:g} m from a slot on to the end of the run (the median of that slot over '
        'the runs that found her). Searching: the share of slots the planner searched for her. Secrecy: the '
        'mean over the slots, per run; its differences paired by seed, 95 % CI over the runs.',
        '',
        '| measurement | planner | found (runs) | found from slot | her error, 2nd half [m] | searching | '
        'mean secrecy [kbit/s] | minus her known path (95 % CI) | minus none (95 % CI) | solve p99 [ms] |',
        '|---|---|---|---|---|---|---|---|---|---|',
    ]
    for measurement, by_setting in analysis['find_eve'].items():
        for setting, v in by_setting.items():
            d, dlo, dhi = v['secrecy_minus_known_path_kbps_ci95']
            e, elo, ehi = v['secrecy_minus_none_kbps_ci95']
            tracked = setting != 'known_path'
            lines.append(
                f'| {measurement} | {"her known path" if not tracked else setting} | '
                + (
                    f'{v["runs_found"]}/{runs} | {v["found_from_slot_median"]:.0f} | '
                    f'{v["eve_error_second_half_median_m"]:.1f} | {100 * v["searching_fraction"]:.0f} % | '
                    if tracked
                    else '- | - | - | - | '
                )
                + f'{v["mean_secrecy_kbps"]:.1f} | {d:+.1f} [{dlo:+.1f}, {dhi:+.1f}] | '
                + (f'{e:+.1f} [{elo:+.1f}, {ehi:+.1f}]' if setting not in ('known_path', 'none') else '-')
                + f' | {v["solve_time_p99_ms"]:.2f} |'
            )
    return '\n'.join(lines) + '\n'


def write_figure(path: pathlib.Path, analysis: dict, slot_s: float) -> None:
    fig, grid = plt.subplots(2, 3, figsize=(16, 9.6))
    axes = grid[0]
    for label, by_a in analysis['by_mode'].items():
        alphas = [float(a) for a in by_a]
        style = dict(marker='o', ls='--' if 'paper' in label else '-', label=label)
        axes[0].plot(alphas, [100 * v['bob_echo_taken_fraction'] for v in by_a.values()], **style)
        axes[1].plot(alphas, [v['longest_gap_slots'] for v in by_a.values()], **style)
        axes[2].plot(alphas, [v['mean_secrecy_mbps'] for v in by_a.values()], **style)
    axes[1].axhline(analysis['tracking_period_slots'], color='k', lw=0.8, ls=':', label='tracking period')
    axes[0].set(xlabel='alpha', ylabel="slots with Bob's echo taken [%]", title="(a) Bob's echo taken")
    axes[1].set(xlabel='alpha', ylabel='slots', yscale='symlog', title='(b) Longest run without it, over the runs')
    axes[1].set_ylim(bottom=0.0)
    axes[2].set(xlabel='alpha', ylabel='mean secrecy rate [Mbit/s]', title='(c) Secrecy')
    # Finding Eve: her median error over the slots, per measurement; and the secrecy against her known path.
    for ax, measurement in zip(grid[1][:2], EVE_MEASUREMENTS):
        for setting, v in analysis['find_eve'][measurement].items():
            if setting == 'known_path':
                continue
            error = np.asarray(v['eve_error_median_per_slot_m'])
            ax.plot(np.arange(len(error)) * slot_s, error, label=f'{setting} ({v["runs_found"]} found)')
        ax.axhline(EVE_FOUND_M, color='k', lw=0.8, ls=':', label=f'{EVE_FOUND_M:g} m')
        ax.set(xlabel='t [s]', ylabel="Eve's error, median over the runs [m]", yscale='log')
        ax.set_title(f'({"de"[EVE_MEASUREMENTS.index(measurement)]}) Finding Eve, {measurement.replace("_", " + ")}')
    ax = grid[1][2]
    labels, centres, errors = [], [], []
    for measurement in EVE_MEASUREMENTS:
        for setting, v in analysis['find_eve'][measurement].items():
            if setting == 'known_path':
                continue
            d, lo, hi = v['secrecy_minus_known_path_kbps_ci95']
            labels.append(f'{measurement.replace("range_doppler", "+Doppler")}\n{setting}')
            centres.append(d)
            errors.append((d - lo, hi - d))
    ax.errorbar(range(len(centres)), centres, yerr=np.array(errors).T, fmt='o', capsize=4)
    ax.axhline(0.0, color='k', lw=0.8)
    ax.set_xticks(range(len(labels)), labels, fontsize=8)
    ax.set(ylabel='secrecy minus her known path [kbit/s]', title='(f) What not knowing her costs (95 % CI)')
    for a in list(axes) + list(grid[1]):
        a.grid(True, alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
