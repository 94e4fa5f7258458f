"""The live Foxglove view of a running graph, and the same view of a recorded bag.

    foxglove_view [--ros-args -p port:=8765]       # a node: serves the graph on ws://127.0.0.1:8765
    foxglove-mcap BAG --out view.mcap [--namespace uav1] [--scenario scenario.yaml]

``run --foxglove`` starts the node beside the graph. It serves the Foxglove WebSocket protocol
(foxglove-sdk; bound to 127.0.0.1 only) with the channels of :mod:`isac_bringup.view`; open it in
the Foxglove app with "Open connection" -> ``ws://localhost:8765`` and the layout
``share/isac_bringup/foxglove/isac.json``. ``foxglove-mcap`` writes the same channels from a bag
into an MCAP file, which the same layout opens.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np
from rclpy.node import Node
from rclpy.serialization import serialize_message

from isac_common import topics
from isac_common.model import POSITION_INDICES
from isac_common.params import (
    JAMMER_PARAM_PREFIX,
    RADAR_PARAM_PREFIX,
    FoxgloveViewParams,
    JammerParams,
    RadarParams,
    SystemParams,
)
from isac_ros.echo_cloud import MalformedCloud
from isac_ros.link_cloud import read_command
from isac_ros.qos import subscription
from isac_ros.ros_convert import odometry_state, pose_xy, slot_of_header, stamp_s
from isac_ros.ros_params import declare_params, run_node

from .bag import BagError, message_definition, read_messages
from .view import FlightView, RangeDopplerView, ViewChannels


# What the view reads, by contract topic.
POSITION = list(POSITION_INDICES)
VIEW_INPUTS = {
    topics.UAV_POSE: 'pose',
    topics.TRUTH_BOB: 'bob',
    topics.TRUTH_EVE: 'eve',
    topics.BOB_STATE: 'state',
    topics.WAYPOINT: 'waypoint',
}
# ... and in a jammer run (jammer.enabled), where the world has the jammer and what it sends.
JAMMER_INPUT = (topics.TRUTH_JAMMER, 'jammer')


def view_inputs(jammer: JammerParams | None) -> dict:
    return {**VIEW_INPUTS, **(dict([JAMMER_INPUT]) if jammer is not None and jammer.enabled else {})}


def feed(view: FlightView, kind: str, msg, now_s: float | None = None):
    """One of the graph's messages into the view: a PoseStamped, or an Odometry (the tracker's
    state carries the covariance of its position). ``now_s``: the live view's monotonic time."""
    if kind == 'jammer':  # one row of the link's fields (isac_common.link)
        try:
            command = read_command(msg, view.system.slot_s)
        except MalformedCloud:
            return view.tick(now_s)  # dropped, as any bad input; its arrival still releases held slots
        return view.add(kind, command.slot, command.xy, now_s=now_s, power_w=command.power_w)
    slot = slot_of_header(msg.header, view.system.slot_s)
    if kind == 'pose' or kind == 'waypoint':
        return view.add(kind, slot, pose_xy(msg), now_s=now_s)
    position_xy, _, cov = odometry_state(msg)
    position_cov = cov[np.ix_(POSITION, POSITION)] if cov is not None and kind == 'state' else None
    return view.add(kind, slot, position_xy, position_cov, now_s=now_s)


def of_namespace(msg, namespace: str, jammer: JammerParams | None = None) -> bool:
    """A /diagnostics array with a status of this UAV's nodes (the topic is global), or in a jammer
    run of the jammer vehicle's."""
    keys = [topics.node_key(namespace, '')]
    if jammer is not None and jammer.enabled:
        keys.append(topics.node_key(topics.normalise_namespace(jammer.namespace), ''))
    return any(status.name.startswith(tuple(keys)) for status in msg.status)


