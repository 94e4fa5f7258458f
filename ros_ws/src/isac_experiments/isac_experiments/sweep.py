"""isac-sweep: a parameter sweep of the closed loop on Dask, from this machine to a cluster.

    isac-sweep SPEC.yaml --out DIR [--workers W | --scheduler tcp://HOST:8786 | --in-process]
               [--batch-runs N] [--table csv|parquet]

SPEC.yaml names a base scenario, the run length, the seeds run at every point and the axes (any
``--set`` name, with a list of values or ``{linspace: [start, stop, count]}``)::

    scenario: paper_default          # a shipped scenario's name, or a path (relative to SPEC.yaml)
    slots: 300
    seeds: [1, 2, 3]
    axes:
      system.tx_power_dbm: [10, 20, 30]
      planner.alpha: {linspace: [0, 1, 11]}
    metrics: [mean_secrecy_mbps, tracking_rmse_m]   # optional; default: DEFAULT_METRICS

Every (point, seed) runs through the batch loop (:func:`isac_sim.loop.run_closed_loop`). DIR gets
``runs.parquet`` (with pyarrow installed; else ``runs.csv``): one row per run, the axes' values
and the seed as columns, then the metrics; ``points.csv``: per point, each metric's mean and 95 %
confidence interval over the seeds (Student t); ``plots/METRIC_vs_AXIS.png``: each metric against
each axis, one line per value of a second axis, the other axes pooled; ``sweep.json``: the spec,
the engine, the timing. Each finished run is saved under ``DIR/runs/`` as it lands: the same
command resumes a stopped or crashed sweep. The whole spec is checked before anything runs.
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import itertools
import json
import math
import pathlib
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from isac_common.params import ParameterError

from .batch import Job, report_stop, run_batch, run_job
from .engine import Engine, EngineError
from isac_sim.loop import RunRecord
from isac_sim.world import default_scenario_path, load_scenario, read_scenario_file, short

MAX_RUNS = 1_000_000  # points x seeds; a larger grid is refused before it is expanded
MAX_AXIS_VALUES = 10_000
SPEC_FIELDS = ('scenario', 'slots', 'seeds', 'axes', 'metrics')
RESERVED_AXES = {'run.seed': 'seeds', 'run.slots': 'slots'}


def _metrics_of(record: RunRecord) -> dict[str, float]:
    """Every metric a sweep can keep, from one run: the run summary's figures (isac_bringup.summary)
    computed on the batch loop's arrays."""
    err = record.tracking_error_m
    err = err[np.isfinite(err)]
    return {
        'mean_rate_bob_mbps': float(np.mean(record.rate_bob_bps) / 1e6),
        'mean_rate_eve_mbps': float(np.mean(record.rate_eve_bps) / 1e6),
        'mean_secrecy_mbps': float(np.mean(record.secrecy_bps) / 1e6),
        'fraction_positive_secrecy': float(np.mean(record.secrecy_bps > 0)),
        'tracking_rmse_m': float(np.sqrt(np.mean(err**2))) if len(err) else math.nan,
        'mean_uav_bob_distance_m': float(np.mean(np.hypot(*(record.uav_xy - record.bob_xy).T))),
        'mean_uav_eve_distance_m': float(np.mean(np.hypot(*(record.uav_xy - record.eve_xy).T))),
    }


METRICS = (
    'mean_rate_bob_mbps',
    'mean_rate_eve_mbps',
    'mean_secrecy_mbps',
    'fraction_positive_secrecy',
    'tracking_rmse_m',
    'mean_uav_bob_distance_m',
    'mean_uav_eve_distance_m',
)
DEFAULT_METRICS = METRICS[:5]
METRIC_LABELS = {
    'mean_rate_bob_mbps': "Bob's mean rate [Mbit/s]",
    'mean_rate_eve_mbps': "Eve's mean rate [Mbit/s]",
    'mean_secrecy_mbps': 'mean secrecy rate [Mbit/s]',
    'fraction_positive_secrecy': 'fraction of slots with secrecy > 0',
    'tracking_rmse_m': 'tracking RMSE [m]',
    'mean_uav_bob_distance_m': 'mean UAV-Bob distance [m]',
    'mean_uav_eve_distance_m': 'mean UAV-Eve distance [m]',
}


def run_metrics(job: Job) -> tuple[dict[str, float], float]:
    """Worker body of a sweep: one run, its metrics only (a few numbers, not the per-slot arrays)."""
    return run_job(job, keep=_metrics_of)


@dataclass(frozen=True)
class Sweep:
    scenario_path: str
    slots: int
    seeds: tuple[int, ...]
    axes: dict[str, tuple]  # name -> values, in the spec's order
    metrics: tuple[str, ...]

    @property
    def points(self) -> list[dict[str, Any]]:
        names = list(self.axes)
        return [dict(zip(names, values)) for values in itertools.product(*self.axes.values())]

    def jobs(self) -> list[Job]:
        return [
            Job((tuple(point.items()), seed), self.scenario_path, {**point, 'run.seed': seed, 'run.slots': self.slots})
            for point in self.points
            for seed in self.seeds
        ]


