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
    # Before slot 0, wait up to this long (after the graph is ready) for the recorder's OK status that it has matched every writer (run sets it): a node that dies before the recorder matched its writers takes what it published with it. 0: do not wait [s]; allowed [0, 600]
    recorder_wait_s: 0.0
    # Lockstep: 1: an onboard node missing from the ROS graph makes the run degraded at once; 0: only the lockstep timeout does; allowed [0, 1]
    graph_check: 1
    # Where to write the simulator's own counts (JSON) when it is done or stopped: a record that does not go over DDS, for the run summary. Empty: none; allowed any string
    counters_file: ''
    # An onboard node that sends no status for this many slots while the simulator flies on is declared stalled (logged, for run to restart it): past the 200 slots of its inputs' history it could not catch up exactly. 0: never [slots]; allowed [0, 1000000]
    stall_restart_slots: 200
    # 1: exit after the last slot; 0: stay up, its topics' history still there for a late recorder, until stopped (run does the stopping); allowed [0, 1]
    exit_when_done: 1
