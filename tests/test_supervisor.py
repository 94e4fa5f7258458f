"""run's supervisor on the lines its children log: which stall declarations it acts on."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from isac_bringup.run import Child, Supervisor, last_stack_dump, said_done
from isac_sim.sim_node import STALL_TEXT

pytestmark = pytest.mark.unit

GRACE_S = 20.0  # stall_restart_slots 200 of dt 0.1 s


def supervisor_with_planner(tmp_path, up_for_s: float) -> tuple[Supervisor, Child]:
    """A supervisor whose planner process came up ``up_for_s`` ago (made by hand, never spawned)."""
    supervisor = Supervisor(tmp_path, max_restarts=3, respawn_delay_s=1.0, driver=None, fresh_grace_s=GRACE_S)
    child = Child('planner_node', ['true'], ['true'], {}, True, False, managed='planner_node')
    child.up_at = time.monotonic() - up_for_s
    child.up.set()
    supervisor.children[child.name] = child
    return supervisor, child


def declaration(slots: int) -> str:
    return f'[WARN] [1797569209.1] [sim_node]: {STALL_TEXT}planner_node has sent no status for {slots} slots'


def test_a_stall_declared_as_a_restarted_node_comes_up_is_not_its_own(tmp_path, capsys):
    # CI9: the silence the simulator counted began with the killed predecessor; the new process
    # had been up for a moment and its first status was still on its way.
    supervisor, child = supervisor_with_planner(tmp_path, up_for_s=0.5)
    supervisor._on_line(declaration(201))
    assert child.stalled is None
    assert 'planner_node is silent but came up only 0.5 s ago' in capsys.readouterr().out


def test_a_node_up_for_longer_than_the_stall_limit_is_held_to_a_declaration(tmp_path):
    supervisor, child = supervisor_with_planner(tmp_path, up_for_s=GRACE_S + 1.0)
    supervisor._on_line(declaration(201))
    assert child.stalled == 'planner_node has sent no status for 201 slots'


def test_a_restart_is_placed_by_the_dead_process_s_own_statuses_when_the_recorder_lags():
    """CI11: the recorder's log of /clock was 20 slots behind when run saw sensing_node die after
    slot 50; by the clock alone the restart was at slot 31 and the node 'back' at 32, from the dead
    process's own statuses still in flight. Its process_id tells its statuses from the new one's."""
    from isac_bringup.summary import restart_report

    died_s = 1000.0
    # The recorder had logged /clock up to slot 31 by the time of the death.
    clock_log = [(int((died_s - (31 - n) * 0.01) * 1e9), n) for n in range(32)]
    old, new = list(range(0, 51)), list(range(109, 400))
    reported = {'sensing_node': set(old + new)}
    lives = {'sensing_node': {4242: set(old), 5151: set(new)}}
    event = {'node': 'sensing_node', 'pid': 4242, 'died_at_unix_s': died_s, 'exit_code': -9, 'restart': 1}
    [report] = restart_report([event], clock_log, reported, 399, lives)
    assert (report['slot'], report['back_at_slot'], report['slots_missed']) == (50, 109, 58)
    # A bag without process ids keeps the clock's lower bound (what the report said before).
    [report] = restart_report([event], clock_log, reported, 399)
    assert (report['slot'], report['back_at_slot']) == (31, 32)


def test_what_the_bag_lacks_is_counted_per_topic_from_its_first_message_to_the_last_slot_flown():
    from isac_bringup.summary import missing_slots, missing_text, slot_spans

    assert slot_spans([]) == []
    assert slot_spans([4]) == [[4, 4]]
    assert slot_spans([1, 2, 3, 7, 9, 10]) == [[1, 3], [7, 7], [9, 10]]
    held = {
        '/isac/uav/pose': set(range(0, 280)),  # the end of the flight lost
        '/isac/uav/waypoint': set(range(1, 300)) - {50, 51, 52},  # the planner's start at slot 1 is not a loss
        '/isac/bob/state': set(range(0, 300)),
    }
    missing = missing_slots(held, 299)
    assert missing == {
        '/isac/uav/pose': {'slots': 20, 'spans': [[280, 299]]},
        '/isac/uav/waypoint': {'slots': 3, 'spans': [[50, 52]]},
    }
    assert missing_slots(held, 279) == {'/isac/uav/waypoint': {'slots': 3, 'spans': [[50, 52]]}}
    assert missing_text(missing) == (
        'the bag lacks /isac/uav/pose: 20 slots (280-299); /isac/uav/waypoint: 3 slots (50-52)'
    )
    assert missing_text({'/t': {'slots': 5, 'spans': [[1, 1], [3, 3], [5, 5], [7, 7], [9, 9]]}}) == (
        'the bag lacks /t: 5 slots (1, 3, 5, ...)'
    )
    assert missing_text({'/t': {'slots': 1, 'spans': [[8, 8]]}}) == 'the bag lacks /t: 1 slot (8)'
    # Hostile stamps and counts stay bounded: nothing before slot 0, nothing past the longest graph run.
    from isac_common.topics import EVE_PATH_MAX_POSES

    forged = missing_slots({'/t': {-(2**31) * 10, 0, 2}}, 10**15)
    assert forged['/t']['spans'] == [[1, 1], [3, EVE_PATH_MAX_POSES]]


@pytest.mark.process
def test_a_hung_childs_last_stack_dump_is_taken_from_its_log(tmp_path):
    # The dump a child writes on STACK_DUMP_SIGNAL, by faulthandler itself in a real process,
    # after lines of its own and an earlier dump (the teardown's, SHUTDOWN_TRACE_S): run shows the
    # last one only, and none of the node's own lines.
    log = tmp_path / 'sim_node.log'
    script = (
        'import faulthandler, sys, threading, time\n'
        "print('[INFO] [1.0] [sim_node]: slot 50', flush=True)\n"
        'faulthandler.dump_traceback(all_threads=True)\n'
        "print('[INFO] [2.0] [sim_node]: still here', flush=True)\n"
        'def parked_in_teardown():\n'
        '    time.sleep(30)\n'
        'threading.Thread(target=parked_in_teardown, daemon=True).start()\n'
        'time.sleep(0.2)\n'
        'faulthandler.dump_traceback(all_threads=True)\n'
    )
    with open(log, 'w') as out:
        subprocess.run([sys.executable, '-c', script], stdout=out, stderr=subprocess.STDOUT, check=True, timeout=60)
    stacks = last_stack_dump(log)
    assert stacks[0].startswith(('Thread 0x', 'Current thread 0x'))
    assert any('parked_in_teardown' in line for line in stacks)
    assert not any('[sim_node]' in line for line in stacks)
    assert sum(line.startswith(('Thread 0x', 'Current thread 0x')) for line in stacks) == 2


def test_a_log_without_stacks_or_no_log_says_so(tmp_path):
    log = tmp_path / 'record.log'
    log.write_text('[INFO] [1.0] [record]: stopping\n')
    assert last_stack_dump(log) == ['(no stacks in its log)']
    assert last_stack_dump(tmp_path / 'missing.log') == ['(its log could not be read)']
    assert last_stack_dump(None) == ['(its log could not be read)']


# A child as run_node stops: on SIGINT it says its work is done (or not), then hangs or leaves.
CHILD = """
import faulthandler, signal, sys, time
faulthandler.register(signal.SIGUSR1, all_threads=True)  # as run_node: run asks for the stacks
say, then = sys.argv[1] == 'say', sys.argv[2]
def stop(signum, frame):
    if say:
        print('[child] {text}', file=sys.stderr, flush=True)
    if then == 'leave':
        sys.exit(0)
    if then == 'bounded':  # as run_node bounds a release: stacks dumped, status 1
        faulthandler.dump_traceback_later(0.5, exit=True)
    time.sleep(120)  # a release that never returns
