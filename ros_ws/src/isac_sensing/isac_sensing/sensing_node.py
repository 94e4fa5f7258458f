"""sensing_node: picks Bob's echo of each slot and publishes his range, his candidate echoes and the
others, for Eve's track (thin shell over :mod:`isac_sensing.sensing`). Slot n runs once its echoes,
the UAV pose q[n] and (after slot 0) the tracker's b[n|n-1] are in.

With ``radar_model: waveform`` its echoes are its own: it takes the slot's received frame
(isac/radar/frame) instead of the simulator's echo list, and finds them in it with the radar front
end (:mod:`isac_sensing.frontend`), each with the variance of its range at its measured SNR."""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from sensor_msgs.msg import PointCloud2, Range

from isac_common.cdr import range_cdr
from isac_ros.echo_cloud import MalformedCloud, echo_cloud_cdr, has_doppler, read_echoes
from isac_common.params import SystemParams
from isac_common import counters, topics
from isac_ros.ros_convert import UAV_FRAME, slot_of_header, slot_of_stamp
from isac_ros.ros_params import declare_params, run_node
from isac_common.slots import stamp_ns_of
from isac_common.params import RADAR_PARAM_PREFIX, RadarParams, SensingParams
from isac_common import ofdm_radar

from .frontend import Echoes, echoes_of, front_end_for
from .sensing import pick_bob_echo, predicted_range_m, range_variance
from isac_ros.slot_node import SlotNode


class SensingNode(SlotNode):
    def __init__(self, **kwargs) -> None:
        super().__init__(topics.SENSING, counters.SENSING, **kwargs)

    def configure(self) -> None:
        self.system = declare_params(self, SystemParams)
        self.params = declare_params(self, SensingParams)
        self.radar = declare_params(self, RadarParams, RADAR_PARAM_PREFIX)
        # Checked as the scenario checks it: a numerology or CFAR window that cannot work is a
        # ParameterError at configure, naming the values, never a failure at the first frame.
        self.front_end = front_end_for(self.system, self.radar) if self.radar.model == 'waveform' else None
        self.pub_range = self.publisher(topics.BOB_RANGE)
        self.pub_echo = self.publisher(topics.BOB_ECHO)
        self.pub_others = self.publisher(topics.OTHER_ECHOES)
        self.pub_diag = self.publisher(topics.DIAGNOSTICS)

    def subscribe_inputs(self) -> None:
        if self.front_end is None:
            self.subscribe(topics.ECHOES, self.on_echoes)
        else:
            self.subscribe(topics.RADAR_FRAME, self.on_frame, raw=True)
        # Poses raw: their x-y read straight from the bytes (SlotNode.read_pose).
        self.subscribe(topics.UAV_POSE, self.on_pose, raw=True)
        self.subscribe(topics.BOB_PREDICTED, self.on_predicted, raw=True)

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
                self._warn(
                    'no_doppler_field',
                    f"slot {slot}: the echo cloud has no doppler field: Bob's echo "
                    'goes on with a NaN Doppler (range-only tracking is unaffected)',
                )
        self._put(slot, 'echoes', echoes)

    def on_frame(self, data: bytes) -> None:
        """A slot's received frame through the front end; a frame refused (its reason counted)
        completes its slot as "no detection", as a malformed echo cloud does."""
        assert self.front_end is not None
        read = ofdm_radar.frame_from_message(data, self.front_end.num)
        if read.stamp is None:  # no Image at all: no slot to complete
            self._warn('frame_malformed', f'a radar frame of {len(data)} bytes is no sensor_msgs/Image; dropped')
            return
        slot = slot_of_stamp(*read.stamp, self.system.slot_s)
        if read.frame is None:
            self._warn(f'frame_{read.refused}', f'slot {slot}: radar frame refused ({read.refused}): no detection')
            self._put(slot, 'echoes', None)
            return
        symbols = ofdm_radar.transmit_symbols(self.radar.symbol_seed, slot, self.front_end.num)
        echoes = echoes_of(self.front_end.process(read.frame, symbols))
        if echoes.cut:
            self.bad_input['detections_cut'] += echoes.cut  # the weakest, beyond radar_max_detections
        self._put(slot, 'echoes', echoes)

    def on_pose(self, data: bytes) -> None:
        if (pose := self.read_pose(data, topics.UAV_POSE)) is not None:
            self._put(pose[0], 'pose', pose[1])

    def on_predicted(self, data: bytes) -> None:
        if (pose := self.read_pose(data, topics.BOB_PREDICTED)) is not None:
            self._put(pose[0], 'predicted', pose[1])

    def process(self, slot: int, inputs: dict) -> None:
        echoes, uav_xy = inputs.get('echoes'), inputs.get('pose')
        predicted = inputs.get('predicted')
        reason = ''
        range_vars = doppler_vars = None  # what the front end measured (radar_model: waveform)
        if echoes is None or uav_xy is None or not np.all(np.isfinite(uav_xy)):
            delays = dopplers = snrs = np.empty(0)
            if self.front_end is not None:
                range_vars = doppler_vars = np.empty(0)
            reason = 'no usable echoes or UAV pose'
        elif isinstance(echoes, Echoes):
            delays, dopplers, snrs = echoes.delay_s, echoes.doppler_hz, echoes.snr_db
            range_vars, doppler_vars = echoes.range_var_m2, echoes.doppler_var_hz2
        else:
            delays, dopplers, snrs = echoes['delay'], echoes['doppler'], echoes['snr']
        if predicted is None and slot > 0 and self.prediction_stale(slot):
            self._warn(
                'prediction_stale',
                f'slot {slot}: no prediction of Bob for '
                f'{self.input_age("predicted", slot)} slots: taking the strongest echo',
            )
        gate_centre = predicted_range_m(predicted, uav_xy, self.system.altitude_m) if uav_xy is not None else None
        pick = pick_bob_echo(delays, snrs, gate_centre, self.params)
        if pick.bad_delays:
            self._warn('bad_delay', f'slot {slot}: {pick.bad_delays} echo(es) with a NaN, negative or zero delay')
        if pick.index is None:
            reason = reason or pick.reason
            self._warn('no_bob_echo', f'slot {slot}: {reason}; publishing "no detection" (+inf, REP 117)')
        stamp_ns = stamp_ns_of(slot, self.system.slot_s)
        # Published as CDR bytes (isac_common.cdr): rclpy's conversion of message objects cost more
        # than the rest of the slot. Range.INFRARED: neither radiation type fits a radar; informational.
        self.pub_range.publish(
            range_cdr(
                stamp_ns,
                UAV_FRAME,
                Range.INFRARED,
                3.14159,
                float(self.system.altitude_m),
                float(self.system.max_range_m),
                pick.range_m,
                range_variance(self.params, range_vars, pick.index),
            )
        )
        chosen, others = list(pick.in_gate), pick.others(len(delays))
        for publisher, rows in ((self.pub_echo, chosen), (self.pub_others, others)):
            variances = (None, None) if range_vars is None else (range_vars[rows], doppler_vars[rows])
            publisher.publish(echo_cloud_cdr(delays[rows], dopplers[rows], snrs[rows], stamp_ns, UAV_FRAME, *variances))
        self.publish_status(
            slot,
            {'slot': slot, 'echoes': len(delays), 'range_m': pick.range_m, **self.bad_input, **self.inbox_figures()},
            DiagnosticStatus.WARN if reason else DiagnosticStatus.OK,
            reason,
        )


def main(args=None) -> int:
    return run_node(SensingNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
