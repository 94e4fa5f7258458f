"""Serialized CDR bytes of the graph's per-slot messages: the few fields a node needs read straight
from them, and the whole messages written as them.

rclpy turns every received message into Python objects, field by field, and every published one
back: for a DiagnosticArray of one status with a few dozen key-value pairs that costs about as much
as the whole rest of a node's slot. So the nodes read only the stamp and the numbers they use
(/diagnostics as the simulator's heartbeat, poses, the clock, the range) and publish bytes written
here.

Plain CDR (XCDR1, the encoding rmw_fastrtps writes): a 4-byte encapsulation header, then each
primitive aligned to its size from the end of that header. Read in either byte order; the bytes
come from outside: every read is bounds-checked, and anything that does not parse is refused
(None), never raised. Written little-endian. No rclpy.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

_ENCAPSULATION = {b'\x00\x00': '>', b'\x00\x01': '<'}  # CDR_BE, CDR_LE


def _in_both_orders(fmt: str) -> dict[str, struct.Struct]:
    return {order: struct.Struct(order + fmt) for order in _ENCAPSULATION.values()}


_UINT32 = _in_both_orders('I')
_STAMP = _in_both_orders('iI')  # builtin_interfaces/Time: sec, nanosec
_POSITION_XY = _in_both_orders('2d')
_RANGE_VALUES = _in_both_orders('5f')  # field_of_view, min_range, max_range, range, variance


class _Reader:
    def __init__(self, data: bytes) -> None:
        self.data = data
        self.order = _ENCAPSULATION[bytes(data[0:2])]
        self.pos = 4  # alignment counts from here

    def _align(self, size: int) -> None:
        self.pos += (-(self.pos - 4)) % size

    def uint32(self) -> int:
        self._align(4)
        end = self.pos + 4
        if end > len(self.data):
            raise ValueError('truncated')
        value = struct.unpack_from(self.order + 'I', self.data, self.pos)[0]
        self.pos = end
        return value

    def int32(self) -> int:
        value = self.uint32()
        return value - (1 << 32) if value >= 1 << 31 else value

    def octet(self) -> int:
        if self.pos >= len(self.data):
            raise ValueError('truncated')
        value = self.data[self.pos]
        self.pos += 1
        return value

    def string(self) -> str:
        length = self.uint32()  # with the terminating NUL
        end = self.pos + length
        if length == 0 or end > len(self.data):
            raise ValueError('bad string length')
        text = bytes(self.data[self.pos : end - 1]).decode('utf-8', errors='replace')
        self.pos = end
        return text

    def skip_string(self) -> None:
        length = self.uint32()
        if length == 0 or self.pos + length > len(self.data):
            raise ValueError('bad string length')
        self.pos += length

    def count(self, min_bytes_each: int) -> int:
        """A sequence length, refused if the rest of the buffer cannot hold that many elements."""
        n = self.uint32()
        if n * min_bytes_each > len(self.data) - self.pos:
            raise ValueError('sequence longer than the message')
        return n


def diagnostic_levels(data: bytes, max_statuses: int | None = None) -> tuple[int, int, list[tuple[str, int]]] | None:
    """(stamp sec, stamp nanosec, [(status name, level), ...]) of a serialized
    diagnostic_msgs/msg/DiagnosticArray, or None if the bytes are no such message, or hold more than
    ``max_statuses`` statuses (refused before any is read: the work a message costs is bounded).

    The key-value pairs, most of the message, are skipped in one tight loop of offsets (a method
    call per field cost the simulator about 40 us a status of 30 pairs, four statuses a slot)."""
    try:
        reader = _Reader(data)
        sec, nanosec = reader.int32(), reader.uint32()
        reader.skip_string()  # header.frame_id
        statuses = []
        size = len(data)
        uint32 = _UINT32[reader.order].unpack_from
        count = reader.count(min_bytes_each=20)  # level, 3 strings, a sequence length each
        if max_statuses is not None and count > max_statuses:
            raise ValueError('too many statuses')
        for _ in range(count):
            level = reader.octet()
            name = reader.string()
            reader.skip_string()  # message
            reader.skip_string()  # hardware_id
            strings = 2 * reader.count(min_bytes_each=10)  # two a pair
            pos = reader.pos
            for _ in range(strings):
                pos += -pos % 4  # aligned from the encapsulation header's end, which is at 4
                if pos + 4 > size:
                    raise ValueError('truncated')
                length = uint32(data, pos)[0]
                pos += 4 + length
                if length == 0 or pos > size:
                    raise ValueError('bad string length')
            reader.pos = pos
            statuses.append((name, level))
    except (ValueError, KeyError, IndexError, struct.error):
        return None
    if nanosec >= 1_000_000_000:
        return None
    return sec, nanosec, statuses


def pose_stamped_xy(data: bytes) -> tuple[int, int, float, float] | None:
    """(stamp sec, stamp nanosec, x, y) of a serialized geometry_msgs/msg/PoseStamped, or None if
    the bytes are no such message (too short for the whole pose, a bad frame_id length, a stamp's
    nanoseconds of a second or more). Receiving a pose as Python objects cost each of the three
    onboard nodes about 50 us a message more than these two numbers."""
    try:
        reader = _Reader(data)
        sec, nanosec = reader.int32(), reader.uint32()
        reader.skip_string()  # header.frame_id
        reader._align(8)
        if reader.pos + 7 * 8 > len(data):  # position and orientation, as rclpy would insist
            return None
        x, y = _POSITION_XY[reader.order].unpack_from(data, reader.pos)
    except (ValueError, KeyError, IndexError, struct.error):
        return None
    if nanosec >= 1_000_000_000:
        return None
    return sec, nanosec, x, y


def clock_stamp(data: bytes) -> tuple[int, int] | None:
    """(sec, nanosec) of a serialized rosgraph_msgs/msg/Clock, or None."""
    if len(data) < 12 or bytes(data[0:2]) not in _ENCAPSULATION:
        return None
    sec, nanosec = _STAMP[_ENCAPSULATION[bytes(data[0:2])]].unpack_from(data, 4)
    return None if nanosec >= 1_000_000_000 else (sec, nanosec)


def range_reading(data: bytes) -> tuple[int, int, float, float] | None:
    """(stamp sec, stamp nanosec, range, variance) of a serialized sensor_msgs/msg/Range, or None."""
    try:
        reader = _Reader(data)
        sec, nanosec = reader.int32(), reader.uint32()
        reader.skip_string()  # header.frame_id
        reader.octet()  # radiation_type
        reader._align(4)
        if reader.pos + 20 > len(data):
            return None
        _, _, _, range_m, variance = _RANGE_VALUES[reader.order].unpack_from(data, reader.pos)
    except (ValueError, KeyError, IndexError, struct.error):
        return None
    if nanosec >= 1_000_000_000:
        return None
    return sec, nanosec, range_m, variance


@dataclass(frozen=True)
class ImageFields:
    """What sensor_msgs/msg/Image says of its pixels, and where they are in the bytes."""

    sec: int
    nanosec: int
    height: int
    width: int
    encoding: str
    is_bigendian: bool
    step: int
    data_offset: int  # the pixels are data[data_offset : data_offset + data_length]
    data_length: int


def image_fields(data: bytes, max_encoding_chars: int = 32) -> ImageFields | None:
    """The layout of a serialized sensor_msgs/msg/Image, its pixels left in place (a frame is
    100 kB: copied only once it is known to be whole), or None if the bytes are no such message.
    Whether the layout is the one expected is the caller's to check."""
    try:
        reader = _Reader(data)
        sec, nanosec = reader.int32(), reader.uint32()
        reader.skip_string()  # header.frame_id
        height, width = reader.uint32(), reader.uint32()
        encoding = reader.string()
        is_bigendian = reader.octet()
        step = reader.uint32()
        data_length = reader.count(min_bytes_each=1)
    except (ValueError, KeyError, IndexError, struct.error):
        return None
    if nanosec >= 1_000_000_000 or is_bigendian > 1 or len(encoding) > max_encoding_chars:
        return None
    return ImageFields(sec, nanosec, height, width, encoding, bool(is_bigendian), step, reader.pos, data_length)


