"""What the README promises on a ROS install, with the real ROS 2 Jazzy tools: `ros2 launch` of the
whole graph (a node killed and respawned by launch comes back active; a namespace), and `ros2 run`
with `ros2 lifecycle` and `ros2 param`. They come from a ROS install, or from the real ros2cli,
launch and launch_ros put into the venv by `make ros2-tools`; where neither is, these tests skip
saying so. No ros2 daemon is started (`--no-daemon`). Every process is ended by its PID."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time

import pytest
import yaml

from procutil import WatchedProcess, alive

ROS2 = shutil.which('ros2')
try:
    import launch_ros  # noqa: F401

    HAVE_LAUNCH = True
except ImportError:
    HAVE_LAUNCH = False
pytestmark = [
    pytest.mark.process,
    pytest.mark.skipif(
        ROS2 is None or not HAVE_LAUNCH,
        reason='no ros2 CLI with launch_ros here: install a ROS 2 Jazzy, or the real tools '
        'into the venv with `make ros2-tools` (needs ../shared/ros2tools)',
    ),
]
SLOTS = 400


class Process(WatchedProcess):
    """A ros2 command in a session of its own, its output read line by line."""

    def __init__(self, *args: str) -> None:
        super().__init__([ROS2, *args])

    def children(self) -> dict[str, int]:
        """The processes launch started, by executable name."""
        found = {}
        for tid in os.listdir(f'/proc/{self.proc.pid}/task'):
            with open(f'/proc/{self.proc.pid}/task/{tid}/children') as f:
                for kid in f.read().split():
                    try:
                        with open(f'/proc/{kid}/cmdline') as c:
                            argv = c.read().split('\0')
                    except FileNotFoundError:
                        continue
                    for arg in argv[:3]:
                        found.setdefault(os.path.basename(arg), int(kid))
        return found

    def stop(self) -> int:
        """SIGINT to the command's process group, as Ctrl-C in its terminal (`ros2 run` leaves the
        signal to reach its child that way); then every child still there and the command itself,
        by PID."""
        kids = self.children() if self.proc.poll() is None else {}
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)  # its own session: the group holds only its processes
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        for pid in kids.values():
            if alive(pid):
                os.kill(pid, signal.SIGKILL)
        return self.proc.returncode


def scenario(tmp_path, slots: int = SLOTS) -> str:
    path = tmp_path / 'scenario.yaml'
    path.write_text(yaml.safe_dump({'run': {'slots': slots}}))
    return str(path)


@pytest.mark.slow
def test_ros2_launch_flies_the_graph_and_a_respawned_node_comes_back_active(tmp_path):
    """kill -9 of the tracker under `ros2 launch`: launch respawns the process, and the node
    configures and activates itself (launch_ros drives the lifecycle only once, at the start)."""
    launch = Process('launch', 'isac_bringup', 'isac_uav.launch.py', f'scenario:={scenario(tmp_path)}')
    try:
        launch.wait_for('slot 100/')
        victim = launch.children()['tracker_node']
        os.kill(victim, signal.SIGKILL)
        launch.wait_for(f'process has died [pid {victim}, exit code -9')
        launch.wait_for('[tracker_node-2]: process started with pid')  # launch's respawn
        done = launch.wait_for('sim_node]: done:')
    finally:
        launch.stop()
    assert f'done: {SLOTS} slots' in done, launch.output
    # The loop needs the tracker's predictions: it flew on in lockstep (or came back to it) only if the
    # respawned tracker configured and activated itself. Left unconfigured, it cost 232 degraded slots.
    degraded = int(done.split(' degraded slots')[0].rsplit(' ', 1)[1])
    assert degraded < 100, done


@pytest.mark.slow
def test_ros2_launch_with_a_namespace(tmp_path):
    launch = Process(
        'launch', 'isac_bringup', 'isac_uav.launch.py', f'scenario:={scenario(tmp_path, 100)}', 'namespace:=uav1'
    )
    try:
        done = launch.wait_for('sim_node]: done:')
    finally:
        launch.stop()
    assert '[uav1.sim_node]' in done and 'done: 100 slots, 0 lockstep timeouts, 0 degraded slots' in done, done


def test_ros2_launch_flies_both_vehicles_and_a_respawned_jammer_node_rejoins(tmp_path):
    """`ros2 launch ... namespace:=uav1 jammer:=true` with a jammer scenario: the jammer vehicle's
    jammer_node in /uav2 beside the ISAC UAV's graph; killed (-9) at slot 50, launch respawns it,
    it configures and activates itself, and the loop flies to its end in lockstep again."""
    path = tmp_path / 'scenario.yaml'
    path.write_text(yaml.safe_dump({'run': {'slots': 200}, 'jammer': {'enabled': 1}}))
    launch = Process(
        'launch', 'isac_bringup', 'isac_uav.launch.py', f'scenario:={path}', 'namespace:=uav1', 'jammer:=true'
    )
    try:
        launch.wait_for('slot 50/')
        victim = launch.children()['jammer_node']
        os.kill(victim, signal.SIGKILL)
        launch.wait_for(f'process has died [pid {victim}, exit code -9')
        launch.wait_for('[jammer_node-4]: process started with pid')  # launch's respawn (its 4th process)
        done = launch.wait_for('sim_node]: done:')
    finally:
        launch.stop()
    assert '[uav1.sim_node]' in done and 'done: 200 slots' in done, launch.output
    # The loop waits in lockstep for the jammer's commands: it flew on only if the respawned node
    # configured and activated itself (left unconfigured, every slot after the kill would be degraded).
    degraded = int(done.split(' degraded slots')[0].rsplit(' ', 1)[1])
    assert degraded < 100, done


def ros2(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([ROS2, *args], capture_output=True, text=True, timeout=60, env=os.environ)


def ros2_found(*args: str, timeout_s: float = 30.0) -> subprocess.CompletedProcess:
    """A ros2 command that finds its node: each command is a new process, whose discovery of the
    node and its services takes a moment ("Node not found"); asked again until it does."""
    deadline = time.monotonic() + timeout_s
    while True:
        result = ros2(*args)
        lost = 'Node not found' in result.stdout + result.stderr or 'not available' in result.stdout + result.stderr
        if not lost or time.monotonic() > deadline:
            return result
        time.sleep(0.5)


def test_ros2_run_with_ros2_lifecycle_and_ros2_param(tmp_path):
    node = Process('run', 'isac_planner', 'planner_node')
    try:
        got = ros2_found('lifecycle', 'get', '--no-daemon', '/planner_node')
        assert got.returncode == 0 and 'unconfigured' in got.stdout, got.stdout + got.stderr
        for transition in ('configure', 'activate'):
            done = ros2_found('lifecycle', 'set', '--no-daemon', '/planner_node', transition)
            assert done.returncode == 0 and 'Transitioning successful' in done.stdout, done.stdout + done.stderr
        refused = ros2_found('param', 'set', '--no-daemon', '/planner_node', 'alpha', '2')
        said = refused.stdout + refused.stderr
        assert 'Setting parameter failed' in said and 'out of range' in said, said
        described = ros2_found('param', 'describe', '--no-daemon', '/planner_node', 'alpha')
        assert 'Type: double' in described.stdout, described.stdout  # it said integer after the refusal
        accepted = ros2_found('param', 'set', '--no-daemon', '/planner_node', 'alpha', '1')
        assert 'Set parameter successful' in accepted.stdout, accepted.stdout
        read_back = ros2_found('param', 'get', '--no-daemon', '/planner_node', 'alpha')
        assert 'Double value is: 1.0' in read_back.stdout, read_back.stdout
        # Finding Eve switched on at run time, as docs/studies.md says; a mode that is none refused by name.
        switched = ros2_found('param', 'set', '--no-daemon', '/planner_node', 'sensing', 'eve')
        assert 'Set parameter successful' in switched.stdout, switched.stdout + switched.stderr
        wrong = ros2_found('param', 'set', '--no-daemon', '/planner_node', 'sensing', 'everywhere')
        said = wrong.stdout + wrong.stderr
        assert 'Setting parameter failed' in said and 'everywhere' in said, said
        read_back = ros2_found('param', 'get', '--no-daemon', '/planner_node', 'sensing')
        assert 'String value is: eve' in read_back.stdout, read_back.stdout
    finally:
        status = node.stop()
    assert status == 0, node.output
