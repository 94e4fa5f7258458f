"""The Foxglove view: the per-slot scene and metrics (core), a WebSocket client that connects to
`run --foxglove` as the Foxglove app does, and the same view of a bag as an MCAP file."""

from __future__ import annotations

import base64
import json
import struct
import subprocess
import time

import numpy as np
import pytest

from conftest import INSTALL, TOP
from procutil import RunProcess, foxglove_mcap, free_port
from isac_bringup.bag import read_messages
from isac_bringup.view import (
    HOLD_S,
    METRICS_TOPIC,
    PENDING_SLOTS,
    SCENE_TOPIC,
    TRAIL_SLOTS,
    FlightView,
    ellipse,
    layout_json,
)
from isac_common import topics
from isac_common.model import POSITION_INDICES, link_rates_bps
from isac_common.params import SystemParams
from isac_ros.ros_convert import odometry_state

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
POSITION = list(POSITION_INDICES)


def test_a_slot_is_shown_once_complete_with_its_rates():
    view = FlightView(SYSTEM)
    q, b, w = np.array([500.0, 500.0]), np.array([520.0, 480.0]), np.array([700.0, 300.0])
    assert view.add('pose', 3, q) == [] and view.add('bob', 3, b) == [] and view.add('eve', 3, w) == []
    assert view.add('state', 3, b + 1.0, np.diag([4.0, 1.0])) == []
    [frame] = view.add('waypoint', 4, q + [5.0, 0.0])  # q[4], planned in slot 3
    rate_bob, rate_eve, secrecy = link_rates_bps(SYSTEM, q, b, w)
    assert frame.slot == 3 and frame.metrics['secrecy_mbps'] == pytest.approx(float(secrecy) / 1e6)
    assert frame.metrics['tracking_error_m'] == pytest.approx(np.sqrt(2.0))
    assert frame.estimate_cov.tolist() == [[4.0, 0.0], [0.0, 1.0]]
    assert view.add('pose', 3, q) == []  # a slot already shown is not shown again


def test_a_jammer_runs_view_waits_for_the_jammer_counts_its_noise_and_shows_it_at_its_altitude():
    from isac_common import jamming
    from isac_common.params import JammerParams

    jammer = JammerParams(enabled=1)
    p_max = jamming.max_power_w(jammer)
    view = FlightView(SYSTEM, jammer)
    q, b, w, j = (np.array(v) for v in ([500.0, 500.0], [520.0, 480.0], [700.0, 300.0], [690.0, 310.0]))
    for kind, xy in (('pose', q), ('bob', b), ('eve', w), ('state', b)):
        assert view.add(kind, 3, xy) == []
    assert view.add('waypoint', 4, q) == []  # complete but for the jammer: its rates need its noise
    assert view.add('jammer', 3, j, power_w=-1.0) == [] and view.add('jammer', 3, j, power_w=np.nan) == []
    [frame] = view.add('jammer', 3, j, power_w=0.5 * p_max)
    _, _, secrecy = jamming.link_rates_bps(SYSTEM, jammer, q, b, w, j, 0.5 * p_max)
    assert frame.metrics['secrecy_mbps'] == pytest.approx(float(secrecy) / 1e6, rel=1e-12)
    assert frame.metrics['secrecy_mbps'] > float(link_rates_bps(SYSTEM, q, b, w)[2]) / 1e6  # Eve drowned
    assert frame.metrics['jammer_power_mw'] == pytest.approx(0.5 * p_max * 1e3)
    scene = view.scene(frame)
    schema = scene.get_schema()
    entities = {e.id: e for e in _decoder(schema.name, schema.encoding, schema.data)(scene.encode()).entities}
    sphere = entities['jammer'].spheres[0]
    assert (sphere.pose.position.x, sphere.pose.position.y, sphere.pose.position.z) == (690.0, 310.0, jammer.altitude_m)
    assert sphere.size.x == pytest.approx(10.0)  # half of p_max: halfway from 6 m to 14 m
    # A slot whose jammer never came is given up once a newer slot has it, and not shown: its
    # rates would leave out a noise that was there.
    for slot in (5, 6):
        for kind, xy in (('pose', q), ('bob', b), ('eve', w), ('state', b)):
            view.add(kind, slot, xy)
        view.add('waypoint', slot + 1, q)
    [shown] = view.add('jammer', 6, j, power_w=0.0)
    assert shown.slot == 6 and view.pending == {}
    # Without a jammer the view has no such kind.
    with pytest.raises(ValueError, match="'jammer'"):
        FlightView(SYSTEM).add('jammer', 3, j, power_w=0.0)


