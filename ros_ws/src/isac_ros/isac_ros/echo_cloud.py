"""/isac/echoes as sensor_msgs/PointCloud2: fields delay (float64, s), doppler (float64, Hz), snr
(float32, dB), one row per echo; sensing's clouds of detections (radar.model: waveform) add
range_var (float64, m^2) and doppler_var (float64, Hz^2). Building and checking clouds (node-shell
code: message types only); a reader takes the first three and leaves the variances. And
isac/eve/cloud, Eve's predicted particles for the planner's search for her (EVE_CLOUD_FIELDS)."""

from __future__ import annotations

import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2, PointField

from isac_common.cdr import point_cloud_cdr
from isac_common.eve_cloud import CLOUD_POINTS, EveCloud

ECHO_DTYPE = np.dtype([('delay', '<f8'), ('doppler', '<f8'), ('snr', '<f4')])
_FIELDS = (('delay', PointField.FLOAT64, 0), ('doppler', PointField.FLOAT64, 8), ('snr', PointField.FLOAT32, 16))
_FIELDS_CDR = tuple((name, int(datatype), offset) for name, datatype, offset in _FIELDS)
# The variances at 8-byte offsets, as a C struct would place them.
VARIANCE_DTYPE = np.dtype(
    {
        'names': ['delay', 'doppler', 'snr', 'range_var', 'doppler_var'],
        'formats': ['<f8', '<f8', '<f4', '<f8', '<f8'],
        'offsets': [0, 8, 16, 24, 32],
        'itemsize': 40,
    }
)
_VARIANCE_FIELDS_CDR = _FIELDS_CDR + (
    ('range_var', int(PointField.FLOAT64), 24),
    ('doppler_var', int(PointField.FLOAT64), 32),
)


class MalformedCloud(ValueError):
    """An echo cloud that does not follow the topic contract; the message says how."""


def echo_cloud_cdr(
    delay_s, doppler_hz, snr_db, stamp_ns: int, frame_id: str, range_var_m2=None, doppler_var_hz2=None
) -> bytes:
    """The cloud of these echoes as the CDR bytes a publisher takes (the per-slot form); with
    ``range_var_m2`` and ``doppler_var_hz2`` given, the cloud carries them too (VARIANCE_DTYPE)."""
    with_variances = range_var_m2 is not None
    dtype, fields = (VARIANCE_DTYPE, _VARIANCE_FIELDS_CDR) if with_variances else (ECHO_DTYPE, _FIELDS_CDR)
    rows = np.zeros(len(delay_s), dtype=dtype)
    rows['delay'], rows['doppler'], rows['snr'] = delay_s, doppler_hz, snr_db
    if with_variances:
        rows['range_var'], rows['doppler_var'] = range_var_m2, doppler_var_hz2
    return point_cloud_cdr(stamp_ns, frame_id, fields, dtype.itemsize, len(rows), rows.tobytes())


def echo_cloud(delay_s, doppler_hz, snr_db, header) -> PointCloud2:
    stamp_ns = header.stamp.sec * 1_000_000_000 + header.stamp.nanosec
    return deserialize_message(echo_cloud_cdr(delay_s, doppler_hz, snr_db, stamp_ns, header.frame_id), PointCloud2)


# More echoes than any scenario makes (clutter is at most 1000 a slot): a cloud beyond this is refused
# before anything is allocated for it.
MAX_ECHOES = 100_000
_SIZES = {PointField.FLOAT64: 8, PointField.FLOAT32: 4}
_FORMATS = {PointField.FLOAT64: '<f8', PointField.FLOAT32: '<f4'}
# A cloud without Doppler is read with NaN there (counted by sensing, refused by a range_doppler tracker).
OPTIONAL_FIELDS = frozenset({'doppler'})


