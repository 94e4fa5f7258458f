"""/isac/echoes as sensor_msgs/PointCloud2: fields delay (float64, s), doppler (float64, Hz), snr
(float32, dB), one row per echo. Building and checking clouds (node-shell code: message types only)."""

from __future__ import annotations

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField

ECHO_DTYPE = np.dtype([('delay', '<f8'), ('doppler', '<f8'), ('snr', '<f4')])
_FIELDS = (('delay', PointField.FLOAT64, 0), ('doppler', PointField.FLOAT64, 8), ('snr', PointField.FLOAT32, 16))


class MalformedCloud(ValueError):
    """An echo cloud that does not follow the topic contract; the message says how."""


def echo_cloud(delay_s, doppler_hz, snr_db, header) -> PointCloud2:
    rows = np.zeros(len(delay_s), dtype=ECHO_DTYPE)
    rows['delay'], rows['doppler'], rows['snr'] = delay_s, doppler_hz, snr_db
    msg = PointCloud2()
    msg.header = header
    msg.height, msg.width = 1, len(rows)
    msg.fields = [PointField(name=n, offset=o, datatype=t, count=1) for n, t, o in _FIELDS]
    msg.is_bigendian = False
    msg.point_step = ECHO_DTYPE.itemsize
    msg.row_step = msg.point_step * msg.width
    msg.data = rows.tobytes()
    msg.is_dense = True
    return msg


def read_echoes(msg: PointCloud2) -> np.ndarray:
    """The echoes of a cloud as a structured array, or :class:`MalformedCloud` saying what is wrong."""
    fields = {f.name: f for f in msg.fields}
    for name, datatype, _ in _FIELDS:
        if name not in fields:
            raise MalformedCloud(f"echo cloud has no field '{name}' (fields: {sorted(fields)})")
        if fields[name].datatype != datatype:
            raise MalformedCloud(f"echo cloud field '{name}' has datatype {fields[name].datatype}, expected {datatype}")
    if msg.is_bigendian:
        raise MalformedCloud('echo cloud is big-endian; the contract is little-endian')
    count = msg.width * msg.height
    needed = count * msg.point_step
    if msg.point_step < ECHO_DTYPE.itemsize or len(msg.data) < needed:
        raise MalformedCloud(f'echo cloud data is truncated: {len(msg.data)} bytes for {count} points of '
                             f'{msg.point_step} bytes')
    dtype = np.dtype({'names': [n for n, _, _ in _FIELDS], 'formats': ['<f8', '<f8', '<f4'],
                      'offsets': [fields[n].offset for n, _, _ in _FIELDS], 'itemsize': msg.point_step})
    return np.frombuffer(bytes(msg.data[:needed]), dtype=dtype, count=count)
