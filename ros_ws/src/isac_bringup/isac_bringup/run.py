"""run: the whole closed loop, each node its own process through its installed entry point,
recorded to a bag, then a summary and plots.

    run --out runs/demo [--scenario FILE] [--slots N] [--set planner.alpha=0.8] [--realtime]
        [--max-restarts 3 | --no-respawn] [--respawn-delay-s 1] [--namespace uav1] [--foxglove]

With ``--set jammer.enabled=1`` (issue 28) run flies two vehicles: the ISAC UAV's graph in
jammer.isac_namespace (/uav1) and the jammer's jammer_node in jammer.namespace (/uav2), fed over the
link topics, both recorded in the one bag (docs/jammer.md). ``--vehicle isac`` and ``--vehicle
jammer`` split that into two runs, one per vehicle (one per host, on one ROS domain): the ISAC
vehicle's with the simulator and the recorder, the jammer's with its jammer_node alone, which ends
once it has decided the last slot.

Each run writes a fresh folder OUT/<date-time>/ (OUT/latest points at it) holding the bag,
the scenario and parameters it ran with, summary.json, trajectories.png and rates.png.

run supervises its children, as ``launch`` does with ``respawn=True``: an onboard node (sensing,
tracker, planner) that exits or is killed is started again with the same arguments after
``--respawn-delay-s``, at most ``--max-restarts`` times each; a recorder that dies is started again
into the next storage file of the same bag. An onboard node that is alive but silent (stopped,
deadlocked, finalized from outside) is killed and restarted the same way once sim_node declares it
stalled (no status for ``--stall-restart-slots``, 200). Every restart is logged and listed in
summary.json. If
sim_node fails, or a node has used up its restarts, run stops everything and exits 1 naming it.
SIGINT, SIGTERM and SIGHUP all stop a run cleanly: nodes first, the recorder last, each given a
bounded time before it is killed; the bag is closed and summary.json written for the slots that
ran; the exit status is 128 + the signal (130, 143, 129).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field

import yaml

from isac_common import topics
from isac_common.params import (
    EVE_PARAM_PREFIX,
    RADAR_PARAM_PREFIX,
    SENSING_PARAM_PREFIX,
    TRACKER_PARAM_PREFIX,
    JAMMER_PARAM_PREFIX,
    ParameterError,
)
from isac_ros.ros_params import ACK_WAIT_S, RELEASING_TEXT, STACK_DUMP_SIGNAL, SUPERVISOR_ENV, UNACKED_TEXT

NODES = [('isac_sensing', topics.SENSING), ('isac_tracker', topics.TRACKER), ('isac_planner', topics.PLANNER)]
STOP_SIGNALS = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}
# The simulator waits this long at most, once the graph is ready, for the recorder to have matched
# every writer before slot 0: in CI a tracker killed at slot 100 (half a second into a lockstep
# run) had never been matched by the recorder, and its predictions were missing from the bag unsaid.
RECORDER_START_WAIT_S = 30.0
STOP_WAIT_S = 14.0  # a child still there this long after its SIGINT is killed (ros_params.SHUTDOWN_TRACE_S)
# A restarted recorder gets the transient-local history of each writer once it has matched it
# (it logs record.MATCHED_TEXT then): until then stopping a node would lose its history. The
# matching can take a few seconds on a loaded machine; past this bound run stops anyway, warning.
RECORDER_MATCH_TIMEOUT_S = 60.0
# Then each writer has to match it from its side and send its history: the recorder logs
# record.HISTORY_TEXT once every topic of the earlier files has a message again. Past this bound
# run stops anyway, warning (a topic whose writer is gone never comes again).
RECORDER_HISTORY_TIMEOUT_S = 30.0
MATCHED_MARK = 'recorder]: matched every writer'  # [recorder] or [uav1.recorder]
HISTORY_MARK = 'recorder]: received the history of every topic'
DONE_MARK = 'sim_node]: done:'  # [sim_node] or [uav1.sim_node]
JAMMER_DONE_MARK = 'jammer_node]: done:'  # [uav2.jammer_node]: the end of a run of the jammer vehicle alone
# Without a lifecycle driver (the two-host split) run cannot see a restarted node come up: it takes
# a stall declared within this long of the node's start for its start-up.
STARTUP_GRACE_S = 20.0
# Before it starts anything, run looks this long for a graph of the same names on the domain (a
# second run without a namespace would configure the first's nodes and fly its waypoints).
TAKEN_CHECK_S = 1.0
# Kept free in the run folder for what the end of a run writes (the recorder's last chunk and its
# metadata.yaml, sim_node's counters, summary.json, the figures): when the bag fills the disk, run
# gives this back before it stops the nodes. About a tenth of it is used.
RESERVE_BYTES = 512 * 1024
RESERVE_FILE = '.space-reserve'
# run's exit status when it refuses to fly: a bad argument, or names another graph already answers for.
REFUSED = 2


def names_taken_text(names, domain_id: str, namespace: str) -> str:
    """Why a run on names another graph holds is refused, and what to do (before start and at configure)."""
    where = f'namespace {namespace}' if namespace != '/' else 'no namespace'
    return (
        f'{", ".join(names)} already run on ROS_DOMAIN_ID {domain_id} with {where}: another graph is flying '
        'there. Give this run a namespace of its own (--namespace uav2) or another ROS_DOMAIN_ID'
    )


def executable(package: str, name: str) -> str:
    from ament_index_python.packages import get_package_prefix

    path = pathlib.Path(get_package_prefix(package)) / 'lib' / package / name
    if not path.is_file():
        raise FileNotFoundError(f'{path} is missing: build the workspace (make setup)')
    return str(path)


def node_params_file(
    scenario,
    scenario_path: pathlib.Path,
    out: pathlib.Path,
    realtime: bool = False,
    sim_params: dict | None = None,
    namespace: str = '/',
) -> pathlib.Path:
    """One ROS parameter file giving every node (in ``namespace``) the scenario's values."""
    # run stops the simulator itself once it is done: a recorder started late still gets what the
    # simulator's writers hold, which would go with them if it exited at once.
    from .summary import SIM_COUNTERS_FILE

    sim = {
        'scenario_file': str(scenario_path),
        'lockstep': 0 if realtime else 1,
        'exit_when_done': 0,
        'counters_file': str(out / SIM_COUNTERS_FILE),
        'recorder_wait_s': RECORDER_START_WAIT_S,
        **(sim_params or {}),
    }
    shared = scenario.system.to_dict()
    jammer_group = scenario.jammer.to_dict()
    # The onboard nodes follow the simulator's /clock: their results come from message stamps
    # alone, and the clock tells a (re)started node which slot is current (isac_ros.slot_node).
    onboard = {'use_sim_time': True}

    def key(node: str) -> str:  # a node's section, by its fully qualified name when namespaced
        return node if namespace == '/' else f'{namespace}/{node}'

    eve = {f'{EVE_PARAM_PREFIX}{k}': v for k, v in scenario.eve.to_dict().items()}  # both take Eve's group
    radar = {f'{RADAR_PARAM_PREFIX}{k}': v for k, v in scenario.radar.to_dict().items()}
    # The planner's model of its radar (planner.sensing) takes the radar's and sensing's groups.
    sensing = {f'{SENSING_PARAM_PREFIX}{k}': v for k, v in scenario.sensing.to_dict().items()}
    # ... and the tracker's, for what it measures (the range rate's information, with the Doppler).
    tracker = {f'{TRACKER_PARAM_PREFIX}{k}': v for k, v in scenario.tracker.to_dict().items()}
    # ... and the jammer's: with jammer.enabled it plans both UAVs and shares the plan.
    jammer = {f'{JAMMER_PARAM_PREFIX}{k}': v for k, v in jammer_group.items()}
    params = {
        '/**': {'ros__parameters': shared},
        key(topics.TRACKER): {'ros__parameters': {**scenario.tracker.to_dict(), **eve, **onboard}},
        key(topics.PLANNER): {
            'ros__parameters': {
                **scenario.planner.to_dict(),
                **eve,
                **radar,
                **sensing,
                **tracker,
                **jammer,
                **onboard,
            }
        },
        key(topics.SENSING): {'ros__parameters': {**scenario.sensing.to_dict(), **radar, **onboard}},
        key(topics.SIM): {'ros__parameters': sim},
        # A waveform run's view shows its range-Doppler maps; a jammer run's, the jammer.
        key('foxglove_view'): {'ros__parameters': {**radar, **jammer}},
    }
    if scenario.jammer.enabled:  # the jammer vehicle's node, in its own namespace
        jammer_ns = topics.normalise_namespace(scenario.jammer.namespace)
        # Its last slot: a run of the jammer vehicle alone ends once it has decided it.
        last = {'last_slot': scenario.run.slots - 1}
        params[f'{jammer_ns}/{topics.JAMMER}'] = {'ros__parameters': {**jammer_group, **last, **onboard}}
    path = out / 'params.yaml'
    path.write_text(yaml.safe_dump(params, sort_keys=False))
    return path