def read_rows(
    msg: PointCloud2, layout, optional: frozenset = frozenset(), max_points: int = MAX_ECHOES, what: str = 'echo cloud'
) -> np.ndarray:
    """The rows of a cloud as a structured array of the fields in ``layout`` ((name, datatype,
    offset) as written; those in ``optional`` may be missing and are left out), or
    :class:`MalformedCloud` saying what is wrong.

    Everything is checked before anything is indexed: each field's datatype and its bytes inside
    ``point_step``, ``row_step`` equal to ``point_step * width``, the data as long as the layout
    says, and the number of points bounded. A message from outside can claim any layout."""
    fields = {f.name: f for f in msg.fields}
    count = int(msg.width) * int(msg.height)
    if count > max_points:
        raise MalformedCloud(f'{what} claims {msg.width} x {msg.height} points; at most {max_points} are read')
    step = int(msg.point_step)
    present = [(name, datatype) for name, datatype, _ in layout if name in fields or name not in optional]
    for name, datatype in present:
        if name not in fields:
            raise MalformedCloud(f"{what} has no field '{name}' (fields: {sorted(fields)[:8]})")
        field = fields[name]
        if field.datatype != datatype:
            raise MalformedCloud(f"{what} field '{name}' has datatype {field.datatype}, expected {datatype}")
        if field.count < 1 or field.offset + _SIZES[datatype] > step:
            raise MalformedCloud(
                f"{what} field '{name}' at offset {field.offset} (count {field.count}) does not "
                f'fit in a point of {step} bytes'
            )
    if msg.is_bigendian:
        raise MalformedCloud(f'{what} is big-endian; the contract is little-endian')
    if count and int(msg.row_step) != step * int(msg.width):
        raise MalformedCloud(f'{what} row_step {msg.row_step} is not point_step {step} x width {msg.width}')
    needed = count * step
    if len(msg.data) < needed:
        raise MalformedCloud(f'{what} data is truncated: {len(msg.data)} bytes for {count} points of {step} bytes')
    try:
        dtype = np.dtype(
            {
                'names': [n for n, _ in present],
                'formats': [_FORMATS[t] for _, t in present],
                'offsets': [fields[n].offset for n, _ in present],
                'itemsize': max(step, 1),
            }
        )
    except (ValueError, TypeError) as exc:  # e.g. fields that overlap
        raise MalformedCloud(f'{what} layout is not readable: {exc}') from None
    if count == 0:
        return np.zeros(0, dtype=dtype)
    return np.frombuffer(bytes(msg.data[:needed]), dtype=dtype, count=count)


def read_echoes(msg: PointCloud2) -> np.ndarray:
    """The echoes of a cloud as a structured array (ECHO_DTYPE; ``doppler`` NaN if the cloud has
    none), or :class:`MalformedCloud` saying what is wrong (:func:`read_rows`)."""
    rows = read_rows(msg, _FIELDS, OPTIONAL_FIELDS)
    if len(rows.dtype.names) == len(_FIELDS):
        return rows
    out = np.empty(len(rows), dtype=ECHO_DTYPE)
    out['doppler'] = np.nan  # a radar without Doppler: range-only tracking still works
    for name in rows.dtype.names:
        out[name] = rows[name]
    return out


# isac/eve/cloud: Eve's predicted particles (isac_common.eve_cloud.EveCloud), one row each, every
# field float64: the state [x, v_x, y, v_y] and, repeated on every row, the filter's measurement
# model (range_rate_var NaN: ranges alone).
EVE_CLOUD_FIELDS = ('x', 'vx', 'y', 'vy', 'range_var', 'range_rate_var', 'detection_probability')
_EVE_CLOUD_LAYOUT = tuple((name, PointField.FLOAT64, 8 * k) for k, name in enumerate(EVE_CLOUD_FIELDS))
_EVE_CLOUD_CDR = tuple((name, int(datatype), offset) for name, datatype, offset in _EVE_CLOUD_LAYOUT)
EVE_CLOUD_DTYPE = np.dtype([(name, '<f8') for name in EVE_CLOUD_FIELDS])


def eve_cloud_cdr(cloud: EveCloud, stamp_ns: int, frame_id: str) -> bytes:
    rows = np.zeros(len(cloud.particles), dtype=EVE_CLOUD_DTYPE)
    for k, name in enumerate(EVE_CLOUD_FIELDS[:4]):
        rows[name] = cloud.particles[:, k]
    rows['range_var'] = cloud.range_variance_m2
    rate = cloud.range_rate_variance_m2ps2
    rows['range_rate_var'] = np.nan if rate is None else rate
    rows['detection_probability'] = cloud.detection_probability
    return point_cloud_cdr(stamp_ns, frame_id, _EVE_CLOUD_CDR, EVE_CLOUD_DTYPE.itemsize, len(rows), rows.tobytes())


def read_eve_cloud(msg: PointCloud2) -> EveCloud:
    """An isac/eve/cloud message as an EveCloud that the planner can weigh, or MalformedCloud
    saying what is wrong: the layout (:func:`read_rows`), a measurement model that is not one for
    all rows, or a cloud the planner cannot weigh (EveCloud.problem)."""
    rows = read_rows(msg, _EVE_CLOUD_LAYOUT, max_points=CLOUD_POINTS, what='Eve cloud')
    if len(rows) == 0:
        raise MalformedCloud('Eve cloud has no particles')
    model_fields = ('range_var', 'range_rate_var', 'detection_probability')
    first = [float(rows[name][0]) for name in model_fields]
    for name, value in zip(model_fields, first):
        column = rows[name]
        if not np.all((column == value) | (np.isnan(column) & np.isnan(value))):
            raise MalformedCloud(f"Eve cloud field '{name}' differs between rows")
    particles = np.column_stack([rows[name] for name in EVE_CLOUD_FIELDS[:4]]).astype(float)
    cloud = EveCloud(particles, first[0], None if np.isnan(first[1]) else first[1], first[2])
    problem = cloud.problem()
    if problem is not None:
        raise MalformedCloud(f'Eve cloud refused: {problem}')
    return cloud


def has_doppler(msg: PointCloud2) -> bool:
    return any(f.name == 'doppler' for f in msg.fields)
