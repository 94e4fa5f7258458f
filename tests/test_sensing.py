"""The sensing front end: picking Bob's echo, and sensing_node surviving malformed clouds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image, PointCloud2, PointField, Range
from std_msgs.msg import Header

from isac_common import model
from isac_ros.echo_cloud import ECHO_DTYPE, VARIANCE_DTYPE, MalformedCloud, echo_cloud, has_doppler, read_echoes
from isac_common.params import SystemParams
from isac_ros.ros_convert import pose_msg, slot_stamp
from isac_common.params import SensingParams
from isac_sensing.sensing import NO_DETECTION, pick_bob_echo, wire_range
from isac_sensing.sensing_node import SensingNode
from rosutil import Probe, make_executor, ros_context, spin_until

pytestmark = pytest.mark.unit

SYSTEM = SystemParams()
PARAMS = SensingParams()


def test_pick_nearest_echo_inside_the_gate():
    delays = model.delay_from_range_s(np.array([180.0, 240.0, 400.0]))
    pick = pick_bob_echo(delays, np.array([5.0, 30.0, 10.0]), 235.0, PARAMS)
    assert pick.index == 1 and pick.range_m == wire_range(240.0)


def test_strongest_echo_before_any_prediction():
    delays = model.delay_from_range_s(np.array([180.0, 240.0, 400.0]))
    assert pick_bob_echo(delays, np.array([5.0, 30.0, 10.0]), None, PARAMS).index == 1


def test_the_gate_passes_every_echo_inside_it_nearest_first_and_bounded():
    ranges = np.array([300.0, 310.0, 290.0, 600.0, 305.0])
    pick = pick_bob_echo(model.delay_from_range_s(ranges), np.full(5, 10.0), 304.0, SensingParams(gate_m=25.0))
    assert pick.index == 4 and pick.in_gate == (4, 0, 1, 2)  # 600 m is outside the gate
    assert pick.others(5) == [0, 1, 2, 3]  # all but Bob's, for Eve's track
    # A flood of echoes in the gate is cut to the nearest MAX_CANDIDATE_ECHOES; the others to MAX_OTHER_ECHOES.
    flood = 304.0 + np.linspace(-20.0, 20.0, 1001)
    pick = pick_bob_echo(model.delay_from_range_s(flood), np.zeros(1001), 304.0, SensingParams(gate_m=25.0))
    assert len(pick.in_gate) == model.MAX_CANDIDATE_ECHOES and pick.in_gate[0] == 500
    misses = np.abs(model.range_from_delay_m(model.delay_from_range_s(flood[list(pick.in_gate)])) - 304.0)
    assert np.all(np.diff(misses) >= 0)
    others = pick.others(1001)
    assert len(others) == model.MAX_OTHER_ECHOES and 500 not in others


def test_nothing_in_the_gate_is_no_detection():
    delays = model.delay_from_range_s(np.array([180.0, 400.0]))
    pick = pick_bob_echo(delays, np.array([5.0, 10.0]), 300.0, PARAMS)
    assert pick.index is None and pick.range_m == NO_DETECTION and 'gate' in pick.reason


def test_nan_and_negative_delays_are_skipped():
    delays = np.array([math.nan, -1e-6, model.delay_from_range_s(250.0)])
    pick = pick_bob_echo(delays, np.array([50.0, 50.0, 1.0]), None, PARAMS)
    assert pick.index == 2


def test_range_is_rounded_as_the_wire_carries_it():
    assert wire_range(123.456789012345) == float(np.float32(123.456789012345))


def test_cloud_round_trip():
    header = Header(stamp=slot_stamp(3, 0.1), frame_id='uav')
    cloud = echo_cloud([1e-6, 2e-6], [10.0, -5.0], [20.0, 3.0], header)
    rows = read_echoes(cloud)
    np.testing.assert_array_equal(rows['delay'], [1e-6, 2e-6])
    np.testing.assert_array_equal(rows['snr'], np.float32([20.0, 3.0]))


def _cloud():
    return echo_cloud([model.delay_from_range_s(120.0)], [0.0], [20.0], Header(stamp=slot_stamp(0, 0.1)))


def without(name, cloud=None):
    c = cloud or _cloud()
    c.fields = [f for f in c.fields if f.name != name]
    return c


def missing_field():
    return without('delay')


def wrong_datatype():
    c = _cloud()
    c.fields = [
        PointField(
            name=f.name, offset=f.offset, datatype=PointField.FLOAT32 if f.name == 'delay' else f.datatype, count=1
        )
        for f in c.fields
    ]
    return c


def truncated():
    c = _cloud()
    c.data = bytes(c.data)[:7]
    return c


@pytest.mark.parametrize(
    'make, text', [(missing_field, "no field 'delay'"), (wrong_datatype, 'datatype'), (truncated, 'truncated')]
)
def test_malformed_clouds_are_refused_with_a_reason(make, text):
    with pytest.raises(MalformedCloud, match=text):
        read_echoes(make())


def test_a_cloud_without_doppler_reads_with_nan_there():
    """A radar that measures no Doppler: ranges as before, the Doppler NaN (a range_doppler
    tracker counts it and updates with the range alone)."""
    rows = read_echoes(without('doppler'))
    assert rows.dtype == ECHO_DTYPE and len(rows) == 1
    assert rows['delay'][0] == pytest.approx(model.delay_from_range_s(120.0)) and np.isnan(rows['doppler'][0])
    assert not has_doppler(without('doppler')) and has_doppler(_cloud())


def _node_run(clouds, frames=None):
    """Sends slot n's UAV pose and cloud (and a prediction from slot 1 on); returns ranges and counters.

    With ``frames`` (radar_model: waveform), slot n's serialized messages on isac/radar/frame
    instead of clouds: each a list, the last of which completes the slot; also returns the Ranges
    and Bob's echo clouds whole."""
    waveform = frames is not None
    radar_topic, radar_type = ('/isac/radar/frame', Image) if waveform else ('/isac/echoes', PointCloud2)
    with ros_context() as ctx:
        params = [Parameter('radar_model', value='waveform')] if waveform else []
        node = SensingNode(context=ctx, autostart=True, parameter_overrides=params)
        probe = Probe(ctx, {'/isac/bob/range': Range, '/isac/bob/echo': PointCloud2, '/diagnostics': DiagnosticArray})
        for topic, t in (
            (radar_topic, radar_type),
            ('/isac/uav/pose', PoseStamped),
            ('/isac/bob/predicted', PoseStamped),
        ):
            probe.publisher(topic, t)
        executor = make_executor(ctx, node, probe)
        probe.wait_for_subscribers(executor, [radar_topic, '/isac/uav/pose', '/isac/bob/predicted'])
        spin_until(executor, lambda: probe.count_publishers('/isac/bob/range') > 0)
        uav, bob = np.array([500.0, 500.0]), np.array([560.0, 480.0])
        for n, slot_input in enumerate(frames if waveform else clouds):
            if n > 0:
                probe.publisher('/isac/bob/predicted', PoseStamped).publish(pose_msg(bob, 0.0, n, SYSTEM.slot_s))
            probe.publisher('/isac/uav/pose', PoseStamped).publish(pose_msg(uav, SYSTEM.altitude_m, n, SYSTEM.slot_s))
            if not waveform:
                slot_input.header.stamp = slot_stamp(n, SYSTEM.slot_s)
            for message in slot_input if waveform else [slot_input]:
                probe.publisher(radar_topic, radar_type).publish(message)
            spin_until(
                executor,
                lambda: len(probe.received['/isac/bob/range']) > n and len(probe.received['/isac/bob/echo']) > n,
            )
        ranges = [m.range for m in probe.received['/isac/bob/range']]
        bob_echoes = [read_echoes(m) for m in probe.received['/isac/bob/echo']]
        counters = dict(node.bad_input)
        whole = (list(probe.received['/isac/bob/range']), list(probe.received['/isac/bob/echo']))
        executor.shutdown()
        node.destroy_node()
        probe.destroy_node()
    return (ranges, counters, bob_echoes, *whole) if waveform else (ranges, counters, bob_echoes)


