"""tracker_node: EKF tracking of Bob on the ROS graph (a thin shell over :mod:`isac_tracker.ekf`).

Subscribes isac/bob/range, isac/uav/pose and isac/bob/feedback; publishes isac/bob/predicted
(b[n+1|n], stamped t_{n+1}), isac/bob/state (x[n] with covariance) and /diagnostics. With
``measurement: range_doppler`` or ``association: pda`` it waits for isac/bob/echo too. With
``eve_source: tracked`` it also tracks Eve from isac/echoes/others (:mod:`isac_tracker.eve`) and
publishes isac/eve/predicted and isac/eve/state. Slot n runs only once all of its inputs are in
(see :class:`isac_common.slots.SlotInbox`).
"""

from __future__ import annotations

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry
from sensor_msgs.msg import PointCloud2

from isac_common.cdr import range_reading
from isac_common.slots import stamp_ns_of
from isac_ros.echo_cloud import MalformedCloud, eve_cloud_cdr, read_echoes
from isac_common.model import MAX_CANDIDATE_ECHOES, MAX_OTHER_ECHOES, echo_measurements
from isac_common.params import EVE_PARAM_PREFIX, EveParams, SystemParams, TrackerParams
from isac_common import counters, topics
from isac_ros.ros_convert import WORLD_FRAME, odometry_cdr, odometry_state, pose_cdr, slot_of_header, slot_of_stamp
from isac_ros.ros_params import declare_params, run_node
from isac_ros.slot_node import SlotNode

from .ekf import BobTracker
from .initiator import FeedbackReport, check_feedback
from .eve import EveTracker


def feedback_from_odometry(msg: Odometry) -> FeedbackReport:
    position_xy, velocity_xy, cov = odometry_state(msg)
    return FeedbackReport(position_xy=position_xy, velocity_xy=velocity_xy, cov=cov)


