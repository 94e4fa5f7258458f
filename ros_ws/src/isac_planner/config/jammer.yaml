# Generated from the parameter specs in isac_common/params.py; the tests check it matches.
# Every value here is the default. Copy this file and pass it with --params-file to change one.
jammer_node:
  ros__parameters:
    # 1: a jammer UAV flies with the ISAC UAV and its noise counts in both SINRs; 0: the paper (no jammer); allowed [0, 1]
    enabled: 0
    # The jammer's transmit power p_j: its most, with power: planned [dBm]; allowed [-100, 50]
    power_dbm: 10.0
    # 'planned': the jammer's power is a variable of each slot's plan, in [0, power_dbm]; 'fixed': it always sends at power_dbm; allowed one of 'planned', 'fixed'
    power: 'planned'
    # The jammer's altitude H_j (its own: a vertical separation from the ISAC UAV at the paper's H) [m]; allowed (0, 10000]
    altitude_m: 60.0
    # The jammer's largest ground speed [m/s]; allowed (0, 1000]
    v_max_mps: 50.0
    # 1: Bob knows the jamming sequence and cancels it (the literature's upper case: only Eve hears the noise); 0: Bob cannot, and the noise counts in his SINR as in hers; allowed [0, 1]
    bob_cancels: 0
    # On the node graph: the jammer vehicle's ROS namespace (its jammer_node, its pose and waypoint, and the link topic it shares, link/jammer); allowed any string
    namespace: 'uav2'
    # On the node graph: the ISAC vehicle's ROS namespace, where its planner shares link/plan; allowed any string
    isac_namespace: 'uav1'
    # On the node graph: shared state over the link between the vehicles older than this many slots is never used: the ISAC UAV then plans alone (the paper's planner) and the jammer holds, silent, over Eve's last shared estimate, until the link is back [slots]; allowed [0, 1000]
    link_max_age_slots: 2
jammer_node:
  ros__parameters:
    # The run's last slot (run.slots - 1): once it has decided it, the node says 'done:' in its log, for a run of the jammer vehicle alone to end on. 0: never (a run of both vehicles ends on the simulator's word) [slots]; allowed [0, 100000000]
    last_slot: 0
planner_node:
  ros__parameters:
    # 1: a jammer UAV flies with the ISAC UAV and its noise counts in both SINRs; 0: the paper (no jammer); allowed [0, 1]
    jammer_enabled: 0
    # The jammer's transmit power p_j: its most, with power: planned [dBm]; allowed [-100, 50]
    jammer_power_dbm: 10.0
    # 'planned': the jammer's power is a variable of each slot's plan, in [0, power_dbm]; 'fixed': it always sends at power_dbm; allowed one of 'planned', 'fixed'
    jammer_power: 'planned'
    # The jammer's altitude H_j (its own: a vertical separation from the ISAC UAV at the paper's H) [m]; allowed (0, 10000]
    jammer_altitude_m: 60.0
    # The jammer's largest ground speed [m/s]; allowed (0, 1000]
    jammer_v_max_mps: 50.0
    # 1: Bob knows the jamming sequence and cancels it (the literature's upper case: only Eve hears the noise); 0: Bob cannot, and the noise counts in his SINR as in hers; allowed [0, 1]
    jammer_bob_cancels: 0
    # On the node graph: the jammer vehicle's ROS namespace (its jammer_node, its pose and waypoint, and the link topic it shares, link/jammer); allowed any string
    jammer_namespace: 'uav2'
    # On the node graph: the ISAC vehicle's ROS namespace, where its planner shares link/plan; allowed any string
    jammer_isac_namespace: 'uav1'
    # On the node graph: shared state over the link between the vehicles older than this many slots is never used: the ISAC UAV then plans alone (the paper's planner) and the jammer holds, silent, over Eve's last shared estimate, until the link is back [slots]; allowed [0, 1000]
    jammer_link_max_age_slots: 2
