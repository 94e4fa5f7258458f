"""The raw CDR reader the simulator uses for /diagnostics, and the encoders every node publishes its
per-slot messages with, held to rclpy's own serialization.

The encoders are checked by what rclpy reads back from their bytes, field by field against a message
built here the plain way, and by length against rclpy's own bytes of that message: rclpy's padding
bytes are left uninitialised, so the bytes themselves differ there."""

from __future__ import annotations

import pytest

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2, PointField, Range

from isac_common import cdr, model
from isac_common.cdr import clock_stamp, diagnostic_levels, pose_stamped_xy, range_reading
from isac_ros.echo_cloud import ECHO_DTYPE, echo_cloud_cdr, read_echoes
from isac_ros.ros_convert import diagnostics_cdr, odometry_cdr, odometry_state, pose_cdr, pose_xy

pytestmark = pytest.mark.unit

TEXT = st.text(max_size=12)
# Names as the encoders get them: any character that UTF-8 can carry but NUL (rclpy keeps C strings).
NAME = st.text(st.characters(blacklist_characters='\x00', blacklist_categories=('Cs',)), max_size=12)
STAMP_NS = st.integers(0, 2**31 * 1_000_000_000 - 1)
FINITE = st.floats(allow_nan=False, allow_infinity=False, width=64)
FLOAT32 = st.floats(allow_nan=False, width=32)


def _stamped(msg, stamp_ns: int, frame: str):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.header.frame_id = frame
    return msg


def _read_back(data: bytes, reference):
    """What rclpy reads from ``data``, after checking the length against rclpy's own bytes."""
    assert data[:4] == b'\x00\x01\x00\x00'
    assert len(data) == len(serialize_message(reference))
    return deserialize_message(data, type(reference))


@settings(max_examples=300, deadline=None)
@given(
    st.integers(-(2**31), 2**31 - 1),
    st.integers(0, 999_999_999),
    TEXT,
    st.lists(st.tuples(st.integers(0, 3), TEXT, TEXT, TEXT, st.lists(st.tuples(TEXT, TEXT), max_size=5)), max_size=4),
)
def test_reads_what_rclpy_serialized(sec, nanosec, frame, statuses):
    msg = DiagnosticArray()
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = sec, nanosec, frame
    for level, name, message, hardware, values in statuses:
        msg.status.append(
            DiagnosticStatus(
                level=bytes([level]),
                name=name,
                message=message,
                hardware_id=hardware,
                values=[KeyValue(key=k, value=v) for k, v in values],
            )
        )
    data = serialize_message(msg)
    # Against what rclpy reads back (it stores C strings: a name with a NUL ends there).
    back = deserialize_message(data, DiagnosticArray)
    assert diagnostic_levels(data) == (sec, nanosec, [(s.name, s.level[0]) for s in back.status])
    assert [s.level[0] for s in back.status] == [s[0] for s in statuses]


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200))
def test_arbitrary_bytes_are_refused_or_read_never_raised(data):
    result = diagnostic_levels(data)
    assert result is None or (isinstance(result, tuple) and len(result) == 3)


def test_a_truncated_or_inflated_message_is_refused():
    msg = DiagnosticArray()
    msg.status = [
        DiagnosticStatus(
            level=DiagnosticStatus.WARN, name='uav1/planner_node', values=[KeyValue(key='slot', value='7')]
        )
    ]
    data = serialize_message(msg)
    assert diagnostic_levels(data) == (0, 0, [('uav1/planner_node', 1)])
    for cut in range(len(data)):
        assert diagnostic_levels(data[:cut]) is None, cut
    # A sequence count of 2**32 - 1 with a few bytes behind it is refused before any loop runs.
    inflated = bytearray(data)
    inflated[12:16] = b'\xff\xff\xff\xff'  # the status count, after the stamp and an empty frame_id
    assert diagnostic_levels(bytes(inflated)) is None


@settings(max_examples=200, deadline=None)
@given(STAMP_NS)
def test_clock_encoder_matches_rclpy(stamp_ns):
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(stamp_ns, 1_000_000_000)
    assert cdr.clock_cdr(stamp_ns) == serialize_message(msg)  # no padding: every byte is held to rclpy's


@settings(max_examples=200, deadline=None)
@given(STAMP_NS, NAME, FINITE, FINITE, FINITE)
def test_pose_encoder_matches_rclpy(stamp_ns, frame, x, y, z):
    msg = _stamped(PoseStamped(), stamp_ns, frame)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, z
    msg.pose.orientation.w = 1.0
    assert _read_back(cdr.pose_stamped_cdr(stamp_ns, frame, x, y, z), msg) == msg


