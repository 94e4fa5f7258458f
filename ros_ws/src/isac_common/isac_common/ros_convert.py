"""Conversions between the topic contract's standard messages and numpy values (node-shell code)."""

from __future__ import annotations

from typing import Iterable

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry

from . import model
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


# Odometry covariances are 6x6 row-major over (x, y, z, rot x, rot y, rot z); the tracker's state
# is [x_b, v_x, y_b, v_y]. Only the x and y rows and columns carry anything here.
_ODOM_XY = (0, 1)
_STATE_POS = list(model.POSITION_INDICES)
_STATE_VEL = list(model.VELOCITY_INDICES)


def odometry_msg(position_xy, velocity_xy, cov, slot: int, slot_s: float, child_frame: str = 'bob') -> Odometry:
    """An Odometry of a ground target; ``cov`` is 4x4 over [x, v_x, y, v_y], or None for none."""
    msg = Odometry()
    msg.header.stamp = slot_stamp(slot, slot_s)
    msg.header.frame_id = WORLD_FRAME
    msg.child_frame_id = child_frame
    msg.pose.pose.position.x, msg.pose.pose.position.y = (float(v) for v in position_xy)
    msg.pose.pose.orientation.w = 1.0
    msg.twist.twist.linear.x, msg.twist.twist.linear.y = (float(v) for v in velocity_xy)
    if cov is not None:
        cov = np.asarray(cov, dtype=float)
        pose_cov, twist_cov = np.zeros((6, 6)), np.zeros((6, 6))
        pose_cov[np.ix_(_ODOM_XY, _ODOM_XY)] = cov[np.ix_(_STATE_POS, _STATE_POS)]
        twist_cov[np.ix_(_ODOM_XY, _ODOM_XY)] = cov[np.ix_(_STATE_VEL, _STATE_VEL)]
        msg.pose.covariance, msg.twist.covariance = pose_cov.ravel().tolist(), twist_cov.ravel().tolist()
    return msg


def odometry_state(msg: Odometry) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(position_xy, velocity_xy, 4x4 cov over [x, v_x, y, v_y] or None when the message has none)."""
    pose_cov = np.asarray(msg.pose.covariance, dtype=float).reshape(6, 6)[np.ix_(_ODOM_XY, _ODOM_XY)]
    twist_cov = np.asarray(msg.twist.covariance, dtype=float).reshape(6, 6)[np.ix_(_ODOM_XY, _ODOM_XY)]
    cov = None
    if np.any(pose_cov) or np.any(twist_cov):
        cov = np.zeros((4, 4))
        cov[np.ix_(_STATE_POS, _STATE_POS)] = pose_cov
        cov[np.ix_(_STATE_VEL, _STATE_VEL)] = twist_cov
    return (np.array([msg.pose.pose.position.x, msg.pose.pose.position.y]),
            np.array([msg.twist.twist.linear.x, msg.twist.twist.linear.y]), cov)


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