class TrackerNode(SlotNode):
    def __init__(self, **kwargs) -> None:
        super().__init__(topics.TRACKER, counters.TRACKER, **kwargs)

    def configure(self) -> None:
        self.system = declare_params(self, SystemParams)
        self.params = declare_params(self, TrackerParams)
        self.tracker = BobTracker(self.system, self.params)
        self.eve_params = declare_params(self, EveParams, EVE_PARAM_PREFIX)
        self.eve = (
            EveTracker(self.system, self.params, self.eve_params) if self.eve_params.source == 'tracked' else None
        )
        self.pub_eve_state = self.publisher(topics.EVE_STATE)
        self.pub_eve_predicted = self.publisher(topics.EVE_PREDICTED)
        self.pub_eve_cloud = self.publisher(topics.EVE_CLOUD)
        self.pub_predicted = self.publisher(topics.BOB_PREDICTED)
        self.pub_predicted_state = self.publisher(topics.BOB_PREDICTED_STATE)
        self.pub_state = self.publisher(topics.BOB_STATE)
        self.pub_diag = self.publisher(topics.DIAGNOSTICS)
        self.slots_without_range = 0  # predict-only slots in a row: the radar's health

    def subscribe_inputs(self) -> None:
        # The range and the pose raw: the few numbers used are read from the bytes (isac_common.cdr).
        self.subscribe(topics.BOB_RANGE, self.on_range, raw=True)
        self.subscribe(topics.UAV_POSE, self.on_pose, raw=True)
        self.subscribe(topics.BOB_FEEDBACK, self.on_feedback)
        # Taken as objects only in a mode that uses them: the paper's filter reads neither.
        self.subscribe(topics.BOB_ECHO, self.on_echo, wanted=lambda: self.tracker.uses_doppler or self.tracker.uses_pda)
        self.subscribe(topics.OTHER_ECHOES, self.on_others, wanted=lambda: self.eve is not None)

    def release(self) -> None:
        self.tracker = self.eve = None

    def _required(self, slot: int) -> set[str]:
        need = {'range', 'pose'}
        if self.tracker.is_feedback_slot(slot):
            need.add('feedback')
        if self.tracker.uses_doppler or self.tracker.uses_pda:
            need.add('echo')
        if self.eve is not None:
            need.add('others')
        return need

    def on_others(self, msg: PointCloud2) -> None:
        """The echoes not taken as Bob's, for Eve's track ([range, range rate] rows; a malformed
        cloud is a slot without her echo)."""
        if self.eve is None:
            return
        slot = slot_of_header(msg.header, self.system.slot_s)
        echoes = None
        try:
            rows = read_echoes(msg)[:MAX_OTHER_ECHOES]
            echoes = echo_measurements(rows['delay'], rows['doppler'], self.system.carrier_hz)
        except MalformedCloud as exc:
            self._warn('others_malformed', f"slot {slot}: the echoes not taken as Bob's: {exc}")
        self._put(slot, 'others', echoes)

    def on_range(self, data: bytes) -> None:
        reading = range_reading(data)
        if reading is None:
            self._malformed(data, topics.BOB_RANGE)
            return
        sec, nanosec, range_m, variance = reading
        usable_variance = variance if math.isfinite(variance) and variance > 0 else None
        self._put(slot_of_stamp(sec, nanosec, self.system.slot_s), 'range', (range_m, usable_variance))

    def on_echo(self, msg: PointCloud2) -> None:
        """Bob's candidate echoes, nearest first: row 0's Doppler as his range rate, every row as a
        PDA candidate (None: no row, no detection). A malformed cloud or one without Doppler still
        completes the slot; the core counts a NaN range rate as bad."""
        if not (self.tracker.uses_doppler or self.tracker.uses_pda):
            return  # ranges alone: not an input (a slot may be done before it arrives, which is no fault)
        slot = slot_of_header(msg.header, self.system.slot_s)
        echo = (None, None)
        try:
            rows = read_echoes(msg)
        except MalformedCloud as exc:
            self._warn('echo_malformed', f"slot {slot}: Bob's echo: {exc}")
            rows = None
        if rows is not None and len(rows):
            candidates = echo_measurements(
                rows['delay'][:MAX_CANDIDATE_ECHOES], rows['doppler'][:MAX_CANDIDATE_ECHOES], self.system.carrier_hz
            )
            echo = (float(candidates[0, 1]), candidates)
        self._put(slot, 'echo', echo)

    def on_pose(self, data: bytes) -> None:
        if (pose := self.read_pose(data, topics.UAV_POSE)) is None:
            return
        slot, xy = pose
        if not np.all(np.isfinite(xy)):
            self._warn('pose_not_finite', f'UAV pose for slot {slot} is not finite: {xy.tolist()}')
            xy = None  # the slot still completes, so it runs predict-only instead of stalling
        self._put(slot, 'pose', xy)

    def on_feedback(self, msg: Odometry) -> None:
        report = feedback_from_odometry(msg)
        slot = slot_of_header(msg.header, self.system.slot_s)
        problem = check_feedback(report)
        if problem is not None:
            self._warn('feedback_invalid', f'feedback for slot {slot} refused: {problem}')
            report = None
        self._put(slot, 'feedback', report)

    def _step_eve(self, slot: int, inputs: dict):
        """Eve's track, every slot it runs (before Bob's: his may not have started yet)."""
        if self.eve is None:
            return None
        outcome = self.eve.step(slot, inputs.get('pose'), inputs.get('others'))
        if outcome.dropped:
            self._warn(
                'eve_track_dropped',
                f"slot {slot}: Eve's track explained none of its echoes for eve_lost_slots = "
                f'{self.eve_params.lost_slots} slots in a row: dropped and started again',
            )
        return outcome

    def _publish_eve(self, slot: int, outcome) -> None:
        """Eve's x[n+1|n] and her cloud first (the planner waits for them), then x[n]."""
        frame = 'eve' if outcome.usable else 'eve_unusable'
        predicted, filtered = outcome.predicted, outcome.filtered
        self.pub_eve_cloud.publish(eve_cloud_cdr(outcome.cloud, stamp_ns_of(slot + 1, self.system.slot_s), WORLD_FRAME))
        self.pub_eve_predicted.publish(
            odometry_cdr(
                predicted.position_xy,
                predicted.velocity_xy,
                predicted.cov,
                slot + 1,
                self.system.slot_s,
                child_frame=frame,
            )
        )
        self.pub_eve_state.publish(
            odometry_cdr(
                filtered.position_xy, filtered.velocity_xy, filtered.cov, slot, self.system.slot_s, child_frame=frame
            )
        )

    def _step(self, slot: int, inputs: dict):
        range_m, variance = inputs.get('range', (None, None))
        range_rate, candidates = inputs.get('echo', (None, None))
        outcome = self.tracker.step(
            slot, inputs.get('pose'), range_m, variance, inputs.get('feedback'), range_rate, candidates
        )
        if outcome is not None:
            self.slots_without_range = 0 if outcome.range_used else self.slots_without_range + 1
        return outcome

    def catch_up(self, slot: int, inputs: dict) -> None:
        """A past slot (a restart replaying its inputs' history): the filter runs, nothing is
        published -- but for the last past slot, whose prediction is for the current one: the
        process that died may have been killed between sending it to one reader and the next
        (the recorder has it, sensing not), and sensing would then wait for it until the clock
        moved, which in lockstep it does not. A reader that has it already drops the repeat."""
        eve = self._step_eve(slot, inputs)
        outcome = self._step(slot, inputs)
        if outcome is None:
            return
        if not np.all(np.isfinite(outcome.predicted.mean)):
            self.tracker.predicted = None
        elif self.is_current(slot + 1):
            if eve is not None:
                self._publish_eve(slot, eve)
            self._publish_prediction(slot, outcome.predicted)

    def _publish_prediction(self, slot: int, predicted) -> None:
        """x[slot+1 | slot]: its position for sensing and the planner, its state for the planner's
        forecast."""
        self.pub_predicted.publish(pose_cdr(predicted.position_xy, 0.0, slot + 1, self.system.slot_s))
        self.pub_predicted_state.publish(
            odometry_cdr(predicted.position_xy, predicted.velocity_xy, predicted.cov, slot + 1, self.system.slot_s)
        )

    def process(self, slot: int, inputs: dict) -> None:
        range_m = inputs.get('range', (None, None))[0]
        if range_m is not None and inputs.get('pose') is None and 'pose' not in inputs:
            self._warn('range_without_pose', f'range for slot {slot} came with no UAV pose: not used')
        bad_ranges_before = self.tracker.counters.bad_range
        no_detection_before = self.tracker.counters.no_detection
        bad_doppler_before = self.tracker.counters.bad_doppler
        eve = self._step_eve(slot, inputs)
        outcome = self._step(slot, inputs)
        if outcome is None:
            self._warn('no_track_yet', f'slot {slot}: no feedback received yet, nothing to track from')
            return
        if self.tracker.counters.bad_range > bad_ranges_before:
            self._warn('range_not_usable', f'slot {slot}: {outcome.rejected_reason}')
        if self.tracker.counters.bad_doppler > bad_doppler_before:
            self._warn(
                'doppler_not_usable',
                f"slot {slot}: Bob's echo has no usable Doppler "
                f'(range rate {inputs.get("echo", (None,))[0]!r}): updated with the range alone',
            )
        if self.tracker.counters.no_detection > no_detection_before:
            self._warn('no_detection', f'slot {slot}: the sensing front end found no echo of Bob (range +inf)')
        if not (np.all(np.isfinite(outcome.predicted.mean)) and np.all(np.isfinite(outcome.filtered.cov))):
            self._warn('output_not_finite', f'slot {slot}: the filter produced a non-finite state; not published')
            self.tracker.predicted = None  # restart at the next feedback rather than propagate NaN
            return
        # The predictions first: sensing and the planner wait for them; the filtered state is for viewers.
        if eve is not None:
            self._publish_eve(slot, eve)
        self._publish_prediction(slot, outcome.predicted)
        filtered = outcome.filtered
        self.pub_state.publish(
            odometry_cdr(filtered.position_xy, filtered.velocity_xy, filtered.cov, slot, self.system.slot_s)
        )
        figures = {
            'slot': slot,
            'range_used': outcome.range_used,
            'restarted': outcome.restarted,
            'innovation_m': outcome.innovation.residual_m if outcome.innovation else float('nan'),
            'nis': outcome.innovation.nis if outcome.innovation else float('nan'),
            'slots_without_range': self.slots_without_range,
            **self.tracker.counters.as_dict(),
            **self.bad_input,
            **self.inbox_figures(),
        }
        if eve is not None:
            figures.update(eve_usable=eve.usable, eve_echoes_used=eve.echoes_used, **self.eve.counters.as_dict())
        level, message = self._health(outcome)
        self.publish_status(slot, figures, level, message)

    def _health(self, outcome) -> tuple[bytes, str]:
        """OK on a range update or a feedback fix; WARN predict-only; ERROR once predict-only has
        lasted longer than a tracking period (the radar has been blind for a whole period)."""
        if self.slots_without_range > self.params.tracking_period_slots:
            return DiagnosticStatus.ERROR, (
                f'predict-only for {self.slots_without_range} slots '
                f'(more than a tracking period of {self.params.tracking_period_slots})'
            )
        if outcome.range_used or outcome.restarted:
            return DiagnosticStatus.OK, ''
        return DiagnosticStatus.WARN, outcome.rejected_reason or ''


def main(args=None) -> int:
    return run_node(TrackerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