def good_cloud():
    d = float(model.slant_range_m([500.0, 500.0], [560.0, 480.0], SYSTEM.altitude_m))
    return echo_cloud(model.delay_from_range_s([d + 1.0, d + 90.0]), [0.0, 0.0], [20.0, 5.0], Header(frame_id='uav'))


@pytest.mark.parametrize(
    'make, counter',
    [(missing_field, 'malformed_cloud'), (wrong_datatype, 'malformed_cloud'), (truncated, 'malformed_cloud')],
)
@pytest.mark.ros
def test_node_counts_malformed_clouds_and_carries_on(make, counter):
    ranges, counters, _ = _node_run([good_cloud(), make(), good_cloud()])
    assert counters[counter] == 1
    assert math.isinf(ranges[1])  # "no detection" for the damaged slot, so the tracker does not wait
    d = float(model.slant_range_m([500.0, 500.0], [560.0, 480.0], SYSTEM.altitude_m))
    assert ranges[2] == pytest.approx(d + 1.0, abs=1e-4)


@pytest.mark.ros
def test_node_counts_nan_and_negative_delays():
    cloud = good_cloud()
    rows = read_echoes(cloud).copy()
    rows['delay'][1] = -1e-6
    bad = echo_cloud(np.array([math.nan, -1e-6]), [0.0, 0.0], [1.0, 1.0], Header(frame_id='uav'))
    ranges, counters, _ = _node_run([good_cloud(), bad, good_cloud()])
    assert counters['bad_delay'] == 1 and counters['no_bob_echo'] == 1
    assert math.isinf(ranges[1]) and math.isfinite(ranges[2])