# -- writing -----------------------------------------------------------------------------------
#
# The nodes publish their per-slot messages as the CDR bytes rclpy would make of them (Publisher
# accepts bytes): building a message as Python objects and having rclpy convert it field by field
# cost up to 0.25 ms a message on this machine, against tens of microseconds for the bytes, and a
# slot publishes sixteen of them. Little-endian, as rmw_fastrtps writes on this hardware; padding
# is zeros. tests/test_cdr.py holds every encoder to rclpy: the length of rclpy's own bytes and
# what rclpy reads back (rclpy leaves its padding uninitialised, so the bytes differ there).

_LE_HEADER = b'\x00\x01\x00\x00'  # CDR_LE, no options
_U32 = _UINT32['<']
_TIME = _STAMP['<']
_POSE_IDENTITY = struct.Struct('<7d')  # position x, y, z; orientation x, y, z, w
_COVARIANCE = struct.Struct('<36d')
_ZERO_COVARIANCE = bytes(_COVARIANCE.size)
_TWIST = struct.Struct('<6d')  # linear x, y, z; angular x, y, z
_RANGE_FIELDS = _RANGE_VALUES['<']
_FLOAT32_MAX = 3.4028234663852886e38
_PADDING = tuple(bytes(n) for n in range(4))
_POINT_FIELD_TAIL = struct.Struct('<IB3xI')  # offset, datatype, padding, count (string before it)


