"""isac-reproduce --eve-study: Eve tracked from her echoes against her known path (issue 13, part 4).

On the same seeds, for each measurement model (ranges alone; range and Doppler): the paper's
planner with Eve's known path, and with Eve tracked from her echoes (``eve.source: tracked``, no
fallback to the path: the planner has only the track), without and with a prior region for her start
(PRIOR_STD_M around her true start, and around a point one std off it on each axis: what a rough
earlier sighting would give). Each run keeps
Eve's position error per slot, whether the track was usable, and the secrecy rate.

Writes eve_study.md, eve_study.json and fig9_eve_tracking.png.
"""

from __future__ import annotations

import pathlib

import numpy as np

from .batch import Job, run_job
from isac_sim.loop import RunRecord
from .plots import plt
from .studies import setting_line
from .sweep import mean_ci95
from isac_sim.world import load_scenario

MEASUREMENTS = ('range', 'range_doppler')
PRIOR_STD_M = 30.0
# 'prior_off': the region's centre off her true start by one std along each axis (42 m).
PRIOR_OFFSET_M = np.array([PRIOR_STD_M, -PRIOR_STD_M])
CONVERGED_M = 10.0  # issue 13: slots until Eve's error is below 10 m
PARAMETERS = (
    'eve.source',
    'eve.path_fallback',
    'eve.prior_x_m',
    'eve.prior_y_m',
    'eve.prior_std_m',
    'tracker.measurement',
    'run.seed',
    'run.slots',
)
NAME, FIGURE = 'eve', 'fig9_eve_tracking.png'


def study_keep(record: RunRecord) -> dict:
    return {
        'eve_error_m': np.hypot(*(record.eve_estimate_xy - record.eve_xy).T),
        'eve_track_usable': record.eve_track_usable,
        'secrecy_bps': record.secrecy_bps,
    }


def study_task(job: Job) -> tuple[dict, float]:
    """Worker body (module level, so that Dask workers import it)."""
    return run_job(job, keep=study_keep)


def settings() -> list[tuple]:
    """Per measurement model (which changes Bob's track too): the known path, then the track
    without and with a prior."""
    return [
        key
        for m in MEASUREMENTS
        for key in (('known_path', m), ('tracked', m, 'none'), ('tracked', m, 'prior'), ('tracked', m, 'prior_off'))
    ]


def build_jobs(runs: int, slots: int, seed: int, extra: dict | None, scenario_path: str | None) -> list[Job]:
    start = load_scenario(scenario_path, extra).eve_start_xy
    jobs = []
    for key in settings():
        overrides = {'tracker.measurement': key[1]}
        if key[0] == 'tracked':
            overrides.update({'eve.source': 'tracked', 'eve.path_fallback': 0})
            if key[2] != 'none':
                centre = start + (PRIOR_OFFSET_M if key[2] == 'prior_off' else 0.0)
                overrides.update(
                    {
                        'eve.prior_x_m': float(centre[0]),
                        'eve.prior_y_m': float(centre[1]),
                        'eve.prior_std_m': PRIOR_STD_M,
                    }
                )
        jobs += [
            Job(key + (k,), scenario_path, {**(extra or {}), **overrides, 'run.seed': seed + k, 'run.slots': slots})
            for k in range(runs)
        ]
    return jobs


def _first_below(error: np.ndarray, level: float) -> float:
    below = np.flatnonzero(error < level)
    return float(below[0]) if len(below) else np.nan


def _stays_below(error: np.ndarray, level: float) -> float:
    """The first slot from which the error stays below ``level`` to the end of the run."""
    above = np.flatnonzero(~(error < level))
    if not len(above):
        return 0.0
    return float(above[-1] + 1) if above[-1] + 1 < len(error) else np.nan