def _follow(
    proc: subprocess.Popen, log_path: pathlib.Path, echo: bool, marks: dict[str, threading.Event], on_line=None
) -> None:
    """Read a child's log as it writes it, setting the event of each mark that a line carries. The
    child writes the file itself: its log survives run, and a full disk or a dead reader never
    blocks it on a pipe."""
    with open(log_path, errors='replace') as log:
        partial = ''
        while True:
            chunk = log.readline()
            if not chunk:
                if proc.poll() is not None:
                    chunk = log.read()  # what it wrote before it exited
                    if not chunk:
                        return
                else:
                    time.sleep(0.05)
                    continue
            partial += chunk
            if not partial.endswith('\n') and proc.poll() is None:
                continue
            line, partial = partial, ''
            for mark, event in marks.items():
                if mark in line:
                    event.set()
            if on_line is not None:
                on_line(line)
            if echo and any(word in line for word in ('slot ', 'done:', 'rror', 'degraded', 'lockstep again')):
                print('  sim: ' + line.split(']: ', 1)[-1].rstrip(), flush=True)


def _die_with_supervisor(supervisor_pid: int):
    """A child's pre-exec step: the kernel sends it SIGTERM when run dies, even by SIGKILL, so that
    no node outlives its supervisor (each stops cleanly on SIGTERM, the recorder closing its bag).
    Each child also watches its parent itself (ros_params.SUPERVISOR_ENV)."""

    def prepare() -> None:
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != supervisor_pid:  # run died before the request took: stop at once
            os.kill(os.getpid(), signal.SIGTERM)

    return prepare


def _any_cause(entry: dict, prefix: str) -> bool:
    return any(cause.startswith(prefix) for cause in entry['causes'])


def lost_text(lost: dict[str, dict]) -> str:
    """One line for summary.json's recording_lost entries: how many, of what, where, and why."""
    total = sum(entry['messages'] for entry in lost.values())
    spans = [entry['slots'] for entry in lost.values() if None not in entry['slots']]
    first = min((span[0] for span in spans), default='?')
    last = max((span[1] for span in spans), default='?')
    causes = sorted({cause for entry in lost.values() for cause in entry['causes']})
    return (
        f'the bag lacks {total} messages of {len(lost)} topics ({", ".join(sorted(lost))}), around slots '
        f"{first}-{last}: {'; '.join(causes)} (per topic in summary.json's recording_lost)"
    )


def unacknowledged_text(unacknowledged: dict[str, list[str]]) -> str:
    """One line for summary.json's unacknowledged_at_exit: which nodes stopped before a reader (the
    recorder, as a rule) had taken all they sent, and on which topics."""
    nodes = sorted({node for names in unacknowledged.values() for node in names})
    return (
        f'{", ".join(nodes)} stopped before every reader acknowledged what they sent on '
        f'{", ".join(unacknowledged)}: the bag may lack their last messages (a recorder stalled for '
        f'longer than {ACK_WAIT_S:g} s)'
    )


def exit_text(code: int | None) -> str:
    if code is not None and code < 0:
        return f'signal {signal.Signals(-code).name}'
    return f'status {code}'


@dataclass
class Child:
    name: str
    cmd: list[str]
    restart_cmd: list[str]
    env: dict
    respawn: bool
    echo: bool
    managed: str | None = None  # a lifecycle node's name: driven to active at each start
    proc: subprocess.Popen | None = None
    drive_error: str | None = None
    names_taken: list[str] | None = None  # configure found another graph's nodes of our names
    restarts: int = 0
    restart_due: float | None = None
    stalled: str | None = None  # why the simulator asked for a restart of this live process
    # This process is configured and active (or, with no driver, has had the time to be): a stall
    # declared before that is its start-up, not a stall, and a kill then would only start it over.
    up: threading.Event = field(default_factory=threading.Event)
    up_at: float = 0.0  # when this process was configured and active (monotonic s)
    spawned_at: float = 0.0
    log_path: pathlib.Path | None = None  # this process's log (stdout and stderr)
    done: threading.Event = field(default_factory=threading.Event)  # the simulator's last slot
    matched: threading.Event = field(default_factory=threading.Event)  # this recorder process's match
    history: threading.Event = field(default_factory=threading.Event)  # and its writers' histories
    threads: list[threading.Thread] = field(default_factory=list)


