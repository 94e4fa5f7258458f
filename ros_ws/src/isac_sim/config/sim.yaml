# Generated from the parameter specs in isac_common/params.py; the tests check it matches.
# Every value here is the default. Copy this file and pass it with --params-file to change one.
sim_node:
  ros__parameters:
    # Scenario YAML; empty: the paper default shipped with isac_sim; allowed any string
    scenario_file: ''
    # 1: advance when the next waypoint arrives (deterministic); 0: every dt of wall time; allowed [0, 1]
    lockstep: 1
    # Lockstep: advance anyway after this long without a waypoint (logged) [s]; allowed (0, 3600]
    lockstep_timeout_s: 5.0
    # Wall time to wait before slot 0 (at least; also until every node is discovered). DDS discovery between processes that start together can take about 2 s to complete on all pairs [s]; allowed [0, 600]
    start_delay_s: 3.0
    # Lockstep: 1: an onboard node missing from the ROS graph makes the run degraded at once; 0: only the lockstep timeout does; allowed [0, 1]
    graph_check: 1
    # 1: exit after the last slot; 0: stay up, its topics' history still there for a late recorder, until stopped (run does the stopping); allowed [0, 1]
    exit_when_done: 1
