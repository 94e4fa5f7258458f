"""isac-reproduce --planner-study: the planners beyond the greedy slot against the paper's, on the
same seeds (issue 14).

1. Receding horizon: planner.horizon_slots H in HORIZONS on the paper-default scenario,
   eve_close.yaml and eve_crossing.yaml (Eve walks across Bob's road).
2. Bob's rate at his predicted mean or expected over his Gaussian (planner.objective), H = 1.
3. Eve off her known path by an error drawn per run (run.eve_path_error_std_m = r for r in
   EVE_ERRORS_M): the planner ignoring it (her path as exact), or assuming it
   (planner.eve_position_std_m = r) with her expected or worst-case leakage, H = 1.

Writes planner_study.md and planner_study.json (means with 95 % Student-t intervals over the seeds;
a gain is the paired difference from the paper's planner on the same seed) and fig7_planners.png.
"""

from __future__ import annotations

import json
import pathlib
import time

import numpy as np

from .batch import Job, run_batch, run_job
from isac_sim.loop import RunRecord
from .plots import plt
from .sweep import mean_ci95
from isac_sim.world import default_scenario_path

HORIZONS = (1, 5, 10, 20)
HORIZON_SCENARIOS = ('paper_default', 'eve_close', 'eve_crossing')
OBJECTIVES = ('mean', 'expected')
EVE_ERRORS_M = (0.0, 10.0, 30.0)
EVE_MODELS = ('path', 'expected', 'worst_case')  # 'path': the planner takes her path as exact
SLOT_BUDGET_S = 0.1


def scenario_file(name: str) -> str:
    return str(default_scenario_path().parent / f'{name}.yaml')


def study_keep(record: RunRecord) -> dict:
    """What the study keeps of a run: the per-slot rates and solve times (a few KB)."""
    return {
        'secrecy_bps': record.secrecy_bps,
        'rate_bob_bps': record.rate_bob_bps,
        'rate_eve_bps': record.rate_eve_bps,
        'solve_time_s': record.solve_time_s,
        'tracking_error_m': record.tracking_error_m,
    }


def study_task(job: Job) -> tuple[dict, float]:
    """Worker body (module level, so that Dask workers import it)."""
    return run_job(job, keep=study_keep)


def build_jobs(runs: int, slots: int, seed: int, extra: dict | None = None) -> list[Job]:
    jobs = []

    def add(key, scenario, overrides):
        for k in range(runs):
            jobs.append(
                Job(
                    key + (k,),
                    scenario_file(scenario),
                    {**(extra or {}), **overrides, 'run.seed': seed + k, 'run.slots': slots},
                )
            )

    for scenario in HORIZON_SCENARIOS:
        for horizon in HORIZONS:
            add(('horizon', scenario, horizon), scenario, {'planner.horizon_slots': horizon})
    for objective in OBJECTIVES[1:]:  # 'mean' at H = 1 is the horizon study's paper_default H = 1
        add(('objective', objective), 'paper_default', {'planner.objective': objective})
    for error in EVE_ERRORS_M:
        for model in EVE_MODELS if error > 0 else EVE_MODELS[:1]:
            planner = {} if model == 'path' else {'planner.eve_position_std_m': error, 'planner.eve_model': model}
            add(('eve', error, model), 'paper_default', {'run.eve_path_error_std_m': error, **planner})
    return jobs


def _runs(results: dict, key: tuple, runs: int) -> list[dict]:
    if key[0] == 'objective' and key[1] == 'mean':
        key = ('horizon', 'paper_default', 1)
    return [results[key + (k,)] for k in range(runs)]


def _summary(results: dict, key: tuple, base: tuple, runs: int, period: int) -> dict:
    """Means over the seeds with their intervals, the paired gain over ``base``, the solve times."""
    these, paper = _runs(results, key, runs), _runs(results, base, runs)
    out = {}
    for name in ('secrecy_bps', 'rate_bob_bps', 'rate_eve_bps'):
        per_run = np.array([np.mean(r[name]) for r in these])
        mean, lo, hi = mean_ci95(per_run)
        out[name] = {'mean': mean, 'ci95': [lo, hi], 'per_run': per_run.tolist()}
    gain = np.array([np.mean(a['secrecy_bps']) - np.mean(b['secrecy_bps']) for a, b in zip(these, paper)])
    mean, lo, hi = mean_ci95(gain)
    out['secrecy_gain_bps'] = {'mean': mean, 'ci95': [lo, hi]}
    solve = np.concatenate([r['solve_time_s'] for r in these])
    solve = solve[solve > 0]  # slots before the first feedback plan nothing
    out['solve_time_s'] = {
        'median': float(np.median(solve)),
        'p99': float(np.percentile(solve, 99)),
        'max': float(np.max(solve)),
    }
    # Late in a tracking period Bob's prediction is at its most uncertain: the paired gain by the
    # slot's place in the period (0: the feedback slot).
    phase = np.arange(len(these[0]['secrecy_bps'])) % period
    by_phase = np.array(
        [
            [np.mean((a['secrecy_bps'] - b['secrecy_bps'])[phase == k]) for k in range(period)]
            for a, b in zip(these, paper)
        ]
    )
    out['secrecy_gain_by_phase_bps'] = [
        dict(zip(('mean', 'lo', 'hi'), mean_ci95(by_phase[:, k]))) for k in range(period)
    ]
    return out


