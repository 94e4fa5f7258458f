"""jammer_node: the jammer vehicle's onboard planner (jammer.enabled, issue 28), in its own namespace
(jammer.namespace, /uav2 by default); a thin shell over :meth:`isac_planner.jammer_plan.JointPlanner.reply`.

Slot m = n + 1 is decided once both its own pose j[n] (isac/uav/pose, from its flight controller)
and the ISAC vehicle's shared plan of slot m (link/plan, in jammer.isac_namespace) are in: it takes
the joint plan's proposal where it can fly it from where it is, and else plans its own position and
power against the ISAC UAV's planned waypoint. Without a shared plan newer than
jammer.link_max_age_slots it flies alone: silent, towards Eve's last shared estimate. Its waypoint
j[m] goes out on isac/uav/waypoint (its flight controller) and, with its power, on link/jammer
(the ISAC planner, and its radio), stamped t_m; its slot 0 state (where it starts, silent) when its
first pose comes.
"""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from sensor_msgs.msg import PointCloud2

from isac_common import counters, jamming, topics
from isac_common.link import JammerCommand, plan_problem
from isac_common.params import JammerNodeParams, JammerParams, PlannerParams, SystemParams
from isac_common.slots import stamp_ns_of
from isac_ros.echo_cloud import MalformedCloud
from isac_ros.link_cloud import command_cdr, read_plan
from isac_ros.ros_convert import pose_cdr
from isac_ros.ros_params import declare_params, run_node
from isac_ros.slot_node import SlotNode

from .jammer_plan import JammerDecision, JointPlanner


class JammerNode(SlotNode):
    def __init__(self, **kwargs) -> None:
        # Slot m = n + 1 is decided from j[n]: lead 1, as the ISAC planner.
        super().__init__(topics.JAMMER, counters.JAMMER, **kwargs)

    def configure(self) -> None:
        self.system = declare_params(self, SystemParams)
        self.jammer = declare_params(self, JammerParams)
        self.node_params = declare_params(self, JammerNodeParams)
        self.said_done = False
        # Its blocks take alpha from the shared plan: the ISAC UAV's weight, as it changes.
        self.planner = JointPlanner(self.system, PlannerParams(), self.jammer)
        self.max_power_w = jamming.max_power_w(self.jammer)
        self.eve_last_xy: np.ndarray | None = None  # Eve as the last usable shared plan had her
        self.started_slot: int | None = None  # the slot whose state it sent at its first pose
        self.last_pose_xy: np.ndarray | None = None
        self.pub_waypoint = self.publisher(topics.JAMMER_WAYPOINT)
        self.pub_link = self.publisher(topics.LINK_JAMMER)
        self.pub_diag = self.publisher(topics.DIAGNOSTICS)

    def subscribe_inputs(self) -> None:
        self.subscribe(topics.JAMMER_POSE, self.on_pose, raw=True)
        self.subscribe(topics.LINK_PLAN.at(self.jammer.isac_namespace), self.on_plan)

    def release(self) -> None:
        self.planner = None

    def _required(self, slot: int) -> set[str]:
        # A stale link is not waited for: the slot is flown alone.
        if self.input_age('plan', slot) > self.jammer.link_max_age_slots:
            return {'pose'}
        return {'pose', 'plan'}

    def on_pose(self, data: bytes) -> None:
        pose = self.read_pose(data, topics.JAMMER_POSE)
        if pose is None:
            return
        slot, xy = pose
        if slot == 0 and self.started_slot is None and self.active and np.all(np.isfinite(xy)):
            # Slot 0's state, which the ISAC planner plans slot 1 against: where it starts, silent.
            self.started_slot = 0
            self.pub_link.publish(command_cdr(JammerCommand(0, xy, 0.0), stamp_ns_of(0, self.slot_s)))
        self._put(slot + 1, 'pose', xy)  # j[n] serves the decision of slot n + 1

    def on_plan(self, msg: PointCloud2) -> None:
        try:
            plan = read_plan(msg, self.system.slot_s)
        except MalformedCloud as exc:
            self._warn('link_malformed', f'link/plan refused: {exc}')
            return
        problem = plan_problem(plan, self.system.area_x_m, self.system.area_y_m, self.max_power_w)
        if problem is not None:
            self._warn('link_invalid', f'link/plan for slot {plan.slot} refused: {problem}')
        self._put(plan.slot, 'plan', None if problem else plan)

    def process(self, slot: int, inputs: dict) -> None:
        jammer_xy = inputs.get('pose')
        if jammer_xy is None or not np.all(np.isfinite(jammer_xy)):
            if jammer_xy is not None:
                self._warn('pose_not_finite', f'jammer pose before slot {slot} is not finite')
            if self.last_pose_xy is None:
                return  # nowhere known to hold: publish nothing rather than a guess
            jammer_xy = self.last_pose_xy
        self.last_pose_xy = jammer_xy
        plan = inputs.get('plan')
        level, message = DiagnosticStatus.OK, ''
        if plan is not None:
            self.eve_last_xy = plan.eve_xy
            decision: JammerDecision = self.planner.reply(jammer_xy, plan)
            if decision.how == 'replanned':
                self.bad_input['jammer_replanned'] += 1
        else:
            self._warn(
                'link_stale',
                f'slot {slot}: no usable shared plan within {self.jammer.link_max_age_slots} slots: '
                "silent, towards Eve's last shared estimate",
            )
            decision = self.planner.alone(jammer_xy, self.eve_last_xy)
            level, message = DiagnosticStatus.WARN, 'link lost: flying alone, silent'
        self.pub_waypoint.publish(pose_cdr(decision.jammer_xy, self.jammer.altitude_m, slot, self.slot_s))
        command = JammerCommand(slot, decision.jammer_xy, decision.power_w)
        self.pub_link.publish(command_cdr(command, stamp_ns_of(slot, self.slot_s)))
        figures = {
            'slot': slot,
            'jammer_power_w': decision.power_w,
            'decision': decision.how,
            'plan_age_slots': self.input_age('plan', slot),
            **self.bad_input,
            **self.inbox_figures(),
        }
        self.publish_status(slot, figures, level, message)
        last = self.node_params.last_slot
        if last and slot >= last and not self.said_done:
            # A run of the jammer vehicle alone ends on this line (isac_bringup.run's JAMMER_DONE_MARK).
            self.said_done = True
            self.get_logger().info(f'done: decided every slot to {last}')


def main(args=None) -> int:
    return run_node(JammerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