class Writer:
    """Appends CDR primitives to a buffer, each aligned to its size from the end of the 4-byte
    encapsulation header."""

    __slots__ = ('buf',)

    def __init__(self) -> None:
        self.buf = bytearray(_LE_HEADER)

    def align(self, size: int) -> None:
        pad = -(len(self.buf) - 4) % size
        if pad:
            self.buf += bytes(pad)

    def packed(self, alignment: int, packer: struct.Struct, *values) -> None:
        self.align(alignment)
        self.buf += packer.pack(*values)

    def raw(self, alignment: int, data: bytes) -> None:
        self.align(alignment)
        self.buf += data

    def uint32(self, value: int) -> None:
        self.packed(4, _U32, value)

    def string(self, text: str) -> None:
        # A lone surrogate (text from outside, quoted in a diagnostic) becomes '?' rather than an
        # exception in the middle of a slot.
        data = text.encode('utf-8', errors='replace')
        self.packed(4, _U32, len(data) + 1)
        self.buf += data
        self.buf += b'\x00'

    def header(self, stamp_ns: int, frame_id: str) -> None:
        self.packed(4, _TIME, *divmod(int(stamp_ns), 1_000_000_000))
        self.string(frame_id)

    def octets(self, data: bytes) -> None:
        self.uint32(len(data))
        self.buf += data

    def done(self) -> bytes:
        return bytes(self.buf)


def clock_cdr(stamp_ns: int) -> bytes:
    """rosgraph_msgs/msg/Clock."""
    return _LE_HEADER + _TIME.pack(*divmod(int(stamp_ns), 1_000_000_000))


def pose_stamped_cdr(stamp_ns: int, frame_id: str, x: float, y: float, z: float) -> bytes:
    """geometry_msgs/msg/PoseStamped at (x, y, z) with the identity orientation."""
    out = Writer()
    out.header(stamp_ns, frame_id)
    out.packed(8, _POSE_IDENTITY, x, y, z, 0.0, 0.0, 0.0, 1.0)
    return out.done()