@pytest.mark.ros
def test_node_passes_on_bobs_echo_and_counts_a_cloud_without_doppler():
    ranges, counters, bob_echoes = _node_run([good_cloud(), without('doppler', good_cloud()), good_cloud()])
    assert counters['no_doppler_field'] == 1 and counters['malformed_cloud'] == 0
    assert all(math.isfinite(r) for r in ranges)  # ranges as ever
    assert [len(e) for e in bob_echoes] == [1, 1, 1]
    assert bob_echoes[0]['doppler'][0] == 0.0 and np.isnan(bob_echoes[1]['doppler'][0])
    # The echo is the one the range came from.
    assert float(model.range_from_delay_m(bob_echoes[2]['delay'][0])) == pytest.approx(ranges[2], abs=1e-4)


@pytest.mark.ros
def test_node_finds_bobs_echo_in_each_frame_and_counts_the_frames_it_refuses():
    from isac_common import ofdm_radar
    from isac_common.params import RadarParams
    from isac_sensing.frontend import echoes_of, front_end_for

    radar = RadarParams(model='waveform')
    front_end = front_end_for(SYSTEM, radar)
    num = front_end.num
    rng = np.random.default_rng(4)
    d = float(model.slant_range_m([500.0, 500.0], [560.0, 480.0], SYSTEM.altitude_m))

    def frame(n):  # Bob alone, 30 dB after integration
        symbols = ofdm_radar.transmit_symbols(radar.symbol_seed, n, num)
        return ofdm_radar.one_target_frame(symbols, d, 40.0, 1e3, num, rng, phase_rad=0.0)

    def message(x, n):
        return ofdm_radar.frame_message(
            x, int(slot_stamp(n, SYSTEM.slot_s).sec * 10**9 + slot_stamp(n, SYSTEM.slot_s).nanosec), 'uav'
        )

    good = {n: frame(n) for n in (0, 3)}
    nan = frame(1)
    nan[7, 9] = math.nan
    narrow = message(frame(2)[:, :-1], 2)  # one symbol short of the numerology
    slots = [
        [message(good[0], 0)],
        [message(nan, 1)],
        [narrow],
        [b'\x00\x01\x00\x00' + bytes(6), message(good[3], 3)],  # bytes that are no Image, then slot 3's frame
    ]
    ranges, counters, bob_echoes, range_msgs, echo_msgs = _node_run(None, frames=slots)
    assert {k: counters[k] for k in ('frame_not_finite', 'frame_wrong_layout', 'frame_malformed')} == dict.fromkeys(
        ('frame_not_finite', 'frame_wrong_layout', 'frame_malformed'), 1
    )
    assert math.isinf(ranges[1]) and math.isinf(ranges[2])  # refused: "no detection", the slot goes on
    for n in (0, 3):
        # What the front end finds in the same frame: the range, its variance (the bound at the
        # measured SNR, not sigma_d^2) and the cloud's variance fields, to the wire's precision.
        expected = echoes_of(front_end.process(good[n], ofdm_radar.transmit_symbols(radar.symbol_seed, n, num)))
        assert len(expected.delay_s) == 1
        assert ranges[n] == wire_range(float(model.range_from_delay_m(expected.delay_s[0])))
        assert abs(ranges[n] - d) < num.range_bin_m / 4
        assert range_msgs[n].variance == wire_range(expected.range_var_m2[0]) != wire_range(PARAMS.sigma_range_m**2)
        fields = np.frombuffer(bytes(echo_msgs[n].data), dtype=VARIANCE_DTYPE)
        assert fields['range_var'][0] == expected.range_var_m2[0]
        assert fields['doppler_var'][0] == expected.doppler_var_hz2[0]
        assert bob_echoes[n]['doppler'][0] == expected.doppler_hz[0]


