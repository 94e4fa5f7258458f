"""Stop signals (SIGINT, SIGTERM, SIGHUP) taken from the first moment of an entry point's life.

A node's module imports numpy, scipy, casadi and rclpy, which can take seconds on a loaded
machine: a signal that came then used to end the process by its default action (status -15, or a
KeyboardInterrupt traceback) instead of cleanly. Each installed entry point therefore starts in
:func:`start`, which takes the signals first and imports the node's module after; the spin loop
(:func:`isac_ros.ros_params.run_node`) reads the same flag. Imports nothing heavy.
"""

from __future__ import annotations

import importlib
import signal
import threading

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
_requested = threading.Event()


def install() -> threading.Event:
    """Every stop signal only sets the flag returned (the spin loop reads it: rclpy's own handler
    would raise inside whatever callback is running)."""
    for sig in STOP_SIGNALS:
        signal.signal(sig, lambda *_: _requested.set())
    return _requested


def start(module: str, function: str = 'main') -> int:
    """Takes the stop signals, then imports ``module`` (one of ours, named here in code, never
    from outside) and runs its entry function; a stop during the imports ends it with status 0."""
    install()
    entry = getattr(importlib.import_module(module), function)
    if _requested.is_set():
        return 0
    return entry()
