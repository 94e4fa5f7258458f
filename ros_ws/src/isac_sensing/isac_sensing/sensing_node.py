"""sensing_node: picks Bob's echo of each slot and publishes his range, his candidate echoes and the
others, for Eve's track (thin shell over
:mod:`isac_sensing.sensing`). Slot n runs once its echoes, the UAV pose q[n] and (after slot 0)
the tracker's b[n|n-1] are in."""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import PointCloud2, Range

from isac_common.echo_cloud import MalformedCloud, echo_cloud, has_doppler, read_echoes
from isac_common.params import SystemParams
from isac_common import topics
from isac_common.ros_convert import diagnostics_msg, pose_xy, slot_of_header, slot_stamp
from isac_common.ros_params import declare_params, run_node
from .sensing import SensingParams, pick_bob_echo, predicted_range_m, wire_range
from isac_common.slot_node import SlotNode


class SensingNode(SlotNode):
    def __init__(self, **kwargs) -> None:
        super().__init__(topics.SENSING, ['malformed_cloud', 'bad_delay', 'no_bob_echo', 'prediction_stale',
                                          'no_doppler_field'], **kwargs)

    def configure(self) -> None:
        self.system = declare_params(self, SystemParams)
        self.params = declare_params(self, SensingParams)
        self.pub_range = self.publisher(topics.BOB_RANGE)
        self.pub_echo = self.publisher(topics.BOB_ECHO)
        self.pub_others = self.publisher(topics.OTHER_ECHOES)
        self.pub_diag = self.publisher(topics.DIAGNOSTICS)

    def subscribe_inputs(self) -> None:
        self.subscribe(topics.ECHOES, self.on_echoes)
        self.subscribe(topics.UAV_POSE, self.on_pose)
        self.subscribe(topics.BOB_PREDICTED, self.on_predicted)

    def _required(self, slot: int) -> set[str]:
        # Slot 0 has no prediction; neither has a slot after the tracker has been silent for more
        # than max_prediction_age_slots (it is down): then the strongest echo is Bob's.
        if slot == 0 or self.prediction_stale(slot):
            return {'echoes', 'pose'}
        return {'echoes', 'pose', 'predicted'}

    def prediction_stale(self, slot: int) -> bool:
        return self.input_age('predicted', slot) > self.params.max_prediction_age_slots

    def on_echoes(self, msg: PointCloud2) -> None:
        slot = slot_of_header(msg.header, self.system.slot_s)
        try:
            echoes = read_echoes(msg)
        except MalformedCloud as exc:
            self._warn('malformed_cloud', f'slot {slot}: {exc}')
            echoes = None  # the slot still completes: the tracker hears "no detection"
        else:
            if not has_doppler(msg):
                self._warn('no_doppler_field', f'slot {slot}: the echo cloud has no doppler field: Bob\'s echo '
                                               'goes on with a NaN Doppler (range-only tracking is unaffected)')
        self._put(slot, 'echoes', echoes)

    def on_pose(self, msg: PoseStamped) -> None:
        self._put(slot_of_header(msg.header, self.system.slot_s), 'pose', pose_xy(msg))

    def on_predicted(self, msg: PoseStamped) -> None:
        self._put(slot_of_header(msg.header, self.system.slot_s), 'predicted', pose_xy(msg))

    def process(self, slot: int, inputs: dict) -> None:
        echoes, uav_xy = inputs.get('echoes'), inputs.get('pose')
        predicted = inputs.get('predicted')
        reason = ''
        if echoes is None or uav_xy is None or not np.all(np.isfinite(uav_xy)):
            delays = dopplers = snrs = np.empty(0)
            reason = 'no usable echoes or UAV pose'
        else:
            delays, dopplers, snrs = echoes['delay'], echoes['doppler'], echoes['snr']
        if predicted is None and slot > 0 and self.prediction_stale(slot):
            self._warn('prediction_stale', f'slot {slot}: no prediction of Bob for '
                                           f"{self.input_age('predicted', slot)} slots: taking the strongest echo")
        gate_centre = predicted_range_m(predicted, uav_xy, self.system.altitude_m) if uav_xy is not None else None
        pick = pick_bob_echo(delays, snrs, gate_centre, self.params)
        if pick.bad_delays:
            self._warn('bad_delay', f'slot {slot}: {pick.bad_delays} echo(es) with a NaN, negative or zero delay')
        if pick.index is None:
            reason = reason or pick.reason
            self._warn('no_bob_echo', f'slot {slot}: {reason}; publishing "no detection" (+inf, REP 117)')
        msg = Range()
        msg.header.stamp = slot_stamp(slot, self.system.slot_s)
        msg.header.frame_id = 'uav'
        msg.radiation_type = Range.INFRARED  # neither type fits a radar; the field is informational
        msg.field_of_view = 3.14159
        msg.min_range = float(self.system.altitude_m)
        msg.max_range = float(self.system.max_range_m)
        msg.range = pick.range_m
        msg.variance = wire_range(self.params.sigma_range_m ** 2)
        self.pub_range.publish(msg)
        chosen = list(pick.in_gate)
        self.pub_echo.publish(echo_cloud(delays[chosen], dopplers[chosen], snrs[chosen], msg.header))
        others = pick.others(len(delays))
        self.pub_others.publish(echo_cloud(delays[others], dopplers[others], snrs[others], msg.header))
        self.pub_diag.publish(diagnostics_msg(self.diagnostics_key, slot, self.system.slot_s,
                                              {'slot': slot, 'echoes': len(delays), 'range_m': pick.range_m,
                                               **self.bad_input, **self.inbox_figures()},
                                              DiagnosticStatus.WARN if reason else DiagnosticStatus.OK, reason))


def main(args=None) -> int:
    return run_node(SensingNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