def _type_unions(node, path='#'):
    """The paths in a JSON schema whose "type" is a list (a union)."""
    if isinstance(node, dict):
        if isinstance(node.get('type'), list):
            yield path
        for key, value in node.items():
            yield from _type_unions(value, f'{path}/{key}')
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _type_unions(value, f'{path}/{i}')


def test_the_metrics_schema_has_one_type_per_field_and_holds_every_slots_metrics():
    """Foxglove Studio 1.48 fails on "type": ["number", "null"] and plots nothing of the channel
    (issue 29): no unions, a missing value left out; and a plain JSON-schema validator takes the
    schema and every slot's metrics, with an estimate and before the first."""
    import jsonschema

    from isac_bringup.view import METRICS_SCHEMA

    jsonschema.Draft202012Validator.check_schema(METRICS_SCHEMA)
    assert list(_type_unions(METRICS_SCHEMA)) == []
    view = FlightView(SYSTEM)
    # Slot 0 without an estimate of Bob: shown once slot 1 has one and a waypoint newer than it.
    slot_inputs(view, 0, ('pose', 'bob', 'eve'))
    slot_inputs(view, 1, ('pose', 'bob', 'eve', 'state'))
    first, second = view.add('waypoint', 2, [0.0, 0.0])
    assert 'tracking_error_m' not in first.metrics and 'tracking_error_m' in second.metrics
    for frame in (first, second):
        jsonschema.validate(frame.metrics, METRICS_SCHEMA)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({**first.metrics, 'tracking_error_m': None}, METRICS_SCHEMA)


def slot_inputs(view, n, kinds=FlightView.KINDS, now_s=None):
    """Every input of ``kinds`` for slot n (the waypoint planned in n is stamped n + 1)."""
    shown = []
    for kind in kinds:
        shown += view.add(kind, n + 1 if kind == 'waypoint' else n, [1.0 + n, 2.0], now_s=now_s)
    return shown


def test_an_incomplete_slot_is_shown_once_a_newer_slot_has_what_it_lacks_and_bad_input_is_dropped():
    view = FlightView(SYSTEM)
    assert slot_inputs(view, 0, ('pose', 'bob', 'eve')) == []  # no state, no waypoint yet
    assert view.add('pose', 1, [np.nan, 1.0]) == []
    # Newer poses alone do not give it up: the tracker's topic may just be behind the UAV's.
    for n in range(1, 30):
        assert slot_inputs(view, n, ('pose', 'bob', 'eve')) == []
    assert view.add('state', 5, [0.0, 0.0]) == []  # a newer state, but no newer waypoint yet
    # Planned in slot 3: slots 0-3 lack only kinds that newer slots have; slot 4 still waits for
    # a newer waypoint.
    shown = view.add('waypoint', 4, [0.0, 0.0])
    assert [f.slot for f in shown] == [0, 1, 2, 3] and shown[0].estimate_xy is None
    assert shown[3].waypoint_xy is not None and min(view.pending) == 4
    assert 'tracking_error_m' not in shown[0].metrics  # no estimate yet: left out, not null
    with pytest.raises(ValueError, match='unknown kind'):
        view.add('rumour', 0, [0.0, 0.0])


def test_a_view_that_gets_each_topic_in_turn_still_pairs_every_slot():
    """A view that joins late gets each topic's history one after another."""
    view = FlightView(SYSTEM)
    shown = []
    for kind in FlightView.KINDS:
        for n in range(60):
            shown += slot_inputs(view, n, (kind,))
    assert [f.slot for f in shown] == list(range(60)) and not view.pending
    assert all(f.estimate_xy is not None and f.waypoint_xy is not None for f in shown)


