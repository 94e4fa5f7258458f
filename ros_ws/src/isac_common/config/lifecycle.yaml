# Generated from the parameter specs in isac_common/params.py; the tests check it matches.
# Every value here is the default. Copy this file and pass it with --params-file to change one.
/**:
  ros__parameters:
    # Configure and activate at start-up, without a lifecycle manager (1; the node exits with status 2 when its parameters are invalid); 0 starts unconfigured, as ROS managed nodes do, for run, launch or `ros2 lifecycle set` to drive; allowed [0, 1]
    autostart: 0