def _plain(value: Any) -> Any:
    """A YAML scalar as the scenario loader takes it (numpy floats from linspace made plain)."""
    return float(value) if isinstance(value, np.floating) else value


def _axis_values(name: str, raw: Any) -> tuple:
    where = f"sweep axis '{name}'"
    if isinstance(raw, dict):
        if set(raw) != {'linspace'}:
            raise ParameterError(f'{where}: a mapping must be {{linspace: [start, stop, count]}}, got {short(raw)}')
        spec = raw['linspace']
        if not (
            isinstance(spec, list)
            and len(spec) == 3
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in spec)
        ):
            raise ParameterError(f'{where}: linspace = {short(spec)} must be [start, stop, count]')
        start, stop, count = spec
        if not (isinstance(count, int) and 1 <= count <= MAX_AXIS_VALUES):
            raise ParameterError(
                f'{where}: linspace count = {short(count)} must be a whole number in [1, {MAX_AXIS_VALUES}]'
            )
        if not (math.isfinite(start) and math.isfinite(stop)):
            raise ParameterError(f'{where}: linspace = {short(spec)} must hold finite numbers')
        # Rounded to 12 significant digits: 0.30000000000000004 from linspace is 0.3 in the table.
        return tuple(float(f'{v:.12g}') for v in np.linspace(start, stop, count))
    if not isinstance(raw, list):
        raise ParameterError(f'{where}: values = {short(raw)} must be a list or {{linspace: [start, stop, count]}}')
    if not raw:
        raise ParameterError(f'{where}: the list of values is empty')
    if len(raw) > MAX_AXIS_VALUES:
        raise ParameterError(f'{where}: {len(raw)} values; at most {MAX_AXIS_VALUES}')
    if len({repr(v) for v in raw}) < len(raw):
        raise ParameterError(f'{where}: values = {short(raw)} repeat a value')
    return tuple(_plain(v) for v in raw)


def _scenario_path(raw: Any, spec_dir: pathlib.Path) -> str:
    if not isinstance(raw, str) or not raw:
        raise ParameterError(f"sweep scenario = {short(raw)} must be a shipped scenario's name or a path")
    shipped = default_scenario_path().parent / f'{raw}.yaml'
    if '/' not in raw and not raw.endswith(('.yaml', '.yml')):
        if not shipped.is_file():
            names = sorted(p.stem for p in shipped.parent.glob('*.yaml'))
            raise ParameterError(
                f'sweep scenario = {raw!r} is not a shipped scenario ({", ".join(names)}) nor a .yaml path'
            )
        return str(shipped)
    path = pathlib.Path(raw)
    return str(path if path.is_absolute() else spec_dir / path)


def load_sweep(path: pathlib.Path) -> Sweep:
    """Read and check a sweep file. Every value of every axis is checked by loading the scenario
    with it, so that a sweep never fails halfway on a bad value; errors name the field."""
    data = read_scenario_file(path)  # the same bounds on size, nesting and aliases as a scenario's
    unknown = sorted(set(data) - set(SPEC_FIELDS))
    if unknown:
        raise ParameterError(
            f'sweep {path}: unknown field(s) {", ".join(map(str, unknown))}; known: {", ".join(SPEC_FIELDS)}'
        )
    scenario_path = _scenario_path(data.get('scenario', 'paper_default'), path.parent)
    slots = data.get('slots', 300)
    if not (isinstance(slots, int) and not isinstance(slots, bool) and slots >= 1):
        raise ParameterError(f'sweep slots = {short(slots)} must be a whole number >= 1')
    seeds = data.get('seeds', [1])
    if not (isinstance(seeds, list) and seeds and all(isinstance(s, int) and not isinstance(s, bool) for s in seeds)):
        raise ParameterError(f'sweep seeds = {short(seeds)} must be a non-empty list of whole numbers')
    if len(set(seeds)) < len(seeds):
        raise ParameterError(f'sweep seeds = {short(seeds)} repeat a seed')
    raw_axes = data.get('axes')
    if not isinstance(raw_axes, dict) or not raw_axes:
        raise ParameterError(f'sweep axes = {short(raw_axes)} must be a non-empty mapping of --set name: values')
    axes = {}
    for name, raw in raw_axes.items():
        if not isinstance(name, str) or '.' not in name:
            raise ParameterError(f"sweep axis {short(name)} must be a --set name like 'planner.alpha'")
        if name in RESERVED_AXES:
            raise ParameterError(f"sweep axis '{name}' is set by the sweep's '{RESERVED_AXES[name]}' field")
        axes[name] = _axis_values(name, raw)
    runs = math.prod(len(v) for v in axes.values()) * len(seeds)
    if runs > MAX_RUNS:
        raise ParameterError(f'sweep {path}: {runs} runs; at most {MAX_RUNS}')
    metrics = data.get('metrics', list(DEFAULT_METRICS))
    if not (isinstance(metrics, list) and metrics and all(m in METRICS for m in metrics)):
        raise ParameterError(f'sweep metrics = {short(metrics)} must be a non-empty list of: {", ".join(METRICS)}')
    # The base scenario, the run length and seeds, then each axis value on its own: the first bad
    # one is named with its axis.
    load_scenario(scenario_path, {'run.slots': slots, 'run.seed': seeds[0]})
    for seed in seeds:
        try:
            load_scenario(scenario_path, {'run.seed': seed})
        except ParameterError as exc:
            raise ParameterError(f'sweep seeds: {seed}: {exc}') from None
    for name, values in axes.items():
        for value in values:
            try:
                load_scenario(scenario_path, {name: value, 'run.slots': slots})
            except ParameterError as exc:
                raise ParameterError(f"sweep axis '{name}': value {short(value)}: {exc}") from None
    return Sweep(scenario_path, slots, tuple(seeds), axes, tuple(dict.fromkeys(metrics)))


