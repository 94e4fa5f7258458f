"""Bags read defensively: damaged, cut short, overwritten, with a lying metadata.yaml or a link out
of the folder. Every case gives a clear BagError or a clearly partial read, never a traceback."""

from __future__ import annotations

import math
import os
import pathlib
import shutil

import numpy as np
import pytest
import yaml
from rclpy.serialization import serialize_message

from isac_bringup.bag import BagError, BagWriter, FileRead, read_messages
from isac_bringup.summary import summarize
from isac_common.params import SystemParams
from isac_ros.ros_convert import odometry_msg, pose_msg

pytestmark = pytest.mark.unit

DT = 0.1
SLOTS = 150


@pytest.fixture(scope='module')
def good_bag(tmp_path_factory) -> tuple[pathlib.Path, list[bytes]]:
    """A bag of the graph's shape: poses, truths and Eve's path, several 64 KiB chunks."""
    folder = tmp_path_factory.mktemp('good') / 'bag'
    writer = BagWriter(folder, chunk_size=8 * 1024)  # many chunks: damage can hit one and spare the rest
    topics = {
        '/isac/uav/pose': 'geometry_msgs/msg/PoseStamped',
        '/isac/truth/bob': 'nav_msgs/msg/Odometry',
        '/isac/truth/eve': 'nav_msgs/msg/Odometry',
        '/isac/bob/state': 'nav_msgs/msg/Odometry',
    }
    for topic, type_name in topics.items():
        writer.add_topic(topic, type_name)
    written = []
    for n in range(SLOTS):
        for topic, msg in (
            ('/isac/uav/pose', pose_msg([500.0 + n, 500.0], 50.0, n, DT)),
            ('/isac/truth/bob', odometry_msg([350.0 + n, 470.0], [10.0, 10.0], None, n, DT)),
            ('/isac/truth/eve', odometry_msg([650.0, 300.0 + n], [0.0, 4.0], None, n, DT)),
            ('/isac/bob/state', odometry_msg([351.0 + n, 471.0], [10.0, 10.0], np.eye(4), n, DT)),
        ):
            cdr = serialize_message(msg)
            writer.write(topic, cdr, 1_000_000_000 + n * 100_000_000)
            written.append(cdr)
    writer.close()
    return folder, written


def damaged_copies(good: pathlib.Path, tmp: pathlib.Path):
    """(label, damaged bag folder): truncations, flipped bytes and overwritten records, seeded."""
    data = (good / 'bag_0.mcap').read_bytes()
    rng = np.random.default_rng(7)
    cases = [('truncated', int(k)) for k in np.linspace(9, len(data) - 1, 25)]
    cases += [('flipped', int(k)) for k in rng.integers(8, len(data) - 64, 25)]
    cases += [('overwritten', int(k)) for k in rng.integers(8, len(data) - 8, 25)]
    for i, (kind, offset) in enumerate(cases):
        folder = tmp / f'{kind}-{offset}'
        folder.mkdir()
        if kind == 'truncated':
            damaged = data[:offset]
        elif kind == 'flipped':
            damaged = data[:offset] + bytes(b ^ 0xFF for b in data[offset : offset + 64]) + data[offset + 64 :]
        else:
            damaged = data[:offset] + rng.integers(0, 256, 8, dtype=np.uint8).tobytes() + data[offset + 8 :]
        (folder / 'bag_0.mcap').write_bytes(damaged)
        if i % 2:  # half of them keep the metadata.yaml that promises every message
            shutil.copy(good / 'metadata.yaml', folder / 'metadata.yaml')
        yield f'{kind} at {offset}', folder


def test_a_good_bag_reads_whole(good_bag):
    folder, written = good_bag
    reports: list[FileRead] = []
    got = [raw for _, _, _, _, raw in read_messages(folder, reports=reports)]
    assert got == written and reports[0].problems() == [] and reports[0].announced == len(written)


