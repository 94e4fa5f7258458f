"""Process helpers for the tests that start the installed entry points: a `run` whose output is
watched line by line, its children found by PID (only the processes this test started), and the
per-slot contents of a recorded bag."""

from __future__ import annotations

import os
import pathlib
import queue
import signal
import socket
import subprocess
import threading

import numpy as np

from conftest import INSTALL
from rosutil import wait_for_node
from isac_bringup.bag import read_messages
from isac_bringup.summary import tracking_errors, window_rmse
from isac_common.slots import slot_of

DT = 0.1


def exe(package: str, name: str) -> str:
    return str(INSTALL / package / 'lib' / package / name)


def child_pids(pid: int) -> dict[str, int]:
    """The direct children of ``pid`` by entry-point name (an entry point runs as `python SCRIPT`)."""
    found = {}
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            with open(f'/proc/{pid}/task/{tid}/children') as f:
                kids = [int(k) for k in f.read().split()]
        except FileNotFoundError:  # that thread ended meanwhile
            continue
        for kid in kids:
            try:
                with open(f'/proc/{kid}/cmdline') as f:
                    argv = f.read().split('\0')
            except FileNotFoundError:
                continue
            for arg in argv[:5]:
                name = pathlib.Path(arg).name
                if name in (
                    'sensing_node',
                    'tracker_node',
                    'planner_node',
                    'sim_node',
                    'record',
                    'foxglove_view',
                    'jammer_node',
                ):
                    found[name] = kid
    return found


def alive(pid: int) -> bool:
    """Running and not a zombie."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().split(')')[-1].split()[0] != 'Z'
    except FileNotFoundError:
        return False


class WatchedProcess:
    """A command as a process of its own session, its output collected by a thread; ``wait_for``
    waits for a line. No wait has a deadline of its own: the test's time limit (pytest-timeout)
    bounds it, and a failed test's processes are ended with their output in its report (conftest)."""

    started: list[WatchedProcess] = []  # every one, so that a failed test's are ended (end_started_since)

    def __init__(self, cmd: list[str]) -> None:
        self.cmd = cmd
        self.proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=os.environ, start_new_session=True
        )
        WatchedProcess.started.append(self)
        self.lines: list[str] = []
        self._queue: queue.Queue = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        with self.proc.stdout:  # closed at its end: the pipe is not left to the garbage collector
            for line in self.proc.stdout:
                self.lines.append(line)
                self._queue.put(line)
        self._queue.put(None)

    def wait_for(self, text: str) -> None:
        """Until a line of the output holds ``text`` (the run's own progress lines)."""
        while True:
            try:
                line = self._queue.get(timeout=1.0)  # in steps: the time limit's signal is taken between them
            except queue.Empty:
                continue
            if line is None:
                raise AssertionError(f'run ended before a line with {text!r}; output:\n' + ''.join(self.lines))
            if text in line:
                return line

    @property
    def output(self) -> str:
        return ''.join(self.lines)

    def kill(self) -> None:
        """Ends the process and every child of ours it still has, by PID."""
        if self.proc.poll() is None:
            kids = child_pids(self.proc.pid)
            self.proc.kill()
            for pid in kids.values():
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            self.proc.wait()


class RunProcess(WatchedProcess):
    """`run` as a process of its own session, its output collected by a thread."""

    def __init__(self, out: pathlib.Path, *args: str) -> None:
        super().__init__([exe('isac_bringup', 'run'), '--out', str(out), *args])
        self.run_dir = out / 'latest'

    def kill_child(self, name: str) -> int:
        pid = child_pids(self.proc.pid)[name]
        os.kill(pid, signal.SIGKILL)
        return pid

    def finish(self) -> int:
        self.proc.wait()
        self._reader.join()  # it has taken the last lines (run's children write to their logs, not to its pipe)
        return self.proc.returncode


def finish_all(*runs: RunProcess) -> None:
    """Every run to its end, each one's exit 0 asserted with its output; whichever are still
    running when one fails are ended (by PID, with their children)."""
    try:
        for run in runs:
            assert run.finish() == 0, run.output
    finally:
        for run in runs:
            run.kill()


def bag_by_slot(bag: pathlib.Path) -> dict[str, dict[int, list]]:
    """topic -> slot -> the messages stamped in that slot (a list, so that repeats show)."""
    out: dict[str, dict[int, list]] = {}
    for topic, _, _, msg, _ in read_messages(bag):
        if topic == '/clock':
            slot = slot_of(msg.clock.sec + msg.clock.nanosec * 1e-9, DT)
        elif hasattr(msg, 'header'):
            slot = slot_of(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, DT)
        else:
            continue
        out.setdefault(topic, {}).setdefault(slot, []).append(msg)
    return out


def foxglove_mcap(bag: pathlib.Path, out: pathlib.Path) -> pathlib.Path:
    """The Foxglove view of ``bag`` written by the installed ``foxglove-mcap`` into ``out``."""
    result = subprocess.run(
        [exe('isac_bringup', 'foxglove-mcap'), str(bag), '--out', str(out)], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    return out


def free_port() -> int:
    """A TCP port on loopback that nothing listens on now (the kernel's pick)."""
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def xy(msg) -> np.ndarray:
    pose = msg.pose if hasattr(msg.pose, 'position') else msg.pose.pose
    return np.array([pose.position.x, pose.position.y])


def last_rmse(bag: pathlib.Path, slots: int, window: int) -> float:
    """Tracking RMSE over the last ``window`` slots of a run of ``slots`` slots."""
    return window_rmse(tracking_errors(bag, DT), slots - window, window)


def stop_with(cmd: list[str], signum: int, node: str | None = None, ready=None) -> tuple[int, str]:
    """Start an installed entry point, wait until it is ready, send it ``signum``; its status and
    output. Ready: its ``node`` is on the graph, or ``ready(proc)`` has returned. The process is
    killed if still there at the end."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        if node is not None:
            wait_for_node(node, proc)
            assert proc.poll() is None, proc.communicate()[0]
        if ready is not None:
            ready(proc)
        proc.send_signal(signum)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, out


def end_started_since(count: int) -> int:
    """Ends (by PID, with their children) the watched processes started after the first ``count``
    that still run: a test that failed before it finished its run must not leave that run on its
    worker's domain for the next test to meet. How many it ended."""
    ended = 0
    for watched in WatchedProcess.started[count:]:
        if watched.proc.poll() is None:
            watched.kill()
            ended += 1
    del WatchedProcess.started[count:]
    return ended


def unclean_exits(summary: dict) -> dict[str, int]:
    """The processes of a run's summary that did not stop cleanly: an exit code other than 0, but
    for one named in ``release_hung`` (its work done, its DDS release hung at the stop and was
    ended: counted and named by run, a Fast DDS teardown deadlock, not a stop of ours that failed)."""
    hung = set(summary.get('release_hung', []))
    return {name: code for name, code in summary['process_exit_codes'].items() if code != 0 and name not in hung}