@settings(max_examples=200, deadline=None)
@given(
    STAMP_NS,
    NAME,
    NAME,
    st.tuples(FINITE, FINITE, FINITE),
    st.tuples(FINITE, FINITE, FINITE),
    st.none() | st.lists(FINITE, min_size=36, max_size=36),
    st.none() | st.lists(FINITE, min_size=36, max_size=36),
)
def test_odometry_encoder_matches_rclpy(stamp_ns, frame, child, position, linear, pose_cov, twist_cov):
    msg = _stamped(Odometry(), stamp_ns, frame)
    msg.child_frame_id = child
    p = msg.pose.pose
    p.position.x, p.position.y, p.position.z = position
    p.orientation.w = 1.0
    msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.linear.z = linear
    if pose_cov is not None:
        msg.pose.covariance = pose_cov
    if twist_cov is not None:
        msg.twist.covariance = twist_cov
    assert _read_back(cdr.odometry_cdr(stamp_ns, frame, child, position, linear, pose_cov, twist_cov), msg) == msg


@settings(max_examples=200, deadline=None)
@given(STAMP_NS, NAME, st.integers(0, 255), FLOAT32, FLOAT32, FLOAT32, FLOAT32, FLOAT32)
def test_range_encoder_matches_rclpy(stamp_ns, frame, radiation, fov, lo, hi, range_m, variance):
    msg = _stamped(Range(), stamp_ns, frame)
    msg.radiation_type = radiation
    msg.field_of_view, msg.min_range, msg.max_range, msg.range, msg.variance = fov, lo, hi, range_m, variance
    assert _read_back(cdr.range_cdr(stamp_ns, frame, radiation, fov, lo, hi, range_m, variance), msg) == msg


def test_a_lone_surrogate_in_a_text_is_replaced_not_raised():
    data = cdr.diagnostic_array_cdr(0, 1, 'planner_node', 'refused: \ud800', 'isac-uav', [])
    assert deserialize_message(data, DiagnosticArray).status[0].message == 'refused: ?'


def test_range_encoder_takes_values_beyond_float32_as_infinite_and_keeps_nan():
    back = deserialize_message(cdr.range_cdr(0, 'uav', 1, 1.0, -1e300, 1e39, math.nan, 2.5), Range)
    assert back.min_range == -math.inf and back.max_range == math.inf and math.isnan(back.range)
    assert back.variance == 2.5 and back.field_of_view == 1.0


@settings(max_examples=200, deadline=None)
@given(STAMP_NS, NAME, st.integers(0, 3), NAME, NAME, NAME, st.lists(st.tuples(NAME, NAME), max_size=40))
def test_diagnostics_encoder_matches_rclpy(stamp_ns, frame_unused, level, name, message, hardware, values):
    msg = _stamped(DiagnosticArray(), stamp_ns, '')
    msg.status = [
        DiagnosticStatus(
            level=bytes([level]),
            name=name,
            message=message,
            hardware_id=hardware,
            values=[KeyValue(key=k, value=v) for k, v in values],
        )
    ]
    data = cdr.diagnostic_array_cdr(stamp_ns, level, name, message, hardware, values)
    assert _read_back(data, msg) == msg
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    assert diagnostic_levels(data) == (sec, nanosec, [(name, level)])  # the simulator's reader agrees


@settings(max_examples=150, deadline=None)
@given(STAMP_NS, NAME, st.lists(st.tuples(FINITE, FINITE, FLOAT32), max_size=30))
def test_echo_cloud_encoder_matches_rclpy(stamp_ns, frame, echoes):
    rows = np.array(echoes, dtype=float).reshape(-1, 3)
    msg = _stamped(PointCloud2(), stamp_ns, frame)
    msg.height, msg.width = 1, len(echoes)
    msg.fields = [
        PointField(name='delay', offset=0, datatype=PointField.FLOAT64, count=1),
        PointField(name='doppler', offset=8, datatype=PointField.FLOAT64, count=1),
        PointField(name='snr', offset=16, datatype=PointField.FLOAT32, count=1),
    ]
    msg.point_step, msg.row_step, msg.is_dense = 20, 20 * len(echoes), True
    msg.data = b''.join(np.array((d, f, s), dtype=ECHO_DTYPE).tobytes() for d, f, s in echoes)
    back = _read_back(echo_cloud_cdr(rows[:, 0], rows[:, 1], rows[:, 2], stamp_ns, frame), msg)
    assert back == msg
    read = read_echoes(back)
    assert np.array_equal(read['delay'], rows[:, 0]) and np.array_equal(read['doppler'], rows[:, 1])


@settings(max_examples=100, deadline=None)
@given(
    st.integers(0, 100_000),
    st.tuples(FINITE, FINITE),
    st.tuples(FINITE, FINITE),
    st.lists(st.floats(-1e6, 1e6), min_size=4, max_size=4),
)
def test_node_builders_round_trip_through_the_readers(slot, position, velocity, diagonal):
    """What a node publishes (x, y; an Odometry's 4x4 state covariance) is what its reader gets."""
    xy = np.array(position)
    assert np.array_equal(pose_xy(deserialize_message(pose_cdr(xy, 100.0, slot, 0.1), PoseStamped)), xy)
    cov = np.diag(diagonal)  # an Odometry holds the position and the velocity block, nothing between
    (x, y), (v_x, v_y) = model.POSITION_INDICES, model.VELOCITY_INDICES
    cov[x, y] = cov[y, x] = 0.25
    cov[v_x, v_y] = cov[v_y, v_x] = -0.5
    got_xy, got_v, got_cov = odometry_state(deserialize_message(odometry_cdr(xy, velocity, cov, slot, 0.1), Odometry))
    assert np.array_equal(got_xy, xy) and np.array_equal(got_v, velocity) and np.array_equal(got_cov, cov)
    diag = deserialize_message(
        diagnostics_cdr('uav1/planner_node', slot, 0.1, {'slot': slot, 'x': 0.1}), DiagnosticArray
    )
    assert [(kv.key, kv.value) for kv in diag.status[0].values] == [('slot', str(slot)), ('x', '0.1')]


