"""isac-reproduce --association-study: which echo is Bob's among clutter (issue 13, part 3).

On the same seeds, the paper-default scenario with CLUTTER_COUNTS clutter echoes a slot (5 is
cluttered.yaml's), each with the nearest-range pick and with PDA (``tracker.association``), each
on ranges alone and on range and Doppler (``tracker.measurement``). The world knows which echo is
Bob's, so each run counts the slots where the echo taken as his (the nearest; PDA's largest
weight) was his, and the RMSE is set against the clutter-free run of the same seed and tracker.

Writes association_study.md, association_study.json and fig8_association.png.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

from .batch import Job, run_job
from isac_sim.loop import RunRecord
from .plots import plt
from .studies import setting_line
from .sweep import mean_ci95

CLUTTER_COUNTS = (0, 5, 20, 100)
ASSOCIATIONS = ('nearest', 'pda')
MEASUREMENTS = ('range', 'range_doppler')
PARAMETERS = ('tracker.association', 'tracker.measurement', 'run.clutter_echoes', 'run.seed', 'run.slots')
NAME, FIGURE = 'association', 'fig8_association.png'


def study_keep(record: RunRecord) -> dict:
    return {'squared_error_m2': record.tracking_error_m**2, 'bob_echo_chosen': record.bob_echo_chosen}


def study_task(job: Job) -> tuple[dict, float]:
    """Worker body (module level, so that Dask workers import it)."""
    return run_job(job, keep=study_keep)


def settings() -> list[tuple]:
    return [(m, a, c) for m in MEASUREMENTS for a in ASSOCIATIONS for c in CLUTTER_COUNTS]


def build_jobs(runs: int, slots: int, seed: int, extra: dict | None, scenario_path: str | None) -> list[Job]:
    return [
        Job(
            key + (k,),
            scenario_path,
            {
                **(extra or {}),
                'tracker.measurement': key[0],
                'tracker.association': key[1],
                'run.clutter_echoes': key[2],
                'run.seed': seed + k,
                'run.slots': slots,
            },
        )
        for key in settings()
        for k in range(runs)
    ]


def analyse(results: dict, runs: int) -> dict:
    out = {}
    for m, a, c in settings():
        these = [results[(m, a, c, k)] for k in range(runs)]
        clean = [results[(m, a, 0, k)] for k in range(runs)]
        mse = float(np.mean([r['squared_error_m2'] for r in these]))
        ratio = np.sqrt(
            np.mean([r['squared_error_m2'] for r in these], axis=1)
            / np.mean([r['squared_error_m2'] for r in clean], axis=1)
        )
        chosen = np.array([np.nanmean(r['bob_echo_chosen']) for r in these])
        out.setdefault(m, {}).setdefault(a, {})[str(c)] = {
            'rmse_m': math.sqrt(mse),
            'rmse_vs_clutter_free': math.sqrt(mse / float(np.mean([r['squared_error_m2'] for r in clean]))),
            'rmse_vs_clutter_free_per_run_ci95': list(mean_ci95(ratio)),
            'bob_echo_chosen_fraction': float(np.mean(chosen)),
            'bob_echo_chosen_per_run_ci95': list(mean_ci95(chosen)),
            'slots_without_choice_fraction': float(np.mean([np.mean(np.isnan(r['bob_echo_chosen'])) for r in these])),
        }
    return out


def markdown(analysis: dict, meta: dict) -> str:
    lines = [
        "# Data association among Bob's echo and clutter (issue 13, part 3)",
        '',
        setting_line(meta) + ' Clutter: echoes at uniform ranges over the area, '
        "Doppler of std 50 Hz. Bob's echo chosen: the slots where the echo taken as his (the nearest range; "
        'with PDA the largest weight) was his, of the slots where one was taken. RMSE ratio: against the '
        'clutter-free run of the same seed and tracker (per-run ratios, 95 % CI).',
        '',
        "| measurement | association | clutter echoes a slot | Bob's echo chosen (95 % CI) | no echo taken | "
        'RMSE [m] | RMSE / clutter-free (95 % CI) |',
        '|---|---|---|---|---|---|---|',
    ]
    for m, by_a in analysis.items():
        for a, by_c in by_a.items():
            for c, v in by_c.items():
                _, lo, hi = v['bob_echo_chosen_per_run_ci95']
                _, rlo, rhi = v['rmse_vs_clutter_free_per_run_ci95']
                lines.append(
                    f'| {m} | {a} | {c} | {100 * v["bob_echo_chosen_fraction"]:.2f} % [{100 * lo:.2f}, '
                    f'{100 * hi:.2f}] | {100 * v["slots_without_choice_fraction"]:.2f} % | '
                    f'{v["rmse_m"]:.3f} | {v["rmse_vs_clutter_free"]:.3f} [{rlo:.3f}, {rhi:.3f}] |'
                )
    return '\n'.join(lines) + '\n'


def write_figure(path: pathlib.Path, analysis: dict, slot_s: float) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for m, by_a in analysis.items():
        for a, by_c in by_a.items():
            style = dict(marker='o', ls='-' if a == 'pda' else '--', label=f'{m}, {a}')
            axes[0].plot(range(len(by_c)), [100 * v['bob_echo_chosen_fraction'] for v in by_c.values()], **style)
            axes[1].plot(range(len(by_c)), [v['rmse_m'] for v in by_c.values()], **style)
    axes[0].set(ylabel="slots where Bob's echo was taken [%]", title="(a) Bob's echo chosen")
    axes[1].set(ylabel="RMSE of Bob's position [m]", yscale='log', title='(b) Tracking RMSE')
    for a in axes:
        a.set(xlabel='clutter echoes a slot', xticks=range(len(CLUTTER_COUNTS)), xticklabels=map(str, CLUTTER_COUNTS))
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
