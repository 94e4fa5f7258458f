"""sim_node: the world on the ROS graph (a thin shell over :class:`isac_sim.world.World`).

Lockstep (default): slot n + 1 starts when the waypoint for t_{n+1} arrives: deterministic for a
seed, as fast as the graph goes. When the loop is broken (an onboard node is missing from the ROS
graph, or no waypoint came within ``lockstep_timeout_s``) the run is *degraded*: the UAV holds (or
takes a waypoint that did come) and slots advance every dt of wall time, counted as
``degraded_slots``, until every onboard node reports on ``/diagnostics`` for the current slot and
its waypoint is in; then lockstep resumes. A run with a node down thus neither stalls nor races
ahead of the restart. Real time: a slot every dt of wall time; a waypoint that is late leaves the
UAV on its last one, and the late slots are counted. The node finishes after the scenario's N slots.
"""

from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Path
from rclpy.node import Node

from isac_common import model, ofdm_radar, topics
from isac_ros.echo_cloud import MalformedCloud, echo_cloud_cdr
from isac_common import jamming
from isac_common.link import JammerCommand, command_problem
from isac_ros.link_cloud import command_cdr, read_command
from isac_ros.qos import publisher, subscription
from isac_ros.ros_convert import (
    UAV_FRAME,
    WORLD_FRAME,
    diagnostics_cdr,
    odometry_cdr,
    pose_cdr,
    pose_msg,
    pose_slot_xy,
    slot_stamp,
)
from isac_common.params import ParameterError
from isac_ros.ros_params import declare_params, run_node
from isac_common.cdr import clock_cdr, diagnostic_levels
from isac_common.slots import DIAGNOSTICS_LEAD, slot_of, stamp_ns_of

from isac_common.params import SimNodeParams

from .world import World, check_graph_run, load_scenario

_OK_LEVEL = DiagnosticStatus.OK[0]
_ERROR_LEVEL = DiagnosticStatus.ERROR[0]  # the level byte as an int, as the raw reader gives it
_STALE_LEVEL = DiagnosticStatus.STALE[0]  # an onboard node alive but waiting for its inputs
# What sim_node logs when an onboard node has gone silent; run restarts the node it names.
STALL_TEXT = 'stalled: '


# The links of the loop, from the topic contract: every topic some node reads, with its readers and
# its onboard writers (/clock and /diagnostics are no link: nodes on wall time have no clock, and a
# node that reports nothing yet is still in the loop; what only the recorder reads is none either).
_LOOP = [t for t in topics.CONTRACT if t.subscribers and t not in (topics.CLOCK, topics.DIAGNOSTICS)]
# How often a graph that never gets ready says which link it lacks.
_NOT_READY_SAY_S = 5.0
_GRAPH_CHECK_S = 0.25


class SimNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__(topics.SIM, **kwargs)
        self.params = declare_params(self, SimNodeParams)
        self.scenario = load_scenario(self.params.scenario_file or None)
        check_graph_run(self.scenario)
        self.world = World(self.scenario)
        self.dt = self.scenario.system.slot_s
        # jammer.enabled: the simulator is the jammer vehicle's flight controller and radio too, in
        # its namespace (jammer.namespace); its jammer_node is watched as this UAV's nodes are.
        ns = self.get_namespace()
        self.jammer_ns = (
            topics.normalise_namespace(self.scenario.jammer.namespace) if self.scenario.jammer.enabled else None
        )
        self.node_ns = {name: ns for name in topics.ONBOARD}
        if self.jammer_ns is not None:
            self.node_ns[topics.JAMMER] = self.jammer_ns
        self.leads = {name: DIAGNOSTICS_LEAD[name] for name in self.node_ns}
        self.jammer_waypoints: dict[int, np.ndarray] = {}
        self.jammer_powers: dict[int, float] = {}
        self.malformed_jammer_commands = 0  # link/jammer messages refused for their layout
        self.invalid_jammer_commands = 0  # ... and for their content (command_problem: place or power)
        self.conflicting_jammer_commands = 0  # a second, different command for a slot ahead (the first stands)
        self.finished = False  # every slot flown
        self.exit_requested = False  # run_node leaves once this is set
        self.started = False
        self.ready_since: float | None = None
        self.waypoints: dict[int, np.ndarray] = {}
        self.timeouts = 0
        self.late_slots = 0
        self.degraded_slots = 0
        self.degraded_reason: str | None = None
        self.reported: dict[str, int] = {}  # the newest slot each onboard node reported on, not in ERROR
        self.heard: dict[str, int] = {}  # the newest slot each onboard node sent any status for
        self.stall_declared: dict[str, int] = {}  # node -> the slot it was last declared stalled at
        self.stall_declarations = 0
        self.missing_nodes: set[str] = set()
        self.graph_checked_at = 0.0
        self.slot_published_at = 0.0
        self.pub_clock = publisher(self, topics.CLOCK)
        self.pub_pose = publisher(self, topics.UAV_POSE)
        # The slot's echoes as the paper's list (radar.model: measurement) or as the received frame
        # (waveform), which sensing_node's front end turns into echoes: one topic or the other.
        self.radar_model = self.scenario.radar.model
        self.pub_radar = publisher(self, topics.radar_input(self.radar_model))
        self.loop_topics = [t for t in _LOOP if t not in topics.unused_under(self.radar_model)]
        if self.jammer_ns is not None:
            self.loop_topics += [t for t in topics.JAMMER_CONTRACT if t.subscribers]
            self.pub_jammer_pose = publisher(self, topics.JAMMER_POSE.at(self.jammer_ns))
            self.pub_truth_jammer = publisher(self, topics.TRUTH_JAMMER)
            subscription(self, topics.JAMMER_WAYPOINT.at(self.jammer_ns), self.on_jammer_waypoint, raw=True)
            subscription(self, topics.LINK_JAMMER.at(self.jammer_ns), self.on_jammer_command)
        self.not_ready_said_at = time.monotonic()
        self.pub_truth = publisher(self, topics.TRUTH_BOB)
        self.pub_truth_eve = publisher(self, topics.TRUTH_EVE)
        self.pub_feedback = publisher(self, topics.BOB_FEEDBACK)
        self.pub_eve = publisher(self, topics.EVE_PATH)
        self.pub_diag = publisher(self, topics.DIAGNOSTICS)
        subscription(self, topics.WAYPOINT, self.on_waypoint, raw=True)
        subscription(self, topics.DIAGNOSTICS, self.on_diagnostics, raw=True)
        self.malformed_diagnostics = 0  # raw /diagnostics messages that did not parse (or too large)
        self.implausible_statuses = 0  # an onboard node's status stamped ahead of what it can have done
        self.malformed_waypoints = 0  # raw waypoints that are no PoseStamped
        self.conflicting_waypoints = 0  # a second, different waypoint for a slot ahead (the first stands)
        # The onboard nodes of this UAV, as their statuses on the global /diagnostics name them.
        self.onboard_keys = {topics.node_key(node_ns, name): name for name, node_ns in self.node_ns.items()}
        # The recorder's OK status: it has matched every writer (isac_bringup.record), for
        # recorder_wait_s. (Anyone may send it: a forged one only starts the flight before the bag
        # is sure of every writer; it cannot hold the loop.)
        self.recorder_key = topics.node_key(self.get_namespace(), 'recorder')
        self.recorder_matched = False
        self.start_at = time.monotonic() + self.params.start_delay_s
        period = 0.01 if self.params.lockstep else self.dt
        self.timer = self.create_timer(period, self.on_timer)
        self.get_logger().info(
            f"scenario '{self.scenario.name}': {self.scenario.run.slots} slots, "
            f'{"lockstep" if self.params.lockstep else "real time"}'
        )

    def graph_ready(self) -> bool:
        """Every link of the loop has its endpoints, by node name (a recorder subscribing to
        everything must not pass for the onboard nodes): sim -> sensing, tracker, planner;
        sensing -> tracker; tracker -> sensing, planner; planner -> sim."""
        ns = self.get_namespace()
        where = dict(self.node_ns, **{topics.SIM: ns})

        def nodes(endpoints) -> set[str]:
            return {e.node_name for e in endpoints if where.get(e.node_name) == e.node_namespace}

        for topic in self.loop_topics:
            name = self.topic_name(topic)
            if not set(topic.subscribers) <= nodes(self.get_subscriptions_info_by_topic(name)):
                self.say_not_ready(topic, nodes)
                return False
            if not set(topic.publishers) - {topics.SIM} <= nodes(self.get_publishers_info_by_topic(name)):
                return False
        # Our own writers must also have matched every reader that discovery shows.
        writers = [self.pub_radar, self.pub_pose, self.pub_feedback, self.pub_eve]
        writers += [self.pub_jammer_pose] if self.jammer_ns is not None else []
        for pub in writers:
            if pub.get_subscription_count() < len(self.get_subscriptions_info_by_topic(pub.topic_name)):
                return False
        return True

    def topic_name(self, topic: topics.Topic) -> str:
        """A topic's absolute name: in the jammer vehicle's namespace if it is one of its own."""
        if topic.vehicle == topics.JAMMER_VEHICLE:
            assert self.jammer_ns is not None
            return topic.resolved(self.jammer_ns)
        return topic.resolved(self.get_namespace())

    def say_not_ready(self, topic: topics.Topic, nodes) -> None:
        """Now and then, which reader the loop still lacks; and a sensing node that reads the other
        radar model's topic by name (its radar_model is not the scenario's), which never resolves."""
        now = time.monotonic()
        if now - self.not_ready_said_at < _NOT_READY_SAY_S:
            return
        self.not_ready_said_at = now
        ns = self.get_namespace()
        text = f'waiting for {", ".join(topic.subscribers)} to subscribe to {self.topic_name(topic)}'
        for other in topics.unused_under(self.radar_model):
            if topics.SENSING in nodes(self.get_subscriptions_info_by_topic(other.resolved(ns))):
                text += (
                    f'; {topics.SENSING} subscribes to {other.resolved(ns)} instead: its radar_model is not the '
                    f"scenario's '{self.radar_model}' (set {topics.SENSING}'s radar_model: {self.radar_model})"
                )
        self.get_logger().warning(text)

    def refuse_a_second_graph(self) -> None:
        """Two graphs of the same names on one domain (two runs without a namespace started together)
        would take each other's inputs: neither starts, each naming the problem."""
        ns = self.get_namespace()
        names = [name for name, node_ns in self.get_node_names_and_namespaces() if node_ns == ns]
        twice = sorted({name for name in names if names.count(name) > 1} & {topics.SIM, *topics.ONBOARD})
        if twice:
            raise ParameterError(
                f'{", ".join(twice)} run twice in namespace {ns} on this ROS domain: another '
                'graph of the same names is starting; give each its own namespace '
                '(run --namespace uav2) or ROS_DOMAIN_ID'
            )

    def on_timer(self) -> None:
        now = time.monotonic()
        if not self.started:
            self.refuse_a_second_graph()
            if self.ready_since is None and self.graph_ready():
                self.ready_since = now
            # Discovery is pairwise: what the simulator sees, the other nodes see a moment later.
            if self.ready_since is not None and now >= max(self.start_at, self.ready_since + 0.5):
                if not self.recorder_ready(now):
                    return
                self.started = True
                self.pub_eve.publish(self.eve_path())
                self.publish_slot()
            return
        if self.finished:
            return
        if self.params.lockstep:
            self.check_graph(now)
            if self.degraded_reason is None:
                reason = self.broken_loop(now)
                if reason is None:
                    return
                self.degraded_reason = reason
                self.get_logger().warning(
                    f'{reason}: the UAV holds and slots advance every {self.dt:g} s of wall '
                    'time until every onboard node is back'
                )
            if now - self.slot_published_at >= self.dt:
                if self.commands_in(self.world.slot + 1) and self.loop_healthy():
                    self.resume_lockstep()
                else:
                    self.degraded_slots += 1
                self.step()
        elif not self.run_complete():
            if not self.commands_in(self.world.slot + 1):
                self.late_slots += 1
            self.step()
        else:
            self.step()

    def recorder_ready(self, now: float) -> bool:
        """The recorder has matched every writer, or is not waited for (recorder_wait_s 0), or has
        been waited for long enough (said: the bag may then miss a node that dies early)."""
        wait = self.params.recorder_wait_s
        if self.recorder_matched or wait == 0.0:
            return True
        assert self.ready_since is not None
        if now - self.ready_since < wait:
            return False
        self.get_logger().warning(
            f'the recorder has not said it matched every writer within {wait:g} s: flying anyway '
            '(the bag may miss what a node publishes before the recorder matches it)'
        )
        return True

    def check_graph(self, now: float) -> None:
        """Which onboard nodes the ROS graph lacks (a node that exits leaves it at once; one that is
        killed stays until its DDS lease runs out, about 20 s: the lockstep timeout catches that)."""
        if self.params.graph_check and now - self.graph_checked_at >= _GRAPH_CHECK_S:
            self.graph_checked_at = now
            present = set(self.get_node_names_and_namespaces())
            self.missing_nodes = {name for name, node_ns in self.node_ns.items() if (name, node_ns) not in present}

    def broken_loop(self, now: float) -> str | None:
        """Why lockstep cannot go on now, or None."""
        if self.missing_nodes:
            return f'onboard node(s) {", ".join(sorted(self.missing_nodes))} left the ROS graph'
        if now - self.slot_published_at > self.params.lockstep_timeout_s:
            self.timeouts += 1
            return f'no waypoint for slot {self.world.slot + 1} within {self.params.lockstep_timeout_s:g} s'
        return None

    def loop_healthy(self) -> bool:
        """Every onboard node is in the graph and has done its part of the current slot, none in ERROR."""
        n = self.world.slot
        return not self.missing_nodes and all(
            self.reported.get(name, -1) >= n + ahead for name, ahead in self.leads.items()
        )

    def resume_lockstep(self) -> None:
        self.get_logger().info(
            f'every onboard node is back at slot {self.world.slot}: lockstep again '
            f'({self.degraded_slots} degraded slots so far)'
        )
        self.degraded_reason = None

    def on_diagnostics(self, data: bytes) -> None:
        # Raw: only the stamp and each status's name and level are read (isac_common.cdr), not the
        # key-value figures, which rclpy would otherwise turn into Python objects four times a slot.
        parsed = diagnostic_levels(data, topics.DIAGNOSTICS_MAX_STATUSES)
        if parsed is None:
            self.malformed_diagnostics += 1
            return
        sec, nanosec, statuses = parsed
        slot = slot_of(sec + nanosec * 1e-9, self.dt)
        for status_name, level in statuses:
            if status_name == self.recorder_key and level == _OK_LEVEL:
                self.recorder_matched = True
                continue
            # A node in ERROR is not doing its part (a planner holding in its failsafe, a tracker
            # blind for a period), nor one in STALE (alive, waiting for its inputs): neither counts
            # as back.
            name = self.onboard_keys.get(status_name)  # another UAV's nodes report here too
            if name is None:
                continue
            if slot > self.world.slot + self.leads[name]:
                # No node can have done a slot the simulator has not published yet: a status from
                # further ahead is no heartbeat (anyone may publish on /diagnostics).
                self.implausible_statuses += 1
                continue
            self.heard[name] = max(slot, self.heard.get(name, -1))  # alive (a stall is silence)
            if level not in (_ERROR_LEVEL, _STALE_LEVEL) and slot > self.reported.get(name, -1):
                self.reported[name] = slot

    def on_waypoint(self, data: bytes) -> None:
        self._take_waypoint(data, self.waypoints)

    def on_jammer_waypoint(self, data: bytes) -> None:
        """The jammer's waypoint for its flight controller, taken as the ISAC UAV's is."""
        self._take_waypoint(data, self.jammer_waypoints)

    def _take_waypoint(self, data: bytes, held: dict[int, np.ndarray]) -> None:
        # Raw: the stamp and x-y read from the bytes (isac_common.cdr), not rclpy's objects.
        waypoint = pose_slot_xy(data, self.dt)
        if waypoint is None:
            self.malformed_waypoints += 1
            return
        slot, xy = waypoint
        if slot <= self.world.slot:
            return  # late for its slot: real time moved on (counted there)
        if slot in held:
            # The first waypoint for a slot stands, as an onboard node's first input does: a second
            # writer on the topic must not steer the UAV by sending later.
            if not np.array_equal(held[slot], xy, equal_nan=True):
                self.conflicting_waypoints += 1
            return
        held[slot] = xy
        self.step_if_due(slot)

    def on_jammer_command(self, msg) -> None:
        """The jammer's power for its radio (link/jammer); the world takes it only in [0, p_max]."""
        try:
            command = read_command(msg, self.dt)
        except MalformedCloud:
            self.malformed_jammer_commands += 1
            return
        sys_ = self.scenario.system
        if command_problem(command, sys_.area_x_m, sys_.area_y_m, jamming.max_power_w(self.scenario.jammer)):
            # Refused before it takes the slot's place: a genuine command after it still counts.
            self.invalid_jammer_commands += 1
            return
        if command.slot <= self.world.slot:
            return  # late for its slot
        if command.slot in self.jammer_powers:
            # The first stands, as for the waypoints: a second writer must not set the power by sending later.
            if self.jammer_powers[command.slot] != command.power_w:
                self.conflicting_jammer_commands += 1
            return
        self.jammer_powers[command.slot] = command.power_w
        self.step_if_due(command.slot)

    def commands_in(self, slot: int) -> bool:
        """Every vehicle's command for ``slot`` has come: the ISAC UAV's waypoint, and with a jammer
        its waypoint and its power."""
        if slot not in self.waypoints:
            return False
        return self.jammer_ns is None or (slot in self.jammer_waypoints and slot in self.jammer_powers)

    def step_if_due(self, slot: int) -> None:
        """Lockstep: the next slot starts once every command for it is in."""
        if not (self.params.lockstep and self.started and slot == self.world.slot + 1 and self.commands_in(slot)):
            return
        if self.degraded_reason is not None:
            if not self.loop_healthy():
                return  # a failsafe hold while a node is still down: taken at the next real-time step
            self.resume_lockstep()
        self.step()

    def run_complete(self) -> bool:
        """Slot N - 1 was the last: no slot N is flown, and no waypoint for it can be late."""
        return self.world.slot + 1 >= self.scenario.run.slots

    def step(self) -> None:
        """Slot n + 1 with whatever commands for it came (none: a vehicle holds)."""
        if self.run_complete():
            self.finished = True
            self.exit_requested = bool(self.params.exit_when_done)
            self.write_counters()
            self.get_logger().info(
                f'done: {self.scenario.run.slots} slots, {self.timeouts} lockstep timeouts, '
                f'{self.degraded_slots} degraded slots, {self.late_slots} late slots'
            )
            return
        nxt = self.world.slot + 1
        self.world.advance(
            self.waypoints.pop(nxt, None), self.jammer_waypoints.pop(nxt, None), self.jammer_powers.pop(nxt, None)
        )
        for held in (self.waypoints, self.jammer_waypoints, self.jammer_powers):
            for old in [k for k in held if k <= nxt]:
                del held[old]  # commands for slots already flown: no use left
        self.publish_slot()
        self.check_stalls()

    def check_stalls(self) -> None:
        """An onboard node that has sent no status for ``stall_restart_slots`` slots while the
        simulator flew on is alive or not, but not doing its part: stopped, deadlocked, or left
        inactive or finalized by a lifecycle call from outside. Logged once a period, with the
        node's name, for run to restart it."""
        limit = self.params.stall_restart_slots
        if not limit:
            return
        n = self.world.slot
        for name, ahead in self.leads.items():
            since = max(self.heard.get(name, -1), self.stall_declared.get(name, -1))
            if n + ahead - since > limit:
                self.stall_declared[name] = n + ahead
                self.stall_declarations += 1
                self.get_logger().warning(
                    f'{STALL_TEXT}{name} has sent no status for {n + ahead - since} slots '
                    f'(limit stall_restart_slots = {limit}): it needs a restart'
                )

    def counters(self) -> dict[str, int]:
        """What the simulator itself counted (also on its /diagnostics status)."""
        # Named in isac_common.counters.SIM (the summary reports them), but slots_flown: work done, not a loss.
        return {
            'slots_flown': self.world.slot + 1 if self.started else 0,
            'lockstep_timeouts': self.timeouts,
            'late_slots': self.late_slots,
            'degraded_slots': self.degraded_slots,
            'malformed_diagnostics': self.malformed_diagnostics,
            'malformed_waypoints': self.malformed_waypoints,
            'implausible_statuses': self.implausible_statuses,
            'conflicting_waypoints': self.conflicting_waypoints,
            'stall_declarations': self.stall_declarations,
            'malformed_jammer_commands': self.malformed_jammer_commands,
            'invalid_jammer_commands': self.invalid_jammer_commands,
            'conflicting_jammer_commands': self.conflicting_jammer_commands,
        }

    def write_counters(self) -> None:
        """Into ``counters_file``, whole or not at all (a full disk loses the file, not the run)."""
        if not self.params.counters_file:
            return
        import json
        import os

        path = self.params.counters_file
        try:
            with open(path + '.tmp', 'w') as f:
                json.dump(self.counters(), f)
            os.replace(path + '.tmp', path)
        except OSError as exc:
            self.get_logger().error(f'could not write {path}: {exc}')

    def finish_work(self) -> None:
        """At its stop, before its DDS entities go (run_node): its counters, for the summary."""
        self.write_counters()
        self.counters_written = True

    def destroy_node(self) -> None:
        if not getattr(self, 'counters_written', False):  # destroyed in a test, not by run_node
            self.write_counters()
        super().destroy_node()

    def eve_path(self) -> Path:
        msg = Path()
        msg.header.stamp = slot_stamp(0, self.dt)
        msg.header.frame_id = WORLD_FRAME
        msg.poses = [pose_msg(self.scenario.eve_xy(n), 0.0, n, self.dt) for n in range(self.scenario.run.slots + 1)]
        return msg

    def publish_slot(self) -> None:
        obs = self.world.observe()
        n, sys_ = obs.slot, self.scenario.system
        # Every per-slot message goes out as its CDR bytes (isac_common.cdr): rclpy's conversion of
        # the Python objects cost more than the rest of the slot.
        self.pub_clock.publish(clock_cdr(stamp_ns_of(n, self.dt)))
        if obs.feedback is not None:
            fb = obs.feedback
            self.pub_feedback.publish(odometry_cdr(fb.position_xy, fb.velocity_xy, fb.cov, n, self.dt))
        if obs.radar_frame is not None:
            self.pub_radar.publish(ofdm_radar.frame_message(obs.radar_frame, stamp_ns_of(n, self.dt), UAV_FRAME))
        else:
            self.pub_radar.publish(
                echo_cloud_cdr(
                    obs.echo_delay_s, obs.echo_doppler_hz, obs.echo_snr_db, stamp_ns_of(n, self.dt), UAV_FRAME
                )
            )
        # The onboard loop's inputs first, then what only the recorder reads: a slot's chain starts
        # as soon as sensing has its echoes and pose.
        self.pub_pose.publish(pose_cdr(obs.uav_xy, sys_.altitude_m, n, self.dt))
        if self.jammer_ns is not None:
            self.pub_jammer_pose.publish(pose_cdr(obs.jammer_xy, self.scenario.jammer.altitude_m, n, self.dt))
        self.slot_published_at = time.monotonic()
        self.pub_truth.publish(
            odometry_cdr(
                model.state_position_xy(obs.bob_state), model.state_velocity_xy(obs.bob_state), None, n, self.dt
            )
        )
        # Eve where the world has her: what the summary computes her leakage from (never from
        # /isac/eve/path, which anyone on the domain could publish to).
        self.pub_truth_eve.publish(
            odometry_cdr(obs.eve_xy, self.scenario.eve_velocity_mps, None, n, self.dt, child_frame='eve')
        )
        if self.jammer_ns is not None:
            truth = JammerCommand(n, obs.jammer_xy, obs.jammer_power_w)
            self.pub_truth_jammer.publish(command_cdr(truth, stamp_ns_of(n, self.dt)))
        if n % 50 == 0:
            self.get_logger().info(f'slot {n}/{self.scenario.run.slots}')
        counters = self.counters()
        del counters['slots_flown']
        self.pub_diag.publish(
            diagnostics_cdr(
                topics.node_key(self.get_namespace(), topics.SIM),
                n,
                self.dt,
                {'slot': n, **counters},
                DiagnosticStatus.WARN if self.degraded_reason else DiagnosticStatus.OK,
                self.degraded_reason or '',
            )
        )


def main(args=None) -> int:
    return run_node(SimNode, args)  # a bad scenario file is a ParameterError: status 2 and its reason


if __name__ == '__main__':
    raise SystemExit(main())
