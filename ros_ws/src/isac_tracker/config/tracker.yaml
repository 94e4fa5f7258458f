# Generated from the parameter specs in isac_common/params.py; the tests check it matches.
# Every value here is the default. Copy this file and pass it with --params-file to change one.
tracker_node:
  ros__parameters:
    # Process noise std of Bob x position per slot (paper sigma_x) [m]; allowed (0, 1000]
    sigma_x_m: 1.0
    # Process noise std of Bob y position per slot (paper sigma_y) [m]; allowed (0, 1000]
    sigma_y_m: 1.0
    # Process noise std of Bob x velocity per slot (paper sigma_vx) [m/s]; allowed (0, 1000]
    sigma_vx_mps: 0.5
    # Process noise std of Bob y velocity per slot (paper sigma_vy) [m/s]; allowed (0, 1000]
    sigma_vy_mps: 0.5
    # Range measurement noise std (paper sigma_d); used when a Range message carries variance 0 [m]; allowed (0, 10000]
    sigma_range_m: 2.0
    # What the EKF updates with: 'range' (the paper) or 'range_doppler' (range and range rate from the echo's Doppler, a 2-d update; needs the UAV's velocity, taken from its poses of this slot and the last); allowed one of 'range', 'range_doppler'
    measurement: 'range'
    # Doppler noise std the filter assumes (range_doppler); the default is that of one slot's coherent integration (run.echo_doppler_std_hz) [Hz]; allowed (0, 1e+06]
    sigma_doppler_hz: 2.89
    # Which echo updates Bob's track: 'nearest' (the one whose range is nearest his predicted range, the paper's setting) or 'pda' (probabilistic data association over every echo in sensing's gate, weighted by its likelihood against clutter); allowed one of 'nearest', 'pda'
    association: 'nearest'
    # PDA: clutter echoes per metre of range (default: cluttered.yaml's 5 a slot over the area's ranges) [1/m]; allowed (0, 1000]
    clutter_density_per_m: 0.00366
    # PDA with range_doppler: the range-rate interval clutter spreads over (its density there is uniform); default: 6 std of the simulator's 50 Hz [m/s]; allowed (0, 10000]
    clutter_range_rate_width_mps: 18.74
    # PDA: probability that Bob's echo is among the slot's echoes; allowed (0, 1]
    detection_probability: 0.99
    # Slots per tracking period; Bob feeds back at each start [slots]; allowed [1, 100000]
    tracking_period_slots: 10
    # Innovation gate: chi-square probability (1 dof) above which a range is rejected; 0 turns the gate off; allowed [0, 1)
    gate_probability: 0.0
    # Std of the position in a feedback report that carries no covariance [m]; allowed (0, 10000]
    init_position_std_m: 1.0
    # Std of the velocity in a feedback report that carries no covariance [m/s]; allowed (0, 1000]
    init_velocity_std_mps: 0.5
planner_node:
  ros__parameters:
    # Process noise std of Bob x position per slot (paper sigma_x) [m]; allowed (0, 1000]
    tracker_sigma_x_m: 1.0
    # Process noise std of Bob y position per slot (paper sigma_y) [m]; allowed (0, 1000]
    tracker_sigma_y_m: 1.0
    # Process noise std of Bob x velocity per slot (paper sigma_vx) [m/s]; allowed (0, 1000]
    tracker_sigma_vx_mps: 0.5
    # Process noise std of Bob y velocity per slot (paper sigma_vy) [m/s]; allowed (0, 1000]
    tracker_sigma_vy_mps: 0.5
    # Range measurement noise std (paper sigma_d); used when a Range message carries variance 0 [m]; allowed (0, 10000]
    tracker_sigma_range_m: 2.0
    # What the EKF updates with: 'range' (the paper) or 'range_doppler' (range and range rate from the echo's Doppler, a 2-d update; needs the UAV's velocity, taken from its poses of this slot and the last); allowed one of 'range', 'range_doppler'
    tracker_measurement: 'range'
    # Doppler noise std the filter assumes (range_doppler); the default is that of one slot's coherent integration (run.echo_doppler_std_hz) [Hz]; allowed (0, 1e+06]
    tracker_sigma_doppler_hz: 2.89
    # Which echo updates Bob's track: 'nearest' (the one whose range is nearest his predicted range, the paper's setting) or 'pda' (probabilistic data association over every echo in sensing's gate, weighted by its likelihood against clutter); allowed one of 'nearest', 'pda'
    tracker_association: 'nearest'
    # PDA: clutter echoes per metre of range (default: cluttered.yaml's 5 a slot over the area's ranges) [1/m]; allowed (0, 1000]
    tracker_clutter_density_per_m: 0.00366
    # PDA with range_doppler: the range-rate interval clutter spreads over (its density there is uniform); default: 6 std of the simulator's 50 Hz [m/s]; allowed (0, 10000]
    tracker_clutter_range_rate_width_mps: 18.74
    # PDA: probability that Bob's echo is among the slot's echoes; allowed (0, 1]
    tracker_detection_probability: 0.99
    # Slots per tracking period; Bob feeds back at each start [slots]; allowed [1, 100000]
    tracker_tracking_period_slots: 10
    # Innovation gate: chi-square probability (1 dof) above which a range is rejected; 0 turns the gate off; allowed [0, 1)
    tracker_gate_probability: 0.0
    # Std of the position in a feedback report that carries no covariance [m]; allowed (0, 10000]
    tracker_init_position_std_m: 1.0
    # Std of the velocity in a feedback report that carries no covariance [m/s]; allowed (0, 1000]
    tracker_init_velocity_std_mps: 0.5
