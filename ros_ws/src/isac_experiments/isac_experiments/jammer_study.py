"""isac-reproduce --jammer-study: a friendly jammer UAV beside the ISAC UAV (issue 28, part 5).

On the scenario, for alpha from 0 to 1 and the same seeds in every setting: the ISAC UAV alone
(jammer.enabled: 0, the reference) against both UAVs planned together (isac_planner.jammer_plan)
at each jammer power in POWERS_DBM (its most: the power is planned in [0, p_max]); with Eve's path
known, and with Eve tracked from her echoes with the Doppler and no prior (eve.source: tracked, no
fallback to her path: both UAVs plan against her track). Per setting: the mean secrecy and its
paired difference to the ISAC UAV alone (95 % CI over the runs), and what the difference is made
of: the change of Bob's rate (the jammer's noise on him) and of Eve's (on her), each paired; the
power the jammer used and how far it flew from Eve and from Bob.

Writes jammer_study.md, jammer_study.json and fig12_jammer.png.
"""

from __future__ import annotations

import numpy as np

from isac_sim.loop import RunRecord

from .batch import Job, run_job
from .plots import plt
from .studies import ci_text, setting_line
from .sweep import mean_ci95

ALPHAS = (0.0, 0.25, 0.5, 0.75, 1.0)
POWERS_DBM = (0.0, 10.0, 20.0)  # jammer.power_dbm of the settings with a jammer
EVES = ('known_path', 'tracked')
ALONE = 'alone'  # the ISAC UAV alone: the reference of each (Eve, alpha)
PARAMETERS = (
    'planner.alpha',
    'jammer.enabled',
    'jammer.power_dbm',
    'eve.source',
    'eve.path_fallback',
    'tracker.measurement',
    'run.seed',
    'run.slots',
)
NAME, FIGURE = 'jammer', 'fig12_jammer.png'


def jammers() -> tuple:
    return (ALONE,) + POWERS_DBM


def settings() -> list[tuple]:
    return [(eve, alpha, power) for eve in EVES for alpha in ALPHAS for power in jammers()]


def study_keep(record: RunRecord) -> dict:
    return {
        'secrecy_bps': float(np.mean(record.secrecy_bps)),
        'rate_bob_bps': float(np.mean(record.rate_bob_bps)),
        'rate_eve_bps': float(np.mean(record.rate_eve_bps)),
        'jammer_power_w': float(np.nanmean(record.jammer_power_w)) if record.scenario.jammer.enabled else 0.0,
        'jammer_to_eve_m': float(np.median(np.hypot(*(record.jammer_xy - record.eve_xy).T)))
        if record.scenario.jammer.enabled
        else float('nan'),
        'jammer_to_bob_m': float(np.median(np.hypot(*(record.jammer_xy - record.bob_xy).T)))
        if record.scenario.jammer.enabled
        else float('nan'),
    }


def study_task(job: Job) -> tuple[dict, float]:
    """Worker body (module level, so that Dask workers import it)."""
    return run_job(job, keep=study_keep)


def build_jobs(runs: int, slots: int, seed: int, extra: dict | None, scenario_path: str | None) -> list[Job]:
    jobs = []
    for eve, alpha, power in settings():
        values = {**(extra or {}), 'planner.alpha': alpha}
        if eve == 'tracked':
            values.update({'eve.source': 'tracked', 'eve.path_fallback': 0, 'tracker.measurement': 'range_doppler'})
        if power != ALONE:
            values.update({'jammer.enabled': 1, 'jammer.power_dbm': power})
        for k in range(runs):
            jobs.append(
                Job((eve, alpha, power, k), scenario_path, {**values, 'run.seed': seed + k, 'run.slots': slots})
            )
    return jobs


def label(power) -> str:
    return 'ISAC UAV alone' if power == ALONE else f'jammer, {power:g} dBm'


def analyse(results: dict, runs: int) -> dict:
    table: dict = {}
    for eve, alpha, power in settings():
        these = [results[(eve, alpha, power, k)] for k in range(runs)]
        alone = [results[(eve, alpha, ALONE, k)] for k in range(runs)]

        def per_run(key, rows):
            return np.array([r[key] for r in rows]) / 1e6

        secrecy = per_run('secrecy_bps', these)
        entry = {
            'mean_secrecy_mbps': float(np.mean(secrecy)),
            'secrecy_minus_alone_mbps_ci95': list(mean_ci95(secrecy - per_run('secrecy_bps', alone))),
            'rate_bob_minus_alone_mbps_ci95': list(
                mean_ci95(per_run('rate_bob_bps', these) - per_run('rate_bob_bps', alone))
            ),
            'rate_eve_minus_alone_mbps_ci95': list(
                mean_ci95(per_run('rate_eve_bps', these) - per_run('rate_eve_bps', alone))
            ),
            'mean_jammer_power_mw': float(np.mean([r['jammer_power_w'] for r in these]) * 1e3),
            # (NaN alone: no jammer to measure from)
            'median_jammer_to_eve_m': float(np.median([r['jammer_to_eve_m'] for r in these])),
            'median_jammer_to_bob_m': float(np.median([r['jammer_to_bob_m'] for r in these])),
        }
        table.setdefault(eve, {}).setdefault(f'{alpha:g}', {})[label(power)] = entry
    return {'runs': runs, 'by_eve': table}


