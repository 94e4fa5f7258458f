"""The installed entry points of the nodes of isac_bringup: the stop signals are taken before their
imports (isac_common.stop_signal)."""

from isac_common.stop_signal import start


def record() -> int:
    return start('isac_bringup.record')


def replay() -> int:
    return start('isac_bringup.replay')


def foxglove_view() -> int:
    return start('isac_bringup.foxglove_view')
