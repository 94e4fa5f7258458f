"""Conversions between the topic contract's standard messages and numpy values (node-shell code)."""

from __future__ import annotations

from typing import Iterable

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message

from isac_common import cdr, model
from isac_common.slots import slot_of, stamp_ns_of

WORLD_FRAME = 'map'
UAV_FRAME = 'uav'  # the UAV's body frame: what its radar's messages are in
HARDWARE_ID = 'isac-uav'  # every node's DiagnosticStatus.hardware_id


def time_msg(stamp_ns: int) -> Time:
    return Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)


def stamp_s(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def slot_stamp(slot: int, slot_s: float) -> Time:
    return time_msg(stamp_ns_of(slot, slot_s))


def slot_of_header(header, slot_s: float) -> int:
    return slot_of(stamp_s(header.stamp), slot_s)


def slot_of_stamp(sec: int, nanosec: int, slot_s: float) -> int:
    """The slot of a stamp read raw, by the same arithmetic as :func:`slot_of_header`."""
    return slot_of(sec + nanosec * 1e-9, slot_s)


def pose_slot_xy(data: bytes, slot_s: float) -> tuple[int, np.ndarray] | None:
    """(slot of the stamp, x-y) of a PoseStamped's serialized bytes, or None if they are none."""
    parsed = cdr.pose_stamped_xy(data)
    if parsed is None:
        return None
    sec, nanosec, x, y = parsed
    return slot_of_stamp(sec, nanosec, slot_s), np.array([x, y])


def pose_xy(msg: PoseStamped) -> np.ndarray:
    return np.array([msg.pose.position.x, msg.pose.position.y], dtype=float)


def pose_cdr(xy: Iterable[float], z: float, slot: int, slot_s: float, frame: str = WORLD_FRAME) -> bytes:
    """A PoseStamped of slot ``slot`` at (x, y, z), as the CDR bytes a publisher takes (the per-slot
    form: see :mod:`isac_common.cdr`)."""
    x, y = (float(v) for v in xy)
    return cdr.pose_stamped_cdr(stamp_ns_of(slot, slot_s), frame, x, y, float(z))


def pose_msg(xy: Iterable[float], z: float, slot: int, slot_s: float, frame: str = WORLD_FRAME) -> PoseStamped:
    return deserialize_message(pose_cdr(xy, z, slot, slot_s, frame), PoseStamped)


# Odometry covariances are 6x6 row-major over (x, y, z, rot x, rot y, rot z); the tracker's state
# is [x_b, v_x, y_b, v_y]. Only the x and y rows and columns carry anything here.
_ODOM_XY = (0, 1)
_STATE_POS = list(model.POSITION_INDICES)
_STATE_VEL = list(model.VELOCITY_INDICES)
# (index in the row-major 6x6, row and column in the 4x4 state covariance) of each cell an Odometry
# carries: the position block in pose.covariance, the velocity block in twist.covariance.
_POSE_CELLS = [
    (6 * i + j, _STATE_POS[a], _STATE_POS[b]) for a, i in enumerate(_ODOM_XY) for b, j in enumerate(_ODOM_XY)
]
_TWIST_CELLS = [
    (6 * i + j, _STATE_VEL[a], _STATE_VEL[b]) for a, i in enumerate(_ODOM_XY) for b, j in enumerate(_ODOM_XY)
]


def odometry_cdr(position_xy, velocity_xy, cov, slot: int, slot_s: float, child_frame: str = 'bob') -> bytes:
    """An Odometry of a ground target as CDR bytes; ``cov`` is 4x4 over [x, v_x, y, v_y], or None
    for none."""
    pose_cov = twist_cov = None
    if cov is not None:
        state_cov = np.asarray(cov, dtype=float).tolist()
        pose_cov, twist_cov = [0.0] * 36, [0.0] * 36
        for flat, row, col in _POSE_CELLS:
            pose_cov[flat] = state_cov[row][col]
        for flat, row, col in _TWIST_CELLS:
            twist_cov[flat] = state_cov[row][col]
    x, y = (float(v) for v in position_xy)
    v_x, v_y = (float(v) for v in velocity_xy)
    return cdr.odometry_cdr(
        stamp_ns_of(slot, slot_s), WORLD_FRAME, child_frame, (x, y, 0.0), (v_x, v_y, 0.0), pose_cov, twist_cov
    )


def odometry_msg(position_xy, velocity_xy, cov, slot: int, slot_s: float, child_frame: str = 'bob') -> Odometry:
    return deserialize_message(odometry_cdr(position_xy, velocity_xy, cov, slot, slot_s, child_frame), Odometry)


def odometry_state(msg: Odometry) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(position_xy, velocity_xy, 4x4 cov over [x, v_x, y, v_y] or None when the message has none)."""
    pose_cov = np.asarray(msg.pose.covariance, dtype=float).reshape(6, 6)[np.ix_(_ODOM_XY, _ODOM_XY)]
    twist_cov = np.asarray(msg.twist.covariance, dtype=float).reshape(6, 6)[np.ix_(_ODOM_XY, _ODOM_XY)]
    cov = None
    if np.any(pose_cov) or np.any(twist_cov):
        cov = np.zeros((4, 4))
        cov[np.ix_(_STATE_POS, _STATE_POS)] = pose_cov
        cov[np.ix_(_STATE_VEL, _STATE_VEL)] = twist_cov
    return (
        np.array([msg.pose.pose.position.x, msg.pose.pose.position.y]),
        np.array([msg.twist.twist.linear.x, msg.twist.twist.linear.y]),
        cov,
    )


def diagnostics_cdr(
    node_name: str, slot: int, slot_s: float, values: dict, level: bytes = DiagnosticStatus.OK, message: str = ''
) -> bytes:
    """A DiagnosticArray of one status (figures as text, floats to 9 digits) as CDR bytes."""
    pairs = [(str(k), f'{v:.9g}' if isinstance(v, float) else str(v)) for k, v in values.items()]
    return cdr.diagnostic_array_cdr(stamp_ns_of(slot, slot_s), level[0], node_name, message, HARDWARE_ID, pairs)


def diagnostics_msg(
    node_name: str, slot: int, slot_s: float, values: dict, level: bytes = DiagnosticStatus.OK, message: str = ''
) -> DiagnosticArray:
    return deserialize_message(diagnostics_cdr(node_name, slot, slot_s, values, level, message), DiagnosticArray)