# -- against the mutants that survived make mutate (docs/mutation.md) ---------------------------


def test_a_pick_cannot_be_changed_once_made():
    import dataclasses

    pick = pick_bob_echo(model.delay_from_range_s(np.array([200.0])), np.array([10.0]), None, PARAMS)
    with pytest.raises(dataclasses.FrozenInstanceError):
        pick.range_m = 0.0


def test_the_others_are_every_echo_but_the_one_taken_wherever_it_is():
    pick = pick_bob_echo(
        model.delay_from_range_s(np.array([300.0, 250.0, 200.0, 400.0, 500.0])), np.zeros(5), 201.0, PARAMS
    )
    assert pick.index == 2
    assert pick.others(5) == [0, 1, 3, 4]


def test_a_zero_delay_is_no_echo():
    pick = pick_bob_echo(np.array([0.0, model.delay_from_range_s(200.0)]), np.array([30.0, 10.0]), None, PARAMS)
    assert pick.index == 1 and pick.bad_delays == 1


def test_a_nan_snr_is_never_the_strongest_even_against_a_negative_one():
    delays = model.delay_from_range_s(np.array([150.0, 200.0]))
    assert pick_bob_echo(delays, np.array([np.nan, -3.0]), None, PARAMS).index == 1


def test_an_echo_exactly_at_the_gate_is_inside_it():
    delays = model.delay_from_range_s(np.array([90.0, 180.0]))
    ranges = model.range_from_delay_m(delays)
    predicted = float(ranges[1] - PARAMS.gate_m)  # exact: 180 and 155 share their binary exponent
    assert abs(ranges[1] - predicted) == PARAMS.gate_m
    pick = pick_bob_echo(delays, np.zeros(2), predicted, PARAMS)
    assert pick.index == 1 and pick.in_gate == (1,)
    # And with a nearer echo, the one at the gate's edge is still a candidate, after it.
    near = model.delay_from_range_s(np.array([predicted + 3.0]))
    both = pick_bob_echo(np.concatenate([delays, near]), np.zeros(3), predicted, PARAMS)
    assert both.in_gate == (2, 1) and both.range_m == wire_range(float(model.range_from_delay_m(near[0])))


def test_no_prediction_gives_no_predicted_range():
    from isac_sensing.sensing import predicted_range_m

    assert predicted_range_m(None, np.array([0.0, 0.0]), 50.0) is None
    assert predicted_range_m(np.array([30.0, 40.0]), np.array([0.0, 0.0]), 120.0) == pytest.approx(130.0)


def test_the_range_variance_is_sigma_d_squared_or_the_measured_one_of_the_echo_taken():
    from isac_sensing.sensing import range_variance

    params = SensingParams(sigma_range_m=3.0)  # not 2 m, where sigma^2 = 2 sigma = sigma + 2
    measured = np.array([0.25, 9.5, 0.1])
    # The measurement model (no measured variances), or no echo taken: the paper's sigma_d^2.
    assert range_variance(params, None, None) == range_variance(params, None, 1) == 9.0
    assert range_variance(params, measured, None) == 9.0
    # The waveform model: the variance of the echo taken, as the wire carries it (float32).
    assert [range_variance(params, measured, k) for k in range(3)] == [0.25, 9.5, float(np.float32(0.1))]
    assert float(np.float32(0.1)) != 0.1
