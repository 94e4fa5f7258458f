"""record: subscribes to every topic of the contract (isac_common.topics), in its namespace, and
writes what arrives, raw CDR, to a bag.

Usage: ``record --out BAG_FOLDER [--append] [--without-radar-frames]`` (ros2 run isac_bringup
record --out ...). SIGINT (Ctrl-C), SIGTERM or SIGHUP closes the bag cleanly; a kill leaves the
MCAP readable up to its last chunk. ``--append`` continues a bag whose recorder died, in its next
storage file. ``--without-radar-frames`` leaves out isac/radar/frame (radar.model: waveform), which
is most of a bag: 112 KiB a slot at the default numerology, against some 10 KiB for the rest.
"""

from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node

from isac_common import cdr, topics
from isac_ros.qos import publisher, subscription
from isac_ros.ros_convert import HARDWARE_ID
from isac_ros.ros_params import run_node
from isac_common.topics import CONTRACT

from .bag import BagError, BagWriter


# What a restarted recorder logs once every writer of the contract is matched, and then once
# every topic of the bag's earlier files has handed it a message again: each writer has matched
# it from its side too and is sending its history. run waits for both before it stops the nodes
# (their histories go with them), which then wait for the recorder's acknowledgements.
MATCHED_TEXT = 'matched every writer'
HISTORY_TEXT = 'received the history of every topic'
MATCH_POLL_S = 0.1
WRITE_ERROR_TEXT = 'cannot write the bag: '
LOST_CAUSE = 'not received: dropped by its writer before the recorder took it (DDS sample lost)'
LOSS_STATUS_PERIOD_S = 1.0  # the recorder's status on /diagnostics, while it has lost anything
_OK, _WARN = 0, 1


class Recorder(Node):
    def __init__(
        self,
        writer: BagWriter,
        left_out: frozenset[topics.Topic] = frozenset(),
        jammer_namespace: str | None = None,
        **kwargs,
    ) -> None:
        super().__init__('recorder', **kwargs)
        self.left_out = left_out
        self.writer = writer
        self.messages_taken = 0  # run_node takes what is still queued on a stop until this stops growing
        self.write_error_said = False
        self.subscriptions_by_topic = {}
        self.clock_topic = self.resolve_topic_name(topics.CLOCK.name)
        # A jammer run (jammer_namespace): the jammer vehicle's topics too, in its namespace, and the link.
        fleet = topics.JAMMER_CONTRACT if jammer_namespace is not None else ()
        for topic in CONTRACT + fleet:
            if topic in left_out:
                continue
            # Relative names resolve in the recorder's namespace: run --namespace uav1 records
            # /uav1/isac/..., and /diagnostics (global) with every UAV's statuses.
            if topic.vehicle == topics.JAMMER_VEHICLE:
                assert jammer_namespace is not None
                topic = topic.at(jammer_namespace)
            name = self.resolve_topic_name(topic.name)
            writer.add_topic(name, topic.type_name)
            # raw=True hands over the serialized CDR bytes: no deserialise and re-serialise. The
            # reader's history keeps all: a depth-limited one (the clock's 1, the slot topics' 200)
            # overwrote under load what the recorder had not yet taken, without a word. Kept all, a
            # message can only be lost at its writer (whose own history overwrites what this reader
            # has not acknowledged), and DDS reports each such loss to this reader: counted in
            # on_lost, none unnamed. (What waits to be taken is then bounded by what the writers
            # send while the recorder lags, not by a depth.)
            self.subscriptions_by_topic[topic] = subscription(
                self,
                topic,
                lambda data, t=name: self.on_message(t, data),
                raw=True,
                keep_all=True,
                event_callbacks=SubscriptionEventCallbacks(message_lost=lambda event, t=name: self.on_lost(t, event)),
            )
        self.match_timer = self.create_timer(MATCH_POLL_S, self.check_matched)
        self.dds_lost: dict[str, int] = {}  # per topic: the reader's running total of lost samples
        self.newest_stamp_ns: dict[str, int] = {}
        self.lost_awaiting_next: set[str] = set()  # their span ends at the next message heard
        # What it lost, said on /diagnostics too (a viewer sees it live), stamped with the newest tick.
        self.status_name = topics.node_key(self.get_namespace(), 'recorder')
        self.pub_status = publisher(self, topics.DIAGNOSTICS)
        self.newest_clock_ns = 0
        self.lost_said = 0
        self.create_timer(LOSS_STATUS_PERIOD_S, self.publish_losses)
        # Every contract topic is transient local: each one recorded before comes again.
        self.awaiting_history = writer.earlier_topics & set(writer.types)
        if writer.append and not self.awaiting_history:
            self.get_logger().info(f'{HISTORY_TEXT} (the earlier files hold none)')

    @property
    def lost_total(self) -> int:
        return sum(entry['messages'] for entry in self.writer.lost.values())

    def publish_losses(self) -> None:
        total = self.lost_total
        if total == self.lost_said:
            return
        self.lost_said = total
        pairs = [(topic, str(entry['messages'])) for topic, entry in sorted(self.writer.lost.items())]
        self.pub_status.publish(
            cdr.diagnostic_array_cdr(
                self.newest_clock_ns,
                _WARN,
                self.status_name,
                f'{total} messages not in the bag (received but not written, or sent but not received)',
                HARDWARE_ID,
                pairs,
            )
        )
        self.get_logger().warning(
            f'{total} messages not in the bag so far: ' + ', '.join(f'{topic} {count}' for topic, count in pairs)
        )

    def check_matched(self) -> None:
        """Log MATCHED_TEXT once each topic has matched as many writers as the contract names.

        This is the recorder's side of each match; a writer sends its history once it has matched
        the recorder from its own side, which HISTORY_TEXT shows."""
        # The recorder's own status writer is one of the /diagnostics writers it sees. Of the radar
        # inputs only the run's model has a writer (the recorder does not know which): one of them
        # is enough, and none when one was left out.
        counts = {topic: sub.get_publisher_count() for topic, sub in self.subscriptions_by_topic.items()}
        radar = set(topics.RADAR_INPUT.values())
        if all(
            count >= len(topic.publishers) + (topic is topics.DIAGNOSTICS)
            for topic, count in counts.items()
            if topic not in radar
        ) and (radar & self.left_out or any(counts.get(topic, 0) >= 1 for topic in radar)):
            self.get_logger().info(f'{MATCHED_TEXT} of {len(self.subscriptions_by_topic)} topics')
            self.match_timer.cancel()
            # Said on /diagnostics too: the simulator waits for it before slot 0 (recorder_wait_s).
            self.pub_status.publish(
                cdr.diagnostic_array_cdr(self.newest_clock_ns, _OK, self.status_name, MATCHED_TEXT, HARDWARE_ID, [])
            )

    def on_lost(self, topic: str, event) -> None:
        """DDS says samples of ``topic`` were lost to this reader: counted, with the span where the
        loss was noticed (the newest message heard so far, and the next one). The report can come
        after later messages were taken, so it is no exact slot range of the lost ones."""
        change = int(event.total_count) - self.dds_lost.get(topic, 0)
        self.dds_lost[topic] = int(event.total_count)
        if change > 0:
            self.writer.count_lost(topic, change, self.newest_stamp_ns.get(topic), LOST_CAUSE)
            self.lost_awaiting_next.add(topic)

    def on_message(self, topic: str, data: bytes) -> None:
        self.messages_taken += 1
        stamp = cdr.clock_stamp(data)  # the leading Time of a Clock, or of any contract message's header
        if stamp is not None and stamp[0] >= 0:
            stamp_ns = stamp[0] * 1_000_000_000 + stamp[1]
            self.newest_stamp_ns[topic] = max(self.newest_stamp_ns.get(topic, 0), stamp_ns)
            if topic == self.clock_topic:
                self.newest_clock_ns = max(self.newest_clock_ns, stamp_ns)
            if topic in self.lost_awaiting_next:
                self.lost_awaiting_next.discard(topic)
                self.writer.count_lost(topic, 0, stamp_ns, LOST_CAUSE)
        if self.awaiting_history and topic in self.awaiting_history:
            self.awaiting_history.discard(topic)
            if not self.awaiting_history:
                self.get_logger().info(HISTORY_TEXT)
        # The receive time on the node's clock, as rosbag2 logs it. On wall time that clock is the
        # system clock, read here without the Time object rclpy builds (about 15 us a message).
        clock = self.get_clock()
        self.writer.write(topic, data, clock.now().nanoseconds if clock.ros_time_is_active else time.time_ns())
        if self.writer.write_error is not None and not self.write_error_said:
            # Once: the flight goes on untouched, and every message from here on is counted lost.
            self.write_error_said = True
            self.get_logger().error(
                f'{WRITE_ERROR_TEXT}{self.writer.write_error}: the messages from here on are counted as lost, not kept'
            )


