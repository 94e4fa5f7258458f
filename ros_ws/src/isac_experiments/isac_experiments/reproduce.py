"""isac-reproduce: the paper's Section V results (Figs. 2-5) from batch Monte-Carlo runs.

    isac-reproduce --out DIR [--quick] [--runs R] [--slots N] [--workers W | --scheduler tcp://HOST:8786]
                   [--scenario FILE] [--seed S] [--set SECTION.NAME=VALUE ...] [--planner-study | --doppler-study | --association-study |
                   --eve-study | --sensing-study | --sensing-planner-study | --jammer-study]

Writes into DIR: fig2a_rate_bob_cdf.png, fig2b_secrecy_cdf.png, fig3_noise_ratio_cdf.png,
fig4_rmse.png, fig5_trajectories.png, the CSV behind each (fig2_rates_by_alpha.csv,
fig3_secrecy_by_noise_ratio.csv, fig4_rmse.csv, fig5_trajectories.csv), results.json (the figures' numbers and
the paper's claims checked against them) and results.md (the same as tables).

With --doppler-study it runs the Doppler-aided tracking study instead (isac_experiments.doppler_study:
the EKF with ranges alone and with range and Doppler, each against its posterior Cramer-Rao bound):
doppler_study.md, doppler_study.json and fig6_doppler_rmse.png.

With --association-study, the data association study (isac_experiments.association_study: the nearest
echo against PDA among clutter): association_study.md, association_study.json and
fig8_association.png.

With --eve-study, Eve tracked from her echoes against her known path (isac_experiments.eve_study):
eve_study.md, eve_study.json and fig9_eve_tracking.png.

With --sensing-study, the radar at the signal level (isac_experiments.sensing_study: the OFDM front
end against its Cramer-Rao bounds and its detection curve, then the closed loop with the paper's
measurement model against the waveform model at 1 and 20 MHz over alpha): sensing_study.md,
sensing_study.json and fig10_sensing.png.

With --sensing-planner-study, planning that keeps sensing and finds Eve (isac_experiments.sensing_planner_study:
the paper's planner against planner.sensing: bob on the waveform model over alpha, Bob's echo taken,
its longest gap, RMSE and the paired secrecy difference): sensing_planner_study.md,
sensing_planner_study.json and fig11_sensing_planner.png.

With --jammer-study, a friendly jammer UAV beside the ISAC UAV (isac_experiments.jammer_study: both
UAVs and the jammer's power planned together against the ISAC UAV alone, over the jammer's power
and alpha, Eve's path known and Eve tracked): jammer_study.md, jammer_study.json and fig12_jammer.png.

With --planner-study it runs the planner study instead (isac_experiments.planner_study: receding horizon,
expected rate, Eve's position error against the paper's planner): planner_study.md,
planner_study.json and fig7_planners.png.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import pathlib
import sys
import time

import numpy as np

from isac_common.params import ParameterError

from . import (
    association_study,
    doppler_study,
    eve_study,
    jammer_study,
    planner_study,
    sensing_planner_study,
    sensing_study,
    studies,
)
from .batch import Job, report_stop, run_batch
from .engine import Engine, EngineError
from isac_sim.world import default_scenario_path, load_scenario, parse_overrides

ALPHAS = (0.0, 0.2, 0.5, 0.8, 1.0)
NOISE_RATIOS = (1.0, 2.0, 3.0, 5.0, 10.0)
TRAJECTORY_ALPHAS = (0.2, 0.5, 1.0)
# Ratios sigma^2 / sigma_e^2 tried, in order, to find the first at which secrecy stays zero all run.
ZERO_SEARCH_RATIOS = (10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0)
DEFAULTS = {'runs': 20, 'slots': 300}
QUICK = {'runs': 3, 'slots': 100}


def noise_eve_dbm_for(ratio: float, noise_bob_dbm: float) -> float:
    """sigma_e^2 in dBm that gives sigma^2 / sigma_e^2 = ratio (linear)."""
    return noise_bob_dbm - 10.0 * math.log10(ratio)


# The filter's assumed process noise against the truth's (model mismatch, results.md): the
# tracker's sigmas set to these multiples of the scenario's true ones (1: the alpha = 0.5 set).
FILTER_NOISE_FACTORS = (0.5, 1.0, 2.0)

# What the figures set per run: --set may not change them.
FIGURE_PARAMETERS = ('planner.alpha', 'run.seed', 'run.slots', 'system.noise_eve_dbm')


def build_jobs(
    scenario_path: str,
    runs: int,
    slots: int,
    seed: int,
    noise_bob_dbm: float,
    extra: dict | None = None,
    true_noise: tuple[float, float] | None = (1.0, 0.5),
) -> list[Job]:
    """Every run of the figures; ``extra`` (from --set) goes into every run's overrides.
    ``true_noise``: the scenario's true (position, velocity) noise std, which the mismatch runs'
    filters assume scaled by FILTER_NOISE_FACTORS (None: a truth without noise, no mismatch runs)."""
    jobs = []
    for alpha in ALPHAS:
        for k in range(runs):
            jobs.append(
                Job(
                    ('alpha', alpha, k),
                    scenario_path,
                    {'planner.alpha': alpha, 'run.seed': seed + k, 'run.slots': slots},
                )
            )
    for ratio in NOISE_RATIOS[1:]:  # ratio 1 is the alpha = 0.5 set above (equal noise powers)
        for k in range(runs):
            jobs.append(
                Job(
                    ('ratio', ratio, k),
                    scenario_path,
                    {
                        'planner.alpha': 0.5,
                        'run.seed': seed + k,
                        'run.slots': slots,
                        'system.noise_eve_dbm': noise_eve_dbm_for(ratio, noise_bob_dbm),
                    },
                )
            )
    for factor in FILTER_NOISE_FACTORS if true_noise else ():
        pos, vel = true_noise
        if factor == 1.0:
            continue  # the alpha = 0.5 set: the filter assumes the true noise
        for k in range(runs):
            jobs.append(
                Job(
                    ('mismatch', factor, k),
                    scenario_path,
                    {
                        'planner.alpha': 0.5,
                        'run.seed': seed + k,
                        'run.slots': slots,
                        'tracker.sigma_x_m': factor * pos,
                        'tracker.sigma_y_m': factor * pos,
                        'tracker.sigma_vx_mps': factor * vel,
                        'tracker.sigma_vy_mps': factor * vel,
                    },
                )
            )
    for ratio in ZERO_SEARCH_RATIOS:
        jobs.append(
            Job(
                ('zero', ratio, 0),
                scenario_path,
                {
                    'planner.alpha': 0.5,
                    'run.seed': seed,
                    'run.slots': slots,
                    'system.noise_eve_dbm': noise_eve_dbm_for(ratio, noise_bob_dbm),
                },
            )
        )
    return [Job(job.key, job.scenario_path, {**(extra or {}), **job.overrides}) for job in jobs]


def _pooled(results, kind, value, field, runs):
    return np.concatenate([results[(kind, value, k)][field] for k in range(runs)])


def _cdf(values):
    x = np.sort(values)
    return x, np.arange(1, len(x) + 1) / len(x)


def _write_csv(path: pathlib.Path, header: list[str], rows) -> None:
    with open(path, 'w', newline='') as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


def analyse(results: dict, runs: int, slots: int, period: int) -> dict:
    """The numbers behind the figures and the paper's six claims, each with what was measured."""
    per_alpha = {}
    for a in ALPHAS:
        rb = _pooled(results, 'alpha', a, 'rate_bob_bps', runs) / 1e6
        rw = _pooled(results, 'alpha', a, 'rate_eve_bps', runs) / 1e6
        rs = _pooled(results, 'alpha', a, 'secrecy_bps', runs) / 1e6
        d_bob = np.concatenate(
            [
                np.hypot(*(results[('alpha', a, k)]['uav_xy'] - results[('alpha', a, k)]['bob_xy']).T)
                for k in range(runs)
            ]
        )
        d_eve = np.concatenate(
            [
                np.hypot(*(results[('alpha', a, k)]['uav_xy'] - results[('alpha', a, k)]['eve_xy']).T)
                for k in range(runs)
            ]
        )
        per_alpha[a] = {
            'median_rate_bob_mbps': float(np.median(rb)),
            'median_rate_eve_mbps': float(np.median(rw)),
            'mean_secrecy_mbps': float(np.mean(rs)),
            'median_secrecy_mbps': float(np.median(rs)),
            'fraction_positive_secrecy': float(np.mean(rs > 0)),
            'mean_uav_bob_distance_m': float(np.mean(d_bob)),
            'median_uav_bob_distance_m': float(np.median(d_bob)),
            'mean_uav_eve_distance_m': float(np.mean(d_eve)),
        }
    per_ratio = {}
    for r in NOISE_RATIOS:
        key = ('alpha', 0.5) if r == 1.0 else ('ratio', r)
        rs = _pooled(results, key[0], key[1], 'secrecy_bps', runs) / 1e6
        per_ratio[r] = {'mean_secrecy_mbps': float(np.mean(rs)), 'fraction_positive_secrecy': float(np.mean(rs > 0))}
    zero = {r: float(np.max(results[('zero', r, 0)]['secrecy_bps'])) for r in ZERO_SEARCH_RATIOS}
    mismatch = {}
    for factor in FILTER_NOISE_FACTORS if ('mismatch', FILTER_NOISE_FACTORS[0], 0) in results else ():
        key = ('alpha', 0.5) if factor == 1.0 else ('mismatch', factor)
        err = _pooled(results, key[0], key[1], 'tracking_error_m', runs)
        nees = _pooled(results, key[0], key[1], 'nees', runs)
        mismatch[f'{factor:g}'] = {
            'tracking_rmse_m': float(np.sqrt(np.nanmean(err**2))),
            'mean_nees': float(np.nanmean(nees)),
            'median_nees': float(np.nanmedian(nees)),
            'mean_secrecy_mbps': float(np.mean(_pooled(results, key[0], key[1], 'secrecy_bps', runs)) / 1e6),
        }
    # The planner's global check (planner.certificate_max_boxes > 0): the largest gap between a
    # flown point and the bound on (17), over every slot of every run.
    gaps = np.concatenate([arrays['optimality_gap_bps'] for arrays in results.values()])
    largest_gap = float(np.nanmax(gaps)) if np.any(np.isfinite(gaps)) else None
    first_zero = next((r for r in ZERO_SEARCH_RATIOS if zero[r] == 0.0), None)
    errors = np.stack([results[('alpha', 0.5, k)]['tracking_error_m'] for k in range(runs)])
    rmse = np.sqrt(np.nanmean(errors**2, axis=0))
    starts = [s for s in range(0, slots, period) if s + period <= slots]
    # Strictly the lowest slot of its own period: a per-period minimum over few runs is at the mercy
    # of Monte-Carlo noise, so the claim is judged on the period-folded RMSE (every period and run
    # pooled by position in the period) and on each period start lying below its period's mean.
    lowest_at_start = [bool(np.argmin(rmse[s : s + period]) == 0) for s in starts]
    folded = np.sqrt(np.nanmean(np.stack([errors[:, s : s + period] for s in starts]) ** 2, axis=(0, 1)))
    below_period_mean = [bool(rmse[s] < np.mean(rmse[s : s + period])) for s in starts]
    a = per_alpha
    ratios = [per_ratio[r]['mean_secrecy_mbps'] for r in NOISE_RATIOS]
    claims = [
        {
            'claim': "1. Bob's rate rises with alpha: median R_b at alpha 0 < 0.5 < 1",
            'holds': a[0.0]['median_rate_bob_mbps'] < a[0.5]['median_rate_bob_mbps'] < a[1.0]['median_rate_bob_mbps'],
            'measured': {f'alpha {k:g}': round(a[k]['median_rate_bob_mbps'], 3) for k in (0.0, 0.5, 1.0)},
        },
        {
            'claim': '2. alpha 0 leaks least (lowest median R_w); alpha 1 gives the highest median R_b',
            'holds': (
                min(ALPHAS, key=lambda k: a[k]['median_rate_eve_mbps']) == 0.0
                and max(ALPHAS, key=lambda k: a[k]['median_rate_bob_mbps']) == 1.0
            ),
            'measured': {
                f'alpha {k:g}': [round(a[k]['median_rate_eve_mbps'], 3), round(a[k]['median_rate_bob_mbps'], 3)]
                for k in ALPHAS
            },
        },
        {
            'claim': '3. alpha 0.5 has a higher mean secrecy rate than alpha 0 and alpha 1',
            'holds': a[0.5]['mean_secrecy_mbps'] > max(a[0.0]['mean_secrecy_mbps'], a[1.0]['mean_secrecy_mbps']),
            'measured': {f'alpha {k:g}': round(a[k]['mean_secrecy_mbps'], 3) for k in ALPHAS},
        },
        {
            'claim': '4. secrecy falls as sigma^2/sigma_e^2 grows; most slots secure at ratio 1; zero all run at a '
            'high enough ratio',
            'holds': (
                all(x > y for x, y in zip(ratios, ratios[1:]))
                and per_ratio[1.0]['fraction_positive_secrecy'] > 0.5
                and first_zero is not None
            ),
            'measured': {
                'mean secrecy by ratio': {f'{r:g}': round(per_ratio[r]['mean_secrecy_mbps'], 3) for r in NOISE_RATIOS},
                'fraction positive at ratio 1': round(per_ratio[1.0]['fraction_positive_secrecy'], 3),
                'first ratio with zero secrecy all run': first_zero,
                'largest secrecy [bit/s] by searched ratio': {f'{r:g}': zero[r] for r in ZERO_SEARCH_RATIOS},
            },
        },
        {
            'claim': '5. tracking RMSE stays bounded with feedback and is lowest right after each feedback',
            'holds': bool(np.nanmax(rmse) < 20.0 and int(np.argmin(folded)) == 0 and all(below_period_mean)),
            'measured': {
                'max RMSE [m]': round(float(np.nanmax(rmse)), 3),
                'RMSE by slot in period, all periods pooled [m]': [round(float(v), 2) for v in folded],
                'periods whose start is below the period mean': f'{sum(below_period_mean)}/{len(starts)}',
                'periods whose strict minimum is the feedback slot': f'{sum(lowest_at_start)}/{len(starts)}',
            },
        },
        # "A few tens of metres" read as a median under 50 m: the mean also counts the approach from
        # the start (the midpoint between Bob and Eve, about 170 m from Bob), which only speed limits.
        {
            'claim': '6. alpha 0.2 keeps the UAV farther from Eve than alpha 1; alpha 1 stays within a few tens of '
            'metres of Bob (median distance < 50 m)',
            'holds': (
                a[0.2]['mean_uav_eve_distance_m'] > a[1.0]['mean_uav_eve_distance_m']
                and a[1.0]['median_uav_bob_distance_m'] < 50.0
            ),
            'measured': {
                'mean UAV-Eve [m], alpha 0.2 / 1': [
                    round(a[0.2]['mean_uav_eve_distance_m'], 1),
                    round(a[1.0]['mean_uav_eve_distance_m'], 1),
                ],
                'UAV-Bob [m], alpha 1, median / mean': [
                    round(a[1.0]['median_uav_bob_distance_m'], 1),
                    round(a[1.0]['mean_uav_bob_distance_m'], 1),
                ],
            },
        },
    ]
    return {
        'per_alpha': {f'{k:g}': v for k, v in per_alpha.items()},
        'per_noise_ratio': {f'{k:g}': v for k, v in per_ratio.items()},
        'zero_secrecy_ratio': first_zero,
        'rmse_per_slot_m': rmse.tolist(),
        'claims': claims,
        'largest_optimality_gap_bps': largest_gap,
        'filter_noise_mismatch': mismatch,
    }


