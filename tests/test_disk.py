"""A disk that fills up or is read-only under a run: the flight goes on untouched, the recorder says
once that it cannot write and counts every message it then cannot keep, and run still writes
summary.json naming the loss (issue: the files and tools, item 6). The small disks are tmpfs
mounts of this test's own, unmounted again; without the right to mount, the tests skip."""

from __future__ import annotations

import contextlib
import json
import pathlib
import subprocess

import numpy as np
import pytest

from isac_bringup.bag import BagError, BagWriter, read_messages, recorded_losses
from isac_common.cdr import pose_stamped_cdr
from procutil import RunProcess, exe, unclean_exits

pytestmark = pytest.mark.process


@contextlib.contextmanager
def small_disk(where: pathlib.Path, size: str, read_only: bool = False):
    where.mkdir()
    options = f'size={size}' + (',ro' if read_only else '')
    result = subprocess.run(
        ['mount', '-t', 'tmpfs', '-o', options, 'tmpfs', str(where)], capture_output=True, text=True
    )
    if result.returncode != 0:
        pytest.skip(f'cannot mount a small disk here: {result.stderr.strip()}')
    try:
        yield where
    finally:
        subprocess.run(['umount', '-l', str(where)], check=True)


def test_a_writer_on_a_full_disk_keeps_whole_chunks_and_counts_every_message_it_lost(tmp_path):
    with small_disk(tmp_path / 'disk', '256k') as disk:
        reserve = disk / 'reserve'  # what run keeps free, given back before the recorder closes
        reserve.write_bytes(bytes(64 * 1024))
        writer = BagWriter(disk / 'bag', chunk_size=4096)
        writer.add_topic('/isac/uav/pose', 'geometry_msgs/msg/PoseStamped')
        sent = 20_000  # about 1.6 MB of poses, random so that they do not compress: more than the disk holds
        xyz = np.random.default_rng(1).uniform(-1e3, 1e3, (sent, 3))
        for n in range(sent):
            writer.write('/isac/uav/pose', pose_stamped_cdr(n * 100_000_000, 'world', *xyz[n]), n)
        assert writer.write_error is not None and 'No space left' in writer.write_error
        with pytest.raises(BagError, match='cannot write .*other_0.mcap: No space left'):
            BagWriter(disk / 'other')  # a full disk refused in one line, no empty file left behind
        assert not (disk / 'other' / 'other_0.mcap').exists()
        reserve.unlink()
        writer.close()
        kept = [
            msg.header.stamp.sec * 10 + msg.header.stamp.nanosec // 100_000_000
            for _, _, _, msg, _ in read_messages(disk / 'bag', allow_truncated=True)
        ]
        [lost] = recorded_losses(disk / 'bag').values()
    assert kept == list(range(len(kept))) and len(kept) > 100  # whole and in order, up to where it stopped
    assert len(kept) + lost['messages'] == sent  # every message is in the bag or counted lost
    assert lost['first_stamp_ns'] == len(kept) * 100_000_000 and lost['last_stamp_ns'] == (sent - 1) * 100_000_000


@pytest.mark.slow
def test_a_run_whose_disk_fills_up_flies_on_and_names_what_the_bag_lacks(tmp_path):
    slots = 1500
    with small_disk(tmp_path / 'disk', '1m') as disk:
        run = RunProcess(disk, '--slots', str(slots))
        status = run.finish()
        assert status == 1, run.output
        assert 'error: the bag lacks' in run.output and 'No space left on device' in run.output, run.output
        assert 'Traceback' not in run.output, run.output
        summary = json.loads((run.run_dir / 'summary.json').read_text())
        bag_poses = summary['messages_per_topic']['/isac/uav/pose']
    # The flight itself is untouched: every slot flown, no restart, every process ended cleanly.
    assert summary['simulator_counted']['slots_flown'] == slots
    assert summary['restarts'] == [] and unclean_exits(summary) == {}
    lost = summary['recording_lost']
    # One pose and one tick a slot (slots 0 to N-1): each in the bag or counted lost, the ones not
    # written from the slot after the last kept to the last. (Under load a tick can also be lost at
    # the simulator's writer before the recorder took it: counted too, with its own cause.)
    for topic in ('/isac/uav/pose', '/clock'):
        in_bag = summary['messages_per_topic'][topic]
        assert in_bag + lost[topic]['messages'] == slots, (topic, in_bag, lost[topic])
        assert lost[topic]['slots'][1] == slots - 1 and lost[topic]['slots'][0] <= in_bag, (topic, lost[topic])
        assert any(cause.startswith('not written: bag_0.mcap: No space left') for cause in lost[topic]['causes'])
    assert 0 < bag_poses < slots
    assert any(
        'the recorder stopped writing it (bag_0.mcap: No space left' in p for p in summary['bag_problems']['bag_0.mcap']
    )


def test_a_read_only_out_is_refused_in_one_line(tmp_path):
    with small_disk(tmp_path / 'disk', '1m', read_only=True) as disk:
        result = subprocess.run(
            [exe('isac_bringup', 'run'), '--out', str(disk / 'runs'), '--slots', '10'],
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert result.returncode == 2, result.stderr
    [line] = result.stderr.strip().splitlines()
    assert line.startswith(f'error: cannot write the run folder {disk / "runs"}/') and 'Read-only' in line, line
