# Generated from the parameter specs in isac_common/params.py; the tests check it matches.
# Every value here is the default. Copy this file and pass it with --params-file to change one.
sensing_node:
  ros__parameters:
    # Half-width of the range gate around Bob's predicted range [m]; allowed (0, 100000]
    gate_m: 25.0
    # Range noise std published as the Range variance (paper sigma_d) [m]; allowed (0, 10000]
    sigma_range_m: 2.0
    # Once Bob's newest prediction is more than this many slots old (the tracker is down), stop waiting for it and pick the strongest echo, so that a restarted tracker gets ranges again [slots]; allowed [1, 100000]
    max_prediction_age_slots: 3