def test_a_slot_is_given_up_after_the_hold_time_or_when_far_behind():
    live = FlightView(SYSTEM)
    slot_inputs(live, 0, ('pose', 'bob', 'eve'), now_s=100.0)  # the tracker and the planner are down
    assert slot_inputs(live, 1, ('pose', 'bob', 'eve'), now_s=100.0 + HOLD_S - 0.01) == []
    shown = slot_inputs(live, 2, ('pose', 'bob', 'eve'), now_s=100.0 + HOLD_S)
    assert [f.slot for f in shown] == [0]
    from_bag = FlightView(SYSTEM)  # no time: held until it is PENDING_SLOTS behind
    shown = []
    for n in range(PENDING_SLOTS + 1):
        shown += slot_inputs(from_bag, n, ('pose', 'bob', 'eve'))
    assert [f.slot for f in shown] == [0] and len(from_bag.pending) == PENDING_SLOTS


def test_an_unreadable_jammer_message_is_dropped_and_still_releases_a_held_slot():
    """The live view's clock moves on each message, read or not: a jammer cloud of the wrong layout
    adds nothing, and a slot held past HOLD_S (the tracker and the planner down) is shown then."""
    from sensor_msgs.msg import PointCloud2

    from isac_bringup.foxglove_view import feed
    from isac_common.params import JammerParams

    live = FlightView(SYSTEM, JammerParams(enabled=1))
    assert slot_inputs(live, 0, ('pose', 'bob', 'eve'), now_s=100.0) == []
    assert live.add('jammer', 0, [600.0, 400.0], now_s=100.0, power_w=0.01) == []
    assert feed(live, 'jammer', PointCloud2(), now_s=100.0 + HOLD_S - 0.01) == []
    shown = feed(live, 'jammer', PointCloud2(), now_s=100.0 + HOLD_S)
    assert [f.slot for f in shown] == [0] and not live.pending


def test_trails_stay_bounded():
    view = FlightView(SYSTEM)
    for n in range(TRAIL_SLOTS + 50):
        for kind in ('pose', 'bob', 'eve', 'state'):
            view.add(kind, n, [1.0, float(n % 7)])
        view.add('waypoint', n + 1, [1.0, 1.0])
    assert all(len(trail) == TRAIL_SLOTS for trail in view.trails.values())


def test_the_covariance_ellipse_has_two_sigma_radii_along_its_axes():
    pts = ellipse([10.0, 20.0], np.array([[9.0, 0.0], [0.0, 4.0]]))
    offsets = pts - [10.0, 20.0]
    assert np.max(np.abs(offsets[:, 0])) == pytest.approx(6.0) and np.max(np.abs(offsets[:, 1])) == pytest.approx(
        4.0, rel=1e-2
    )
    # every point lies on the ellipse (x/6)^2 + (y/4)^2 = 1
    assert np.allclose((offsets[:, 0] / 6.0) ** 2 + (offsets[:, 1] / 4.0) ** 2, 1.0)


def test_the_shipped_layout_is_the_one_the_code_makes():
    shipped = TOP / 'ros_ws' / 'src' / 'isac_bringup' / 'foxglove' / 'isac.json'
    assert shipped.read_text() == layout_json() + '\n'
    text = json.loads(shipped.read_text())
    panels = json.dumps(text)
    assert SCENE_TOPIC in panels and f'{METRICS_TOPIC}.secrecy_mbps' in panels and '/diagnostics' in panels


