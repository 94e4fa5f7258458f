"""The link topics between the vehicles (isac_common.link) as one-row sensor_msgs/PointCloud2
messages of float64 fields, built as CDR bytes and read defensively (echo_cloud.read_rows: every
layout claim checked before anything is indexed, one row at most)."""

from __future__ import annotations

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField

from isac_common.cdr import point_cloud_cdr
from isac_common.link import JAMMER_FIELDS, PLAN_FIELDS, JammerCommand, SharedPlan

from .echo_cloud import MalformedCloud, read_rows
from .ros_convert import WORLD_FRAME, slot_of_header


def _layout(names: tuple[str, ...]) -> tuple[tuple[str, int, int], ...]:
    return tuple((name, int(PointField.FLOAT64), 8 * k) for k, name in enumerate(names))


_PLAN_LAYOUT = _layout(PLAN_FIELDS)
_JAMMER_LAYOUT = _layout(JAMMER_FIELDS)


def _row_cdr(layout, values: tuple[float, ...], stamp_ns: int) -> bytes:
    data = np.asarray(values, dtype='<f8').tobytes()
    return point_cloud_cdr(stamp_ns, WORLD_FRAME, layout, 8 * len(layout), 1, data)


def plan_cdr(plan: SharedPlan, stamp_ns: int) -> bytes:
    return _row_cdr(_PLAN_LAYOUT, plan.row(), stamp_ns)


def command_cdr(command: JammerCommand, stamp_ns: int) -> bytes:
    return _row_cdr(_JAMMER_LAYOUT, command.row(), stamp_ns)


def _one_row(msg: PointCloud2, layout, what: str) -> tuple[float, ...]:
    rows = read_rows(msg, layout, max_points=1, what=what)
    if len(rows) != 1:
        raise MalformedCloud(f'{what} has {len(rows)} rows; the contract is one')
    return tuple(float(rows[name][0]) for name, _, _ in layout)


def read_plan(msg: PointCloud2, slot_s: float) -> SharedPlan:
    """A link/plan message as a SharedPlan (its slot from the stamp), or MalformedCloud."""
    return SharedPlan.from_row(slot_of_header(msg.header, slot_s), _one_row(msg, _PLAN_LAYOUT, 'shared plan'))


def read_command(msg: PointCloud2, slot_s: float) -> JammerCommand:
    """A link/jammer message as a JammerCommand (its slot from the stamp), or MalformedCloud."""
    return JammerCommand.from_row(slot_of_header(msg.header, slot_s), _one_row(msg, _JAMMER_LAYOUT, 'jammer command'))