def write_figures(out: pathlib.Path, results: dict, runs: int, slots: int, analysis: dict, dt: float) -> None:
    from .plots import finish, plt

    header = ['value', 'run', 'slot', 'rate_bob_mbps', 'rate_eve_mbps', 'secrecy_mbps']

    def rate_rows(keys):
        for kind, value, k in keys:
            arr = results[(kind, value, k)]
            for n in range(slots):
                yield [
                    value,
                    k,
                    n,
                    arr['rate_bob_bps'][n] / 1e6,
                    arr['rate_eve_bps'][n] / 1e6,
                    arr['secrecy_bps'][n] / 1e6,
                ]

    _write_csv(
        out / 'fig2_rates_by_alpha.csv',
        ['alpha'] + header[1:],
        rate_rows([('alpha', a, k) for a in ALPHAS for k in range(runs)]),
    )
    # Ratio 1 is the alpha = 0.5 set (equal noise powers); its rows carry the ratio, not alpha.
    fig3 = [[1.0] + row[1:] for row in rate_rows([('alpha', 0.5, k) for k in range(runs)])]
    fig3 += list(rate_rows([('ratio', r, k) for r in NOISE_RATIOS[1:] for k in range(runs)]))
    _write_csv(out / 'fig3_secrecy_by_noise_ratio.csv', ['noise_ratio'] + header[1:], fig3)
    for field, name, label in (
        ('rate_bob_bps', 'fig2a_rate_bob_cdf', "Bob's rate $R_b$ [Mbit/s]"),
        ('secrecy_bps', 'fig2b_secrecy_cdf', 'secrecy rate $[R_b - R_w]^+$ [Mbit/s]'),
    ):
        fig, ax = plt.subplots(figsize=(6, 4))
        for a in ALPHAS:
            x, y = _cdf(_pooled(results, 'alpha', a, field, runs) / 1e6)
            ax.step(x, y, where='post', label=f'alpha = {a:g}')
        finish(
            fig,
            ax,
            out / f'{name}.png',
            xlabel=label,
            ylabel='CDF',
            title=f'Fig. 2{"a" if "bob" in field else "b"}: {runs} runs x {slots} slots per alpha',
        )
    fig, ax = plt.subplots(figsize=(6, 4))
    for r in NOISE_RATIOS:
        key = ('alpha', 0.5) if r == 1.0 else ('ratio', r)
        x, y = _cdf(_pooled(results, key[0], key[1], 'secrecy_bps', runs) / 1e6)
        ax.step(x, y, where='post', label=f'$\\sigma^2/\\sigma_e^2$ = {r:g}')
    finish(
        fig,
        ax,
        out / 'fig3_noise_ratio_cdf.png',
        xlabel='secrecy rate $[R_b - R_w]^+$ [Mbit/s]',
        ylabel='CDF',
        title='Fig. 3: secrecy rate by noise ratio, alpha = 0.5',
    )
    rmse = np.array(analysis['rmse_per_slot_m'])
    _write_csv(out / 'fig4_rmse.csv', ['slot', 'time_s', 'rmse_m'], [[n, n * dt, v] for n, v in enumerate(rmse)])
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(np.arange(slots), rmse, marker='.', lw=1)
    finish(
        fig,
        ax,
        out / 'fig4_rmse.png',
        xlabel='time slot n',
        ylabel='position RMSE [m]',
        legend=False,
        title=f'Fig. 4: tracking RMSE over {runs} runs, feedback every 10 slots, alpha = 0.5',
    )
    traj_rows = []
    fig, ax = plt.subplots(figsize=(6, 6))
    first = results[('alpha', TRAJECTORY_ALPHAS[0], 0)]
    ax.plot(*first['bob_xy'].T, 'k-', lw=2, label='Bob')
    ax.plot(*first['eve_xy'].T, 'r-', lw=2, label='Eve')
    for a in TRAJECTORY_ALPHAS:
        arr = results[('alpha', a, 0)]
        ax.plot(*arr['uav_xy'].T, label=f'UAV, alpha = {a:g}')
        traj_rows += [[a, n, *arr['uav_xy'][n], *arr['bob_xy'][n], *arr['eve_xy'][n]] for n in range(slots)]
    ax.plot(*first['uav_xy'][0], 'bo', label='UAV start')
    finish(
        fig,
        ax,
        out / 'fig5_trajectories.png',
        xlabel='x [m]',
        ylabel='y [m]',
        equal=True,
        title='Fig. 5: UAV trajectories (run 0)',
    )
    _write_csv(
        out / 'fig5_trajectories.csv',
        ['alpha', 'slot', 'uav_x_m', 'uav_y_m', 'bob_x_m', 'bob_y_m', 'eve_x_m', 'eve_y_m'],
        traj_rows,
    )


