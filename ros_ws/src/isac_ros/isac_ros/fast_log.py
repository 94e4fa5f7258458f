"""A warning to the ROS log (console, /rosout, log file) without rclpy's caller lookup.

``RcutilsLogger.log`` finds its caller with ``inspect.getframeinfo`` and ``os.path.realpath`` on
every call, filters or not: about 1.7 ms in a node process, and seconds in a process that holds
three nodes and other busy threads (each of the many ``lstat`` calls gives the GIL away and waits
up to the 5 ms switch interval to get it back): the replay test's fresh nodes missed their
inputs' deadlines while logging that they had missed them. This logs the same line, with the
caller's function, file and line from its frame, through the same rcutils call that ``log`` ends
in. Falls back to the public API where that call is missing (another rclpy)."""

from __future__ import annotations

import sys

from rclpy.impl.logging_severity import LoggingSeverity

try:
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    _rcutils_log = _rclpy.rclpy_logging_rcutils_log
except (ImportError, AttributeError):  # pragma: no cover - not on rclpy of Jazzy
    _rcutils_log = None


def log_warning(logger, text: str) -> None:
    if _rcutils_log is None:
        logger.warning(text)
        return
    if not logger.is_enabled_for(LoggingSeverity.WARN):
        return
    caller = sys._getframe(1)
    _rcutils_log(
        LoggingSeverity.WARN, logger.name, text, caller.f_code.co_name, caller.f_code.co_filename, caller.f_lineno
    )