class FoxgloveView(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('foxglove_view', **kwargs)
        import foxglove

        self.system = declare_params(self, SystemParams)
        self.params = declare_params(self, FoxgloveViewParams)
        # radar_model: waveform: each slot's frame shown as its range-Doppler map.
        radar = declare_params(self, RadarParams, RADAR_PARAM_PREFIX)
        self.range_doppler = RangeDopplerView(self.system, radar) if radar.model == 'waveform' else None
        # A jammer run's view shows the jammer and counts its noise in the rates.
        self.jammer = declare_params(self, JammerParams, JAMMER_PARAM_PREFIX)
        self.view = FlightView(self.system, self.jammer)
        self.foxglove_context = foxglove.Context()
        self.channels = ViewChannels(self.foxglove_context, message_definition(topics.DIAGNOSTICS.type_name))
        try:
            self.server = foxglove.start_server(
                name='isac-uav', host='127.0.0.1', port=self.params.port, context=self.foxglove_context
            )
        except Exception as exc:  # the SDK's own error type: a port in use, most often
            from isac_common.params import ParameterError

            raise ParameterError(f"parameter 'port' = {self.params.port}: cannot serve on it: {exc}") from exc
        for topic, kind in view_inputs(self.jammer).items():
            subscription(self, topic, lambda msg, k=kind: self.on_input(k, msg))
        subscription(self, topics.DIAGNOSTICS, self.on_diagnostics)
        if self.range_doppler is not None:
            subscription(self, topics.RADAR_FRAME, self.on_radar_frame, raw=True)
        self.get_logger().info(f'Foxglove view on ws://127.0.0.1:{self.server.port}')

    def on_input(self, kind: str, msg) -> None:
        for frame in feed(self.view, kind, msg, time.monotonic()):
            self.channels.log_frame(self.view, frame)

    def on_radar_frame(self, data: bytes) -> None:
        assert self.range_doppler is not None
        shown = self.range_doppler.image(data, self.system.slot_s)
        if shown is None:
            self.get_logger().warning(
                f'a radar frame refused, not shown (so far: {dict(self.range_doppler.refused)})',
                throttle_duration_sec=5.0,
            )
            return
        self.channels.log_range_doppler(*shown, self.system.slot_s)

    def on_diagnostics(self, msg) -> None:
        if of_namespace(msg, self.get_namespace(), self.jammer):
            self.channels.log_diagnostics(serialize_message(msg), int(round(stamp_s(msg.header.stamp) * 1e9)))

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main(args=None) -> int:
    return run_node(FoxgloveView, args)


def bag_to_mcap(
    bag: pathlib.Path,
    out: pathlib.Path,
    system: SystemParams,
    namespace: str | None = None,
    radar=None,
    jammer: JammerParams | None = None,
) -> int:
    """The view's channels of a recorded flight, into an MCAP file; returns the slots written.
    With ``radar`` (RadarParams) of the waveform model, the bag's frames as range-Doppler maps too;
    with ``jammer`` of a jammer run, the jammer and its noise in the rates."""
    import foxglove

    from .summary import bag_namespace

    namespace = bag_namespace(bag, namespace)
    wanted = {topic.resolved(namespace): kind for topic, kind in view_inputs(jammer).items()}
    view = FlightView(system, jammer)
    context = foxglove.Context()
    writer = foxglove.open_mcap(str(out), allow_overwrite=True, context=context)
    channels = ViewChannels(context, message_definition(topics.DIAGNOSTICS.type_name))
    range_doppler = RangeDopplerView(system, radar) if radar is not None and radar.model == 'waveform' else None
    frame_topic = topics.RADAR_FRAME.resolved(namespace)
    frames = 0
    try:
        for topic, _, _, msg, raw in read_messages(bag, allow_truncated=True):
            if topic == frame_topic and range_doppler is not None:
                if (shown := range_doppler.image(raw, system.slot_s)) is not None:
                    channels.log_range_doppler(*shown, system.slot_s)
            elif topic in wanted:
                for frame in feed(view, wanted[topic], msg):
                    channels.log_frame(view, frame)
                    frames += 1
            elif topic == topics.DIAGNOSTICS.name and of_namespace(msg, namespace, jammer):
                channels.log_diagnostics(raw, int(round(stamp_s(msg.header.stamp) * 1e9)))
        for frame in view.flush():
            channels.log_frame(view, frame)
            frames += 1
    finally:
        writer.close()
    return frames


def mcap_main(argv: list[str] | None = None) -> int:
    from isac_common.params import ParameterError
    from isac_sim.world import load_scenario

    parser = argparse.ArgumentParser(
        prog='foxglove-mcap', description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument('bag', type=pathlib.Path, help='bag folder (run writes OUT/latest/bag)')
    parser.add_argument('--out', type=pathlib.Path, required=True, help='MCAP file to write')
    parser.add_argument('--namespace', default=None, help="the flight to show (default: the bag's only one)")
    parser.add_argument(
        '--scenario',
        type=pathlib.Path,
        default=None,
        help='the scenario it flew, for the rates (default: scenario.yaml beside the bag)',
    )
    args = parser.parse_args(argv)
    scenario_path = args.scenario or args.bag.parent / 'scenario.yaml'
    try:
        scenario = load_scenario(scenario_path) if scenario_path.is_file() else None
        system = scenario.system if scenario is not None else SystemParams()
        namespace = args.namespace
        if namespace is None and scenario is not None and scenario.jammer.enabled:
            namespace = scenario.jammer.isac_namespace  # a jammer run's bag holds two vehicles: the ISAC one's flight
        frames = bag_to_mcap(
            args.bag,
            args.out,
            system,
            namespace,
            scenario.radar if scenario else None,
            scenario.jammer if scenario else None,
        )
    except (BagError, ParameterError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print(f'wrote {frames} slots of the view to {args.out}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
