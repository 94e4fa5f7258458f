"""planner_node: per-slot secure trajectory design on the ROS graph (a thin shell over
:mod:`isac_planner.sca`).

Slot m = n + 1 is planned once both b[m|n] (isac/bob/predicted, stamped t_m) and q[n]
(isac/uav/pose, stamped t_n) are in; Eve's w[m] comes from isac/eve/path, or with
``eve_source: tracked`` from isac/eve/predicted (isac_planner.eve_source), and with
``sensing: eve | both`` her cloud isac/eve/cloud too (isac_planner.find_eve). The waypoint q[m]
goes out on isac/uav/waypoint stamped t_m, with the slot's figures on /diagnostics.
"""

from __future__ import annotations

import threading

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import PointCloud2

from isac_common.link import SharedPlan, command_problem
from isac_common.model import link_rates_bps
from isac_common.params import (
    EVE_PARAM_PREFIX,
    JAMMER_PARAM_PREFIX,
    RADAR_PARAM_PREFIX,
    SENSING_PARAM_PREFIX,
    TRACKER_PARAM_PREFIX,
    EveParams,
    JammerParams,
    PlannerParams,
    RadarParams,
    SensingParams,
    SystemParams,
    TrackerParams,
)
from isac_common import counters, jamming, model, topics
from isac_ros.echo_cloud import MalformedCloud, read_eve_cloud
from isac_ros.link_cloud import plan_cdr, read_command
from isac_ros.ros_convert import odometry_state, pose_cdr, slot_of_header, stamp_s
from isac_ros.ros_params import declare_params, run_node
from isac_ros.slot_node import SlotNode
from isac_sensing.information import RangeInformation
from isac_common.slots import stamp_ns_of

from .eve_path import EvePath
from .eve_source import PlannerEve
from .geometry import clip_to_area, in_area, is_feasible, rounded
from .horizon import HorizonPlanner, check_predicted_state, make_planner, mode_key, needs_forecast, plan_next
from .jammer_plan import JointPlanner
from .sca import ScaPlanner


