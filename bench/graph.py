"""Whole-graph benchmark, every node its own process (the `run` entry point): lockstep slots per
second, and in real-time mode the latency from echoes published to waypoint received.

Both are read off the recorder's receive times in the bag, one clock for every topic."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import tempfile

import numpy as np

from bench.common import Row, print_table


def _run(out: pathlib.Path, slots: int, realtime: bool) -> pathlib.Path:
    cmd = [sys.executable, '-m', 'isac_bringup.run', '--out', str(out), '--slots', str(slots)]
    if realtime:
        cmd.append('--realtime')
    subprocess.run(cmd, check=True, env=dict(os.environ, ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID', '88')),
                   stdout=subprocess.DEVNULL)
    return out / 'latest' / 'bag'


def _by_slot(bag, topic, dt):
    from isac_bringup.bag import read_messages
    from isac_common.ros_convert import stamp_s
    from isac_common.slots import slot_of
    times = {}
    for _, _, log_ns, msg, _ in read_messages(bag, [topic]):
        times[slot_of(stamp_s(msg.clock if topic == '/clock' else msg.header.stamp), dt)] = log_ns
    return times


def run(slots: int = 500) -> None:
    dt = 0.1
    with tempfile.TemporaryDirectory() as tmp:
        bag = _run(pathlib.Path(tmp) / 'lockstep', slots, realtime=False)
        clock = _by_slot(bag, '/clock', dt)
        ordered = np.array([clock[n] for n in sorted(clock)], dtype=float) * 1e-9
        # Slot 0 -> 1 also waits for the last DDS endpoint matches of start-up (now and then ~2 s
        # between processes); it is reported on its own row, not mixed into the steady state.
        startup = np.diff(ordered[:2])
        per_slot = np.diff(ordered[1:])
        rate = (len(ordered) - 2) / (ordered[-1] - ordered[1])
        rt_slots = min(slots, 300)
        bag_rt = _run(pathlib.Path(tmp) / 'realtime', rt_slots, realtime=True)
        echoes = _by_slot(bag_rt, '/isac/echoes', dt)
        waypoints = _by_slot(bag_rt, '/isac/uav/waypoint', dt)
        latency_by_slot = {n: (waypoints[n + 1] - echoes[n]) * 1e-9 for n in echoes if n + 1 in waypoints}
        latency = np.array([v for n, v in latency_by_slot.items() if n >= 10])
        latency_startup = np.array([v for n, v in latency_by_slot.items() if n < 10])
    rows = [Row(f'lockstep slot, {slots} slots as processes', per_slot, f'{rate:.1f} slots/s from slot 1 on'),
            Row('lockstep start-up: slot 0 -> slot 1', startup, 'includes the end of DDS discovery'),
            Row(f'real time: echoes out -> waypoint in, slots 10-{rt_slots - 1}', latency,
                f'{len(latency_by_slot)} of {len(echoes)} slots got their waypoint'),
            Row('real time start-up: the same, slots 0-9', latency_startup, 'includes the end of DDS discovery')]
    print_table('Whole graph (sim, sensing, tracker, planner, recorder as processes)', rows)
