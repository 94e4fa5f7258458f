"""The test helpers' own promise: a test that fails inside ros_context leaves no node behind whose
writers a later test in the same process (the same DDS domain) would hear."""

from __future__ import annotations

import pytest
from geometry_msgs.msg import PoseStamped

from isac_ros.qos import SLOT_QOS
from rosutil import Probe, make_executor, ros_context, spin_until

pytestmark = pytest.mark.ros

TOPIC = '/isac/test/leftover'


class _Failed(Exception):
    pass


def test_a_failed_test_leaves_no_writer_behind():
    with pytest.raises(_Failed):
        with ros_context() as ctx:
            leaver = Probe(ctx)
            pub = leaver.publisher(TOPIC, PoseStamped, SLOT_QOS)  # transient local: its history stays
            for _ in range(5):
                pub.publish(PoseStamped())
            raise _Failed  # the test fails with leaver still referenced by its traceback
    with ros_context() as ctx:
        listener = Probe(ctx, {TOPIC: PoseStamped}, SLOT_QOS)
        executor = make_executor(ctx, listener)
        with pytest.raises(AssertionError, match='not met'):  # nothing comes: no writer is left
            spin_until(executor, lambda: listener.received[TOPIC], timeout_s=3.0)
        executor.shutdown()
        listener.destroy_node()


HANGING_TEST = """
import sys

import pytest

from procutil import WatchedProcess

pytestmark = pytest.mark.process


@pytest.mark.timeout(5)
def test_waits_for_a_line_that_never_comes():
    sleeper = 'import os, time; print("sleeper pid", os.getpid(), flush=True); time.sleep(600)'
    WatchedProcess([sys.executable, '-c', sleeper]).wait_for('a line it never writes')
"""


@pytest.mark.process
def test_a_hung_wait_is_ended_by_the_time_limit_with_the_process_and_its_output(tmp_path):
    """No wait has a deadline of its own: the test's time limit (pytest-timeout) ends it, the
    process the test started is ended with it, and the report shows what that process said."""
    import os
    import re
    import subprocess
    import sys

    from procutil import alive

    test_file = tmp_path / 'test_hang.py'
    test_file.write_text(HANGING_TEST)
    tests_dir = os.path.dirname(os.path.abspath(__file__))
    # This suite's conftest as a plugin (the file is outside tests/), the same ini.
    result = subprocess.run(
        [
            sys.executable,
            '-m',
            'pytest',
            '-p',
            'conftest',
            '-p',
            'no:cacheprovider',
            '-q',
            '-c',
            os.path.join(tests_dir, '..', 'pytest.ini'),
            '--rootdir',
            str(tmp_path),
            str(test_file),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ, PYTHONPATH=os.pathsep.join([tests_dir, os.environ.get('PYTHONPATH', '')])),
        cwd=tmp_path,
    )
    assert result.returncode == 1, result.stdout + result.stderr
    assert 'Failed: Timeout (>5.0s) from pytest-timeout' in result.stdout, result.stdout
    # The report's section of the process's output, and in it what the process said.
    section = re.search(r'- output of [^\n]*sleeper[^\n]* -\nsleeper pid (\d+)', result.stdout)
    assert section, result.stdout
    pid = int(section.group(1))
    assert not alive(pid)
