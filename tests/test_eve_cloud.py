"""isac/eve/cloud, Eve's predicted particles for the planner's search for her: what the tracker
writes is what the planner reads, and a cloud from outside is refused with its reason before it is
believed, whatever its layout or contents."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2, PointField

from isac_common.eve_cloud import CLOUD_POINTS, EveCloud
from isac_ros.echo_cloud import EVE_CLOUD_FIELDS, MalformedCloud, eve_cloud_cdr, read_eve_cloud

pytestmark = pytest.mark.unit

STAMP_NS = 1_200_000_000


def particles(count=10, seed=1):
    return np.random.default_rng(seed).uniform(0, 1000, (count, 4))


def message(cloud: EveCloud) -> PointCloud2:
    return deserialize_message(eve_cloud_cdr(cloud, STAMP_NS, 'map'), PointCloud2)


@pytest.mark.parametrize('rate_variance', [None, 0.033])
def test_what_the_tracker_writes_the_planner_reads_back_exactly(rate_variance):
    cloud = EveCloud(particles(CLOUD_POINTS), 4.0, rate_variance, 0.9)
    msg = message(cloud)
    assert [f.name for f in msg.fields] == list(EVE_CLOUD_FIELDS)
    assert msg.header.stamp.sec == 1 and msg.header.stamp.nanosec == 200_000_000 and msg.header.frame_id == 'map'
    back = read_eve_cloud(msg)
    np.testing.assert_array_equal(back.particles, cloud.particles)
    assert (back.range_variance_m2, back.range_rate_variance_m2ps2, back.detection_probability) == (
        4.0,
        rate_variance,
        0.9,
    )


def edited(cloud: EveCloud, edit) -> PointCloud2:
    msg = message(cloud)
    edit(msg)
    return msg


def set_row_value(msg, row, field, value):
    data = bytearray(msg.data)
    offset = row * msg.point_step + EVE_CLOUD_FIELDS.index(field) * 8
    data[offset : offset + 8] = np.float64(value).tobytes()
    msg.data = bytes(data)


@pytest.mark.parametrize(
    'make, text',
    [
        (lambda: message(EveCloud(particles(CLOUD_POINTS + 1), 4.0, None, 0.9)), f'at most {CLOUD_POINTS}'),
        (lambda: message(EveCloud(particles(0), 4.0, None, 0.9)), 'no particles'),
        (lambda: message(EveCloud(particles(1), 4.0, None, 0.9)), 'shape'),  # one point: no pair to tell apart
        (lambda: edited(EveCloud(particles(), 4.0, None, 0.9), lambda m: set_row_value(m, 3, 'range_var', 9.0)), 'differs'),
        (lambda: edited(EveCloud(particles(), 4.0, 0.03, 0.9), lambda m: set_row_value(m, 2, 'range_rate_var', np.nan)), 'differs'),
        (lambda: edited(EveCloud(particles(), 4.0, None, 0.9), lambda m: set_row_value(m, 4, 'x', np.inf)), 'not finite'),
        (lambda: message(EveCloud(particles(), 0.0, None, 0.9)), 'variances'),
        (lambda: message(EveCloud(particles(), 4.0, -1.0, 0.9)), 'variances'),
        (lambda: message(EveCloud(particles(), 4.0, None, 1.5)), 'detection probability'),
        (lambda: edited(EveCloud(particles(), 4.0, None, 0.9), lambda m: setattr(m, 'data', bytes(m.data)[:100])), 'truncated'),
        (lambda: edited(EveCloud(particles(), 4.0, None, 0.9), lambda m: setattr(m, 'is_bigendian', True)), 'big-endian'),
        (lambda: edited(EveCloud(particles(), 4.0, None, 0.9), lambda m: setattr(m, 'fields', m.fields[:4])), "no field 'range_var'"),
    ],
)  # fmt: skip
def test_a_cloud_the_planner_cannot_weigh_is_refused_with_its_reason(make, text):
    with pytest.raises(MalformedCloud, match=text):
        read_eve_cloud(make())


floats = st.floats(allow_nan=True, allow_infinity=True, width=64)


@st.composite
def clouds(draw) -> PointCloud2:
    """Half the contract's layout with any values and any number of rows, half any layout at all."""
    msg = PointCloud2()
    if draw(st.booleans()):
        rows = draw(st.integers(0, CLOUD_POINTS + 3))
        values = draw(st.lists(floats, min_size=7 * rows, max_size=7 * rows))
        msg.fields = [PointField(name=n, offset=8 * k, datatype=8, count=1) for k, n in enumerate(EVE_CLOUD_FIELDS)]
        msg.data = np.array(values, dtype='<f8').tobytes()
        msg.point_step, msg.width, msg.height, msg.row_step = 56, rows, 1, 56 * rows
    else:
        names = draw(st.lists(st.sampled_from(list(EVE_CLOUD_FIELDS) + ['']), max_size=8))
        msg.fields = [
            PointField(name=n, offset=draw(st.integers(0, 200)), datatype=draw(st.integers(0, 9)), count=draw(st.integers(0, 2)))
            for n in names
        ]  # fmt: skip
        msg.point_step = draw(st.integers(0, 80))
        msg.width, msg.height = draw(st.integers(0, 10**9)), draw(st.integers(0, 3))
        msg.row_step = draw(st.one_of(st.just(msg.point_step * msg.width), st.integers(0, 5000)))
        msg.data = draw(st.binary(max_size=4096))
    msg.is_bigendian = draw(st.booleans()) and draw(st.booleans())
    return msg


@settings(max_examples=400, deadline=None, derandomize=True)
@given(clouds())
def test_reading_a_cloud_from_outside_never_raises_anything_but_malformed_and_never_passes_a_bad_one(msg):
    try:
        cloud = read_eve_cloud(msg)
    except MalformedCloud:
        return
    assert cloud.problem() is None  # what is read is what the planner can weigh
    assert 2 <= len(cloud.particles) <= CLOUD_POINTS and np.all(np.isfinite(cloud.particles))