def test_the_studio_1x_layout_holds_the_same_panels_topics_and_proportions():
    """The layout for Foxglove Studio 1.x (the web app the browser test opens, test_browser.py) is
    made from the same definition: each panel of isac.json once, under its 1.x type, with its
    topics, its title and its share of the split it is in."""
    from isac_bringup.view import studio_layout, studio_layout_json

    shipped = TOP / 'ros_ws' / 'src' / 'isac_bringup' / 'foxglove' / 'isac-studio-1.x.json'
    assert shipped.read_text() == studio_layout_json() + '\n'
    current = json.loads(layout_json())
    old = studio_layout(current)
    assert set(old) == {'configById', 'globalVariables', 'userNodes', 'playbackConfig', 'layout'}

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node['first']) + leaves(node['second'])

    ids = leaves(old['layout'])
    assert sorted(ids) == sorted(old['configById']) and len(set(ids)) == len(ids)
    types = [i.split('!')[0] for i in ids]
    assert types == ['3D', 'Plot', 'Plot', 'ImageViewPanel', 'DiagnosticSummary']
    configs = [old['configById'][i] for i in ids]
    assert configs[0]['topics'] == {SCENE_TOPIC: {'visible': True}}
    assert configs[0]['cameraState']['targetOffset'] == [500.0, 500.0, 0.0]  # the area's centre
    assert [p['value'] for p in configs[1]['paths']] == [
        f'{METRICS_TOPIC}.rate_bob_mbps',
        f'{METRICS_TOPIC}.rate_eve_mbps',
        f'{METRICS_TOPIC}.secrecy_mbps',
    ]
    assert configs[3]['cameraTopic'] == '/isac/view/range_doppler'
    assert configs[4]['topicToRender'] == '/diagnostics'
    titles = [c['foxglovePanelTitle'] for c in configs]
    assert titles[:3] == ['Flight (map frame)', 'Rates [Mbit/s]', 'Tracking error [m]']
    # The scene takes 1.4 of 2.4 of the row; the column of four is split evenly, one binary split at a time.
    assert old['layout']['direction'] == 'row'
    assert old['layout']['splitPercentage'] == pytest.approx(100 * 1.4 / 2.4)
    column = old['layout']['second']
    shares = []
    while isinstance(column, dict):
        assert column['direction'] == 'column'
        shares.append(column['splitPercentage'])
        column = column['second']
    assert shares == pytest.approx([25.0, 100 / 3, 50.0])


# -- live: a client as the Foxglove app connects ------------------------------------------------


def _decoder(schema_name: str, encoding: str, schema: bytes):
    """A decoder of one channel's payloads from its advertised schema."""
    if encoding == 'protobuf':
        from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

        pool = descriptor_pool.DescriptorPool()
        for file in descriptor_pb2.FileDescriptorSet.FromString(schema).file:
            pool.Add(file)
        cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))
        return cls.FromString
    return lambda data: json.loads(data)


def _flight(bag):
    """Per slot: the UAV pose, Bob's truth, Eve's truth and the tracker's state, from the bag."""
    got = {k: {} for k in ('pose', 'bob', 'eve', 'state', 'state_cov')}
    names = {
        topics.UAV_POSE.resolved(): 'pose',
        topics.TRUTH_BOB.resolved(): 'bob',
        topics.TRUTH_EVE.resolved(): 'eve',
        topics.BOB_STATE.resolved(): 'state',
    }
    for topic, _, _, msg, _ in read_messages(bag, list(names)):
        slot = round((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9) / SYSTEM.slot_s)
        pose = msg.pose if hasattr(msg.pose, 'position') else msg.pose.pose
        got[names[topic]][slot] = (pose.position.x, pose.position.y)
        if names[topic] == 'state':
            got['state_cov'][slot] = odometry_state(msg)[2][np.ix_(POSITION, POSITION)]
    return got


def _check_against_the_flight(scenes, metrics, flight):
    """Every decoded scene and metrics message shows the flight's positions of its slot."""
    assert len(scenes) >= 10 and len(metrics) >= 10, (len(scenes), len(metrics))
    for slot, scene in scenes.items():
        entities = {e.id: e for e in scene.entities}
        uav = entities['uav'].spheres[0].pose.position
        assert (uav.x, uav.y, uav.z) == (*flight['pose'][slot], SYSTEM.altitude_m), slot
        for name, kind in (('bob', 'bob'), ('eve', 'eve'), ('bob_estimate', 'state')):
            p = entities[name].spheres[0].pose.position
            assert (p.x, p.y) == flight[kind][slot], (slot, name)
        assert entities['area'].lines
        # The estimate's 2-sigma ellipse is the tracker's own covariance of that slot.
        ring = [(p.x, p.y) for p in entities['bob_estimate'].lines[1].points]
        assert np.allclose(ring, ellipse(flight['state'][slot], flight['state_cov'][slot]), atol=1e-9), slot
    for slot, m in metrics.items():
        q, b, w = (np.array(flight[k][slot]) for k in ('pose', 'bob', 'eve'))
        rate_bob, rate_eve, secrecy = link_rates_bps(SYSTEM, q, b, w)
        assert m['rate_bob_mbps'] == pytest.approx(float(rate_bob) / 1e6, rel=1e-12)
        assert m['secrecy_mbps'] == pytest.approx(float(secrecy) / 1e6, rel=1e-12, abs=1e-12)
        assert m['tracking_error_m'] == pytest.approx(np.hypot(*(np.array(flight['state'][slot]) - b)))