class PlannerNode(SlotNode):
    def __init__(self, **kwargs) -> None:
        # Slot m = n + 1 is planned from q[n]: lead 1.
        super().__init__(topics.PLANNER, counters.PLANNER, **kwargs)

    def configure(self) -> None:
        self.system = declare_params(self, SystemParams)
        self.params = declare_params(self, PlannerParams)
        self.planner_eve = PlannerEve(self.system, declare_params(self, EveParams, EVE_PARAM_PREFIX))
        # The radar's information on Bob by distance (planner.sensing: bob), made whatever the mode,
        # so that switching sensing on at run time needs nothing built: a table, 40 ms.
        self.information = RangeInformation(
            self.system,
            declare_params(self, RadarParams, RADAR_PARAM_PREFIX),
            declare_params(self, SensingParams, SENSING_PARAM_PREFIX),
            declare_params(self, TrackerParams, TRACKER_PARAM_PREFIX),
        )
        # Builds the NLP: here, never inside a slot.
        self.planner = make_planner(self.system, self.params, self.information)
        # The paper's planner, for a slot whose predicted state did not come (a horizon mode's fallback).
        self.greedy = (
            self.planner
            if isinstance(self.planner, ScaPlanner)
            else ScaPlanner(self.system, self.params, information=self.information)
        )
        self._rebuild_lock = threading.Lock()
        self._rebuild_generation = 0
        self._rebuilt = None  # a planner built on the rebuild thread, not yet in use
        self.watch_dynamic(lambda: self.params, self._set_params)
        self.eve_path: EvePath | None = None
        self.last_pose_xy: np.ndarray | None = None
        self.pub_waypoint = self.publisher(topics.WAYPOINT)
        self.pub_diag = self.publisher(topics.DIAGNOSTICS)
        # jammer.enabled: both UAVs planned together, the plan shared with the jammer vehicle over
        # the link (isac_common.link); its state read from the jammer's namespace.
        self.jammer = declare_params(self, JammerParams, JAMMER_PARAM_PREFIX)
        self.joint = (
            JointPlanner(self.system, self.params, self.jammer, self.information) if self.jammer.enabled else None
        )
        self.pub_link = self.publisher(topics.LINK_PLAN) if self.joint is not None else None

    def subscribe_inputs(self) -> None:
        # Poses raw: their x-y read straight from the bytes (SlotNode.read_pose).
        self.subscribe(topics.BOB_PREDICTED, self.on_predicted, raw=True)
        self.subscribe(topics.UAV_POSE, self.on_pose, raw=True)
        self.subscribe(topics.EVE_PATH, self.on_eve_path)
        # Taken as objects only in a mode that uses them: the paper's planner reads neither.
        self.subscribe(topics.BOB_PREDICTED_STATE, self.on_predicted_state, wanted=lambda: needs_forecast(self.params))
        self.subscribe(topics.EVE_PREDICTED, self.on_eve_predicted, wanted=lambda: self.planner_eve.tracked)
        self.subscribe(topics.EVE_CLOUD, self.on_eve_cloud, wanted=self._searches_for_eve)
        if self.joint is not None:
            self.subscribe(topics.LINK_JAMMER.at(self.jammer.namespace), self.on_jammer)

    def _searches_for_eve(self) -> bool:
        """planner.sensing: eve | both with Eve tracked: her cloud is an input of every slot."""
        return self.planner_eve.tracked and self.params.sensing in ('eve', 'both')

    def release(self) -> None:
        self.planner = self.greedy = self.joint = None
        self.eve_path = None

    def _required(self, slot: int) -> set[str]:
        # Failsafe: a stale prediction is no longer waited for, so the slot runs on the pose alone
        # and holds. In lockstep the age is 1 whenever a slot is decided, so this never fires there.
        if self.input_age('predicted', slot) > self.params.max_prediction_age_slots:
            return {'pose'}
        need = {'predicted', 'pose', 'predicted_state'} if needs_forecast(self.params) else {'predicted', 'pose'}
        if self.planner_eve.tracked:
            need = need | {'eve_predicted'}
        if self.joint is not None and self.input_age('jammer', slot) <= self.jammer.link_max_age_slots:
            need = need | {'jammer'}  # a stale link is not waited for: the slot is planned alone
        return need | {'eve_cloud'} if self._searches_for_eve() else need

    def on_eve_predicted(self, msg: Odometry) -> None:
        """Eve's predicted state from her track; whether it is usable is decided when the slot is
        planned (PlannerEve), where the fallback is chosen too."""
        if not self.planner_eve.tracked:
            return
        self._put(slot_of_header(msg.header, self.system.slot_s), 'eve_predicted', odometry_state(msg))

    def on_jammer(self, msg: PointCloud2) -> None:
        """The jammer's state of slot n (link/jammer): it serves the plan of slot n + 1. One that
        cannot be used is counted and stands as none: that slot is planned alone."""
        try:
            command = read_command(msg, self.system.slot_s)
        except MalformedCloud as exc:
            self._warn('link_malformed', f'link/jammer refused: {exc}')
            return
        problem = command_problem(command, self.system.area_x_m, self.system.area_y_m, jamming.max_power_w(self.jammer))
        if problem is not None:
            self._warn('link_invalid', f'link/jammer for slot {command.slot} refused: {problem}')
        self._put(command.slot + 1, 'jammer', None if problem else command)

    def on_eve_cloud(self, msg: PointCloud2) -> None:
        """Eve's cloud for the slot it is stamped with; one that cannot be weighed is counted and
        stands as none (the slot is then planned as the paper's)."""
        slot = slot_of_header(msg.header, self.system.slot_s)
        try:
            cloud = read_eve_cloud(msg)
        except MalformedCloud as exc:
            self._warn('eve_cloud_invalid', f"Eve's cloud for slot {slot} refused: {exc}")
            cloud = None
        self._put(slot, 'eve_cloud', cloud)

    def _set_params(self, params: PlannerParams) -> None:
        if params.alpha != self.params.alpha:
            self.get_logger().info(f'alpha {self.params.alpha:g} -> {params.alpha:g} from the next slot on')
        rebuild = mode_key(params) != mode_key(self.params)
        self.params = params
        # The global check's settings are read by the core each slot; the solver is not dynamic,
        # so the NLP built at configure stays valid -- but for a new planning mode, whose NLP is
        # built on a thread of its own while the slots go on with the planner in use.
        self.greedy.params = params
        if rebuild:
            self._start_rebuild(params)
        else:
            self.planner.params = params
        self._release()  # a larger or smaller failsafe age may decide a waiting slot

    def _start_rebuild(self, params: PlannerParams) -> None:
        with self._rebuild_lock:
            self._rebuild_generation += 1
            generation = self._rebuild_generation
        self.get_logger().info(
            f'planning mode {mode_key(params)}: building its NLP; the slots keep the planner in use until it is ready'
        )

        def build() -> None:
            planner = make_planner(self.system, params, self.information)
            with self._rebuild_lock:
                if generation == self._rebuild_generation:  # a later change supersedes this one
                    self._rebuilt = planner

        threading.Thread(target=build, name='planner-rebuild', daemon=True).start()

    def _adopt_rebuilt(self) -> None:
        with self._rebuild_lock:
            rebuilt, self._rebuilt = self._rebuilt, None
        if rebuilt is not None:
            self.planner = rebuilt
            self.planner.params = self.params
            self.get_logger().info(f'planning mode {mode_key(self.params)} in use')

    def on_predicted_state(self, msg: Odometry) -> None:
        if not needs_forecast(self.params):
            return  # the paper's planner: its slot may be done before this arrives, which is no fault
        slot = slot_of_header(msg.header, self.system.slot_s)
        position, velocity, cov = odometry_state(msg)
        problem = check_predicted_state(position, velocity, cov)
        if problem is not None:
            self._warn('predicted_state_invalid', f"Bob's predicted state for slot {slot} refused: {problem}")
        self._put(slot, 'predicted_state', None if problem else (position, velocity, cov))

    def on_eve_path(self, msg: Path) -> None:
        if len(msg.poses) > self.params.max_eve_path_poses:
            self._warn(
                'eve_path_invalid',
                f'Eve path of {len(msg.poses)} poses refused: more than '
                f'max_eve_path_poses = {self.params.max_eve_path_poses}',
            )
            return
        sys_ = self.system
        try:
            path = EvePath.from_samples(
                [stamp_s(p.header.stamp) for p in msg.poses],
                [[p.pose.position.x, p.pose.position.y] for p in msg.poses],
                (sys_.area_x_m, sys_.area_y_m),
            )
        except ValueError as exc:
            self._warn('eve_path_invalid', f'Eve path refused: {exc}')
            return
        flown = self.inbox.last_released
        if self.eve_path is not None and flown is not None and not path.agrees_with(self.eve_path, flown * sys_.slot_s):
            self._warn(
                'eve_path_conflict',
                f'a new Eve path disagrees with the one in use on the slots already flown (up to {flown}): refused',
            )
            return
        self.eve_path = path

    def on_predicted(self, data: bytes) -> None:
        if (pose := self.read_pose(data, topics.BOB_PREDICTED)) is not None:
            self._put(pose[0], 'predicted', pose[1])

    def on_pose(self, data: bytes) -> None:
        if (pose := self.read_pose(data, topics.UAV_POSE)) is not None:
            self._put(pose[0] + 1, 'pose', pose[1])  # q[n] serves the plan of slot n + 1

    def process(self, slot: int, inputs: dict) -> None:
        sys_ = self.system
        self._adopt_rebuilt()
        uav_xy = inputs.get('pose')
        if uav_xy is None or not np.all(np.isfinite(uav_xy)):
            if uav_xy is not None:
                self._warn('pose_not_finite', f'UAV pose before slot {slot} is not finite')
            if self.last_pose_xy is None:
                return  # nowhere known to hold: publish nothing rather than a guess
            uav_xy = self.last_pose_xy
        elif self.last_pose_xy is not None and np.linalg.norm(uav_xy - self.last_pose_xy) > sys_.step_m + 1e-6:
            self._warn(
                'pose_jump',
                f'UAV pose jumped {np.linalg.norm(uav_xy - self.last_pose_xy):.2f} m in one slot '
                f'(V_max dt = {sys_.step_m:g} m); planning from the new pose',
            )
        self.last_pose_xy = uav_xy
        hold = clip_to_area(uav_xy, sys_.area_x_m, sys_.area_y_m)
        bob_xy = inputs.get('predicted')
        t_s = slot * sys_.slot_s
        reason = ''
        eve_xy = None
        path = self.eve_path
        path_at = None if path is None else (lambda k: path.position_at(k * sys_.slot_s)[0])
        eve_at, eve_source = self.planner_eve.choose(slot, inputs.get('eve_predicted'), path_at)
        if eve_at is None:
            self._warn('eve_path_missing', f'no Eve path yet at slot {slot}: holding position')
            reason = 'no Eve path: holding'
        else:
            eve_xy = eve_at(slot)
            if eve_source.startswith('path') and not path.position_at(t_s)[1]:
                self._warn('eve_path_stale', f'Eve path ends before t = {t_s:.2f} s: using her last known position')
            if eve_source not in ('path', 'track'):
                self._warn(
                    'eve_track_unusable', f"slot {slot}: Eve's track is not usable: planning against {eve_source}"
                )
        failsafe = False
        if bob_xy is None and self.input_age('predicted', slot) > self.params.max_prediction_age_slots:
            failsafe = True
            age = self.input_age('predicted', slot)
            self._warn(
                'prediction_stale',
                f"slot {slot}: Bob's newest prediction is {age} slots old "
                f'(max_prediction_age_slots = {self.params.max_prediction_age_slots}): '
                'holding position',
            )
            reason = f'failsafe: prediction {age} slots old, holding'
        elif bob_xy is None:
            self._warn('prediction_missing', f'no prediction of Bob for slot {slot}: holding position')
            reason = reason or 'no prediction: holding'
        elif not np.all(np.isfinite(bob_xy)):
            self._warn('prediction_not_finite', f'prediction of Bob for slot {slot} is not finite: holding position')
            reason = reason or 'no usable prediction: holding'
        elif not in_area(bob_xy, sys_.area_x_m, sys_.area_y_m):
            self._warn(
                'prediction_outside_area',
                f'prediction {rounded(bob_xy, 2)} is outside the area: planning towards its nearest point inside',
            )
            bob_xy = clip_to_area(bob_xy, sys_.area_x_m, sys_.area_y_m)
        figures: dict = {'slot': slot, 'alpha': self.params.alpha, 'eve_source': eve_source}
        waypoint = hold
        planner = self.planner
        state = inputs.get('predicted_state')
        # The planner in use decides (a new mode's may still be building): its own parameters.
        if not reason and state is None and needs_forecast(planner.params):
            self._warn(
                'predicted_state_missing',
                f"no usable predicted state of Bob for slot {slot}: planning this slot with the paper's greedy planner",
            )
            if isinstance(planner, HorizonPlanner):
                planner = self.greedy  # (the greedy planner, given no covariance, plans as the paper's)
        eve_cloud = None
        if not reason and eve_at is not None and self._searches_for_eve():
            eve_cloud = self.planner_eve.cloud_to_search(eve_source, inputs.get('eve_cloud'))
            if eve_cloud is None and eve_source != 'track':
                self._warn(
                    'eve_cloud_missing',
                    f"slot {slot}: no usable cloud of Eve to search for her with: the paper's plan",
                )
        shared_jammer = None
        planned = False  # the waypoint is a plan (not a hold): shared with the jammer
        if not reason and self.joint is not None:
            command = inputs.get('jammer')
            if command is None:
                self._warn(
                    'jammer_link_stale',
                    f'slot {slot}: no usable state of the jammer within {self.jammer.link_max_age_slots} slots: '
                    "planning alone (the paper's planner)",
                )
            else:
                keeps_bob = self.params.sensing == 'bob' and state is not None
                joint = self.joint.plan(
                    uav_xy,
                    command.xy,
                    bob_xy,
                    eve_xy,
                    self.params.alpha,
                    model.position_cov(state[2]) if keeps_bob else None,
                )
                waypoint, shared_jammer, planned = joint.uav_xy, (joint.jammer_xy, joint.power_w), True
                rate_bob, rate_eve, secrecy = jamming.link_rates_bps(
                    sys_, self.jammer, waypoint, bob_xy, eve_xy, joint.jammer_xy, joint.power_w
                )
                figures.update(
                    solve_time_s=joint.solve_time_s,
                    iterations=joint.rounds,
                    predicted_rate_bob_bps=float(rate_bob),
                    predicted_rate_eve_bps=float(rate_eve),
                    predicted_secrecy_bps=float(secrecy),
                    jammer_power_w=joint.power_w,
                )
                if joint.flagged:
                    self._warn('solver_flagged', f'slot {slot}: ' + '; '.join(joint.flagged))
                    reason = joint.flagged[-1]
        if not reason and shared_jammer is None:
            result = plan_next(
                planner, uav_xy, bob_xy, state, eve_at, slot, sys_.slot_s, alpha=self.params.alpha, eve_cloud=eve_cloud
            )
            waypoint, planned = result.uav_xy, True
            rate_bob, rate_eve, secrecy = link_rates_bps(sys_, waypoint, bob_xy, eve_xy)
            figures.update(
                solve_time_s=result.solve_time_s,
                iterations=result.iterations,
                status=result.status,
                horizon_slots=getattr(planner, 'horizon', 1),
                predicted_rate_bob_bps=float(rate_bob),
                predicted_rate_eve_bps=float(rate_eve),
                predicted_secrecy_bps=float(secrecy),
                start_projected=result.start_projected,
            )
            if result.sensing is not None:
                kept = result.sensing
                figures.update(
                    sensing_required_kappa=kept.required_kappa,
                    sensing_rho_min_m=kept.rho_min_m,
                    sensing_rho_max_m=kept.rho_max_m,
                    sensing_relaxed=kept.relaxed,
                    sensing_closing_in=kept.closing_in,
                    sensing_counted_range_rate=kept.counted_range_rate,
                )
            if result.eve_search is not None:
                found = result.eve_search
                figures.update(
                    eve_searching=True,
                    eve_pairs_told_apart=found.pairs_told_apart,
                    eve_search_expected_objective_bps=found.expected_objective_bps,
                    eve_search_best_expected_objective_bps=found.best_expected_objective_bps,
                )
            if self.params.certificate_max_boxes > 0:
                figures.update(
                    optimality_gap_bps=result.optimality_gap_bps,
                    upper_bound_bps=result.upper_bound_bps,
                    certified=result.certified,
                    restarted=result.restarted,
                )
            if result.flagged:
                self._warn('solver_flagged', f'slot {slot}: ' + '; '.join(result.flagged))
                reason = result.flagged[-1]
        if not (
            np.all(np.isfinite(waypoint)) and is_feasible(waypoint, hold, sys_.step_m, sys_.area_x_m, sys_.area_y_m)
        ):
            waypoint, reason, planned = hold, 'planned point failed the final check: holding', False
        self.pub_waypoint.publish(pose_cdr(waypoint, sys_.altitude_m, slot, sys_.slot_s))
        if self.pub_link is not None and planned:
            # The plan the jammer decides from: what the ISAC UAV flies, against whom, and the joint
            # plan's proposal for the jammer (NaN when this slot was planned alone).
            proposal = shared_jammer if shared_jammer is not None else (np.full(2, np.nan), float('nan'))
            shared = SharedPlan(slot, waypoint, bob_xy, eve_xy, self.params.alpha, *proposal)
            self.pub_link.publish(plan_cdr(shared, stamp_ns_of(slot, sys_.slot_s)))
        figures.update(prediction_age_slots=self.input_age('predicted', slot), **self.bad_input, **self.inbox_figures())
        level = DiagnosticStatus.ERROR if failsafe else DiagnosticStatus.WARN if reason else DiagnosticStatus.OK
        self.publish_status(slot, figures, level, reason)


def main(args=None) -> int:
    return run_node(PlannerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