def analyse(results: dict, runs: int, period: int) -> dict:
    paper = ('horizon', 'paper_default', 1)
    horizon = {
        scenario: {
            str(h): _summary(results, ('horizon', scenario, h), ('horizon', scenario, 1), runs, period)
            for h in HORIZONS
        }
        for scenario in HORIZON_SCENARIOS
    }
    objective = {o: _summary(results, ('objective', o), paper, runs, period) for o in OBJECTIVES}
    eve = {
        f'{e:g}': {
            m: _summary(results, ('eve', e, m), ('eve', e, 'path'), runs, period)
            for m in (EVE_MODELS if e > 0 else EVE_MODELS[:1])
        }
        for e in EVE_ERRORS_M
    }
    worst_p99 = max(
        [v['solve_time_s']['p99'] for s in horizon.values() for v in s.values()]
        + [v['solve_time_s']['p99'] for v in objective.values()]
        + [v['solve_time_s']['p99'] for e in eve.values() for v in e.values()]
    )
    return {
        'horizon': horizon,
        'objective': objective,
        'eve_error': eve,
        'largest_solve_p99_s': worst_p99,
        'real_time': worst_p99 < SLOT_BUDGET_S,
    }


def _mbps(v: dict) -> str:
    lo, hi = v['ci95']
    interval = '' if np.isnan(lo) else f' [{lo / 1e6:.4f}, {hi / 1e6:.4f}]'
    return f'{v["mean"] / 1e6:.4f}{interval}'


def _kbps(v: dict) -> str:
    lo, hi = v['ci95']
    interval = '' if np.isnan(lo) else f' [{lo / 1e3:+.2f}, {hi / 1e3:+.2f}]'
    return f'{v["mean"] / 1e3:+.2f}{interval}'


def _row(label: list[str], s: dict) -> str:
    t = s['solve_time_s']
    return (
        '| ' + ' | '.join(label) + f' | {_mbps(s["secrecy_bps"])} | {_kbps(s["secrecy_gain_bps"])} | '
        f'{_mbps(s["rate_bob_bps"])} | {_mbps(s["rate_eve_bps"])} | {1e3 * t["median"]:.2f} / {1e3 * t["p99"]:.2f} |'
    )


HEADER = (
    'mean secrecy [Mbit/s] (95 % CI) | gain [kbit/s] (paired, 95 % CI) | R_b [Mbit/s] | R_w [Mbit/s] | '
    'solve median / p99 [ms] |'
)


def markdown(analysis: dict, meta: dict) -> str:
    lines = [
        '# Planner study (issue 14)',
        '',
        f'{meta["runs"]} runs of {meta["slots"]} slots per setting, seeds {meta["seed"]}..{meta["seed"] + meta["runs"] - 1} '
        f'(the same seeds in every setting), on {meta["engine"]}, {meta["wall_time_s"]:.0f} s. A gain is the '
        "paired difference from the reference planner on the same seed. Solve times are this machine's, "
        'per planned slot, pooled over the runs.',
        '',
        "## Receding horizon (reference: H = 1, the paper's greedy planner)",
        '',
        '| scenario | H | ' + HEADER,
        '|---|---|---|---|---|---|---|',
    ]
    for scenario, by_h in analysis['horizon'].items():
        for h, s in by_h.items():
            lines.append(_row([scenario, h], s))
    lines += [
        '',
        "## Bob's rate: at the predicted mean or expected over the prediction (H = 1; reference: mean)",
        '',
        '| objective | ' + HEADER + ' gain by slot of the tracking period, 0 (feedback) .. last [kbit/s] |',
        '|---|---|---|---|---|---|---|---|',
    ]
    for objective, s in analysis['objective'].items():
        lines.append(
            _row([objective], s)
            + ' '
            + ', '.join(f'{v["mean"] / 1e3:+.2f}' for v in s['secrecy_gain_by_phase_bps'])
            + ' |'
        )
    lines += [
        '',
        '## Eve off her known path by an error of std r per axis (H = 1; reference: her path taken as exact)',
        '',
        '| r [m] | Eve model | ' + HEADER,
        '|---|---|---|---|---|---|---|',
    ]
    for error, by_model in analysis['eve_error'].items():
        for model, s in by_model.items():
            lines.append(_row([error, model], s))
    verdict = 'below' if analysis['real_time'] else '**above**'
    lines += [
        '',
        f'Largest p99 solve time of any mode: {1e3 * analysis["largest_solve_p99_s"]:.1f} ms, {verdict} '
        f'the {1e3 * SLOT_BUDGET_S:.0f} ms slot.',
        '',
    ]
    return '\n'.join(lines)


