"""The raw CDR reader the simulator uses for /diagnostics, held to rclpy's own serialization."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message

from isac_common.cdr import diagnostic_levels

TEXT = st.text(max_size=12)


@settings(max_examples=300, deadline=None)
@given(st.integers(-2 ** 31, 2 ** 31 - 1), st.integers(0, 999_999_999), TEXT,
       st.lists(st.tuples(st.integers(0, 3), TEXT, TEXT, TEXT, st.lists(st.tuples(TEXT, TEXT), max_size=5)),
                max_size=4))
def test_reads_what_rclpy_serialized(sec, nanosec, frame, statuses):
    msg = DiagnosticArray()
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = sec, nanosec, frame
    for level, name, message, hardware, values in statuses:
        msg.status.append(DiagnosticStatus(level=bytes([level]), name=name, message=message, hardware_id=hardware,
                                           values=[KeyValue(key=k, value=v) for k, v in values]))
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
    msg.status = [DiagnosticStatus(level=DiagnosticStatus.WARN, name='uav1/planner_node',
                                   values=[KeyValue(key='slot', value='7')])]
    data = serialize_message(msg)
    assert diagnostic_levels(data) == (0, 0, [('uav1/planner_node', 1)])
    for cut in range(len(data)):
        assert diagnostic_levels(data[:cut]) is None, cut
    # A sequence count of 2**32 - 1 with a few bytes behind it is refused before any loop runs.
    inflated = bytearray(data)
    inflated[12:16] = b'\xff\xff\xff\xff'  # the status count, after the stamp and an empty frame_id
    assert diagnostic_levels(bytes(inflated)) is None
