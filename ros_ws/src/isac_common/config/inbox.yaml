# Generated from the parameter specs in isac_common/params.py; the tests check it matches.
# Every value here is the default. Copy this file and pass it with --params-file to change one.
/**:
  ros__parameters:
    # An input more than this many slots ahead of the current slot (the clock, or the newest slot done; on sim time plus the slots of wall time since the clock last moved) is refused and counted as future_input; the inbox holds at most 200 (the topics' history depth) + 4x this many slots, a new one evicting the oldest. No input of the graph runs more than 2 slots ahead [slots]; allowed [1, 10000]
    max_future_slots: 10
