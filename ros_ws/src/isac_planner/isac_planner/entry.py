"""The installed entry point: the stop signals are taken before the node's imports (isac_common.stop_signal)."""

from isac_common.stop_signal import start


def planner_node() -> int:
    return start('isac_planner.planner_node')


def jammer_node() -> int:
    return start('isac_planner.jammer_node')