@settings(max_examples=300, deadline=None)
@given(st.integers(-(2**31), 2**31 - 1), st.integers(0, 999_999_999), TEXT, st.floats(), st.floats(), st.floats())
def test_pose_reader_reads_what_rclpy_serialized_and_refuses_it_cut_short(sec, nanosec, frame, x, y, z):
    msg = PoseStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = sec, nanosec, frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, z
    data = serialize_message(msg)
    got = pose_stamped_xy(data)
    assert got[:2] == (sec, nanosec)
    assert np.array_equal(got[2:], (x, y), equal_nan=True)
    for cut in range(len(data)):
        assert pose_stamped_xy(data[:cut]) is None, cut


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=120))
def test_pose_reader_refuses_or_reads_arbitrary_bytes_never_raises(data):
    got = pose_stamped_xy(data)
    assert got is None or (len(got) == 4 and 0 <= got[1] < 1_000_000_000)


@settings(max_examples=300, deadline=None)
@given(
    st.integers(-(2**31), 2**31 - 1),
    st.integers(0, 999_999_999),
    TEXT,
    st.integers(0, 255),
    st.floats(width=32),
    st.floats(width=32),
)
def test_range_reader_reads_what_rclpy_serialized_and_refuses_it_cut_short(
    sec, nanosec, frame, radiation, range_m, variance
):
    msg = Range()
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = sec, nanosec, frame
    msg.radiation_type, msg.min_range, msg.range, msg.variance = radiation, 1.5, range_m, variance
    data = serialize_message(msg)
    got = range_reading(data)
    assert got[:2] == (sec, nanosec)
    assert np.array_equal(got[2:], (range_m, variance), equal_nan=True)
    for cut in range(len(data)):
        assert range_reading(data[:cut]) is None, cut


@settings(max_examples=200, deadline=None)
@given(st.integers(-(2**31), 2**31 - 1), st.integers(0, 999_999_999))
def test_clock_reader_reads_what_rclpy_serialized_and_refuses_it_cut_short(sec, nanosec):
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = sec, nanosec
    data = serialize_message(msg)
    assert clock_stamp(data) == (sec, nanosec)
    for cut in range(len(data)):
        assert clock_stamp(data[:cut]) is None, cut


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=120))
def test_range_and_clock_readers_refuse_or_read_arbitrary_bytes_never_raise(data):
    got = range_reading(data)
    assert got is None or (len(got) == 4 and 0 <= got[1] < 1_000_000_000)
    stamp = clock_stamp(data)
    assert stamp is None or 0 <= stamp[1] < 1_000_000_000


@settings(max_examples=200, deadline=None)
@given(STAMP_NS, NAME, st.integers(0, 6), st.integers(0, 6), st.sampled_from(['32FC2', 'mono8', '']))
def test_image_encoder_matches_rclpy_and_the_reader_finds_its_pixels(stamp_ns, frame, height, width, encoding):
    from sensor_msgs.msg import Image

    pixels = bytes(i % 256 for i in range(height * width * 8))
    data = cdr.image_cdr(stamp_ns, frame, height, width, encoding, width * 8, pixels)
    msg = _stamped(Image(), stamp_ns, frame)
    msg.height, msg.width, msg.encoding, msg.step, msg.data = height, width, encoding, width * 8, pixels
    got = _read_back(data, msg)
    assert (got.height, got.width, got.encoding, got.step, bytes(got.data)) == (
        height,
        width,
        encoding,
        width * 8,
        pixels,
    )
    fields = cdr.image_fields(serialize_message(msg))
    assert (fields.sec, fields.nanosec) == divmod(stamp_ns, 1_000_000_000)
    assert (fields.height, fields.width, fields.encoding, fields.step, fields.is_bigendian) == (
        height,
        width,
        encoding,
        width * 8,
        False,
    )
    raw = serialize_message(msg)
    assert raw[fields.data_offset : fields.data_offset + fields.data_length] == pixels
    for cut in range(fields.data_offset - 4):  # cut before the pixel count: no Image
        assert cdr.image_fields(raw[:cut]) is None, cut


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200))
def test_image_reader_refuses_or_reads_arbitrary_bytes_never_raises(data):
    fields = cdr.image_fields(data)
    assert fields is None or fields.data_offset + fields.data_length <= len(data)