def markdown(analysis: dict, meta: dict) -> str:
    lines = [
        '# A friendly jammer UAV (issue 28)',
        '',
        setting_line(meta) + " Each setting with a jammer plans both UAVs and the jammer's power (up to the "
        'power named) by block coordinate descent; Eve tracked: from her echoes with the Doppler, no prior, no '
        'fallback to her path. Differences are to the ISAC UAV alone at the same Eve and alpha, paired by seed, '
        "95 % CI over the runs; Bob's and Eve's rates are the means over the slots.",
        '',
        "| Eve | alpha | setting | mean secrecy [Mbit/s] | minus alone (95 % CI) | Bob's rate minus alone | "
        "Eve's rate minus alone | jammer's mean power [mW] | median distance to Eve / Bob [m] |",
        '|---|---|---|---|---|---|---|---|---|',
    ]
    for eve, by_alpha in analysis['by_eve'].items():
        for alpha, by_setting in by_alpha.items():
            for name, v in by_setting.items():
                jammer = name != label(ALONE)
                lines.append(
                    f'| {eve.replace("_", " ")} | {alpha} | {name} | {v["mean_secrecy_mbps"]:.3f} | '
                    + (
                        f'{ci_text(v["secrecy_minus_alone_mbps_ci95"])} | {ci_text(v["rate_bob_minus_alone_mbps_ci95"])} | '
                        f'{ci_text(v["rate_eve_minus_alone_mbps_ci95"])} | {v["mean_jammer_power_mw"]:.2f} | '
                        f'{v["median_jammer_to_eve_m"]:.0f} / {v["median_jammer_to_bob_m"]:.0f} |'
                        if jammer
                        else '- | - | - | - | - |'
                    )
                )
    return '\n'.join(lines) + '\n'


def write_figure(path, analysis: dict, slot_s: float) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.8))
    # A colour per setting, a line style per Eve: known solid, tracked dashed.
    colours = {label(power): f'C{k}' for k, power in enumerate(jammers())}
    for eve, by_alpha in analysis['by_eve'].items():
        alphas = [float(a) for a in by_alpha]
        style = '-' if eve == 'known_path' else '--'
        for name in next(iter(by_alpha.values())):
            values = [by_alpha[a][name] for a in by_alpha]
            tag = f'{name}, Eve {eve.replace("_", " ")}'
            axes[0].plot(
                alphas, [v['mean_secrecy_mbps'] for v in values], marker='o', ls=style, color=colours[name], label=tag
            )
            if name == label(ALONE):
                continue
            centre = np.array([v['secrecy_minus_alone_mbps_ci95'] for v in values])
            axes[1].errorbar(
                alphas,
                centre[:, 0],
                yerr=[centre[:, 0] - centre[:, 1], centre[:, 2] - centre[:, 0]],
                marker='o',
                ls=style,
                capsize=3,
                color=colours[name],
                label=tag,
            )
            if name == label(POWERS_DBM[1]):
                bob = np.array([v['rate_bob_minus_alone_mbps_ci95'][0] for v in values])
                eve_rate = np.array([v['rate_eve_minus_alone_mbps_ci95'][0] for v in values])
                where = eve.replace('_', ' ')
                axes[2].plot(alphas, bob, marker='o', ls=style, color='C0', label=f"Bob's rate, Eve {where}")
                axes[2].plot(alphas, eve_rate, marker='s', ls=style, color='C3', label=f"Eve's rate, Eve {where}")
    axes[0].set(xlabel='alpha', ylabel='mean secrecy rate [Mbit/s]', title='(a) Secrecy')
    axes[1].axhline(0.0, color='k', lw=0.8)
    axes[1].set(
        xlabel='alpha', ylabel='secrecy minus the ISAC UAV alone [Mbit/s]', title='(b) What the jammer gives (95 % CI)'
    )
    axes[2].axhline(0.0, color='k', lw=0.8)
    axes[2].set(
        xlabel='alpha',
        ylabel='rate minus the ISAC UAV alone [Mbit/s]',
        title=f'(c) Where it comes from, jammer at {POWERS_DBM[1]:g} dBm',
    )
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