def results_markdown(analysis: dict, meta: dict) -> str:
    lines = [
        f'# Reproduced results ({meta["runs"]} runs x {meta["slots"]} slots, seed {meta["seed"]}, '
        f'scenario `{meta["scenario"]}`)',
        '',
        f'Wall time {meta["wall_time_s"]:.1f} s on {meta["engine"]}; {meta["runs_computed"]} of '
        f'{meta["runs_total"]} runs computed here, the others loaded from `runs/` (an earlier, stopped batch).'
        + (f' {meta["slots_per_second_per_worker"]:.0f} slots/s per worker.' if meta['runs_computed'] else ''),
        '',
        '## Per alpha (Fig. 2, Fig. 5)',
        '',
        '| alpha | median R_b [Mbit/s] | median R_w [Mbit/s] | mean secrecy [Mbit/s] | secrecy > 0 | '
        'mean UAV-Bob [m] | mean UAV-Eve [m] |',
        '|---|---|---|---|---|---|---|',
    ]
    for a, v in analysis['per_alpha'].items():
        lines.append(
            f'| {a} | {v["median_rate_bob_mbps"]:.3f} | {v["median_rate_eve_mbps"]:.3f} | '
            f'{v["mean_secrecy_mbps"]:.3f} | {v["fraction_positive_secrecy"]:.0%} | '
            f'{v["mean_uav_bob_distance_m"]:.1f} | {v["mean_uav_eve_distance_m"]:.1f} |'
        )
    lines += [
        '',
        '## Per noise ratio sigma^2 / sigma_e^2 at alpha = 0.5 (Fig. 3)',
        '',
        '| ratio | mean secrecy [Mbit/s] | secrecy > 0 |',
        '|---|---|---|',
    ]
    for r, v in analysis['per_noise_ratio'].items():
        lines.append(f'| {r} | {v["mean_secrecy_mbps"]:.3f} | {v["fraction_positive_secrecy"]:.0%} |')
    lines += [
        '',
        f'First searched ratio at which the secrecy rate stays zero for the whole run: '
        f'{analysis["zero_secrecy_ratio"]}',
        '',
    ]
    if analysis['filter_noise_mismatch']:
        lines += [
            '## The filter against the truth (alpha = 0.5)',
            '',
            "The tracker's process noise (tracker.sigma_*) set to a multiple of the truth's "
            '(run.bob_*_noise_std); NEES of the 4-d filtered state, 4 when the filter is consistent.',
            '',
            "| filter's noise / true noise | tracking RMSE [m] | mean NEES | median NEES | mean secrecy [Mbit/s] |",
            '|---|---|---|---|---|',
        ]
        for factor, v in analysis['filter_noise_mismatch'].items():
            lines.append(
                f'| {factor} | {v["tracking_rmse_m"]:.2f} | {v["mean_nees"]:.2f} | {v["median_nees"]:.2f} | '
                f'{v["mean_secrecy_mbps"]:.3f} |'
            )
        lines.append('')
    if analysis['largest_optimality_gap_bps'] is not None:
        lines += [
            f"Largest gap between a flown point and the planner's global bound on (17), over every slot: "
            f'{analysis["largest_optimality_gap_bps"]:.0f} bit/s',
            '',
        ]
    lines += ["## The paper's claims", '', '| claim | holds here | measured |', '|---|---|---|']
    for c in analysis['claims']:
        lines.append(f'| {c["claim"]} | {"yes" if c["holds"] else "**no**"} | `{json.dumps(c["measured"])}` |')
    return '\n'.join(lines) + '\n'