def test_every_damage_gives_a_clear_error_or_a_clearly_partial_read(good_bag, tmp_path):
    folder, written = good_bag
    originals = set(written)
    system = SystemParams()
    partial = errors = 0
    for k, (label, bag) in enumerate(damaged_copies(folder, tmp_path)):
        try:
            strict = [raw for _, _, _, _, raw in read_messages(bag)]
        except BagError as exc:
            errors += 1
            assert str(bag) in str(exc) or 'metadata' in str(exc), (label, exc)
        else:
            assert strict == written, f'{label}: a strict read returned something other than the whole bag'
        reports: list[FileRead] = []
        try:
            tolerant = [raw for _, _, _, _, raw in read_messages(bag, allow_truncated=True, reports=reports)]
        except BagError as exc:  # only a file that is no MCAP file at all is refused here
            assert 'not an MCAP file' in str(exc), (label, exc)
            continue
        assert set(tolerant) <= originals, f'{label}: a message that was never written came out'
        if len(tolerant) < len(written):
            partial += 1
            assert reports[0].problems(), f'{label}: {len(tolerant)} of {len(written)} messages and no word of it'
        if k % 3 == 0:  # the summary (with its plots) on a third of the cases: never a traceback
            out = tmp_path / f'summary-{label.replace(" ", "-")}'
            out.mkdir()
            summary = summarize(bag, system, out)
            assert summary['slots'] <= SLOTS
            if len(tolerant) < len(written):
                assert summary['bag_problems']
    print(f'{errors} of 75 damaged bags refused by a strict read, {partial} read partly under allow_truncated')
    assert errors >= 25 and partial >= 25  # the damage reached the messages: the checks above were exercised


