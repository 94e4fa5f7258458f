"""Reads the few fields a node needs straight from a message's serialized CDR bytes.

rclpy turns every received message into Python objects, field by field: for a DiagnosticArray of
one status with a dozen key-value pairs that costs about as much as the whole rest of the
simulator's slot. The simulator reads /diagnostics only as the loop's heartbeat (each status's name
and level, and the slot of the stamp), so it subscribes raw and reads just that here.

Plain CDR (XCDR1, the encoding rmw_fastrtps writes), either byte order: a 4-byte encapsulation
header, then each primitive aligned to its size from the end of that header. The bytes come from
outside: every read is bounds-checked, and anything that does not parse is refused (None), never
raised. No rclpy.
"""

from __future__ import annotations

import struct

_ENCAPSULATION = {b'\x00\x00': '>', b'\x00\x01': '<'}  # CDR_BE, CDR_LE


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
        text = bytes(self.data[self.pos:end - 1]).decode('utf-8', errors='replace')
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


_UINT32 = {'>': struct.Struct('>I').unpack_from, '<': struct.Struct('<I').unpack_from}


def diagnostic_levels(data: bytes) -> tuple[int, int, list[tuple[str, int]]] | None:
    """(stamp sec, stamp nanosec, [(status name, level), ...]) of a serialized
    diagnostic_msgs/msg/DiagnosticArray, or None if the bytes are no such message.

    The key-value pairs, most of the message, are skipped in one tight loop of offsets (a method
    call per field cost the simulator about 40 us a status of 30 pairs, four statuses a slot)."""
    try:
        reader = _Reader(data)
        sec, nanosec = reader.int32(), reader.uint32()
        reader.skip_string()  # header.frame_id
        statuses = []
        size = len(data)
        uint32 = _UINT32[reader.order]
        for _ in range(reader.count(min_bytes_each=20)):  # level, 3 strings, a sequence length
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