# What the planner study sets per run.
STUDY_PARAMETERS = (
    'planner.horizon_slots',
    'planner.objective',
    'planner.eve_position_std_m',
    'planner.eve_model',
    'run.eve_path_error_std_m',
    'run.seed',
    'run.slots',
)


def _study(args, name: str, jobs: int, slots: int, engine: Engine, run, report) -> int:
    """Runs one of the studies: ``run()`` returns its analysis, ``report(analysis)`` the lines to print."""
    print(f'{name} study: {jobs} runs of {slots} slots on {engine.describe()} -> {args.out}', file=sys.stderr)
    started = time.monotonic()
    try:
        analysis = run()
    except KeyboardInterrupt:
        return report_stop(args.out / 'runs')
    except EngineError as exc:
        return report_stop(args.out / 'runs', exc)
    for line in report(analysis):
        print(line)
    print(
        f'wrote {name}_study.md, {name}_study.json and its figure to {args.out} in {time.monotonic() - started:.1f} s'
    )
    return 0


def _planner_report(analysis: dict) -> list[str]:
    lines = []
    for scenario, by_h in analysis['horizon'].items():
        gains = ', '.join(f'H={h}: {v["secrecy_gain_bps"]["mean"] / 1e3:+.2f}' for h, v in by_h.items())
        lines.append(f'{scenario}: secrecy gain over the greedy planner [kbit/s] {gains}')
    lines.append(
        f'largest p99 solve time {1e3 * analysis["largest_solve_p99_s"]:.1f} ms '
        f'({"within" if analysis["real_time"] else "OVER"} the 100 ms slot)'
    )
    return lines