def analyse(results: dict, runs: int) -> dict:
    out = {
        'known_path': {
            m: {'mean_secrecy_bps': float(np.mean([results[('known_path', m, k)]['secrecy_bps'] for k in range(runs)]))}
            for m in MEASUREMENTS
        }
    }
    for key in settings():
        if key[0] != 'tracked':
            continue
        these = [results[key + (k,)] for k in range(runs)]
        known = [results[('known_path', key[1], k)] for k in range(runs)]  # the same Bob tracker
        error = np.array([r['eve_error_m'] for r in these])
        gain = np.array([np.mean(a['secrecy_bps']) - np.mean(b['secrecy_bps']) for a, b in zip(these, known)])
        first = np.array([_first_below(e, CONVERGED_M) for e in error])
        stays = np.array([_stays_below(e, CONVERGED_M) for e in error])
        out['/'.join(key[1:])] = {
            'rmse_per_slot_m': np.sqrt(np.mean(error**2, axis=0)).tolist(),
            'median_error_per_slot_m': np.median(error, axis=0).tolist(),
            'rmse_last_half_m': float(np.sqrt(np.mean(error[:, error.shape[1] // 2 :] ** 2))),
            'median_error_last_half_m': float(np.median(error[:, error.shape[1] // 2 :])),
            'slots_to_below_10m_median': float(np.nanmedian(first)) if np.any(np.isfinite(first)) else None,
            'runs_below_10m': int(np.sum(np.isfinite(first))),
            'slots_to_stay_below_10m_median': float(np.nanmedian(stays)) if np.any(np.isfinite(stays)) else None,
            'runs_staying_below_10m': int(np.sum(np.isfinite(stays))),
            'usable_fraction': float(np.nanmean([r['eve_track_usable'] for r in these])),
            'usable_with_error_over_10m_fraction': float(
                np.mean([np.mean((r['eve_track_usable'] == 1) & (r['eve_error_m'] >= CONVERGED_M)) for r in these])
            ),
            'mean_secrecy_bps': float(np.mean([r['secrecy_bps'] for r in these])),
            'secrecy_vs_known_bps': dict(zip(('mean', 'lo', 'hi'), mean_ci95(gain))),
        }
    return out


def markdown(analysis: dict, meta: dict) -> str:
    lines = [
        '# Eve tracked from her echoes (issue 13, part 4)',
        '',
        setting_line(meta) + " Tracked: the planner has Eve's track only (no "
        f'fallback to her path). Prior: a region of std {PRIOR_STD_M:g} m around her true start; prior_off: '
        f'around a point {PRIOR_STD_M:g} m off it on each axis. Error: '
        "of Eve's filtered position; 'below 10 m': the first slot with an error under 10 m, and the first "
        'from which it stays there (median over the runs that get there; how many do). Usable: slots whose '
        'track the planner took; of them, the share where it was 10 m or more off (confidently wrong). '
        "Secrecy against the known-path run of the same seed and the same measurement model (Bob's track "
        'changes with it too); with her known path the mean secrecy is '
        + ', '.join(f'{v["mean_secrecy_bps"] / 1e6:.4f} Mbit/s ({m})' for m, v in analysis['known_path'].items())
        + '.',
        '',
        '| measurement / prior | RMSE, last half [m] | median error, last half [m] | slots to < 10 m (runs) | '
        'slots to stay < 10 m (runs) | usable | usable and >= 10 m off | mean secrecy [Mbit/s] | '
        'secrecy vs known path [kbit/s] (paired 95 % CI) |',
        '|---|---|---|---|---|---|---|---|---|',
    ]

    def slots(v, key, runs_key):
        return f'{v[key]:.0f} ({v[runs_key]}/{meta["runs"]})' if v[key] is not None else f'- (0/{meta["runs"]})'

    for name, v in analysis.items():
        if name == 'known_path':
            continue
        g = v['secrecy_vs_known_bps']
        lines.append(
            f'| {name} | {v["rmse_last_half_m"]:.1f} | {v["median_error_last_half_m"]:.1f} | '
            f'{slots(v, "slots_to_below_10m_median", "runs_below_10m")} | '
            f'{slots(v, "slots_to_stay_below_10m_median", "runs_staying_below_10m")} | '
            f'{100 * v["usable_fraction"]:.0f} % | {100 * v["usable_with_error_over_10m_fraction"]:.0f} % | '
            f'{v["mean_secrecy_bps"] / 1e6:.4f} | {g["mean"] / 1e3:+.1f} [{g["lo"] / 1e3:+.1f}, '
            f'{g["hi"] / 1e3:+.1f}] |'
        )
    return '\n'.join(lines) + '\n'


def write_figure(path: pathlib.Path, analysis: dict, slot_s: float) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8), gridspec_kw={'width_ratios': [2, 1]})
    names = [n for n in analysis if n != 'known_path']
    for name in names:
        v = analysis[name]
        t = np.arange(len(v['median_error_per_slot_m'])) * slot_s
        (line,) = axes[0].plot(t, v['median_error_per_slot_m'], lw=1.3, label=f'{name}: median')
        axes[0].plot(t, v['rmse_per_slot_m'], lw=0.8, ls='--', color=line.get_color(), label=f'{name}: RMSE')
    axes[0].axhline(CONVERGED_M, color='k', lw=0.8, ls=':')
    axes[0].set(
        xlabel='time [s]', ylabel="Eve's position error [m]", yscale='log', title="(a) Eve's track: error over the runs"
    )
    gains = [analysis[n]['secrecy_vs_known_bps'] for n in names]
    mean = np.array([g['mean'] for g in gains]) / 1e3
    err = np.nan_to_num(
        [mean - np.array([g['lo'] for g in gains]) / 1e3, np.array([g['hi'] for g in gains]) / 1e3 - mean]
    )
    axes[1].barh(range(len(names)), mean, xerr=err, capsize=3, color='C1')
    axes[1].set(
        yticks=range(len(names)),
        yticklabels=names,
        xlabel='secrecy against the known path [kbit/s]',
        title='(b) What tracking her costs (paired, 95 % CI)',
    )
    axes[1].axvline(0.0, color='k', lw=0.8)
    for a in axes:
        a.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
