"""Conversions between the topic contract's standard messages and numpy values (node-shell code)."""

from __future__ import annotations

import math
from typing import Iterable

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped

from .slots import slot_of, stamp_ns_of

WORLD_FRAME = 'map'


def time_msg(stamp_ns: int) -> Time:
    return Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)


def stamp_s(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def slot_stamp(slot: int, slot_s: float) -> Time:
    return time_msg(stamp_ns_of(slot, slot_s))


def slot_of_header(header, slot_s: float) -> int:
    return slot_of(stamp_s(header.stamp), slot_s)


def pose_xy(msg: PoseStamped) -> np.ndarray:
    return np.array([msg.pose.position.x, msg.pose.position.y], dtype=float)


def pose_msg(xy: Iterable[float], z: float, slot: int, slot_s: float, frame: str = WORLD_FRAME) -> PoseStamped:
    x, y = (float(v) for v in xy)
    msg = PoseStamped()
    msg.header.stamp = slot_stamp(slot, slot_s)
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, float(z)
    msg.pose.orientation.w = 1.0
    return msg


def all_finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def diagnostics_msg(node_name: str, slot: int, slot_s: float, values: dict, level: bytes = DiagnosticStatus.OK,
                    message: str = '') -> DiagnosticArray:
    status = DiagnosticStatus(level=level, name=node_name,
                              message=message, hardware_id='isac-uav')
    status.values = [KeyValue(key=str(k), value=f'{v:.9g}' if isinstance(v, float) else str(v))
                     for k, v in values.items()]
    out = DiagnosticArray()
    out.header.stamp = slot_stamp(slot, slot_s)
    out.status = [status]
    return out