def _association_report(analysis: dict) -> list[str]:
    return [
        f"{m}, {a}, {c} clutter echoes: Bob's echo chosen in {100 * v['bob_echo_chosen_fraction']:.2f} % of slots, "
        f'RMSE {v["rmse_m"]:.3f} m ({v["rmse_vs_clutter_free"]:.3f} x clutter-free)'
        for m, by_a in analysis.items()
        for a, by_c in by_a.items()
        for c, v in by_c.items()
    ]


def _eve_report(analysis: dict) -> list[str]:
    lines = []
    for name, v in analysis.items():
        if name != 'known_path':
            g = v['secrecy_vs_known_bps']['mean']
            lines.append(
                f'Eve tracked, {name}: median error in the last half {v["median_error_last_half_m"]:.1f} m, '
                f'below 10 m in {v["runs_below_10m"]} runs, secrecy {g / 1e3:+.1f} kbit/s against her known path'
            )
    return lines


def _sensing_report(analysis: dict) -> list[str]:
    lines = []
    for m, by_b in analysis['closed_loop'].items():
        for b, by_a in by_b.items():
            lines.append(
                f'{m}, {b}: mean secrecy [Mbit/s] by alpha '
                + ', '.join(f'{a}: {v["mean_secrecy_mbps"]:.3f}' for a, v in by_a.items())
                + "; Bob's echo taken "
                + ', '.join(f'{a}: {100 * v["bob_echo_taken_fraction"]:.0f} %' for a, v in by_a.items())
            )
    fa = analysis['front_end']['false_alarms']
    lines.append(f'front end: false alarms {fa["rate"]:.3g} against the design {fa["design"]:g}')
    return lines


