"""The installed entry point: the stop signals are taken before the node's imports (isac_common.stop_signal)."""

from isac_common.stop_signal import start


def tracker_node() -> int:
    return start('isac_tracker.tracker_node')
