"""Shared test set-up: DDS stays on this machine, in a domain of this test run's own."""

from __future__ import annotations

import os
import pathlib
import sys

# Before anything imports rclpy: loopback discovery only, and a domain picked from the pid so
# that two test runs on one machine do not hear each other. CI sets its own and we keep it.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
os.environ.setdefault('MPLBACKEND', 'Agg')

TOP = pathlib.Path(__file__).resolve().parent.parent
if str(TOP) not in sys.path:
    sys.path.insert(0, str(TOP))  # bench/ (its instance sets) is importable from the tests
INSTALL = TOP / 'ros_ws' / 'install'
PACKAGES = ['isac_common', 'isac_sensing', 'isac_tracker', 'isac_planner', 'isac_sim', 'isac_bringup']
LIBRARY_PACKAGES = {'isac_common'}  # no executables: no lib/<pkg>/ for ros2 run