def middle_of_a_chunk(data: bytes) -> int:
    """An offset inside the middle chunk of an MCAP file (the summary at its end, with the schemas
    and the channels' QoS, can be most of a small file: a third of the way in may be no chunk)."""
    import io
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    stream, start, chunks = io.BytesIO(data), 0, []
    for record in StreamReader(stream, emit_chunks=True).records:
        if isinstance(record, Chunk):
            chunks.append((start, stream.tell()))
        start = stream.tell()
    begin, end = chunks[len(chunks) // 2]
    return (begin + end) // 2


def test_a_damaged_chunk_is_skipped_and_named_by_offset(good_bag, tmp_path):
    folder, written = good_bag
    data = bytearray((folder / 'bag_0.mcap').read_bytes())
    middle = middle_of_a_chunk(bytes(data))
    data[middle : middle + 16] = bytes(16)  # inside a compressed chunk: its CRC no longer holds
    bag = tmp_path / 'bag_0.mcap'
    bag.write_bytes(bytes(data))
    with pytest.raises(BagError, match=r'chunk at offset \d+ is damaged'):
        list(read_messages(bag))
    reports: list[FileRead] = []
    got = [raw for _, _, _, _, raw in read_messages(bag, allow_truncated=True, reports=reports)]
    assert 0 < len(got) < len(written) and got == [w for w in written if w in set(got)]  # in order, chunks skipped
    assert any('chunk at offset' in d for d in reports[0].damage)


def test_metadata_is_checked(good_bag, tmp_path):
    folder, _ = good_bag

    def bag_with(meta_text: str | None, name: str) -> pathlib.Path:
        bag = tmp_path / name
        bag.mkdir()
        shutil.copy(folder / 'bag_0.mcap', bag / 'bag_0.mcap')
        if meta_text is not None:
            (bag / 'metadata.yaml').write_text(meta_text)
        return bag

    info = yaml.safe_load((folder / 'metadata.yaml').read_text())
    escaping = dict(info['rosbag2_bagfile_information'], relative_file_paths=['../../etc/passwd'])
    absolute = dict(info['rosbag2_bagfile_information'], relative_file_paths=['/etc/passwd'])
    future = dict(info['rosbag2_bagfile_information'], version=99)
    # One file listed tens of thousands of times (under the size limit) made replay read it again and again.
    repeated = dict(info['rosbag2_bagfile_information'], relative_file_paths=['bag_0.mcap'] * 50_000)
    respelled = dict(info['rosbag2_bagfile_information'], relative_file_paths=['bag_0.mcap', './bag_0.mcap'])
    cases = {
        'repeated': (yaml.safe_dump({'rosbag2_bagfile_information': repeated}), 'listed more than once'),
        'respelled': (yaml.safe_dump({'rosbag2_bagfile_information': respelled}), 'listed more than once'),
        'garbage': ('{{{ not yaml', 'not valid YAML'),
        'no-info': ('just: text\n', "no 'rosbag2_bagfile_information'"),
        'escaping': (yaml.safe_dump({'rosbag2_bagfile_information': escaping}), 'not a plain file name'),
        'absolute': (yaml.safe_dump({'rosbag2_bagfile_information': absolute}), 'not a plain file name'),
        'version': (yaml.safe_dump({'rosbag2_bagfile_information': future}), 'version 99'),
    }
    for name, (text, message) in cases.items():
        with pytest.raises(BagError, match=message):
            list(read_messages(bag_with(text, name)))


def test_a_storage_file_that_links_out_of_the_folder_is_not_followed(tmp_path):
    secret = tmp_path / 'secret.txt'
    secret.write_text('root:x:0:0:root:/root:/bin/bash\n')
    bag = tmp_path / 'bag'
    bag.mkdir()
    os.symlink(secret, bag / 'bag_0.mcap')
    with pytest.raises(BagError) as err:
        list(read_messages(bag))
    assert 'leaves the bag folder' in str(err.value) and 'root' not in str(err.value).replace(str(tmp_path), '')


def test_a_non_mcap_file_is_refused_without_showing_its_bytes(tmp_path):
    path = tmp_path / 'notes.mcap'
    path.write_text('root:x:0:0:secret')
    with pytest.raises(BagError, match='no MCAP magic') as err:
        list(read_messages(path))
    assert 'secret' not in str(err.value) and 'root:x' not in str(err.value)


@pytest.mark.process
def test_replay_says_when_it_cannot_play_all_the_bag_announces(good_bag, tmp_path):
    import subprocess
    from procutil import exe

    folder, _ = good_bag
    data = bytearray((folder / 'bag_0.mcap').read_bytes())
    middle = middle_of_a_chunk(bytes(data))
    data[middle : middle + 16] = bytes(16)
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'bag_0.mcap').write_bytes(bytes(data))
    strict = subprocess.run(
        [exe('isac_bringup', 'replay'), str(bag), '--wait-s', '0'], capture_output=True, text=True, timeout=60
    )
    assert strict.returncode == 2 and 'chunk at offset' in strict.stderr, strict.stderr
    tolerant = subprocess.run(
        [exe('isac_bringup', 'replay'), str(bag), '--wait-s', '0', '--rate', '1000', '--allow-truncated'],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert tolerant.returncode == 1 and 'not all it announces' in tolerant.stderr, tolerant.stderr
    assert 'Traceback' not in tolerant.stderr


def test_the_summary_takes_eve_from_the_simulators_truth_not_from_a_published_path(good_bag, tmp_path):
    """A bag whose /isac/eve/path an outsider replaced by one far away: the leakage is still Eve's."""
    from nav_msgs.msg import Path
    from isac_common.model import link_rates_bps

    folder, _ = good_bag
    bag = tmp_path / 'bag'
    writer = BagWriter(bag)
    for topic, type_name in (
        ('/isac/uav/pose', 'geometry_msgs/msg/PoseStamped'),
        ('/isac/truth/bob', 'nav_msgs/msg/Odometry'),
        ('/isac/truth/eve', 'nav_msgs/msg/Odometry'),
        ('/isac/eve/path', 'nav_msgs/msg/Path'),
    ):
        writer.add_topic(topic, type_name)
    fake = Path()
    fake.poses = [pose_msg([1000.0, 1000.0], 0.0, n, DT) for n in range(20)]
    writer.write('/isac/eve/path', serialize_message(fake), 1)
    for n in range(20):
        writer.write('/isac/uav/pose', serialize_message(pose_msg([500.0, 500.0], 50.0, n, DT)), 10 + n)
        writer.write(
            '/isac/truth/bob', serialize_message(odometry_msg([520.0, 500.0], [0.0, 0.0], None, n, DT)), 10 + n
        )
        writer.write(
            '/isac/truth/eve', serialize_message(odometry_msg([560.0, 500.0], [0.0, 0.0], None, n, DT)), 10 + n
        )
    writer.close()
    system = SystemParams()
    summary = summarize(bag, system, tmp_path)
    _, eve_rate, _ = link_rates_bps(
        system, np.array([500.0, 500.0]), np.array([520.0, 500.0]), np.array([560.0, 500.0])
    )
    assert summary['mean_rate_eve_mbps'] == pytest.approx(float(eve_rate) / 1e6, rel=1e-12)


def test_appending_to_a_closed_bag_lists_every_file(good_bag, tmp_path):
    folder, written = good_bag
    bag = tmp_path / 'bag'
    shutil.copytree(folder, bag)  # closed: its metadata.yaml lists bag_0.mcap only
    writer = BagWriter(bag, append=True)
    # What a restarted recorder waits to hear again (record.HISTORY_TEXT): the earlier file's topics.
    assert writer.earlier_topics == {topic for topic, *_ in read_messages(folder, allow_truncated=True)}
    assert '/isac/uav/pose' in writer.earlier_topics
    writer.add_topic('/isac/uav/pose', 'geometry_msgs/msg/PoseStamped')
    writer.write('/isac/uav/pose', written[0], 5)  # already in bag_0: skipped
    writer.write('/isac/uav/pose', serialize_message(pose_msg([1.0, 2.0], 50.0, 999, DT)), 6)
    writer.close()
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['relative_file_paths'] == ['bag_0.mcap', 'bag_1.mcap'] and writer.repeats_skipped == 1
    assert sum(1 for _ in read_messages(bag)) == len(written) + 1


def summary_bag(tmp_path):
    """A bag of the topics the run summary reads a flight from, its folder and writer."""
    folder = tmp_path / 'run' / 'bag'
    writer = BagWriter(folder)
    for topic, type_name in {
        '/clock': 'rosgraph_msgs/msg/Clock',
        '/isac/uav/pose': 'geometry_msgs/msg/PoseStamped',
        '/isac/truth/bob': 'nav_msgs/msg/Odometry',
        '/isac/truth/eve': 'nav_msgs/msg/Odometry',
        '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    }.items():
        writer.add_topic(topic, type_name)
    return folder, writer


def test_the_summary_keeps_each_slots_first_message_and_ignores_statuses_from_the_future(tmp_path):
    """A second writer's later pose for a slot, and statuses stamped far past every tick, must not
    rewrite summary.json: the first message of a slot stands (counted otherwise), the statuses are
    ignored and counted, and the simulator's own counts come from its file, apart."""
    import json
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from builtin_interfaces.msg import Time
    from isac_ros.ros_convert import diagnostics_msg

    folder, writer = summary_bag(tmp_path)
    t = 1_000_000_000
    for n in range(20):
        t += 1000
        writer.write('/clock', serialize_message(Clock(clock=Time(sec=n // 10, nanosec=(n % 10) * 100_000_000))), t)
        for topic, msg in (
            ('/isac/uav/pose', pose_msg([500.0 + n, 500.0], 50.0, n, DT)),
            ('/isac/truth/bob', odometry_msg([350.0 + n, 470.0], [10.0, 10.0], None, n, DT)),
            ('/isac/truth/eve', odometry_msg([650.0, 300.0 + n], [0.0, 4.0], None, n, DT)),
            ('/diagnostics', diagnostics_msg('sim_node', n, DT, {'degraded_slots': 1})),
        ):
            writer.write(topic, serialize_message(msg), t)
    writer.write('/isac/uav/pose', serialize_message(pose_msg([2.6e278, 0.0], 50.0, 5, DT)), t + 1)
    writer.write(
        '/diagnostics', serialize_message(diagnostics_msg('sim_node', 1_000_000, DT, {'degraded_slots': 14782})), t + 2
    )
    flood = DiagnosticArray()  # more statuses than any node sends: not even decoded
    flood.header = diagnostics_msg('sim_node', 19, DT, {}).header
    flood.status = [diagnostics_msg('sim_node', 19, DT, {'degraded_slots': 999}).status[0] for _ in range(9)]
    writer.write('/diagnostics', serialize_message(flood), t + 3)
    writer.close()
    (folder.parent / 'sim_counters.json').write_text(
        json.dumps({'degraded_slots': 1, 'slots_flown': 20, 'not_a_count': 'x'})
    )
    summary = summarize(folder, SystemParams(), folder.parent)
    assert summary['slots'] == 20 and math.isfinite(summary['mean_rate_bob_mbps'])
    assert summary['conflicting_messages'] == {'/isac/uav/pose': 1}
    assert summary['ignored_statuses'] == 2
    assert summary['late_or_dropped']['sim_node.degraded_slots'] == 1
    assert summary['simulator_counted'] == {'degraded_slots': 1, 'slots_flown': 20}
    assert set(summary['figures_from']) >= {'late_or_dropped', 'simulator_counted'}


def _one_topic_mcap(path: pathlib.Path, topic: str, schema_name: str, schema_text: str, data: bytes) -> None:
    """An MCAP file written by hand, with whatever names a hostile file may carry."""
    from mcap.writer import Writer

    with open(path, 'wb') as f:
        writer = Writer(f)
        writer.start(profile='ros2', library='hostile')
        schema = writer.register_schema(name=schema_name, encoding='ros2msg', data=schema_text.encode())
        channel = writer.register_channel(topic=topic, message_encoding='cdr', schema_id=schema)
        writer.add_message(channel, log_time=1, data=data, publish_time=1)
        writer.finish()


@pytest.mark.parametrize(
    'topic, schema_name, text',
    [
        ('/clock', 'this/msg/Clock', 'no message type of the known interface packages'),  # Python's `this`
        ('/clock', 'os/msg/System', 'no message type of the known interface packages'),
        ('/clock', 'std_msgs/msg/NoSuchType', 'std_msgs/msg has no message NoSuchType'),
        ('/bad topic name!', 'rosgraph_msgs/msg/Clock', 'is no valid ROS topic name'),
    ],
)
@pytest.mark.process
def test_replay_imports_nothing_a_bag_names_and_refuses_bad_names(tmp_path, topic, schema_name, text):
    import subprocess
    from rosgraph_msgs.msg import Clock
    from procutil import exe

    path = tmp_path / 'hostile.mcap'
    _one_topic_mcap(path, topic, schema_name, 'builtin_interfaces/Time clock\n', serialize_message(Clock()))
    result = subprocess.run(
        [exe('isac_bringup', 'replay'), str(path), '--wait-s', '0'], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 2 and text in result.stderr, result.stderr
    assert 'Traceback' not in result.stderr and 'Beautiful is better than ugly' not in result.stdout + result.stderr


def _bomb(path: pathlib.Path, announced: int, payload: bytes) -> None:
    """An MCAP file of one zstd chunk holding ``payload`` (its CRC right) that announces ``announced``."""
    import zlib
    import zstandard
    from mcap.data_stream import RecordBuilder
    from mcap.records import Chunk, DataEnd, Footer, Header
    from mcap.writer import MCAP0_MAGIC

    builder = RecordBuilder()
    Header(profile='ros2', library='hostile').write(builder)
    Chunk(
        compression='zstd',
        data=zstandard.ZstdCompressor().compress(payload),
        message_end_time=0,
        message_start_time=0,
        uncompressed_crc=zlib.crc32(payload),
        uncompressed_size=announced,
    ).write(builder)
    DataEnd(data_section_crc=0).write(builder)
    Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(builder)
    path.write_bytes(MCAP0_MAGIC + builder.end() + MCAP0_MAGIC)


@pytest.mark.parametrize(
    'announced, size, text',
    [
        (4 << 30, 1 << 20, 'announces 4294967296 bytes'),  # a header that asks for 4 GiB
        (1 << 20, 80 << 20, 'decompresses to more than'),  # 80 MiB of zeros behind a 1 MiB claim
    ],
)
def test_a_decompression_bomb_is_refused_before_its_memory_is_taken(tmp_path, announced, size, text):
    import resource

    path = tmp_path / 'bomb.mcap'
    _bomb(path, announced, bytes(size))
    assert path.stat().st_size < 64 * 1024
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    reports: list[FileRead] = []
    assert list(read_messages(path, allow_truncated=True, reports=reports)) == []
    assert any(text in d for d in reports[0].damage), reports[0].damage
    with pytest.raises(BagError, match='is damaged'):
        list(read_messages(path))
    grown_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before
    assert grown_kib < 200 * 1024  # well under the 4 GiB announced (the test's own 80 MiB payload aside)


def test_what_the_bag_lacks_is_counted_from_the_bag_itself_not_from_what_the_summary_trusts(tmp_path):
    """A bag whose /clock kept only its first ticks (depth 1: a stalled recorder loses the rest):
    the statuses past them are not taken for their figures (ignored_statuses), but they are in the
    bag, so they are not missing from it. The three poses the bag lacks are, and no more."""
    import json
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock
    from isac_ros.ros_convert import diagnostics_msg

    folder, writer = summary_bag(tmp_path)
    t = 1_000_000_000
    for n in range(40):
        t += 1000
        if n <= 5:
            writer.write('/clock', serialize_message(Clock(clock=Time(sec=0, nanosec=n * 100_000_000))), t)
        if n not in (30, 31, 32):
            writer.write('/isac/uav/pose', serialize_message(pose_msg([500.0 + n, 500.0], 50.0, n, DT)), t)
        for topic, msg in (
            ('/isac/truth/bob', odometry_msg([350.0 + n, 470.0], [10.0, 10.0], None, n, DT)),
            ('/isac/truth/eve', odometry_msg([650.0, 300.0 + n], [0.0, 4.0], None, n, DT)),
            ('/diagnostics', diagnostics_msg('sim_node', n, DT, {'degraded_slots': 0})),
        ):
            writer.write(topic, serialize_message(msg), t)
    writer.close()
    (folder.parent / 'sim_counters.json').write_text(json.dumps({'slots_flown': 40}))
    summary = summarize(folder, SystemParams(), folder.parent)
    assert summary['ignored_statuses'] == 40 - 16  # past tick 5 + the summary's slack of 10
    assert summary['missing_from_bag'] == {'/isac/uav/pose': {'slots': 3, 'spans': [[30, 32]]}}
