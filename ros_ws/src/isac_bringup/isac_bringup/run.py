"""run: the whole closed loop, each node its own process through its installed entry point,
recorded to a bag, then a summary and plots.

    run --out runs/demo [--scenario FILE] [--slots N] [--set planner.alpha=0.8]

Each run writes a fresh folder OUT/<date-time>/ (OUT/latest points at it) holding the bag,
the scenario and parameters it ran with, summary.json, trajectories.png and rates.png.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

import yaml

from isac_sensing.params import ParameterError

NODES = [('isac_sensing', 'sensing_node'), ('isac_tracker', 'tracker_node'), ('isac_planner', 'planner_node')]


def executable(package: str, name: str) -> str:
    from ament_index_python.packages import get_package_prefix
    path = pathlib.Path(get_package_prefix(package)) / 'lib' / package / name
    if not path.is_file():
        raise FileNotFoundError(f'{path} is missing: build the workspace (make setup)')
    return str(path)


def node_params_file(scenario, scenario_path: pathlib.Path, out: pathlib.Path, realtime: bool = False) -> pathlib.Path:
    """One ROS parameter file giving every node the scenario's values."""
    shared = scenario.system.to_dict()
    # The onboard nodes follow the simulator's /clock (their results come from message stamps
    # alone; sim time only governs their logging and any timer). sim_node makes the clock.
    onboard = {'use_sim_time': True}
    params = {'/**': {'ros__parameters': shared},
              'tracker_node': {'ros__parameters': {**scenario.tracker.to_dict(), **onboard}},
              'planner_node': {'ros__parameters': {**scenario.planner.to_dict(), **onboard}},
              'sensing_node': {'ros__parameters': {**scenario.sensing.to_dict(), **onboard}},
              'sim_node': {'ros__parameters': {'scenario_file': str(scenario_path), 'lockstep': 0 if realtime else 1}}}
    path = out / 'params.yaml'
    path.write_text(yaml.safe_dump(params, sort_keys=False))
    return path


def parse_overrides(items: list[str]) -> dict:
    overrides = {}
    for item in items:
        key, sep, value = item.partition('=')
        if not sep or '.' not in key:
            raise ParameterError(f'--set {item!r}: expected SECTION.NAME=VALUE, e.g. planner.alpha=0.8')
        overrides[key] = yaml.safe_load(value)
    return overrides


def _pump(proc: subprocess.Popen, log, echo: bool) -> None:
    for line in proc.stdout:
        log.write(line)
        log.flush()
        if echo and ('slot ' in line or 'done:' in line or 'error' in line.lower()):
            print('  sim: ' + line.split(']: ', 1)[-1].rstrip(), flush=True)


def main(argv: list[str] | None = None) -> int:
    from isac_sim.world import default_scenario_path, load_scenario, scenario_data
    parser = argparse.ArgumentParser(prog='run', description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--out', type=pathlib.Path, default=pathlib.Path('runs/demo'))
    parser.add_argument('--scenario', type=pathlib.Path, default=None, help='scenario YAML (default: paper default)')
    parser.add_argument('--slots', type=int, default=None, help='override run.slots')
    parser.add_argument('--set', action='append', default=[], metavar='SECTION.NAME=VALUE')
    parser.add_argument('--realtime', action='store_true',
                        help='advance a slot every dt of wall time instead of in lockstep with the planner')
    parser.add_argument('--timeout-s', type=float, default=None, help='give up after this long (default: 2 s + dt a slot, plus 60 s)')
    args = parser.parse_args(argv)
    try:
        overrides = parse_overrides(args.set)
        if args.slots is not None:
            overrides['run.slots'] = args.slots
        source = args.scenario or default_scenario_path()
        scenario = load_scenario(source, overrides)
    except (ParameterError, FileNotFoundError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    out = args.out / datetime.datetime.now().strftime('%Y%m%d-%H%M%S-%f')
    out.mkdir(parents=True)
    latest = args.out / 'latest'
    if latest.is_symlink() or not latest.exists():
        latest.unlink(missing_ok=True)
        latest.symlink_to(out.name)
    scenario_path = out / 'scenario.yaml'
    scenario_path.write_text(yaml.safe_dump(scenario_data(source, overrides), sort_keys=False))
    params = node_params_file(scenario, scenario_path, out, args.realtime)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    env.setdefault('ROS_DOMAIN_ID', '42')
    print(f"run '{scenario.name}': {scenario.run.slots} slots, alpha = {scenario.planner.alpha:g}, "
          f"ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}, output {out}", flush=True)
    logs = out / 'logs'
    logs.mkdir()
    procs: dict[str, subprocess.Popen] = {}
    threads = []

    def start(name: str, cmd: list[str], echo: bool = False) -> None:
        log = open(logs / f'{name}.log', 'w')
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
        procs[name] = proc
        thread = threading.Thread(target=_pump, args=(proc, log, echo), daemon=True)
        thread.start()
        threads.append(thread)

    ros_args = ['--ros-args', '--params-file', str(params)]
    started = time.monotonic()
    status = 0
    try:
        start('record', [executable('isac_bringup', 'record'), '--out', str(out / 'bag')])
        for package, name in NODES:
            start(name, [executable(package, name)] + ros_args)
        start('sim_node', [executable('isac_sim', 'sim_node')] + ros_args, echo=True)
        timeout = args.timeout_s or (2.0 + scenario.system.slot_s) * scenario.run.slots + 60.0
        try:
            procs['sim_node'].wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            print(f'error: the run did not finish within {timeout:g} s', file=sys.stderr)
            status = 1
        if procs['sim_node'].returncode not in (0, None):
            print(f"error: sim_node exited with {procs['sim_node'].returncode}; see {logs / 'sim_node.log'}",
                  file=sys.stderr)
            status = 1
        time.sleep(0.5)  # the last slot's messages reach the recorder
    except KeyboardInterrupt:
        print('interrupted: stopping the nodes and closing the bag', file=sys.stderr)
        status = 130
    finally:
        # Nodes first, the recorder last, so that it keeps what they send on the way out.
        for name in [n for n in procs if n != 'record'] + ['record']:
            proc = procs.get(name)
            if proc is not None and proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    proc.kill()
        for thread in threads:
            thread.join(timeout=5)
    exits = {name: proc.returncode for name, proc in procs.items()}
    elapsed = time.monotonic() - started
    if any(code != 0 for code in exits.values()):
        print(f'error: not every process exited cleanly: {exits}', file=sys.stderr)
        status = status or 1
    if not (out / 'bag' / 'metadata.yaml').is_file():
        print('error: no bag was written', file=sys.stderr)
        return status or 1
    from .summary import summarize
    summary = summarize(out / 'bag', scenario.system, out)
    summary['wall_time_s'] = elapsed
    summary['process_exit_codes'] = exits
    (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    print(f"done in {elapsed:.1f} s: mean R_b {summary['mean_rate_bob_mbps']:.3f}, R_w "
          f"{summary['mean_rate_eve_mbps']:.3f}, R_s {summary['mean_secrecy_mbps']:.3f} Mbit/s; secrecy > 0 in "
          f"{summary['fraction_positive_secrecy']:.0%} of slots; tracking RMSE {summary['tracking_rmse_m']:.2f} m")
    print(f'wrote {out}/summary.json, trajectories.png, rates.png and the bag {out}/bag')
    return status


if __name__ == '__main__':
    raise SystemExit(main())