def mean_ci95(values: np.ndarray) -> tuple[float, float, float]:
    """Mean and the 95 % Student-t interval; a single run has no interval (NaN half-width)."""
    mean = float(np.mean(values))
    if len(values) < 2:
        return mean, math.nan, math.nan
    from scipy.stats import t

    half = float(t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1) / math.sqrt(len(values)))
    return mean, mean - half, mean + half


def tidy_rows(sweep: Sweep, results: dict) -> list[dict[str, Any]]:
    """One row per run, in the grid's order whatever order the runs finished in."""
    rows = []
    for job in sweep.jobs():
        point, seed = job.key
        kept = results[job.key]
        rows.append({**dict(point), 'seed': seed, **{m: float(kept[m]) for m in sweep.metrics}})
    return rows


def point_rows(sweep: Sweep, rows: list[dict]) -> list[dict[str, Any]]:
    out = []
    per_point = len(sweep.seeds)
    for start in range(0, len(rows), per_point):
        group = rows[start : start + per_point]
        row = {name: group[0][name] for name in sweep.axes}
        row['runs'] = len(group)
        for metric in sweep.metrics:
            mean, low, high = mean_ci95(np.array([r[metric] for r in group]))
            row.update({f'{metric}_mean': mean, f'{metric}_ci95_low': low, f'{metric}_ci95_high': high})
        out.append(row)
    return out


def _write_csv(path: pathlib.Path, rows: list[dict]) -> None:
    with open(path, 'w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        # repr: every float written to the bit (the engines' results compare equal as text).
        writer.writerows({k: repr(v) if isinstance(v, float) else v for k, v in row.items()} for row in rows)


def write_table(out: pathlib.Path, rows: list[dict], table: str) -> pathlib.Path:
    """runs.parquet (pyarrow) or runs.csv; 'auto' takes Parquet when pyarrow is importable."""
    if table in ('auto', 'parquet'):
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            if table == 'parquet':
                raise ParameterError('--table parquet needs pyarrow (pip install pyarrow)') from None
        else:
            path = out / 'runs.parquet'
            pq.write_table(pa.Table.from_pylist(rows), path)
            return path
    path = out / 'runs.csv'
    _write_csv(path, rows)
    return path


def _text(value: Any) -> str:
    return f'{value:g}' if isinstance(value, (int, float)) and not isinstance(value, bool) else str(value)


def write_plots(out: pathlib.Path, sweep: Sweep, rows: list[dict]) -> list[pathlib.Path]:
    """Each metric against each axis with its 95 % interval; one line per value of the next axis
    (the other axes and the seeds pooled)."""
    from .plots import finish, plt

    plots = out / 'plots'
    plots.mkdir(exist_ok=True)
    names = list(sweep.axes)
    written = []
    for metric in sweep.metrics:
        for k, axis in enumerate(names):
            other = names[(k + 1) % len(names)] if len(names) > 1 else None
            fig, ax = plt.subplots(figsize=(6.5, 4.2))
            for value in sweep.axes[other] if other else (None,):
                xs, means, lows, highs = [], [], [], []
                for x in sweep.axes[axis]:
                    picked = np.array(
                        [r[metric] for r in rows if r[axis] == x and (other is None or r[other] == value)]
                    )
                    mean, low, high = mean_ci95(picked)
                    xs.append(x), means.append(mean), lows.append(low), highs.append(high)
                label = f'{other} = {_text(value)}' if other else metric
                if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs):
                    (line,) = ax.plot(xs, means, marker='o', label=label)
                    if not np.all(np.isnan(lows)):
                        ax.fill_between(xs, lows, highs, color=line.get_color(), alpha=0.15)
                else:  # values that are not numbers (a solver's name): categorical positions
                    (line,) = ax.plot(range(len(xs)), means, marker='o', label=label)
                    if not np.all(np.isnan(lows)):
                        ax.fill_between(range(len(xs)), lows, highs, color=line.get_color(), alpha=0.15)
                    ax.set_xticks(range(len(xs)), [_text(x) for x in xs])
            path = plots / f'{metric}_vs_{axis}.png'
            finish(
                fig,
                ax,
                path,
                xlabel=axis,
                ylabel=METRIC_LABELS[metric],
                legend=other is not None,
                title=f'{len(sweep.seeds)} seed(s) a point; band: 95 % CI',
            )
            written.append(path)
    return written