def _sensing_planner_report(analysis: dict) -> list[str]:
    lines = []
    for label, by_a in analysis['by_mode'].items():
        lines.append(
            f"{label}: Bob's echo taken by alpha "
            + ', '.join(f'{a}: {100 * v["bob_echo_taken_fraction"]:.0f} %' for a, v in by_a.items())
            + '; longest gap '
            + ', '.join(f'{a}: {v["longest_gap_slots"]}' for a, v in by_a.items())
            + '; mean secrecy [Mbit/s] '
            + ', '.join(f'{a}: {v["mean_secrecy_mbps"]:.3f}' for a, v in by_a.items())
        )
    for measurement, by_setting in analysis['find_eve'].items():
        lines.append(
            f'finding Eve, {measurement}: found in '
            + ', '.join(
                f'{setting} {v["runs_found"]}/{analysis["runs"]}'
                for setting, v in by_setting.items()
                if 'runs_found' in v
            )
            + '; secrecy minus her known path [kbit/s] '
            + ', '.join(
                f'{setting} {v["secrecy_minus_known_path_kbps_ci95"][0]:+.1f}'
                for setting, v in by_setting.items()
                if setting != 'known_path'
            )
        )
    return lines


def _jammer_report(analysis: dict) -> list[str]:
    lines = []
    for eve, by_alpha in analysis['by_eve'].items():
        for name in next(iter(by_alpha.values())):
            if name == jammer_study.label(jammer_study.ALONE):
                continue
            lines.append(
                f'{name}, Eve {eve.replace("_", " ")}: secrecy minus the ISAC UAV alone [Mbit/s] by alpha '
                + ', '.join(
                    f'{a}: {by_a[name]["secrecy_minus_alone_mbps_ci95"][0]:+.3f}' for a, by_a in by_alpha.items()
                )
            )
    return lines