def said_done(log_path: pathlib.Path | None) -> bool:
    """The process said RELEASING_TEXT (ros_params.run_node): its work was done when it hung."""
    try:
        return RELEASING_TEXT in log_path.read_text(errors='replace')[-64 * 1024 :]
    except (OSError, AttributeError):
        return False


STACK_DUMP_LINES = 120  # at most this many lines of a hung child's stacks go to run's own output


def last_stack_dump(log_path: pathlib.Path | None) -> list[str]:
    """The last block of faulthandler's thread stacks at the end of a log (at most STACK_DUMP_LINES).

    A child that hangs in its teardown is seen once in hundreds of runs; its stacks in run's own
    output reach a CI log, where the child's log file does not."""
    try:
        lines = log_path.read_text(errors='replace').splitlines()[-4 * STACK_DUMP_LINES :]
    except (OSError, AttributeError):
        return ['(its log could not be read)']
    dump_line = re.compile(r'^(Thread 0x|Current thread 0x|  File |  <no Python frame>|  \.\.\.|$)')
    start = len(lines)
    while start > 0 and dump_line.match(lines[start - 1]):
        start -= 1
    block = [line for line in lines[start:] if line]
    return block[-STACK_DUMP_LINES:] or ['(no stacks in its log)']


class Supervisor:
    """Starts, watches, restarts and stops the run's processes. It sees processes, not ROS."""

    def __init__(
        self, logs: pathlib.Path, max_restarts: int, respawn_delay_s: float, driver=None, fresh_grace_s: float = 0.0
    ) -> None:
        self.logs = logs
        self.driver = driver  # a LifecycleDriver, or None when the managed nodes start themselves
        self.max_restarts, self.respawn_delay_s = max_restarts, respawn_delay_s
        # How long a process that has just come up may still be blamed for silence that began
        # before it: the simulator counts a node's silence from its last status, which for a
        # restarted node is its dead predecessor's. Its first status needs discovery of the new
        # process, seconds under load; a declaration in that time would kill it as it starts
        # (CI9 of 2026-12-18: two restarts for one kill). A process up for longer than the
        # stall limit's own length of wall time is held to the declaration.
        self.fresh_grace_s = fresh_grace_s
        self.children: dict[str, Child] = {}
        # Children killed at the stop after they had said their work was done (said_done): their
        # DDS release hung. Counted and named; their exit codes stay as they were (-9).
        self.release_hung: list[str] = []
        self.events: list[dict] = []
        # topic -> the nodes that stopped before every reader acknowledged what they sent on it
        self.unacknowledged: dict[str, set[str]] = {}

    def start(
        self,
        name: str,
        cmd: list[str],
        env: dict,
        *,
        restart_cmd: list[str] | None = None,
        respawn: bool = True,
        echo: bool = False,
        managed: str | None = None,
    ) -> subprocess.Popen:
        child = Child(name, cmd, restart_cmd or cmd, env, respawn, echo, managed)
        self.children[name] = child
        self._spawn(child, child.cmd)
        return child.proc

    def _spawn(self, child: Child, cmd: list[str]) -> None:
        suffix = f'.{child.restarts}' if child.restarts else ''
        log_path = self.logs / f'{child.name}{suffix}.log'
        # A session of its own: a Ctrl-C in the terminal reaches run alone, which then stops the
        # children in order (nodes first, the recorder last) instead of all at once.
        with open(log_path, 'w') as log:
            child.proc = subprocess.Popen(
                cmd,
                stdout=log,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                text=True,
                env=dict(child.env, **{SUPERVISOR_ENV: str(os.getpid())}),
                start_new_session=True,
                preexec_fn=_die_with_supervisor(os.getpid()),
            )
        child.matched = threading.Event()  # per process: a restarted recorder matches anew
        child.history = threading.Event()
        child.up, child.spawned_at, child.log_path = threading.Event(), time.monotonic(), log_path
        marks = {
            DONE_MARK: child.done,
            JAMMER_DONE_MARK: child.done,
            MATCHED_MARK: child.matched,
            HISTORY_MARK: child.history,
        }
        thread = threading.Thread(
            target=_follow, args=(child.proc, log_path, child.echo, marks, self._on_line), daemon=True
        )
        thread.start()
        child.threads.append(thread)
        if child.managed and self.driver is not None:
            # A managed node starts unconfigured, and so does one restarted after a crash.
            drive = threading.Thread(target=self._bring_up, args=(child, child.proc, str(log_path)), daemon=True)
            drive.start()
            child.threads.append(drive)

    def _on_line(self, line: str) -> None:
        """A child's log line that run acts on: a node that stopped before its readers had all it
        sent (UNACKED_TEXT), or sim_node naming an onboard node that has gone silent."""
        from isac_sim.sim_node import STALL_TEXT

        if f']: {UNACKED_TEXT}' in line:
            head, names = line.split(f']: {UNACKED_TEXT}', 1)
            node = head.rsplit('[', 1)[-1]
            for topic in names.split(','):
                if topic.strip():
                    self.unacknowledged.setdefault(topic.strip(), set()).add(node)
            return
        if f']: {STALL_TEXT}' not in line:
            return
        words = line.split(f']: {STALL_TEXT}', 1)[1].split()
        child = self.children.get(words[0]) if words else None
        if child is None or not child.managed:
            return
        now = time.monotonic()
        if child.up.is_set() and now - child.up_at < self.fresh_grace_s:
            print(
                f'  run: {child.name} is silent but came up only {now - child.up_at:.1f} s ago: '
                'left to send its first status',
                flush=True,
            )
            return
        started = child.up.is_set() or (self.driver is None and now - child.spawned_at > STARTUP_GRACE_S)
        if started:
            child.stalled = line.split(f']: {STALL_TEXT}', 1)[1].strip()
        else:
            print(f'  run: {child.name} is silent but still starting up: left to come up', flush=True)

    def _respawn(self, child: Child) -> None:
        child.restart_due = None
        child.restarts += 1
        self._spawn(child, child.restart_cmd)

    def _bring_up(self, child: Child, proc: subprocess.Popen, log_path: str) -> None:
        from .lifecycle import LifecycleError

        started = time.monotonic()
        try:
            self.driver.bring_up(child.managed)
        except Exception as exc:  # LifecycleError, or the driver failing under a run that stops
            if proc is not child.proc or proc.poll() is not None or not self.driver.context.ok():
                return  # that process is gone (its restart is driven anew), or the run is ending
            reason = next(
                (
                    line.split('configure failed: ', 1)[1].strip()
                    for line in open(log_path, errors='replace')
                    if 'configure failed: ' in line
                ),
                None,
            )
            text = str(exc) if isinstance(exc, LifecycleError) else f'{child.managed}: bringing it up failed: {exc!r}'
            twice = self.driver.nodes_twice()
            if twice:  # the check before start missed the other graph (discovery is slow under load)
                child.names_taken = twice
                reason = names_taken_text(twice, os.environ.get('ROS_DOMAIN_ID', '0'), self.driver.node.get_namespace())
            child.drive_error = text + (f': {reason}' if reason else '')
            return
        if proc is child.proc:
            child.up_at = time.monotonic()
            child.up.set()
        if child.restarts:
            print(
                f'  run: {child.name} configured and active again {time.monotonic() - started:.1f} s after its restart',
                flush=True,
            )

    def names_taken(self) -> list[str]:
        return sorted({name for child in self.children.values() for name in child.names_taken or ()})

    def poll(self) -> str | None:
        """Restart what died (after the respawn delay); return why the run must stop, or None."""
        now = time.monotonic()
        if self.driver is not None and any(
            c.managed and not c.restarts and not c.up.is_set() for c in self.children.values()
        ):
            # Until the first bring-up is done (later, a restarted node's dead twin lingers in the
            # graph until its lease ends): a second graph seen even briefly is remembered, and
            # named if a transition fails because one of its nodes answered.
            self.driver.look_for_twins()
        for child in self.children.values():
            if child.drive_error is not None:
                return f'{child.drive_error}; see {self.logs}'
            if child.restart_due is not None:
                if now >= child.restart_due:
                    self._respawn(child)
                continue
            code = child.proc.poll()
            if code is None and child.stalled is not None and child.respawn:
                # Alive but not doing its part (stopped, deadlocked, finalized from outside):
                # killed by its PID (SIGKILL ends a stopped process too) and restarted as if it died.
                print(f'  run: {child.name} stalled ({child.stalled}): killed', flush=True)
                child.proc.kill()
                continue
            if code is None or not child.respawn:
                continue
            if child.restarts >= self.max_restarts:
                limit = (
                    'respawn is off (--no-respawn)'
                    if self.max_restarts == 0
                    else f'has used all {self.max_restarts} restarts (--max-restarts)'
                )
                return f'{child.name} exited with {exit_text(code)} and {limit}; see {self.logs}'
            self.events.append(
                {
                    'node': child.name,
                    'pid': child.proc.pid,  # as its statuses name it (process_id): the summary finds its last slot by it
                    'exit_code': code,
                    'restart': child.restarts + 1,
                    'died_at_unix_s': time.time(),
                    'stalled': child.stalled is not None,
                }
            )
            child.stalled = None
            print(
                f'  run: {child.name} exited with {exit_text(code)}: restart {child.restarts + 1} of '
                f'{self.max_restarts} in {self.respawn_delay_s:g} s',
                flush=True,
            )
            child.restart_due = now + self.respawn_delay_s
        return None

    def stop_all(self) -> None:
        """Nodes first, the recorder last, so that it keeps what they send on the way out; a
        recorder that was restarted is first given the time to match every writer."""
        recorder = self.children.get('record')
        if recorder is not None and recorder.restart_due is not None:
            # The run ends inside the recorder's respawn delay: start it now, or the nodes' history
            # since it died would be lost with them.
            self._respawn(recorder)
        if recorder is not None and recorder.restarts and recorder.proc.poll() is None:
            waited = time.monotonic()
            if not recorder.matched.wait(RECORDER_MATCH_TIMEOUT_S):
                print(
                    f'warning: the restarted recorder did not match every writer within '
                    f'{RECORDER_MATCH_TIMEOUT_S:g} s; the bag may miss what was published while it was down',
                    file=sys.stderr,
                    flush=True,
                )
            elif recorder.history.wait(RECORDER_HISTORY_TIMEOUT_S):
                print(
                    f"  run: the restarted recorder matched every writer and received every topic's history "
                    f'{time.monotonic() - waited:.1f} s after the run ended',
                    flush=True,
                )
            else:
                print(
                    f"warning: the restarted recorder matched every writer but not every topic's history "
                    f'came within {RECORDER_HISTORY_TIMEOUT_S:g} s; see {self.logs}/record.*.log',
                    file=sys.stderr,
                    flush=True,
                )
        groups = (
            [c for c in self.children.values() if c.name != 'record'],
            [c for c in self.children.values() if c.name == 'record'],
        )
        for group in groups:
            running = [c for c in group if c.proc.poll() is None]
            for child in running:
                child.proc.send_signal(signal.SIGINT)
            deadline = time.monotonic() + STOP_WAIT_S
            for child in running:
                try:
                    child.proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
                except subprocess.TimeoutExpired:
                    # Where it hangs goes to its log first (run_node dumps its stacks on this signal).
                    child.proc.send_signal(STACK_DUMP_SIGNAL)
                    time.sleep(1.0)
                    stacks = last_stack_dump(child.log_path)
                    if said_done(child.log_path):
                        self.release_hung.append(child.name)
                    what = (
                        'had done its work but hung releasing its DDS entities'
                        if child.name in self.release_hung
                        else f'did not stop within {STOP_WAIT_S:g} s'
                    )
                    print(
                        f"  run: {child.name} {what}: killed; its threads' stacks (from the end of {child.log_path}):",
                        *(f'    {line}' for line in stacks),
                        sep='\n',
                        flush=True,
                    )
                    child.proc.kill()
                    child.proc.wait()
        for child in self.children.values():
            # A release that bounded itself (ros_params.RELEASE_LIMIT_S: stacks dumped, status 1),
            # at this stop or at an exit of its own before it: its work was done.
            code = child.proc.returncode if child.proc is not None else None
            if code not in (0, None) and child.name not in self.release_hung and said_done(child.log_path):
                self.release_hung.append(child.name)
                print(
                    f'  run: {child.name} had done its work but hung releasing its DDS entities, and ended itself '
                    f"(status {code}); its threads' stacks (from the end of {child.log_path}):",
                    *(f'    {line}' for line in last_stack_dump(child.log_path)),
                    sep='\n',
                    flush=True,
                )
        for child in self.children.values():
            for thread in child.threads:
                thread.join(timeout=5)

    def exit_codes(self) -> dict[str, int | None]:
        return {name: child.proc.returncode for name, child in self.children.items()}