def odometry_cdr(
    stamp_ns: int,
    frame_id: str,
    child_frame_id: str,
    position: tuple[float, float, float],
    linear: tuple[float, float, float],
    pose_covariance=None,
    twist_covariance=None,
) -> bytes:
    """nav_msgs/msg/Odometry with the identity orientation and no angular velocity; a covariance is
    36 floats (row-major 6x6) or None for zeros."""
    out = Writer()
    out.header(stamp_ns, frame_id)
    out.string(child_frame_id)
    out.packed(8, _POSE_IDENTITY, *position, 0.0, 0.0, 0.0, 1.0)
    out.raw(8, _ZERO_COVARIANCE if pose_covariance is None else _COVARIANCE.pack(*pose_covariance))
    out.packed(8, _TWIST, *linear, 0.0, 0.0, 0.0)
    out.raw(8, _ZERO_COVARIANCE if twist_covariance is None else _COVARIANCE.pack(*twist_covariance))
    return out.done()


def range_cdr(
    stamp_ns: int,
    frame_id: str,
    radiation_type: int,
    field_of_view: float,
    min_range: float,
    max_range: float,
    range_m: float,
    variance: float,
) -> bytes:
    """sensor_msgs/msg/Range (float32 fields, rounded to nearest; beyond float32's range: +-inf, as
    a C cast gives, where struct would raise)."""
    floats = (field_of_view, min_range, max_range, range_m, variance)
    try:
        packed = _RANGE_FIELDS.pack(*floats)
    except OverflowError:
        packed = _RANGE_FIELDS.pack(*(math.copysign(math.inf, v) if abs(v) > _FLOAT32_MAX else v for v in floats))
    out = Writer()
    out.header(stamp_ns, frame_id)
    out.buf += bytes((radiation_type,))
    out.raw(4, packed)
    return out.done()


def point_cloud_cdr(
    stamp_ns: int,
    frame_id: str,
    fields: tuple[tuple[str, int, int], ...],
    point_step: int,
    width: int,
    data: bytes,
    is_dense: bool = True,
) -> bytes:
    """sensor_msgs/msg/PointCloud2, one row of ``width`` points, little-endian; ``fields`` are
    (name, datatype, offset), each of count 1."""
    out = Writer()
    out.header(stamp_ns, frame_id)
    out.packed(4, _U32, 1)
    out.uint32(width)
    out.uint32(len(fields))
    for name, datatype, offset in fields:
        out.string(name)
        out.packed(4, _POINT_FIELD_TAIL, offset, datatype, 1)
    out.buf += b'\x00'  # is_bigendian
    out.uint32(point_step)
    out.uint32(point_step * width)
    out.octets(data)
    out.buf += b'\x01' if is_dense else b'\x00'
    return out.done()


def image_cdr(stamp_ns: int, frame_id: str, height: int, width: int, encoding: str, step: int, data: bytes) -> bytes:
    """sensor_msgs/msg/Image, little-endian pixels."""
    out = Writer()
    out.header(stamp_ns, frame_id)
    out.uint32(height)
    out.uint32(width)
    out.string(encoding)
    out.buf += b'\x00'  # is_bigendian
    out.uint32(step)
    out.octets(data)
    return out.done()


def diagnostic_array_cdr(
    stamp_ns: int, level: int, name: str, message: str, hardware_id: str, values: list[tuple[str, str]]
) -> bytes:
    """diagnostic_msgs/msg/DiagnosticArray with one status (header frame_id empty)."""
    out = Writer()
    out.header(stamp_ns, '')
    out.uint32(1)
    out.buf += bytes((level,))
    out.string(name)
    out.string(message)
    out.string(hardware_id)
    out.uint32(len(values))
    # The key-value pairs, most of the message (some 30 a node a slot), in one loop without a call
    # per string.
    buf, pack = out.buf, _U32.pack
    for pair in values:
        for text in pair:
            data = text.encode('utf-8', errors='replace')
            buf += _PADDING[-(len(buf) - 4) % 4]
            buf += pack(len(data) + 1)
            buf += data
            buf += b'\x00'
    return out.done()