def run_sweep(sweep: Sweep, out: pathlib.Path, engine: Engine, table: str = 'auto', progress: bool = True) -> dict:
    """Runs (or resumes) the sweep into ``out``; returns what sweep.json holds."""
    out.mkdir(parents=True, exist_ok=True)
    jobs = sweep.jobs()
    started = time.monotonic()
    results, run_times = run_batch(
        jobs,
        engine.workers,
        label='isac-sweep',
        progress=progress,
        cache_dir=out / 'runs',
        engine=engine,
        task=run_metrics,
    )
    wall = time.monotonic() - started
    rows = tidy_rows(sweep, results)
    table_path = write_table(out, rows, table)
    _write_csv(out / 'points.csv', point_rows(sweep, rows))
    plots = write_plots(out, sweep, rows)
    meta = {
        'scenario': sweep.scenario_path,
        'slots': sweep.slots,
        'seeds': list(sweep.seeds),
        'axes': {k: list(v) for k, v in sweep.axes.items()},
        'metrics': list(sweep.metrics),
        'runs_total': len(jobs),
        'runs_computed': len(run_times),
        'engine': engine.describe(),
        'wall_time_s': wall,
        'runs_per_s': len(run_times) / wall if run_times else None,
        'run_time_s_total': sum(run_times),
        'table': table_path.name,
        'plots': [str(p.relative_to(out)) for p in plots],
    }
    (out / 'sweep.json').write_text(json.dumps(meta, indent=2))
    return meta


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog='isac-sweep', description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument('spec', type=pathlib.Path, help='sweep file (YAML)')
    parser.add_argument('--out', type=pathlib.Path, required=True, help='output folder (created; resumed if present)')
    parser.add_argument(
        '--workers', type=int, default=None, help='worker processes of the local Dask cluster (default: cores)'
    )
    parser.add_argument(
        '--scheduler',
        default=None,
        metavar='tcp://HOST:8786',
        help='run on this existing Dask cluster instead of a local one',
    )
    parser.add_argument('--in-process', action='store_true', help='no Dask: every run in this process, in order')
    parser.add_argument(
        '--batch-runs',
        type=int,
        default=None,
        help='runs per Dask task (default: enough tasks for 8 a worker, at most 20 runs each)',
    )
    parser.add_argument(
        '--table',
        choices=('auto', 'parquet', 'csv'),
        default='auto',
        help='format of the per-run table (auto: Parquet when pyarrow is installed)',
    )
    args = parser.parse_args(argv)
    try:
        engine = Engine(
            **({'workers': args.workers} if args.workers is not None else {}),
            scheduler=args.scheduler,
            in_process=args.in_process,
            batch_runs=args.batch_runs,
        )
        sweep = load_sweep(args.spec)
        if args.table == 'parquet' and importlib.util.find_spec('pyarrow') is None:  # refused now, not after the runs
            raise ParameterError('--table parquet needs pyarrow (pip install pyarrow)')
    except (ParameterError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    total = len(sweep.points) * len(sweep.seeds)
    print(
        f'{len(sweep.points)} points x {len(sweep.seeds)} seeds = {total} runs of {sweep.slots} slots on '
        f'{engine.describe()} -> {args.out}',
        file=sys.stderr,
    )
    try:
        meta = run_sweep(sweep, args.out, engine, table=args.table)
    except KeyboardInterrupt:
        return report_stop(args.out / 'runs')
    except EngineError as exc:
        return report_stop(args.out / 'runs', exc)
    except ParameterError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    rate = f', {meta["runs_per_s"]:.1f} runs/s' if meta['runs_per_s'] else ''
    print(
        f'wrote {meta["table"]}, points.csv, {len(meta["plots"])} plots and sweep.json to {args.out}: '
        f'{meta["runs_computed"]} of {meta["runs_total"]} runs computed in {meta["wall_time_s"]:.1f} s{rate}'
    )
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