@pytest.fixture(scope='module')
def live(tmp_path_factory):
    from websockets.exceptions import ConnectionClosed, InvalidStatus
    from websockets.sync.client import connect

    out = tmp_path_factory.mktemp('live')
    port = free_port()
    run = RunProcess(out, '--slots', '80', '--foxglove', '--foxglove-port', str(port))
    proc = run.proc
    uri = f'ws://127.0.0.1:{port}'
    legacy_status = None
    scenes, metrics, diagnostics, channels = {}, {}, 0, {}
    try:
        deadline = time.monotonic() + 60.0
        while True:
            try:
                ws = connect(uri, subprotocols=['foxglove.sdk.v1'], open_timeout=2.0)
                break
            except (OSError, TimeoutError):
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise AssertionError('the view never served: ' + run.output) from None
                time.sleep(0.2)
        try:  # the SDK answers the legacy subprotocol with HTTP 400, as the app expects
            connect(uri, subprotocols=['foxglove.websocket.v1'], open_timeout=2.0).close()
        except InvalidStatus as exc:
            legacy_status = exc.response.status_code
        with ws:
            subscribed = {}
            deadline = time.monotonic() + 120.0
            while time.monotonic() < deadline and proc.poll() is None:
                try:
                    frame = ws.recv(timeout=1.0)
                except TimeoutError:
                    continue
                except ConnectionClosed:
                    break  # the run ended and its view with it
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg.get('op') == 'advertise':
                        for ch in msg['channels']:
                            schema = ch['schema']
                            raw = (
                                base64.b64decode(schema)
                                if ch.get('schemaEncoding') in ('protobuf', 'ros2msg')
                                else schema.encode()
                            )
                            channels[ch['topic']] = ch
                            sub_id = len(subscribed) + 1
                            subscribed[sub_id] = (
                                ch['topic'],
                                _decoder(ch['schemaName'], ch.get('schemaEncoding'), raw),
                            )
                            ws.send(
                                json.dumps(
                                    {'op': 'subscribe', 'subscriptions': [{'id': sub_id, 'channelId': ch['id']}]}
                                )
                            )
                    continue
                opcode, sub_id, log_ns = struct.unpack_from('<BIQ', frame)
                assert opcode == 1
                topic, decode = subscribed[sub_id]
                payload = frame[13:]
                slot = round(log_ns * 1e-9 / SYSTEM.slot_s)
                if topic == SCENE_TOPIC:
                    scenes[slot] = decode(payload)
                elif topic == METRICS_TOPIC:
                    metrics[slot] = decode(payload)
                elif topic == '/diagnostics':
                    diagnostics += 1
        status = run.finish()
    finally:
        run.kill()  # only if still running: it and its children, by PID
    assert status == 0, run.output
    return {
        'run': out / 'latest',
        'scenes': scenes,
        'metrics': metrics,
        'diagnostics': diagnostics,
        'channels': channels,
        'legacy_status': legacy_status,
    }


@pytest.mark.process
def test_a_client_sees_the_channels_with_their_schemas(live):
    channels = live['channels']
    assert channels[SCENE_TOPIC]['schemaName'] == 'foxglove.SceneUpdate'
    assert channels[SCENE_TOPIC]['encoding'] == 'protobuf'
    assert channels[METRICS_TOPIC]['encoding'] == 'json'
    assert 'secrecy_mbps' in json.loads(channels[METRICS_TOPIC]['schema'])['properties']
    assert channels['/diagnostics']['schemaName'] == 'diagnostic_msgs/msg/DiagnosticArray'
    assert live['legacy_status'] == 400
    assert live['diagnostics'] > 0


@pytest.mark.process
def test_live_scene_and_metrics_show_the_flight_the_bag_recorded(live):
    _check_against_the_flight(live['scenes'], live['metrics'], _flight(live['run'] / 'bag'))


