"""Whole-graph benchmark, every node its own process (the `run` entry point): lockstep slots per
second, the CPU time a slot costs each process, and in real-time mode the latency from echoes
published to waypoint received.

Slot times are read off the recorder's receive times in the bag, one clock for every topic. CPU
times are sampled from /proc (utime + stime of each of run's child processes) every 0.25 s during
the lockstep run, and taken between the samples nearest slot 10 % and slot 90 % of the run."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

from bench.common import Row, print_table


CPU_SAMPLE_S = 0.25
_TICKS_PER_S = os.sysconf('SC_CLK_TCK')


def _children_cpu_s(parent: int) -> dict[str, float]:
    """CPU seconds so far of each child process of ``parent``, by its program's name."""
    out = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            stat = pathlib.Path(f'/proc/{entry}/stat').read_text()
            argv = pathlib.Path(f'/proc/{entry}/cmdline').read_bytes().split(b'\0')
        except OSError:
            continue  # ended meanwhile
        fields = stat[stat.rindex(')') + 2 :].split()  # after the command name, which may hold spaces
        # The node's program: the first argument after the interpreter that is no option.
        program = next((a for a in argv[1:] if a and not a.startswith(b'-')), argv[0])
        if int(fields[1]) == parent:
            out[pathlib.Path(program.decode(errors='replace')).name] = (
                int(fields[11]) + int(fields[12])
            ) / _TICKS_PER_S
    return out


# radar.model: waveform: the simulator sends each slot's frame (112 KiB), sensing_node's front end
# finds the echoes; with the frames in the bag and without them.
WAVEFORM = ('--set', 'radar.model=waveform')


def _run(out: pathlib.Path, slots: int, realtime: bool, *extra: str) -> tuple[pathlib.Path, list]:
    cmd = [sys.executable, '-m', 'isac_bringup.run', '--out', str(out), '--slots', str(slots), *extra]
    if realtime:
        cmd.append('--realtime')
    proc = subprocess.Popen(
        cmd, env=dict(os.environ, ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID', '88')), stdout=subprocess.DEVNULL
    )
    samples = []  # (wall ns, {process: CPU s})
    while proc.poll() is None:
        samples.append((time.time_ns(), _children_cpu_s(proc.pid)))
        time.sleep(CPU_SAMPLE_S)
    if proc.returncode:
        raise subprocess.CalledProcessError(proc.returncode, cmd)
    return out / 'latest' / 'bag', samples


def _cpu_per_slot(samples: list, slot_times_ns: np.ndarray) -> tuple[dict[str, float], int]:
    """CPU ms a slot of each process between the samples nearest 10 % and 90 % of the slots."""
    lo, hi = slot_times_ns[len(slot_times_ns) // 10], slot_times_ns[len(slot_times_ns) * 9 // 10]
    inside = [s for s in samples if lo <= s[0] <= hi]
    if len(inside) < 2:
        return {}, 0
    (t0, first), (t1, last) = inside[0], inside[-1]
    slots = int(np.searchsorted(slot_times_ns, t1) - np.searchsorted(slot_times_ns, t0))
    return {name: (last[name] - first[name]) * 1e3 / slots for name in last if name in first}, slots


def _by_slot(bag, topic, dt):
    from isac_bringup.bag import read_messages
    from isac_ros.ros_convert import stamp_s
    from isac_common.slots import slot_of

    times = {}
    for _, _, log_ns, msg, _ in read_messages(bag, [topic]):
        times[slot_of(stamp_s(msg.clock if topic == '/clock' else msg.header.stamp), dt)] = log_ns
    return times


def _lockstep(out: pathlib.Path, slots: int, dt: float, *extra: str):
    """(slot 0 -> 1, the later slots' durations, slots/s from slot 1 on, CPU ms a slot per process)."""
    bag, samples = _run(out, slots, False, *extra)
    clock = _by_slot(bag, '/clock', dt)
    ordered = np.array([clock[n] for n in sorted(clock)], dtype=float) * 1e-9
    cpu = _cpu_per_slot(samples, np.array([clock[n] for n in sorted(clock)]))
    # Slot 0 -> 1 also waits for the last DDS endpoint matches of start-up (now and then ~2 s
    # between processes); it is reported on its own row, not mixed into the steady state.
    return np.diff(ordered[:2]), np.diff(ordered[1:]), (len(ordered) - 2) / (ordered[-1] - ordered[1]), cpu


def run(slots: int = 500) -> None:
    dt = 0.1
    with tempfile.TemporaryDirectory() as tmp:
        startup, per_slot, rate, (cpu_ms, cpu_slots) = _lockstep(pathlib.Path(tmp) / 'lockstep', slots, dt)
        # The waveform model side by side, in the same minutes of this machine.
        _, wf_slot, wf_rate, (wf_cpu, _) = _lockstep(pathlib.Path(tmp) / 'waveform', slots, dt, *WAVEFORM)
        _, wfn_slot, wfn_rate, _ = _lockstep(
            pathlib.Path(tmp) / 'waveform-nf', slots, dt, *WAVEFORM, '--without-radar-frames'
        )
        rt_slots = min(slots, 300)
        bag_rt, _ = _run(pathlib.Path(tmp) / 'realtime', rt_slots, realtime=True)
        echoes = _by_slot(bag_rt, '/isac/echoes', dt)
        waypoints = _by_slot(bag_rt, '/isac/uav/waypoint', dt)
        latency_by_slot = {n: (waypoints[n + 1] - echoes[n]) * 1e-9 for n in echoes if n + 1 in waypoints}
        latency = np.array([v for n, v in latency_by_slot.items() if n >= 10])
        latency_startup = np.array([v for n, v in latency_by_slot.items() if n < 10])
    rows = [
        Row(f'lockstep slot, {slots} slots as processes', per_slot, f'{rate:.1f} slots/s from slot 1 on'),
        Row('lockstep start-up: slot 0 -> slot 1', startup, 'includes the end of DDS discovery'),
        Row(f'lockstep slot, radar.model waveform, {slots} slots', wf_slot, f'{wf_rate:.1f} slots/s from slot 1 on'),
        Row(
            'the same, --without-radar-frames (not in the bag)',
            wfn_slot,
            f'{wfn_rate:.1f} slots/s from slot 1 on',
        ),
        Row(
            f'real time: echoes out -> waypoint in, slots 10-{rt_slots - 1}',
            latency,
            f'{len(latency_by_slot)} of {len(echoes)} slots got their waypoint',
        ),
        Row('real time start-up: the same, slots 0-9', latency_startup, 'includes the end of DDS discovery'),
    ]
    print_table('Whole graph (sim, sensing, tracker, planner, recorder as processes)', rows)
    if cpu_ms:
        print(f'\nCPU time a lockstep slot, from /proc over {cpu_slots} slots of the steady state:')
        for name, ms in sorted(cpu_ms.items()):
            print(f'  {name:<16} {ms:5.2f} ms')
        print(f'  {"all":<16} {sum(cpu_ms.values()):5.2f} ms')
    if wf_cpu:
        print('\nThe same, radar.model waveform:')
        for name, ms in sorted(wf_cpu.items()):
            print(f'  {name:<16} {ms:5.2f} ms')
        print(f'  {"all":<16} {sum(wf_cpu.values()):5.2f} ms')