def main(args=None) -> int:
    argv = rclpy.utilities.remove_ros_args(args if args is not None else sys.argv)[1:]
    parser = argparse.ArgumentParser(prog='record', description=__doc__)
    parser.add_argument('--out', required=True, help='bag folder to create (must not exist or be empty)')
    parser.add_argument(
        '--append', action='store_true', help='add the next storage file to an existing bag (a restarted recorder)'
    )
    parser.add_argument(
        '--without-radar-frames',
        action='store_true',
        help=f'leave {topics.RADAR_FRAME.name} out of the bag (radar.model: waveform; 112 KiB a slot)',
    )
    parser.add_argument(
        '--jammer-namespace',
        default=None,
        metavar='NS',
        help="a two-vehicle run (jammer.enabled): record the jammer vehicle's topics in NS and the link too",
    )
    options = parser.parse_args(argv)
    try:
        writer = BagWriter(options.out, append=options.append)
    except BagError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    recorder = None

    def make() -> Recorder:
        nonlocal recorder
        recorder = Recorder(
            writer,
            frozenset({topics.RADAR_FRAME}) if options.without_radar_frames else frozenset(),
            jammer_namespace=options.jammer_namespace,
        )
        return recorder

    try:
        status = run_node(make, args, done_before_release=False)
    finally:
        try:
            writer.close()
        except BagError as exc:
            print(f'error: {exc}', file=sys.stderr)
            status = 1
    for topic, entry in sorted(writer.lost.items()):
        print(f'lost {entry["messages"]} messages of {topic} ({", ".join(entry["causes"])})', file=sys.stderr)
    repeats = f' ({writer.repeats_skipped} repeats of earlier files skipped)' if writer.repeats_skipped else ''
    if recorder is not None and recorder.awaiting_history:
        print(
            f'warning: no message came again on {", ".join(sorted(recorder.awaiting_history))}, recorded '
            'in the earlier files: their history may be missing from this one',
            file=sys.stderr,
        )
    print(
        f'recorded {sum(writer.counts.values())} messages to {options.out}/{writer.file_name}{repeats}', file=sys.stderr
    )
    return status


if __name__ == '__main__':
    raise SystemExit(main())
