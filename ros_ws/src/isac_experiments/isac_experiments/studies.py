"""The tracking studies of isac-reproduce (--doppler-study, --association-study) run the same way:
a study module names its settings and jobs (``build_jobs``), what a run keeps (``study_task``), and
how the runs become a table and a figure (``analyse``, ``markdown``, ``write_figure``); this runs
them on the engine and writes NAME_study.json, NAME_study.md and the FIGURE."""

from __future__ import annotations

import json
import pathlib
import time

from .batch import run_batch


def setting_line(meta: dict) -> str:
    """The first sentence of a study's table: how many runs of what, where, on what, how long."""
    return (
        f'{meta["runs"]} runs of {meta["slots"]} slots per setting on {pathlib.Path(meta["scenario"]).name}, '
        f'seeds {meta["seed"]}..{meta["seed"] + meta["runs"] - 1} (the same in every setting), on '
        f'{meta["engine"]}, {meta["wall_time_s"]:.0f} s.'
    )


def ci_text(ci, digits: int = 3) -> str:
    """A (mean, low, high) interval as the tables write it: +1.234 [+1.000, +1.468]."""
    mean, low, high = ci
    return f'{mean:+.{digits}f} [{low:+.{digits}f}, {high:+.{digits}f}]'


def run_study(
    study,
    out: pathlib.Path,
    runs: int,
    slots: int,
    seed: int,
    engine,
    workers: int,
    extra: dict | None,
    scenario_path: str,
    slot_s: float,
) -> dict:
    jobs = study.build_jobs(runs, slots, seed, extra, scenario_path)
    started = time.monotonic()
    results, _ = run_batch(
        jobs, workers, label=f'{study.NAME} study', cache_dir=out / 'runs', engine=engine, task=study.study_task
    )
    meta = {
        'runs': runs,
        'slots': slots,
        'seed': seed,
        'engine': engine.describe(),
        'scenario': scenario_path,
        'wall_time_s': time.monotonic() - started,
        'runs_total': len(jobs),
    }
    analysis = study.analyse(results, runs)
    (out / f'{study.NAME}_study.json').write_text(json.dumps({'meta': meta, **analysis}, indent=2))
    (out / f'{study.NAME}_study.md').write_text(study.markdown(analysis, meta))
    study.write_figure(out / study.FIGURE, analysis, slot_s)
    return analysis
