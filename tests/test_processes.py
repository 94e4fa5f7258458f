"""The installed entry points as processes: a 50-slot run, its bag, replay through fresh nodes."""

from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from rclpy.executors import MultiThreadedExecutor
from rclpy.parameter import Parameter

from conftest import INSTALL
from procutil import unclean_exits
from isac_bringup.bag import BagError, BagWriter, read_messages
from isac_common.topics import CONTRACT
from isac_planner.planner_node import PlannerNode
from isac_sensing.sensing_node import SensingNode
from isac_tracker.tracker_node import TrackerNode
from rosutil import Probe, ros_context, spin_until

pytestmark = pytest.mark.process

SLOTS = 50


def exe(package, name):
    return str(INSTALL / package / 'lib' / package / name)


def run_to(out: pathlib.Path, *args: str, env=None) -> pathlib.Path:
    result = subprocess.run(
        [exe('isac_bringup', 'run'), '--out', str(out), '--slots', str(SLOTS), *args],
        capture_output=True,
        text=True,
        timeout=600,
        env=env or os.environ,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return out / 'latest'


@pytest.fixture(scope='module')
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp('runs')
    # Every node of this run also profiles its spin loop (ISAC_PROFILE_DIR): checked below.
    return run_to(out, env={**os.environ, 'ISAC_PROFILE_DIR': str(out / 'profiles')})


# radar.model: waveform, with clutter: the simulator sends each slot's received frame, and
# sensing_node's front end finds Bob's echo (and the clutter's) in it.
WAVEFORM = ('--set', 'radar.model=waveform', '--set', 'run.clutter_echoes=2')


@pytest.fixture(scope='module')
def waveform_run_dir(tmp_path_factory):
    return run_to(tmp_path_factory.mktemp('waveform'), *WAVEFORM)


def test_isac_profile_dir_leaves_a_readable_profile_of_every_node(run_dir):
    import pstats

    profiles = sorted((run_dir.parent / 'profiles').glob('*.prof'))
    names = sorted(p.name.rsplit('-', 1)[0] for p in profiles)
    assert names == ['planner_node', 'recorder', 'sensing_node', 'sim_node', 'tracker_node'], names
    planner = pstats.Stats(str(next(p for p in profiles if p.name.startswith('planner_node'))))
    functions = {(pathlib.Path(file).name, name) for file, _, name in planner.stats}
    assert ('planner_node.py', 'process') in functions and ('sca.py', 'plan') in functions


def test_run_finishes_and_every_process_exits_cleanly(run_dir):
    summary = json.loads((run_dir / 'summary.json').read_text())
    assert set(summary['process_exit_codes']) == {'record', 'sensing_node', 'tracker_node', 'planner_node', 'sim_node'}
    assert unclean_exits(summary) == {}
    assert summary['slots'] == SLOTS
    assert summary['late_or_dropped']['sim_node.lockstep_timeouts'] == 0
    assert 0 < summary['mean_secrecy_mbps'] <= summary['mean_rate_bob_mbps']
    assert summary['tracking_rmse_m'] < 10.0
    # Every topic that carries a message each slot, and every node's statuses, whole in the bag.
    assert summary['missing_from_bag'] == {}, summary['missing_from_bag']
    for png in ('trajectories.png', 'rates.png'):
        assert (run_dir / png).stat().st_size > 10_000


def test_bag_holds_every_topic_with_the_expected_count(run_dir):
    meta = yaml.safe_load((run_dir / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']}
    types = {t['topic_metadata']['name']: t['topic_metadata']['type'] for t in meta['topics_with_message_count']}
    assert types == {t.resolved(): t.type_name for t in CONTRACT}
    per_slot = [
        '/clock',
        '/isac/echoes',
        '/isac/bob/range',
        '/isac/uav/pose',
        '/isac/bob/predicted',
        '/isac/bob/state',
        '/isac/uav/waypoint',
        '/isac/truth/bob',
    ]
    assert {t: counts[t] for t in per_slot} == {t: SLOTS for t in per_slot}
    assert counts['/isac/bob/feedback'] == SLOTS // 10
    assert counts['/isac/eve/path'] == 1
    # sim, sensing, tracker and planner, once a slot each, and the recorder's OK once it matched every writer
    assert counts['/diagnostics'] == 4 * SLOTS + 1
    assert meta['storage_identifier'] == 'mcap' and meta['message_count'] == sum(counts.values())


def test_bag_decodes_with_its_embedded_schemas(run_dir):
    from mcap.reader import make_reader

    with open(next((run_dir / 'bag').glob('*.mcap')), 'rb') as f:
        summary = make_reader(f).get_summary()
    schemas = {s.name: s for s in summary.schemas.values()}
    assert set(schemas) == {t.type_name for t in CONTRACT}
    assert all(s.encoding == 'ros2msg' for s in schemas.values())
    assert 'MSG: std_msgs/Header' in schemas['geometry_msgs/msg/PoseStamped'].data.decode()
    decoded = {}
    for topic, _, _, msg, _ in read_messages(run_dir / 'bag'):
        decoded.setdefault(topic, msg)
    assert decoded['/isac/uav/pose'].pose.position.z == 50.0
    assert [f.name for f in decoded['/isac/echoes'].fields] == ['delay', 'doppler', 'snr']
    assert len(decoded['/isac/eve/path'].poses) == SLOTS + 1


def test_rosbags_reads_every_message_of_the_bag_through_its_folder(run_dir):
    """rosbags, the reader people use without ROS, matches each MCAP channel to metadata.yaml's topic
    by its QoS: every message metadata.yaml announces must come out, each equal to ours."""
    from rosbags.highlevel import AnyReader

    meta = yaml.safe_load((run_dir / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    ours = [(topic, raw) for topic, _, _, _, raw in read_messages(run_dir / 'bag')]
    with AnyReader([run_dir / 'bag']) as reader:
        theirs = [(conn.topic, bytes(raw)) for conn, _, raw in reader.messages()]
        pose = next(
            reader.deserialize(raw, conn.msgtype)
            for conn, _, raw in reader.messages()
            if conn.topic == '/isac/uav/pose'
        )
    assert len(theirs) == meta['message_count'] == len(ours)
    assert sorted(theirs) == sorted(ours)
    assert pose.pose.position.z == 50.0


def test_a_waveform_run_records_each_slots_frame_and_ranges_with_their_own_variance(waveform_run_dir):
    from rosbags.highlevel import AnyReader

    from isac_common import ofdm_radar
    from isac_sim.world import load_scenario

    summary = json.loads((waveform_run_dir / 'summary.json').read_text())
    assert unclean_exits(summary) == {}
    assert summary['missing_from_bag'] == {}, summary['missing_from_bag']
    # Nothing refused or cut, each counter reported (at 0) by its name.
    for name in ('frame_malformed', 'frame_wrong_layout', 'frame_not_finite', 'detections_cut'):
        assert summary['late_or_dropped'][f'sensing_node.{name}'] == 0, name
    meta = yaml.safe_load((waveform_run_dir / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']}
    assert counts['/isac/radar/frame'] == SLOTS and counts['/isac/echoes'] == 0  # the frame, in its place
    num = load_scenario(None, {'radar.model': 'waveform'}).numerology
    with AnyReader([waveform_run_dir / 'bag']) as reader:  # as a user without ROS reads it
        frames = [(conn, raw) for conn, _, raw in reader.messages() if conn.topic == '/isac/radar/frame']
        image = reader.deserialize(frames[0][1], frames[0][0].msgtype)
    assert (image.height, image.width, image.encoding) == (num.subcarriers, num.symbols, '32FC2')
    assert len(frames[0][1]) < 128 * 1024  # the bound on a slot's frame
    ours = ofdm_radar.frame_from_message(bytes(frames[0][1]), num).frame
    assert np.array_equal(np.frombuffer(bytes(image.data), '<c8').reshape(num.subcarriers, num.symbols), ours)
    # Each range's variance is the bound at its echo's SNR: it changes as the UAV flies, where the
    # measurement model's is sigma_d^2 in every slot.
    variances = [msg.variance for _, _, _, msg, _ in read_messages(waveform_run_dir / 'bag', ['/isac/bob/range'])]
    assert len(set(variances)) > SLOTS // 2 and 4.0 not in variances
    echo = next(msg for _, _, _, msg, _ in read_messages(waveform_run_dir / 'bag', ['/isac/bob/echo']))
    assert [f.name for f in echo.fields] == ['delay', 'doppler', 'snr', 'range_var', 'doppler_var']


def test_a_run_without_radar_frames_leaves_them_out_of_its_bag(tmp_path):
    run = run_to(tmp_path, *WAVEFORM, '--without-radar-frames')
    meta = yaml.safe_load((run / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']}
    assert '/isac/radar/frame' not in counts
    assert counts['/isac/bob/range'] == SLOTS  # the rest of the flight, all there
    assert sum(f.stat().st_size for f in (run / 'bag').glob('*.mcap')) < SLOTS * 64 * 1024


def recorded_xy(run_dir, topic):
    out = {}
    for _, _, _, msg, _ in read_messages(run_dir / 'bag', [topic]):
        out[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = (msg.pose.position.x, msg.pose.position.y)
    return [out[k] for k in sorted(out)]


# The simulator's topics of each radar model, and what the fresh sensing node is told.
REPLAYED = {
    'run_dir': (['/isac/echoes'], []),
    'waveform_run_dir': (['/isac/radar/frame'], [Parameter('radar_model', value='waveform')]),
}


@pytest.mark.parametrize('recording', REPLAYED)
def test_replaying_the_inputs_through_fresh_nodes_reproduces_the_flight(recording, request):
    run_dir = request.getfixturevalue(recording)
    radar_topics, radar_params = REPLAYED[recording]
    # The replay runs on wall time, so the nodes' wall-time guards would make the outcome depend on
    # how fast this process runs (three nodes and the test in one interpreter, on a loaded machine,
    # can fall behind a 5x replay by seconds): the stale-prediction failsafe (0.3 s without a
    # prediction) and the refusal of inputs too far ahead. Both are tested on their own; here they
    # are set out of reach, so that only the inputs decide what the nodes send.
    patient = [Parameter('max_prediction_age_slots', value=100_000), Parameter('max_future_slots', value=10_000)]
    with ros_context() as ctx:
        nodes = [
            cls(context=ctx, autostart=True, parameter_overrides=patient + (radar_params if cls is SensingNode else []))
            for cls in (SensingNode, TrackerNode, PlannerNode)
        ]
        probe = Probe(ctx, {'/isac/bob/predicted': PoseStamped, '/isac/uav/waypoint': PoseStamped})
        executor = MultiThreadedExecutor(num_threads=3, context=ctx)
        for node in nodes + [probe]:
            executor.add_node(node)
        replay = subprocess.Popen(
            [
                exe('isac_bringup', 'replay'),
                str(run_dir / 'bag'),
                '--rate',
                '5',
                '--topics',
                *radar_topics,
                '/isac/uav/pose',
                '/isac/bob/feedback',
                '/isac/eve/path',
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=os.environ,
        )
        spin_until(executor, lambda: len(probe.received['/isac/uav/waypoint']) >= SLOTS)
        out, err = replay.communicate(timeout=60)
        assert replay.returncode == 0, err
        got = {
            t: [
                (m.pose.position.x, m.pose.position.y)
                for m in sorted(probe.received[t], key=lambda m: (m.header.stamp.sec, m.header.stamp.nanosec))
            ]
            for t in probe.received
        }
        executor.shutdown()
        for node in nodes + [probe]:
            node.destroy_node()
    assert got['/isac/bob/predicted'] == recorded_xy(run_dir, '/isac/bob/predicted')
    assert got['/isac/uav/waypoint'] == recorded_xy(run_dir, '/isac/uav/waypoint')


def test_replay_refuses_truncated_and_non_mcap_files(run_dir, tmp_path):
    data = next((run_dir / 'bag').glob('*.mcap')).read_bytes()
    truncated = tmp_path / 'truncated.mcap'
    truncated.write_bytes(data[: len(data) // 2])
    not_mcap = tmp_path / 'notes.mcap'
    not_mcap.write_text('hello, this is not a bag')
    for path, text in ((truncated, 'truncated'), (not_mcap, 'not an MCAP file'), (tmp_path / 'nope', 'does not exist')):
        result = subprocess.run([exe('isac_bringup', 'replay'), str(path)], capture_output=True, text=True, timeout=60)
        assert result.returncode == 2 and text in result.stderr, result.stderr


def test_killed_recorder_leaves_a_bag_readable_up_to_its_last_chunk(tmp_path):
    bag = tmp_path / 'bag'
    log = tmp_path / 'record.log'
    with log.open('w') as err:  # a file, not a pipe that nobody reads while the test publishes
        proc = subprocess.Popen([exe('isac_bringup', 'record'), '--out', str(bag)], stderr=err, env=os.environ)
    try:
        from geometry_msgs.msg import PoseStamped as Pose
        from isac_ros.ros_convert import pose_msg

        with ros_context() as ctx:
            probe = Probe(ctx)
            pub = probe.publisher('/isac/uav/pose', Pose)
            from rosutil import make_executor

            executor = make_executor(ctx, probe)
            probe.wait_for_subscribers(executor, ['/isac/uav/pose'])
            # Poses in paced bursts until the bag holds more than 100 kB (several 64 KiB chunks). Of a
            # burst some may be lost at the probe's writer, which keeps 200, when the recorder is slow
            # (a loaded machine): so the test publishes until the file is big, not a fixed count.
            mcap = bag / 'bag_0.mcap'
            n = 0
            deadline = time.monotonic() + 180.0
            while not (mcap.exists() and mcap.stat().st_size > 100_000):
                assert time.monotonic() < deadline, (
                    f'the bag is not past 100 kB after {n} poses in 180 s: {log.read_text()}'
                )
                assert proc.poll() is None, log.read_text()
                for _ in range(50):
                    pub.publish(pose_msg([n * 0.01, 1.0], 50.0, n, 0.1))
                    n += 1
                executor.spin_once(timeout_sec=0.02)
            executor.shutdown()
            probe.destroy_node()
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert not (bag / 'metadata.yaml').exists()  # it never got to close the bag
    with pytest.raises(BagError, match='truncated'):
        list(read_messages(bag))
    poses = [msg for topic, _, _, msg, _ in read_messages(bag, allow_truncated=True) if topic == '/isac/uav/pose']
    assert len(poses) > 1000
    xs = np.array([p.pose.position.x for p in poses])
    # In publish order and all whole. (Those lost at the probe's writer leave gaps, which the
    # recorder counts on /diagnostics, also in this bag.)
    assert np.all(np.diff(xs) > 0)
    np.testing.assert_allclose(xs / 0.01, np.round(xs / 0.01), atol=1e-6)


@pytest.mark.parametrize(
    'args, text',
    [
        (['--set', 'planner.alpha=2'], "'alpha' = 2"),
        (['--set', 'alpha=0.5'], 'expected SECTION.NAME=VALUE'),
        (['--scenario', '/nonexistent.yaml'], 'does not exist'),
        (['--max-restarts', '-1'], '--max-restarts = -1'),
        (['--respawn-delay-s', 'nan'], '--respawn-delay-s = nan'),
        (['--lockstep-timeout-s', '0'], "'lockstep_timeout_s' = 0"),
        (['--sim-netns', 'a'], 'go together'),
        # Valid for the batch loop, too long for one Eve-path message:
        # refused at once, not after minutes of building her path.
        (['--slots', '10000000'], 'run.slots = 10000000: a run of the node graph'),
        # A waveform whose CFAR window does not fit its range-Doppler map: refused with the scenario.
        (['--set', 'radar.model=waveform', '--set', 'radar.cfar_training_cells=40'], 'cfar_training_cells'),
    ],
)
def test_run_refuses_bad_settings_before_starting_anything(tmp_path, args, text):
    result = subprocess.run(
        [exe('isac_bringup', 'run'), '--out', str(tmp_path)] + args, capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 2 and text in result.stderr, result.stderr
    assert not any(tmp_path.iterdir())  # no run folder for a run that never started


@pytest.mark.unit
def test_bag_writer_refuses_a_used_folder(tmp_path):
    (tmp_path / 'x').mkdir()
    (tmp_path / 'x' / 'file').write_text('')
    with pytest.raises(BagError, match='not empty'):
        BagWriter(tmp_path / 'x')


def test_interrupted_run_stops_every_process_and_keeps_the_bag(tmp_path):
    proc = subprocess.Popen(
        [exe('isac_bringup', 'run'), '--out', str(tmp_path), '--slots', '5000'],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=os.environ,
    )
    # Wait until the simulator has begun (its progress line), then Ctrl-C the run.
    for line in proc.stdout:
        if 'sim: slot 50/' in line:
            break
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    run_dir = tmp_path / 'latest'
    assert (run_dir / 'bag' / 'metadata.yaml').is_file()  # the recorder closed its bag
    summary = json.loads((run_dir / 'summary.json').read_text())
    assert 50 <= summary['slots'] < 5000
    assert unclean_exits(summary) == {}, summary['process_exit_codes']


def test_a_run_with_eve_tracked_publishes_her_track_and_summarises_it(tmp_path):
    """The installed entry points with eve.source tracked: the tracker's isac/eve/* each slot, the
    planner flying against them, and the summary's Eve figures from the bag."""
    slots = 150  # her track takes a few dozen slots to settle (docs/figures/eve_study.md)
    result = subprocess.run(
        [
            exe('isac_bringup', 'run'),
            '--out',
            str(tmp_path),
            '--slots',
            str(slots),
            '--set',
            'eve.source=tracked',
            '--set',
            'tracker.measurement=range_doppler',
            '--set',
            'eve.prior_x_m=650',
            '--set',
            'eve.prior_y_m=300',
            '--set',
            'eve.prior_std_m=30',
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    run_dir = tmp_path / 'latest'
    summary = json.loads((run_dir / 'summary.json').read_text())
    assert summary['messages_per_topic']['/isac/eve/predicted'] == slots
    assert summary['messages_per_topic']['/isac/eve/state'] == slots
    assert summary['eve_tracking_median_error_m'] < 10.0  # from a 30 m prior
    assert 0.0 <= summary['eve_track_usable_fraction'] <= 1.0
    assert "Eve's track: median error" in result.stdout


def test_a_recorder_stopped_under_a_burst_keeps_or_counts_every_message(tmp_path):
    """The recorder is stopped (SIGSTOP) while 5000 ticks are sent by a writer that keeps the last
    200, then continued: most are gone before it can take them. Every tick is then either in the
    bag or counted lost, with the span it lies in, in metadata.yaml, on the recorder's log and on
    /diagnostics (before the recorder kept all it was sent, its own queue overwrote them unsaid)."""
    from rosgraph_msgs.msg import Clock
    from isac_ros.qos import SLOT_QOS
    from diagnostic_msgs.msg import DiagnosticArray
    from isac_bringup.bag import recorded_losses
    from isac_ros.qos import qos_of
    from builtin_interfaces.msg import Time
    from isac_common import topics

    def stamp_of(n: int) -> Time:  # slot n of 0.1 s, exactly
        return Time(sec=n // 10, nanosec=(n % 10) * 100_000_000)

    bag = tmp_path / 'bag'
    log = tmp_path / 'record.log'
    with open(log, 'w') as out:
        proc = subprocess.Popen(
            [exe('isac_bringup', 'record'), '--out', str(bag)], stdout=out, stderr=subprocess.STDOUT, env=os.environ
        )
    sent = 5001
    try:
        with ros_context() as ctx:
            probe = Probe(ctx, {'/diagnostics': DiagnosticArray}, qos=qos_of(topics.DIAGNOSTICS))
            pub = probe.publisher('/clock', Clock, SLOT_QOS)  # a slot topic's writer: keeps the last 200
            from rosutil import make_executor

            executor = make_executor(ctx, probe)
            probe.wait_for_subscribers(executor, ['/clock'])
            pub.publish(Clock(clock=stamp_of(0)))
            pub.wait_for_all_acked()  # the first tick is with the recorder before it stops
            time.sleep(1.0)
            os.kill(proc.pid, signal.SIGSTOP)
            try:
                for n in range(1, sent):
                    pub.publish(Clock(clock=stamp_of(n)))
            finally:
                os.kill(proc.pid, signal.SIGCONT)
            pub.wait_for_all_acked()
            spin_until(
                executor,
                lambda: any(s.name == 'recorder' for m in probe.received['/diagnostics'] for s in m.status),
            )
            [status] = [s for m in probe.received['/diagnostics'] for s in m.status if s.name == 'recorder'][-1:]
            executor.shutdown()
            probe.destroy_node()
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 0, log.read_text()
    ticks = [
        round((msg.clock.sec + msg.clock.nanosec * 1e-9) / 0.1)
        for topic, _, _, msg, _ in read_messages(bag)
        if topic == '/clock'
    ]
    lost = recorded_losses(bag).get('/clock', {'messages': 0})
    assert ticks == sorted(ticks) and len(set(ticks)) == len(ticks) and ticks[0] == 0
    assert len(ticks) + lost['messages'] == sent, (len(ticks), lost)
    assert lost['messages'] > 0, 'no tick was lost: the burst did not overflow the queue, nothing was tested'
    # Where DDS reported them: inside the burst (its report may come after later ticks were taken,
    # so the span is where the loss was noticed, not the lost ticks' own stamps).
    assert 0 <= lost['first_stamp_ns'] <= lost['last_stamp_ns'] < sent * 100_000_000, lost
    assert status.level == b'\x01' and dict((v.key, v.value) for v in status.values)['/clock'] != '0'
    assert 'messages not in the bag so far' in log.read_text()


# A reader in a process of its own, to be stopped: it counts the frames it takes and says so.
FRAME_READER = """
import sys, time
import rclpy
from sensor_msgs.msg import Image
from isac_ros.qos import SLOT_QOS
rclpy.init()
node = rclpy.create_node('frame_reader')
got = []
node.create_subscription(Image, '/isac/radar/frame', lambda m: got.append(m.header.stamp.sec), SLOT_QOS)
said, heard_at, started = 0, time.monotonic(), time.monotonic()
print('ready', flush=True)
while time.monotonic() - heard_at < 20 and time.monotonic() - started < 120:
    rclpy.spin_once(node, timeout_sec=0.1)
    if node.count_publishers('/isac/radar/frame') and said == 0:
        print('matched', flush=True)
        said = -1
    if len(got) != max(said, 0):
        said = len(got)
        heard_at = time.monotonic()
        print(f'got {said}', flush=True)
"""


def test_replay_waits_for_a_stalled_reader_to_take_its_last_frames(waveform_run_dir):
    """The reader is stopped (SIGSTOP) while the replay plays 50 frames (5.6 MB, more than a
    socket holds) and for a second after, then continued. The replay waits for its readers'
    acknowledgements before its publishers go, and the reader gets every frame; with a fixed
    half second the replayer left first, and the frames still unsent went with it."""
    from procutil import WatchedProcess

    reader = WatchedProcess([sys.executable, '-c', FRAME_READER])
    reader.wait_for('ready')
    replay = WatchedProcess(
        [exe('isac_bringup', 'replay'), str(waveform_run_dir / 'bag'), '--rate', '10', '--topics', '/isac/radar/frame']
    )
    try:
        reader.wait_for('matched')
        os.kill(reader.proc.pid, signal.SIGSTOP)
        try:
            time.sleep(1.5)  # the replay plays for 0.5 s
        finally:
            os.kill(reader.proc.pid, signal.SIGCONT)
        reader.wait_for(f'got {SLOTS}')
        assert replay.proc.wait() == 0, replay.output
    finally:
        reader.kill()
        replay.kill()