def _doppler_report(analysis: dict) -> list[str]:
    r = analysis['range']
    lines = [f'range only: RMSE {r["rmse_m"]:.3f} m, {r["ratio_to_bound"]:.3f} x its bound']
    for std, s in analysis['range_doppler'].items():
        lines.append(
            f'range + Doppler at {std} Hz: RMSE {s["rmse_m"]:.3f} m, {s["ratio_to_bound"]:.3f} x its bound, '
            f'{100 * s["reduction_vs_range"]:.1f} % below range only'
        )
    lines += [f'{"met" if met else "MISSED"}: {target}' for target, met in analysis['targets_at_2hz'].items()]
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog='isac-reproduce', description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument('--out', type=pathlib.Path, required=True, help='output folder (created)')
    parser.add_argument('--quick', action='store_true', help=f'small scale for tests: {QUICK}')
    parser.add_argument(
        '--runs', type=int, default=None, help=f'Monte-Carlo runs per setting (default {DEFAULTS["runs"]})'
    )
    parser.add_argument('--slots', type=int, default=None, help=f'slots per run (default {DEFAULTS["slots"]})')
    parser.add_argument(
        '--workers',
        type=int,
        default=os.cpu_count() or 1,
        help='worker processes of the local Dask cluster (default: cores; 1: in this process)',
    )
    parser.add_argument(
        '--scheduler',
        default=None,
        metavar='tcp://HOST:8786',
        help='run on this existing Dask cluster instead of a local one',
    )
    parser.add_argument('--scenario', type=pathlib.Path, default=None, help='scenario YAML (default: paper default)')
    parser.add_argument('--seed', type=int, default=1, help='seed of run 0; run k uses seed + k')
    parser.add_argument(
        '--set',
        action='append',
        default=[],
        metavar='SECTION.NAME=VALUE',
        help='change a parameter of every run (not ' + ', '.join(FIGURE_PARAMETERS) + ')',
    )
    choice = parser.add_mutually_exclusive_group()
    choice.add_argument(
        '--planner-study',
        action='store_true',
        help="the planner study instead of the paper's figures (fig7_planners.png, planner_study.md)",
    )
    choice.add_argument(
        '--doppler-study',
        action='store_true',
        help='the Doppler-aided tracking study, ranges alone against range and Doppler with their '
        'bounds, on --scenario (fig6_doppler_rmse.png, doppler_study.md)',
    )
    choice.add_argument(
        '--association-study',
        action='store_true',
        help="which echo is Bob's among 0-100 clutter echoes a slot, nearest against PDA, on "
        '--scenario (fig8_association.png, association_study.md)',
    )
    choice.add_argument(
        '--eve-study',
        action='store_true',
        help='Eve tracked from her echoes against her known path, on --scenario (fig9_eve_tracking.png, eve_study.md)',
    )
    choice.add_argument(
        '--sensing-planner-study',
        action='store_true',
        help="the paper's planner against planner.sensing: bob on the waveform model over alpha, on --scenario "
        '(fig11_sensing_planner.png, sensing_planner_study.md)',
    )
    choice.add_argument(
        '--jammer-study',
        action='store_true',
        help="a friendly jammer UAV: both UAVs planned together against the ISAC UAV alone over the jammer's "
        'power and alpha, Eve known and tracked, on --scenario (fig12_jammer.png, jammer_study.md)',
    )
    choice.add_argument(
        '--sensing-study',
        action='store_true',
        help='the OFDM radar front end against its bounds, then the closed loop with the measurement and the '
        'waveform model at 1 and 20 MHz over alpha, on --scenario (fig10_sensing.png, sensing_study.md)',
    )
    args = parser.parse_args(argv)
    scale = QUICK if args.quick else DEFAULTS
    runs = args.runs if args.runs is not None else scale['runs']
    slots = args.slots if args.slots is not None else scale['slots']
    for name, value in (('--runs', runs), ('--slots', slots), ('--workers', args.workers)):
        if value < 1:
            print(f'error: {name} = {value} must be at least 1', file=sys.stderr)
            return 2
    try:
        engine = Engine(workers=args.workers, scheduler=args.scheduler)
        extra = parse_overrides(args.set)
        per_run = next(
            (
                study.PARAMETERS
                for study in (
                    doppler_study,
                    association_study,
                    eve_study,
                    sensing_study,
                    sensing_planner_study,
                    jammer_study,
                )
                if getattr(args, f'{study.NAME}_study')
            ),
            STUDY_PARAMETERS if args.planner_study else FIGURE_PARAMETERS,
        )
        for name in extra:
            if name in per_run:
                raise ParameterError(
                    f'--set {name}: isac-reproduce sets it per '
                    + ('figure' if per_run is FIGURE_PARAMETERS else 'setting of the study')
                )
        if args.planner_study and args.scenario is not None:
            raise ParameterError(
                '--planner-study runs on its own scenarios ('
                + ', '.join(planner_study.HORIZON_SCENARIOS)
                + '): --scenario does not apply'
            )
        scenario_path = str(args.scenario or default_scenario_path())
        base = load_scenario(scenario_path, {**extra, 'run.slots': slots})
    except (ParameterError, FileNotFoundError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    if args.planner_study:
        return _study(
            args,
            'planner',
            len(planner_study.build_jobs(runs, slots, args.seed, extra)),
            slots,
            engine,
            lambda: planner_study.run_study(
                args.out, runs, slots, args.seed, engine, args.workers, base.tracker.tracking_period_slots, extra
            ),
            _planner_report,
        )
    for study, report in (
        (doppler_study, _doppler_report),
        (association_study, _association_report),
        (eve_study, _eve_report),
        (sensing_study, _sensing_report),
        (sensing_planner_study, _sensing_planner_report),
        (jammer_study, _jammer_report),
    ):
        if getattr(args, f'{study.NAME}_study'):
            return _study(
                args,
                study.NAME,
                len(study.settings()) * runs,
                slots,
                engine,
                lambda study=study: studies.run_study(
                    study,
                    args.out,
                    runs,
                    slots,
                    args.seed,
                    engine,
                    args.workers,
                    extra,
                    scenario_path,
                    base.system.slot_s,
                ),
                report,
            )
    jobs = build_jobs(
        scenario_path,
        runs,
        slots,
        args.seed,
        base.system.noise_bob_dbm,
        extra,
        (base.run.bob_position_noise_std_m, base.run.bob_velocity_noise_std_mps)
        if base.run.bob_process_noise
        and base.run.bob_position_noise_std_m > 0
        and base.run.bob_velocity_noise_std_mps > 0
        else None,
    )
    print(f'{len(jobs)} runs of {slots} slots on {engine.describe()} -> {args.out}', file=sys.stderr)
    started = time.monotonic()
    try:
        results, run_times = run_batch(
            jobs, args.workers, label='isac-reproduce', cache_dir=args.out / 'runs', engine=engine
        )
    except KeyboardInterrupt:
        return report_stop(args.out / 'runs')
    except EngineError as exc:
        return report_stop(args.out / 'runs', exc)
    wall = time.monotonic() - started
    analysis = analyse(results, runs, slots, base.tracker.tracking_period_slots)
    computed = len(run_times)  # runs loaded from an earlier, stopped batch took no time here
    meta = {
        'runs': runs,
        'slots': slots,
        'seed': args.seed,
        'workers': args.workers,
        'engine': engine.describe(),
        # The shipped default by its name in the package (not this machine's install path).
        'scenario': (
            f'isac_sim/scenarios/{pathlib.Path(scenario_path).name}' if args.scenario is None else scenario_path
        ),
        'wall_time_s': wall,
        'runs_computed': computed,
        'runs_total': len(jobs),
        'slots_per_second_per_worker': slots * computed / sum(run_times) if computed else None,
    }
    write_figures(args.out, results, runs, slots, analysis, base.system.slot_s)
    (args.out / 'results.json').write_text(json.dumps({'meta': meta, **analysis}, indent=2))
    (args.out / 'results.md').write_text(results_markdown(analysis, meta))
    for c in analysis['claims']:
        print(f'{"holds" if c["holds"] else "DOES NOT HOLD"}: {c["claim"]}')
    print(f'wrote figures, CSVs, results.md and results.json to {args.out} in {wall:.1f} s')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