signal.signal(signal.SIGINT, stop)
print('up', flush=True)
while True:
    time.sleep(0.1)
"""


@pytest.mark.process
def test_a_child_that_hangs_releasing_after_its_work_is_named_and_one_hung_at_work_fails(tmp_path):
    """At the stop, a child that said its work was done (RELEASING_TEXT) and then hung is killed
    and named in release_hung, and its exit code kept; one that hung without saying so is killed
    and is no such case."""
    from isac_bringup.run import STOP_WAIT_S
    from isac_ros.ros_params import RELEASING_TEXT

    supervisor = Supervisor(tmp_path, max_restarts=0, respawn_delay_s=1.0)
    script = CHILD.format(text=RELEASING_TEXT)
    children = (
        ('released', 'say', 'leave'),
        ('release_hung', 'say', 'hang'),
        ('release_bounded', 'say', 'bounded'),
        ('work_hung', 'no', 'hang'),
    )
    for name, say, then in children:
        supervisor.start(name, [sys.executable, '-c', script, say, then], dict(os.environ), respawn=False)
    for child in supervisor.children.values():
        while 'up' not in child.log_path.read_text():
            time.sleep(0.05)
    started = time.monotonic()
    supervisor.stop_all()
    assert time.monotonic() - started < STOP_WAIT_S + 10.0  # both hung ones ended by the one deadline
    assert sorted(supervisor.release_hung) == ['release_bounded', 'release_hung']
    assert supervisor.exit_codes() == {'released': 0, 'release_hung': -9, 'release_bounded': 1, 'work_hung': -9}


# A node whose release hangs: run_node bounds it from C (faulthandler), whatever Python can do.
HUNG_RELEASE = """
import time
from rclpy.node import Node
from isac_ros.ros_params import run_node

class Stuck(Node):
    def __init__(self):
        super().__init__('stuck_release')
        print('up', flush=True)

    def destroy_node(self):
        time.sleep(120)  # as rcl_node_fini once did in CI

raise SystemExit(run_node(Stuck))
"""


@pytest.mark.process
def test_run_node_ends_a_release_that_hangs_with_its_stacks_and_status_1(tmp_path):
    from isac_ros.ros_params import RELEASE_LIMIT_S, RELEASING_TEXT

    log = tmp_path / 'stuck.log'
    with open(log, 'w') as out:
        proc = subprocess.Popen(
            [sys.executable, '-c', HUNG_RELEASE], stdout=out, stderr=subprocess.STDOUT, env=os.environ
        )
    try:
        while 'up' not in log.read_text():
            assert proc.poll() is None, log.read_text()
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        status = proc.wait(timeout=RELEASE_LIMIT_S + 30.0)  # the acknowledgement wait, then the bound
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = log.read_text()
    assert status == 1, text
    assert RELEASING_TEXT in text and 'in destroy_node' in text  # said, then where it hung
    assert said_done(log) and last_stack_dump(log)[0].startswith(('Thread 0x', 'Current thread 0x'))
