"""What the two vehicles of a jammer run share over DDS (issue 28, part 3): one definition of each
message's content, and the checks every message from the link passes before it is used.

- ``link/plan`` (the ISAC vehicle's planner -> the jammer's ``jammer_node``), stamped t_{n+1}: the
  ISAC UAV's planned waypoint q[n+1], Bob's prediction b[n+1|n] and Eve's w[n+1] as it planned
  against them, the weight alpha, and what the joint plan proposes for the jammer (its waypoint and
  power; NaN when the ISAC UAV planned alone, without the jammer's state).
- ``link/jammer`` (``jammer_node`` -> the ISAC planner and the jammer's flight controller and radio),
  stamped t_m: the jammer's waypoint j[m] and the power p_j[m] it sends in slot m. Slot 0's is where
  it starts, silent.

Each is one row of a sensor_msgs/PointCloud2 whose float64 fields are named as below
(isac_ros.link_cloud): read by rosbags, Foxglove and ``ros2 topic echo`` with no message package to
build, as the other clouds of the contract are. No rclpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# The fields of each message's one row, in order, every one float64 (SI: m, W).
PLAN_FIELDS = ('uav_x', 'uav_y', 'bob_x', 'bob_y', 'eve_x', 'eve_y', 'alpha', 'jammer_x', 'jammer_y', 'jammer_power_w')
JAMMER_FIELDS = ('x', 'y', 'power_w')


@dataclass(frozen=True)
class SharedPlan:
    """``link/plan``: the ISAC UAV's plan of slot ``slot`` as the jammer gets it."""

    slot: int
    uav_xy: np.ndarray
    bob_xy: np.ndarray
    eve_xy: np.ndarray
    alpha: float
    jammer_xy: np.ndarray  # the joint plan's proposal; NaN: none (the ISAC UAV planned alone)
    jammer_power_w: float

    @property
    def proposes(self) -> bool:
        return bool(np.all(np.isfinite(self.jammer_xy)) and math.isfinite(self.jammer_power_w))

    def row(self) -> tuple[float, ...]:
        return (
            *map(float, self.uav_xy),
            *map(float, self.bob_xy),
            *map(float, self.eve_xy),
            float(self.alpha),
            *map(float, self.jammer_xy),
            float(self.jammer_power_w),
        )

    @classmethod
    def from_row(cls, slot: int, row) -> SharedPlan:
        v = [float(x) for x in row]
        return cls(slot, np.array(v[0:2]), np.array(v[2:4]), np.array(v[4:6]), v[6], np.array(v[7:9]), v[9])


@dataclass(frozen=True)
class JammerCommand:
    """``link/jammer``: where the jammer is in slot ``slot`` and what it sends there."""

    slot: int
    xy: np.ndarray
    power_w: float

    def row(self) -> tuple[float, ...]:
        return (float(self.xy[0]), float(self.xy[1]), float(self.power_w))

    @classmethod
    def from_row(cls, slot: int, row) -> JammerCommand:
        v = [float(x) for x in row]
        return cls(slot, np.array(v[0:2]), v[2])


def _outside(xy, area_x_m: float, area_y_m: float) -> bool:
    return not (0.0 <= xy[0] <= area_x_m and 0.0 <= xy[1] <= area_y_m)


def plan_problem(plan: SharedPlan, area_x_m: float, area_y_m: float, max_power_w: float) -> str | None:
    """Why a shared plan from the link cannot be used, or None. Every position finite and inside the
    area, alpha in [0, 1]; the proposal for the jammer either absent (all NaN) or whole: a point
    inside the area and a power in [0, p_max]."""
    for name, xy in (('uav', plan.uav_xy), ('bob', plan.bob_xy), ('eve', plan.eve_xy)):
        if not np.all(np.isfinite(xy)):
            return f'{name} position is not finite'
        if _outside(xy, area_x_m, area_y_m):
            return f'{name} position ({xy[0]:.6g}, {xy[1]:.6g}) m is outside the area'
    if not 0.0 <= plan.alpha <= 1.0:  # NaN fails too
        return f'alpha = {plan.alpha!r} is outside [0, 1]'
    parts = [*plan.jammer_xy, plan.jammer_power_w]
    if all(math.isnan(x) for x in parts):
        return None
    if not plan.proposes:
        return 'the proposal for the jammer is neither whole nor absent (some fields NaN or infinite)'
    if _outside(plan.jammer_xy, area_x_m, area_y_m):
        return 'the proposed jammer waypoint is outside the area'
    if not 0.0 <= plan.jammer_power_w <= max_power_w * (1.0 + 1e-9):
        return f'the proposed jammer power {plan.jammer_power_w!r} W is outside [0, {max_power_w:.6g}] W'
    return None


def command_problem(command: JammerCommand, area_x_m: float, area_y_m: float, max_power_w: float) -> str | None:
    """Why a jammer command from the link cannot be used, or None: its point finite and inside the
    area, its power in [0, p_max]."""
    if not np.all(np.isfinite(command.xy)):
        return 'jammer position is not finite'
    if _outside(command.xy, area_x_m, area_y_m):
        return f'jammer position ({command.xy[0]:.6g}, {command.xy[1]:.6g}) m is outside the area'
    if not 0.0 <= command.power_w <= max_power_w * (1.0 + 1e-9):  # NaN fails too
        return f'jammer power {command.power_w!r} W is outside [0, {max_power_w:.6g}] W'
    return None