def write_figure(path: pathlib.Path, analysis: dict) -> None:
    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    ax = axes[0, 0]
    for scenario, by_h in analysis['horizon'].items():
        hs = [int(h) for h in by_h]
        gain = np.array([by_h[str(h)]['secrecy_gain_bps']['mean'] for h in hs]) / 1e3
        lo = np.array([by_h[str(h)]['secrecy_gain_bps']['ci95'][0] for h in hs]) / 1e3
        hi = np.array([by_h[str(h)]['secrecy_gain_bps']['ci95'][1] for h in hs]) / 1e3
        ax.errorbar(hs, gain, yerr=np.nan_to_num([gain - lo, hi - gain]), marker='o', capsize=3, label=scenario)
    ax.axhline(0.0, color='k', lw=0.8)
    ax.set(
        xlabel='horizon H [slots]',
        ylabel='secrecy gain over H = 1 [kbit/s]',
        title='(a) Receding horizon: paired gain, 95 % CI',
    )
    ax = axes[0, 1]
    for scenario, by_h in analysis['horizon'].items():
        hs = [int(h) for h in by_h]
        ax.plot(hs, [1e3 * by_h[str(h)]['solve_time_s']['median'] for h in hs], marker='o', label=f'{scenario} median')
        ax.plot(
            hs, [1e3 * by_h[str(h)]['solve_time_s']['p99'] for h in hs], marker='^', ls='--', label=f'{scenario} p99'
        )
    ax.axhline(1e3 * SLOT_BUDGET_S, color='r', lw=1.0, label='slot (100 ms)')
    ax.set(
        xlabel='horizon H [slots]',
        ylabel='solve time per slot [ms]',
        yscale='log',
        title='(b) Solve time of the horizon NLP',
    )
    ax = axes[1, 0]
    errors = list(analysis['eve_error'])
    for model in EVE_MODELS:
        xs = [float(e) for e in errors if model in analysis['eve_error'][e]]
        ys = [
            analysis['eve_error'][e][model]['secrecy_bps']['mean'] / 1e6
            for e in errors
            if model in analysis['eve_error'][e]
        ]
        if model == 'path':
            label = "Eve's path taken as exact"
        else:
            label = f'{model} leakage'
        ax.plot(xs, ys, marker='o', label=label)
    ax.set(
        xlabel="Eve's path error std r [m]", ylabel='realised mean secrecy [Mbit/s]', title='(c) Eve off her known path'
    )
    ax = axes[1, 1]
    phases = analysis['objective']['expected']['secrecy_gain_by_phase_bps']
    mean = np.array([v['mean'] for v in phases]) / 1e3
    lo, hi = np.array([v['lo'] for v in phases]) / 1e3, np.array([v['hi'] for v in phases]) / 1e3
    ax.errorbar(
        np.arange(len(phases)),
        mean,
        yerr=np.nan_to_num([mean - lo, hi - mean]),
        marker='o',
        capsize=3,
        label="objective 'expected' minus 'mean'",
    )
    ax.axhline(0.0, color='k', lw=0.8)
    ax.set(
        xlabel='slot within the tracking period (0: feedback)',
        ylabel='secrecy gain [kbit/s]',
        title="(d) Bob's expected rate against his mean: paired gain, 95 % CI",
    )
    for a in axes.ravel():
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_study(
    out: pathlib.Path, runs: int, slots: int, seed: int, engine, workers: int, period: int, extra: dict | None = None
) -> dict:
    jobs = build_jobs(runs, slots, seed, extra)
    started = time.monotonic()
    results, _ = run_batch(jobs, workers, label='planner study', cache_dir=out / 'runs', engine=engine, task=study_task)
    meta = {
        'runs': runs,
        'slots': slots,
        'seed': seed,
        'engine': engine.describe(),
        'wall_time_s': time.monotonic() - started,
        'runs_total': len(jobs),
    }
    analysis = analyse(results, runs, period)
    (out / 'planner_study.json').write_text(json.dumps({'meta': meta, **analysis}, indent=2))
    (out / 'planner_study.md').write_text(markdown(analysis, meta))
    write_figure(out / 'fig7_planners.png', analysis)
    return analysis