@pytest.mark.process
def test_a_bag_becomes_the_same_view_as_an_mcap_file(live, tmp_path):
    from mcap.reader import make_reader

    out = foxglove_mcap(live['run'] / 'bag', tmp_path / 'view.mcap')
    scenes, metrics = {}, {}
    with open(out, 'rb') as f:
        for schema, channel, message in make_reader(f).iter_messages(topics=[SCENE_TOPIC, METRICS_TOPIC]):
            slot = round(message.log_time * 1e-9 / SYSTEM.slot_s)
            decode = _decoder(schema.name, schema.encoding, schema.data)
            (scenes if channel.topic == SCENE_TOPIC else metrics)[slot] = decode(message.data)
    flight = _flight(live['run'] / 'bag')
    assert len(scenes) == len(flight['pose'])  # every slot of the flight
    _check_against_the_flight(scenes, metrics, flight)
    # The live view missed at most the slots before the client connected: the rest are identical.
    for slot, m in live['metrics'].items():
        assert metrics[slot] == m


@pytest.mark.process
def test_foxglove_mcap_names_a_bad_bag(tmp_path):
    result = subprocess.run(
        [
            str(INSTALL / 'isac_bringup' / 'lib' / 'isac_bringup' / 'foxglove-mcap'),
            str(tmp_path / 'nope'),
            '--out',
            str(tmp_path / 'v.mcap'),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2 and 'nope' in result.stderr


def test_a_waveform_bags_frames_become_range_doppler_maps_with_the_target_where_it_is(tmp_path):
    """Frames of one target on a cell's centre, written to a bag as the recorder writes them: the
    MCAP view has a map per slot, its brightest pixel at the target's range cell and Doppler cell
    (zero Doppler in the middle column), and a frame refused is counted and not shown."""
    from mcap.reader import make_reader

    from isac_bringup.bag import BagWriter
    from isac_bringup.foxglove_view import bag_to_mcap
    from isac_bringup.view import RANGE_DOPPLER_TOPIC, RangeDopplerView
    from isac_common import ofdm_radar
    from isac_common.params import RadarParams

    radar = RadarParams(model='waveform')
    num = ofdm_radar.numerology(SYSTEM, radar)
    range_cell, doppler_cell = 4, 2
    rng = np.random.default_rng(5)
    bag = tmp_path / 'bag'
    writer = BagWriter(bag)
    writer.add_topic(topics.RADAR_FRAME.resolved(), topics.RADAR_FRAME.type_name)
    slots = 5
    for n in range(slots):
        symbols = ofdm_radar.transmit_symbols(radar.symbol_seed, n, num)
        frame = ofdm_radar.one_target_frame(
            symbols, range_cell * num.range_bin_m, doppler_cell / (num.symbols * num.symbol_s), 1e3, num, rng, 0.0
        )
        stamp_ns = round(n * SYSTEM.slot_s * 1e9)
        writer.write(topics.RADAR_FRAME.resolved(), ofdm_radar.frame_message(frame, stamp_ns, 'uav'), stamp_ns)
    # And one that is no Image: refused, counted by the view, not shown.
    writer.write(topics.RADAR_FRAME.resolved(), b'\x00\x01\x00\x00' + bytes(8), round(slots * SYSTEM.slot_s * 1e9))
    writer.close()
    out = tmp_path / 'view.mcap'
    bag_to_mcap(bag, out, SYSTEM, radar=radar)
    view = RangeDopplerView(SYSTEM, radar)
    assert view.rows == int(np.ceil(SYSTEM.max_range_m / num.range_bin_m)) + 1 < num.subcarriers
    images = []
    with open(out, 'rb') as f:
        for schema, _, message in make_reader(f).iter_messages(topics=[RANGE_DOPPLER_TOPIC]):
            images.append(_decoder(schema.name, schema.encoding, schema.data)(message.data))
    assert len(images) == slots
    for image in images:
        assert (image.encoding, image.height, image.width) == ('mono8', view.rows, num.symbols)
        pixels = np.frombuffer(image.data, np.uint8).reshape(image.height, image.width)
        assert np.unravel_index(np.argmax(pixels), pixels.shape) == (range_cell, num.symbols // 2 + doppler_cell)
        assert pixels.max() == 255 and np.median(pixels) < 128  # 30 dB over the noise, 40 dB shown
    assert view.image(b'\x00\x01\x00\x00' + bytes(8), SYSTEM.slot_s) is None and view.refused == {'malformed': 1}