VEHICLES = ('both', 'isac', 'jammer')


@dataclass
class RunPlan:
    """What a run flies, checked before anything starts."""

    args: argparse.Namespace
    scenario: object  # isac_sim.world.Scenario
    source: pathlib.Path
    overrides: dict
    namespace: str


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """run's command line (its --help is the module docstring)."""
    parser = argparse.ArgumentParser(
        prog='run', description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument('--out', type=pathlib.Path, default=pathlib.Path('runs/demo'))
    parser.add_argument('--scenario', type=pathlib.Path, default=None, help='scenario YAML (default: paper default)')
    parser.add_argument('--slots', type=int, default=None, help='override run.slots')
    parser.add_argument('--set', action='append', default=[], metavar='SECTION.NAME=VALUE')
    parser.add_argument(
        '--realtime',
        action='store_true',
        help='advance a slot every dt of wall time instead of in lockstep with the planner',
    )
    parser.add_argument(
        '--timeout-s', type=float, default=None, help='give up after this long (default: 2 s + dt a slot, plus 60 s)'
    )
    parser.add_argument(
        '--lockstep-timeout-s',
        type=float,
        default=None,
        help="lockstep: after this long without a waypoint the run goes degraded (sim_node's lockstep_timeout_s)",
    )
    parser.add_argument(
        '--stall-restart-slots',
        type=int,
        default=None,
        metavar='N',
        help='restart an onboard node that has sent no status for N slots while the simulator '
        "flies on (sim_node's stall_restart_slots, default 200; 0: never)",
    )
    parser.add_argument(
        '--no-graph-check',
        action='store_true',
        help='lockstep: only the timeout makes the run degraded, not a node missing from the graph',
    )
    parser.add_argument(
        '--without-radar-frames',
        action='store_true',
        help='leave the received radar frames (radar.model: waveform, 112 KiB a slot) out of the bag',
    )
    parser.add_argument('--max-restarts', type=int, default=3, help='restarts allowed per node (default 3)')
    parser.add_argument(
        '--no-respawn', action='store_true', help='stop the run when a node dies instead of restarting it'
    )
    parser.add_argument('--respawn-delay-s', type=float, default=1.0, help='wait before a restart (default 1 s)')
    parser.add_argument(
        '--namespace',
        default='/',
        metavar='NS',
        help='run the whole graph under this ROS namespace (one per UAV: uav1, uav2, ...)',
    )
    parser.add_argument(
        '--foxglove',
        action='store_true',
        help='serve a live Foxglove view of the run on ws://127.0.0.1:PORT (foxglove_view)',
    )
    parser.add_argument(
        '--foxglove-port',
        type=int,
        default=None,
        metavar='PORT',
        help="the view's port (default: foxglove_view's port parameter, 8765)",
    )
    parser.add_argument(
        '--sim-netns',
        default=None,
        metavar='NAME',
        help='start sim_node and the recorder inside this network namespace (needs --onboard-netns)',
    )
    parser.add_argument(
        '--onboard-netns',
        default=None,
        metavar='NAME',
        help='start the onboard nodes inside this network namespace: the two-host split',
    )
    parser.add_argument(
        '--vehicle',
        choices=VEHICLES,
        default='both',
        help="a jammer run's (jammer.enabled): which vehicle's nodes this run starts: both (default), "
        "isac (the ISAC UAV's, the simulator and the recorder) or jammer (its jammer_node alone): two "
        'runs, one per vehicle, on one ROS domain',
    )
    parser.add_argument(
        '--jammer-netns',
        default=None,
        metavar='NAME',
        help="a jammer run's (jammer.enabled): start the jammer vehicle's jammer_node inside this network "
        "namespace, another than --onboard-netns (the ISAC vehicle's); --sim-netns is either's",
    )
    return parser.parse_args(argv)


def check_args(args: argparse.Namespace) -> RunPlan:
    """Every argument against its range and the scenario loaded, or a ParameterError naming the bad value."""
    from isac_sim.world import default_scenario_path, load_scenario

    if args.max_restarts < 0:
        raise ParameterError(f'--max-restarts = {args.max_restarts} must be >= 0')
    if not args.respawn_delay_s >= 0:
        raise ParameterError(f'--respawn-delay-s = {args.respawn_delay_s} must be >= 0')
    try:
        namespace = topics.normalise_namespace(args.namespace)
    except ValueError as exc:
        raise ParameterError(f'--namespace: {exc}') from None
    if (args.sim_netns is None) != (args.onboard_netns is None):
        raise ParameterError('--sim-netns and --onboard-netns go together: the graph is split across both')
    if args.foxglove_port is not None:
        from isac_common.params import FoxgloveViewParams

        FoxgloveViewParams(port=args.foxglove_port)  # its range, with its message
    if args.lockstep_timeout_s is not None:
        from isac_common.params import SimNodeParams

        SimNodeParams(lockstep_timeout_s=args.lockstep_timeout_s)  # its range, with its message
    if args.stall_restart_slots is not None:
        from isac_common.params import SimNodeParams

        SimNodeParams(stall_restart_slots=args.stall_restart_slots)
    from isac_sim.world import check_graph_run, parse_overrides

    overrides = parse_overrides(args.set)
    if args.slots is not None:
        overrides['run.slots'] = args.slots
    source = args.scenario or default_scenario_path()
    scenario = load_scenario(source, overrides)
    check_graph_run(scenario)
    if args.vehicle != 'both' and not scenario.jammer.enabled:
        raise ParameterError(f"--vehicle {args.vehicle}: a jammer run's (--set jammer.enabled=1)")
    if args.vehicle == 'jammer' and args.sim_netns:
        raise ParameterError(
            "--vehicle jammer starts the jammer vehicle's node alone: --sim-netns / --onboard-netns are the "
            "ISAC vehicle's run's; give --jammer-netns"
        )
    if args.vehicle == 'isac' and args.jammer_netns:
        raise ParameterError(
            f"--vehicle isac starts no jammer_node: --jammer-netns {args.jammer_netns} is the jammer vehicle's run's"
        )
    if scenario.jammer.enabled:
        # Two vehicles, each in its namespace: the ISAC UAV's is the scenario's, one definition.
        isac_ns = topics.normalise_namespace(scenario.jammer.isac_namespace)
        if namespace not in ('/', isac_ns):
            raise ParameterError(
                f"--namespace {args.namespace}: with jammer.enabled = 1 the ISAC vehicle's namespace is "
                f'jammer.isac_namespace = {scenario.jammer.isac_namespace!r}; set that instead '
                f'(--set jammer.isac_namespace={namespace.strip("/")})'
            )
        if args.vehicle == 'both' and args.sim_netns and not args.jammer_netns:
            raise ParameterError(
                "--sim-netns / --onboard-netns with jammer.enabled = 1: name the jammer vehicle's network "
                'namespace too (--jammer-netns), one per vehicle, the simulator in either'
            )
        if args.jammer_netns and args.vehicle == 'both':
            if not args.sim_netns:
                raise ParameterError(
                    f"--jammer-netns {args.jammer_netns}: goes with --onboard-netns (the ISAC vehicle's) and "
                    "--sim-netns (either vehicle's)"
                )
            if args.jammer_netns == args.onboard_netns:
                raise ParameterError(
                    f'--jammer-netns {args.jammer_netns} is --onboard-netns: each vehicle in a namespace of its own'
                )
            if args.sim_netns not in (args.onboard_netns, args.jammer_netns):
                raise ParameterError(
                    f'--sim-netns {args.sim_netns}: with two vehicles the simulator flies in one of theirs '
                    f'(--onboard-netns {args.onboard_netns} or --jammer-netns {args.jammer_netns})'
                )
        namespace = isac_ns
    elif args.jammer_netns:
        raise ParameterError(f"--jammer-netns {args.jammer_netns}: a jammer run's (--set jammer.enabled=1)")
    return RunPlan(args, scenario, source, overrides, namespace)


def make_run_folder(plan: RunPlan, out: pathlib.Path) -> None:
    """``out`` (OUT/<date-time>/) with the scenario it flies and the space reserve; OUT/latest
    points at it. An OSError (a read-only or full --out) leaves nothing behind."""
    from isac_sim.world import scenario_data

    args = plan.args
    scenario_path = out / 'scenario.yaml'
    try:
        out.mkdir(parents=True)
        (out / RESERVE_FILE).write_bytes(bytes(RESERVE_BYTES))
        scenario_path.write_text(yaml.safe_dump(scenario_data(plan.source, plan.overrides), sort_keys=False))
        latest = args.out / 'latest'
        if latest.is_symlink() or not latest.exists():
            latest.unlink(missing_ok=True)
            latest.symlink_to(out.name)
    except OSError:
        shutil.rmtree(out, ignore_errors=True)
        raise


@dataclass
class Launch:
    """How each child starts: the environment, the command prefix (a network namespace) and the
    ROS arguments of the simulator's side (sim_node, the recorder, the view) and of the onboard side."""

    env: dict
    sim_env: dict
    onboard_env: dict
    sim_prefix: list[str]
    onboard_prefix: list[str]
    remaps: list[str]
    ros_args: list[str]
    onboard_args: list[str]
    # A jammer run's jammer vehicle: its network namespace (--jammer-netns) or the onboard side's.
    jammer_prefix: list[str]


def launch_settings(plan: RunPlan, out: pathlib.Path) -> Launch:
    """The nodes' parameter file in ``out`` and how each child is started."""
    args, scenario, namespace = plan.args, plan.scenario, plan.namespace
    scenario_path = out / 'scenario.yaml'
    sim_params = {'graph_check': 0 if args.no_graph_check else 1}
    if args.lockstep_timeout_s is not None:
        sim_params['lockstep_timeout_s'] = args.lockstep_timeout_s
    if args.stall_restart_slots is not None:
        sim_params['stall_restart_slots'] = args.stall_restart_slots
    params = node_params_file(scenario, scenario_path, out, args.realtime, sim_params, namespace)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    env.setdefault('ROS_DOMAIN_ID', '42')
    sim_prefix, onboard_prefix, sim_env, onboard_env = [], [], env, env
    jammer_prefix: list[str] = []
    if args.sim_netns or args.jammer_netns:
        # Inside a network namespace of its own, a process's subnet is the veth link to the other
        # namespace and nothing else: discovery goes across that link only. UDP only: processes of
        # one machine would otherwise exchange data through shared memory, around the link.
        split = dict(env, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
        sim_prefix, onboard_prefix = (
            ['ip', 'netns', 'exec', args.sim_netns] if args.sim_netns else [],
            ['ip', 'netns', 'exec', args.onboard_netns] if args.onboard_netns else [],
        )
        sim_env = onboard_env = split
        jammer_prefix = ['ip', 'netns', 'exec', args.jammer_netns] if args.jammer_netns else onboard_prefix
    # Every run flies a simulated world of its own, with a time of its own: under a namespace its
    # clock goes there too, so that two runs on one domain do not follow each other's time.
    remaps = (
        []
        if namespace == '/'
        else ['-r', f'__ns:={namespace}', '-r', f'{topics.CLOCK.name}:={namespace}{topics.CLOCK.name}']
    )
    ros_args = ['--ros-args', '--params-file', str(params)] + remaps
    onboard_args = ros_args
    if args.onboard_netns or args.jammer_netns:
        # run's own process stays in the host's namespace, which the split graph cannot reach:
        # there the onboard nodes configure and activate themselves (their autostart).
        onboard_args = ros_args + ['-p', 'autostart:=1']
    return Launch(env, sim_env, onboard_env, sim_prefix, onboard_prefix, remaps, ros_args, onboard_args, jammer_prefix)


def supervise(plan: RunPlan, out: pathlib.Path, launch: Launch, supervisor: Supervisor, stop: dict) -> int:
    """Start every child and watch the run until the simulator's last slot (a run of the jammer
    vehicle alone: its node's), a stop signal, a failure or the timeout; then stop them all (nodes
    first, the recorder last). Its exit status so far."""
    args, scenario = plan.args, plan.scenario
    ros_args, onboard_args = launch.ros_args, launch.onboard_args
    started = time.monotonic()
    status = 0
    jammer_ns = topics.normalise_namespace(scenario.jammer.namespace) if scenario.jammer.enabled else None
    isac_vehicle, jammer_vehicle = args.vehicle in ('both', 'isac'), args.vehicle in ('both', 'jammer')
    try:
        if isac_vehicle:
            start_isac_vehicle(plan, out, launch, supervisor)
        if jammer_ns is not None and jammer_vehicle:
            # The jammer vehicle: its node in its namespace, on the one world's clock (the ISAC
            # run's, remapped as the ISAC nodes' is). Driven by its absolute name.
            jammer_args = ros_args[:3] + [
                '-r',
                f'__ns:={jammer_ns}',
                '-r',
                f'{topics.CLOCK.name}:={plan.namespace}{topics.CLOCK.name}',
            ]
            # Split across network namespaces it configures and activates itself, as the onboard nodes do.
            jammer_args += onboard_args[len(ros_args) :]
            supervisor.start(
                topics.JAMMER,
                launch.jammer_prefix + [executable('isac_planner', topics.JAMMER)] + jammer_args,
                launch.onboard_env,
                managed=f'{jammer_ns}/{topics.JAMMER}',
            )
        if isac_vehicle:
            ended_by = 'sim_node'
            sim = supervisor.start(
                'sim_node',
                launch.sim_prefix + [executable('isac_sim', 'sim_node')] + ros_args,
                launch.sim_env,
                respawn=False,
                echo=True,
            )
        else:
            ended_by, sim = topics.JAMMER, None  # the jammer vehicle alone: its node's last slot ends it
        done = supervisor.children[ended_by].done
        timeout = args.timeout_s or (2.0 + scenario.system.slot_s) * scenario.run.slots + 60.0
        while True:
            if stop['signal'] is not None:
                print(
                    f'{signal.Signals(stop["signal"]).name}: stopping the nodes'
                    + (' and closing the bag' if isac_vehicle else ''),
                    file=sys.stderr,
                    flush=True,
                )
                status = STOP_SIGNALS[stop['signal']]
                break
            if done.is_set():
                time.sleep(0.5)  # the last slot's messages reach the recorder; stop_all stops sim_node
                break
            if sim is not None and sim.poll() is not None:
                print(
                    f'error: sim_node exited with {exit_text(sim.returncode)} before its last slot; see '
                    f'{supervisor.logs / "sim_node.log"}',
                    file=sys.stderr,
                )
                status = 1
                break
            problem = supervisor.poll()
            if problem is not None:
                print(f'error: {problem}: stopping the run', file=sys.stderr, flush=True)
                status = REFUSED if supervisor.names_taken() else 1
                break
            if time.monotonic() - started > timeout:
                print(f'error: the run did not finish within {timeout:g} s', file=sys.stderr)
                status = 1
                break
            time.sleep(0.05)
    finally:
        (out / RESERVE_FILE).unlink(missing_ok=True)  # room for what the stopping nodes write
        supervisor.stop_all()
    return status


def start_isac_vehicle(plan: RunPlan, out: pathlib.Path, launch: Launch, supervisor: Supervisor) -> None:
    """The recorder, the ISAC vehicle's onboard nodes and the view (not the simulator, which
    starts last: it waits for the graph)."""
    args, scenario = plan.args, plan.scenario
    jammer_ns = topics.normalise_namespace(scenario.jammer.namespace) if scenario.jammer.enabled else None
    recorder = launch.sim_prefix + [executable('isac_bringup', 'record'), '--out', str(out / 'bag')]
    recorder += ['--without-radar-frames'] if args.without_radar_frames else []
    recorder += ['--jammer-namespace', jammer_ns] if jammer_ns is not None else []
    recorder_ros = ['--ros-args'] + launch.remaps if launch.remaps else []
    supervisor.start(
        'record', recorder + recorder_ros, launch.sim_env, restart_cmd=recorder + ['--append'] + recorder_ros
    )
    for package, name in NODES:
        supervisor.start(
            name,
            launch.onboard_prefix + [executable(package, name)] + launch.onboard_args,
            launch.onboard_env,
            managed=name,
        )
    if args.foxglove:
        view = [executable('isac_bringup', 'foxglove_view')] + launch.ros_args
        if args.foxglove_port is not None:
            view += ['-p', f'port:={args.foxglove_port}']
        supervisor.start('foxglove_view', launch.sim_prefix + view, launch.sim_env)


def done_text(summary: dict, elapsed: float) -> str:
    """run's last word on a flight: the rates, the tracking and the restarts, from summary.json."""
    restarted = ', '.join(f'{e["node"]} at slot {e["slot"]}' for e in summary['restarts'])
    if summary['slots']:
        rmse = summary['tracking_rmse_m']
        return (
            f'done in {elapsed:.1f} s: mean R_b {summary["mean_rate_bob_mbps"]:.3f}, R_w '
            f'{summary["mean_rate_eve_mbps"]:.3f}, R_s {summary["mean_secrecy_mbps"]:.3f} Mbit/s; secrecy > 0 in '
            f'{summary["fraction_positive_secrecy"]:.0%} of slots; tracking RMSE '
            + (f'{rmse:.2f} m' if rmse is not None else 'none (no tracked slot)')
            + (
                f"; Eve's track: median error {summary['eve_tracking_median_error_m']:.1f} m, usable in "
                f'{summary["eve_track_usable_fraction"]:.0%} of slots'
                if summary['eve_tracking_median_error_m'] is not None
                else ''
            )
            + (
                f'; the jammer sent {summary["jammer_mean_power_w"] * 1e3:.2f} mW on average'
                if summary.get('jammer_mean_power_w') is not None
                else ''
            )
            + (f'; restarted: {restarted}' if restarted else '')
        )
    return f'done in {elapsed:.1f} s: the bag holds no whole slot to summarise'


def finish(
    plan: RunPlan, out: pathlib.Path, launch: Launch, supervisor: Supervisor, status: int, elapsed: float
) -> int:
    """After the children have stopped: the refusal if another graph had our names, else the bag
    checked and closed, summary.json and the figures, and every loss said. The run's exit status."""
    scenario, namespace, env = plan.scenario, plan.namespace, launch.env
    exits = supervisor.exit_codes()
    unclean = {name: code for name, code in exits.items() if code != 0 and name not in supervisor.release_hung}
    if supervisor.release_hung:
        print(
            f'warning: {", ".join(supervisor.release_hung)} had done their work but hung releasing their DDS '
            'entities at the stop, and were killed (nothing lost; summary.json release_hung)',
            file=sys.stderr,
        )
    if status == 0 and unclean:
        print(f'error: not every process exited cleanly: {exits}', file=sys.stderr)
        status = 1
    taken = supervisor.names_taken()
    if taken:
        # Said whichever node's failure stopped the run (that one may have failed before the twin
        # showed). What our recorder heard is the other graph's flight: nothing of it is summarised.
        print(f'error: {names_taken_text(taken, env["ROS_DOMAIN_ID"], namespace)}', file=sys.stderr)
        print(f"refused: the bag in {out} holds the other graph's messages, not a flight of this run", file=sys.stderr)
        return REFUSED
    if plan.args.vehicle == 'jammer':
        return finish_jammer_vehicle(plan, out, supervisor, status, elapsed, exits)
    from .bag import BagError, ensure_metadata

    bag = out / 'bag'
    try:
        if ensure_metadata(bag):  # the last recorder was killed before it could close the bag
            print(
                f'warning: the recorder did not close {bag}; metadata.yaml written from its storage files',
                file=sys.stderr,
            )
    except BagError:
        print('error: no bag was written', file=sys.stderr)
        return status or 1
    from .summary import missing_text, summarize

    try:
        summary = summarize(
            bag,
            scenario.system,
            out,
            restarts=supervisor.events,
            namespace=namespace,
            jammer=scenario.jammer if scenario.jammer.enabled else None,
        )
        # What the recorder had and could not write fails the run (a disk, a local fault); what DDS
        # says a writer dropped before it reached the recorder (a killed node's last sample, a
        # writer's history overrun) is the fault being survived: said and counted, no failure.
        for unwritten, entries in (
            (True, {t: e for t, e in summary['recording_lost'].items() if _any_cause(e, 'not written')}),
            (False, {t: e for t, e in summary['recording_lost'].items() if not _any_cause(e, 'not written')}),
        ):
            if entries:
                if unwritten:
                    status = status or 1
                print(('error: ' if unwritten else 'warning: ') + lost_text(entries), file=sys.stderr)
        unacknowledged = {topic: sorted(nodes) for topic, nodes in sorted(supervisor.unacknowledged.items())}
        if unacknowledged:
            # A process killed earlier leaves its readers matched until their lease runs out: they
            # never acknowledge, and the bag may well hold everything.
            killed = sorted(child.name for child in supervisor.children.values() if child.restarts)
            print(
                f'warning: {unacknowledged_text(unacknowledged)}'
                + (
                    f' (or the readers of {", ".join(killed)}, killed earlier in the run and still matched '
                    'until their lease ran out)'
                    if killed
                    else ''
                ),
                file=sys.stderr,
            )
        summary['unacknowledged_at_exit'] = unacknowledged
        summary['wall_time_s'] = elapsed
        summary['process_exit_codes'] = exits
        summary['release_hung'] = list(supervisor.release_hung)
        summary['exit_status'] = status
        (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    except OSError as exc:
        print(f'error: cannot write the summary in {out}: {exc.strerror or exc}', file=sys.stderr)
        return status or 1
    print(done_text(summary, elapsed))
    for name, problems in summary['bag_problems'].items():
        print(f'warning: bag file {name}: ' + '; '.join(problems), file=sys.stderr)
    if summary['missing_from_bag']:
        print(f'warning: {missing_text(summary["missing_from_bag"])}', file=sys.stderr)
    print(f'wrote {out}/summary.json, trajectories.png, rates.png and the bag {out}/bag')
    return status


def finish_jammer_vehicle(
    plan: RunPlan, out: pathlib.Path, supervisor: Supervisor, status: int, elapsed: float, exits: dict
) -> int:
    """A run of the jammer vehicle alone records nothing: its flight, its link and its node's
    statuses are in the ISAC vehicle's run's bag, summarised there. Its own summary.json says how
    its node ran."""
    jammer = supervisor.children[topics.JAMMER]
    summary = {
        'vehicle': 'jammer',
        'namespace': topics.normalise_namespace(plan.scenario.jammer.namespace),
        'decided_every_slot': jammer.done.is_set(),
        'last_slot': plan.scenario.run.slots - 1,
        'restarts': supervisor.events,
        'wall_time_s': elapsed,
        'process_exit_codes': exits,
        'exit_status': status,
    }
    try:
        (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    except OSError as exc:
        print(f'error: cannot write the summary in {out}: {exc.strerror or exc}', file=sys.stderr)
        return status or 1
    if status == 0 and not jammer.done.is_set():
        status = 1
    print(
        f'done in {elapsed:.1f} s: the jammer vehicle '
        + (f'decided every slot to {summary["last_slot"]}' if jammer.done.is_set() else 'stopped before the last slot')
        + "; its flight is in the ISAC vehicle's run's bag"
    )
    print(f'wrote {out}/summary.json')
    return status


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        plan = check_args(args)
    except (ParameterError, FileNotFoundError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return REFUSED
    out = args.out / datetime.datetime.now().strftime('%Y%m%d-%H%M%S-%f')
    try:
        make_run_folder(plan, out)
    except OSError as exc:  # a read-only or full --out: said in one line, before anything starts
        print(f'error: cannot write the run folder {out}: {exc.strerror or exc}', file=sys.stderr)
        return REFUSED
    launch = launch_settings(plan, out)
    scenario, namespace, env = plan.scenario, plan.namespace, launch.env
    print(
        f"run '{scenario.name}': {scenario.run.slots} slots, alpha = {scenario.planner.alpha:g}, "
        f'ROS_DOMAIN_ID {env["ROS_DOMAIN_ID"]}'
        + (f', namespace {namespace}' if namespace != '/' and args.vehicle != 'jammer' else '')
        + (
            f", the jammer vehicle in {topics.normalise_namespace(scenario.jammer.namespace)} on {namespace}'s clock"
            if args.vehicle == 'jammer'
            else ''
        )
        + f', output {out}',
        flush=True,
    )
    logs = out / 'logs'
    logs.mkdir()
    stop = {'signal': None}

    def on_signal(signum, _frame):
        stop['signal'] = stop['signal'] or signum

    previous = {sig: signal.signal(sig, on_signal) for sig in STOP_SIGNALS}
    driver = None
    if not (args.onboard_netns or args.jammer_netns):
        from .lifecycle import LifecycleDriver

        # The driver is a node of run's own process: on the children's domain, on loopback.
        os.environ.update(ROS_DOMAIN_ID=env['ROS_DOMAIN_ID'], ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        # A run of the jammer vehicle alone looks for a twin of its node in the jammer's namespace
        # (the ISAC vehicle's nodes are the other run's, and meant to be there); it drives its node
        # by its absolute name either way.
        own_ns = topics.normalise_namespace(scenario.jammer.namespace) if args.vehicle == 'jammer' else namespace
        driver = LifecycleDriver(own_ns)
        ours = (
            {topics.JAMMER}
            if args.vehicle == 'jammer'
            else {topics.SIM, 'recorder', 'foxglove_view', *(name for _, name in NODES)}
        )
        taken = driver.nodes_already_running(ours, TAKEN_CHECK_S)
        if taken:
            driver.close()
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            print(f'error: {names_taken_text(taken, env["ROS_DOMAIN_ID"], own_ns)}', file=sys.stderr)
            return REFUSED
    from isac_common.params import SimNodeParams

    stall_slots = (
        args.stall_restart_slots if args.stall_restart_slots is not None else SimNodeParams().stall_restart_slots
    )
    supervisor = Supervisor(
        logs,
        0 if args.no_respawn else args.max_restarts,
        args.respawn_delay_s,
        driver,
        # A silent node holds the simulator to one slot per dt of wall time at most: so many
        # slots last at least this long.
        fresh_grace_s=stall_slots * scenario.system.slot_s,
    )
    started = time.monotonic()
    try:
        status = supervise(plan, out, launch, supervisor, stop)
    finally:
        if driver is not None:
            driver.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return finish(plan, out, launch, supervisor, status, time.monotonic() - started)


if __name__ == '__main__':
    raise SystemExit(main())
