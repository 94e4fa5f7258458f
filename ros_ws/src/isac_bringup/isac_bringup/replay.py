"""replay: publishes a recorded bag's topics again, raw CDR, with their original timing.

    replay BAG [--rate 2.0] [--topics /isac/echoes /isac/uav/pose ...] [--wait-s 10]

``--rate`` scales time (2.0 plays twice as fast); ``/clock`` is replayed from the bag like any
other topic when it is chosen. Topics of the contract are published in the replayer's own
namespace, whichever they were recorded in (``--topics`` names them as the bag does). ``--wait-s`` waits for a subscriber on every chosen topic before
the first message, so that nothing is published into the void. Feeding a flight's echoes, UAV
poses, feedback and Eve's path through fresh sensing, tracker and planner nodes reproduces its
predictions and waypoints.
"""

from __future__ import annotations

import argparse
import sys
import time

import rclpy
import rclpy.executors
from rclpy.node import Node

from isac_common import stop_signal, topics
from isac_ros.qos import SLOT_QOS, qos_of
from isac_ros.ros_params import ACK_WAIT_S, wait_for_acknowledgements

from .bag import BagError, FileRead, read_messages


def load(
    bag: str, topics: list[str] | None, allow_truncated: bool = False, reports: list[FileRead] | None = None
) -> list[tuple[str, str, int, bytes]]:
    """Every chosen message of the bag as (topic, type, log time, cdr), in log-time order."""
    messages = [
        (topic, type_name, log_ns, raw)
        for topic, type_name, log_ns, _, raw in read_messages(
            bag, topics, allow_truncated=allow_truncated, reports=reports
        )
    ]
    messages.sort(key=lambda m: m[2])
    if topics:
        missing = sorted(set(topics) - {m[0] for m in messages})
        if missing:
            raise BagError(f'{bag} has no messages on {", ".join(missing)}')
    return messages


def check_topics(messages) -> None:
    """Every topic's name and type, before any publisher is made: a BagError naming the first that
    is no valid topic name or no known message type (a bag is a file from outside)."""
    from rclpy.validate_full_topic_name import validate_full_topic_name

    seen = set()
    for topic, type_name, _, _ in messages:
        if topic in seen:
            continue
        seen.add(topic)
        try:
            validate_full_topic_name(topic)
        except Exception as exc:  # rclpy's InvalidTopicNameException and its kin
            raise BagError(f'topic {topic[:80]!r} is no valid ROS topic name: {exc}') from None
        try:
            topics.message_class(type_name)
        except (ValueError, ImportError) as exc:
            raise BagError(f'topic {topic!r}: {exc}') from None


class Replayer(Node):
    def __init__(self, messages, **kwargs) -> None:
        super().__init__('replayer', **kwargs)
        self.messages = messages
        self.pubs = {}
        self.unpublishable = 0  # recorded bytes the middleware would not send (counted, skipped)
        self.stop = stop_signal.install()  # SIGINT, SIGTERM, SIGHUP end the replay between messages
        for topic, type_name, _, _ in messages:
            if topic not in self.pubs:
                # A topic of the contract goes out under its own name in the replayer's namespace,
                # whatever namespace it was recorded in: a bag of /uav1 replays into /uav2 with
                # `--ros-args -r __ns:=/uav2`, and into the plain graph without one.
                found = topics.split(topic)
                name, qos = (found[1].name, qos_of(found[1])) if found else (topic, SLOT_QOS)
                self.pubs[topic] = self.create_publisher(topics.message_class(type_name), name, qos)

    def wait_for_subscribers(self, timeout_s: float) -> list[str]:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not self.stop.is_set():
            waiting = [t for t, p in self.pubs.items() if p.get_subscription_count() == 0]
            if not waiting:
                return []
            rclpy.spin_once(self, timeout_sec=0.05)
        return [t for t, p in self.pubs.items() if p.get_subscription_count() == 0]

    def play(self, rate: float) -> int:
        start_wall = time.monotonic()
        start_log = self.messages[0][2]
        played = 0
        for topic, _, log_ns, raw in self.messages:
            due = start_wall + (log_ns - start_log) * 1e-9 / rate
            while (delay := due - time.monotonic()) > 0 and not self.stop.is_set():
                rclpy.spin_once(self, timeout_sec=min(delay, 0.05))
            if self.stop.is_set():
                break
            try:
                self.pubs[topic].publish(raw)  # serialized bytes go out as they were recorded
            except RuntimeError:  # rclpy's RCLError: bytes that are no such message (a hostile bag)
                self.unpublishable += 1
                continue
            played += 1
        return played


def main(args=None) -> int:
    argv = rclpy.utilities.remove_ros_args(args if args is not None else sys.argv)[1:]
    parser = argparse.ArgumentParser(
        prog='replay', description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument('bag', help='bag folder (with metadata.yaml) or .mcap file')
    parser.add_argument('--rate', type=float, default=1.0, help='time scale, > 0 (default 1: original timing)')
    parser.add_argument('--topics', nargs='+', default=None, help='only these topics (default: all)')
    parser.add_argument(
        '--allow-truncated',
        action='store_true',
        help='play a bag whose recorder was killed, up to its last complete chunk',
    )
    parser.add_argument('--wait-s', type=float, default=10.0, help='wait this long for subscribers (default 10 s)')
    options = parser.parse_args(argv)
    if not options.rate > 0:
        print(f'error: --rate = {options.rate} must be > 0', file=sys.stderr)
        return 2
    reports: list[FileRead] = []
    try:
        messages = load(options.bag, options.topics, options.allow_truncated, reports)
    except BagError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    # Under --allow-truncated what could be read is played; what could not is said, and the exit
    # status is 1 when less was played than the bag announces (or a chunk was damaged).
    incomplete = [(r.path, r.problems()) for r in reports if r.problems()]
    for path, problems in incomplete:
        print(f'warning: {path}: ' + '; '.join(problems), file=sys.stderr)
    short = any(
        r.damage or r.skipped_messages or (r.announced is not None and r.messages < r.announced) for r in reports
    )
    if not messages:
        print(f'error: {options.bag} holds no messages', file=sys.stderr)
        return 2
    try:
        check_topics(messages)
    except BagError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    rclpy.init(args=args)
    node = Replayer(messages)
    try:
        unmatched = node.wait_for_subscribers(options.wait_s)
        if unmatched:
            print(
                f'warning: no subscriber on {", ".join(unmatched)} after {options.wait_s:g} s; playing anyway',
                file=sys.stderr,
            )
        count = node.play(options.rate)
        # The last messages leave before the publishers go away: until every subscriber has
        # acknowledged them (bounded, ACK_WAIT_S). A fixed half second lost the last 13 frames of a
        # 50-slot waveform replay on a loaded machine (112 KiB each, still in flight).
        unacknowledged = wait_for_acknowledgements(node)
        if unacknowledged:
            print(
                f'warning: not every subscriber acknowledged what was replayed on {", ".join(unacknowledged)} '
                f'within {ACK_WAIT_S:g} s: its last messages may not have reached them',
                file=sys.stderr,
            )
            short = True
        print(
            f'replayed {count} messages from {options.bag}' + (' (not all it announces)' if short else ''),
            file=sys.stderr,
        )
        if node.unpublishable:
            print(
                f'warning: {node.unpublishable} recorded messages could not be sent (bytes that are no message '
                'of their type): skipped',
                file=sys.stderr,
            )
            short = True
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 1 if short else 0


if __name__ == '__main__':
    raise SystemExit(main())
