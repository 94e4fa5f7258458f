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
sensing_node:
  ros__parameters:
    # How echoes are made: 'measurement' (the paper's eq. (4)) or 'waveform' (the frame of eq. (1), processed by the front end); allowed one of 'measurement', 'waveform'
    radar_model: 'measurement'
    # OFDM subcarriers N over the bandwidth B (spacing B / N); allowed [8, 4096]
    radar_subcarriers: 256
    # OFDM symbols M of a slot used for sensing (the coherent processing interval); allowed [2, 4096]
    radar_symbols: 56
    # Cyclic prefix; it must exceed the longest round-trip delay of the area (no inter-symbol interference) [s]; allowed [0, 0.01]
    radar_cyclic_prefix_s: 1.2e-05
    # Receiver noise figure (noise power k T0 B F) [dB]; allowed [0, 40]
    radar_noise_figure_db: 7.0
    # Gain of the transmit and of the receive antenna (monostatic: the same) [dBi]; allowed [-20, 40]
    radar_antenna_gain_dbi: 0.0
    # Bob's radar cross-section (a person or a handset) [dBsm]; allowed [-60, 40]
    radar_bob_rcs_dbsm: 0.0
    # Eve's radar cross-section [dBsm]; allowed [-60, 40]
    radar_eve_rcs_dbsm: 0.0
    # Radar cross-section of each clutter scatterer [dBsm]; allowed [-60, 40]
    radar_clutter_rcs_dbsm: 0.0
    # Design false-alarm probability of the CA-CFAR detector, per cell; allowed [1e-12, 0.1]
    radar_cfar_pfa: 1e-06
    # CFAR guard cells on each side of the cell under test, in range and in Doppler [cells]; allowed [0, 64]
    radar_cfar_guard_cells: 2
    # CFAR training cells beyond the guard cells on each side, in range and in Doppler [cells]; allowed [1, 256]
    radar_cfar_training_cells: 8
    # Most detections kept a slot (the strongest; the rest are cut and counted); allowed [1, 1024]
    radar_max_detections: 16
    # Seed of the QPSK data symbols (the transmitter and the radar receiver share them); allowed [0, 2147483647]
    radar_symbol_seed: 7
planner_node:
  ros__parameters:
    # Half-width of the range gate around Bob's predicted range [m]; allowed (0, 100000]
    sensing_gate_m: 25.0
    # Range noise std published as the Range variance (paper sigma_d) [m]; allowed (0, 10000]
    sensing_sigma_range_m: 2.0
    # Once Bob's newest prediction is more than this many slots old (the tracker is down), stop waiting for it and pick the strongest echo, so that a restarted tracker gets ranges again [slots]; allowed [1, 100000]
    sensing_max_prediction_age_slots: 3
planner_node:
  ros__parameters:
    # How echoes are made: 'measurement' (the paper's eq. (4)) or 'waveform' (the frame of eq. (1), processed by the front end); allowed one of 'measurement', 'waveform'
    radar_model: 'measurement'
    # OFDM subcarriers N over the bandwidth B (spacing B / N); allowed [8, 4096]
    radar_subcarriers: 256
    # OFDM symbols M of a slot used for sensing (the coherent processing interval); allowed [2, 4096]
    radar_symbols: 56
    # Cyclic prefix; it must exceed the longest round-trip delay of the area (no inter-symbol interference) [s]; allowed [0, 0.01]
    radar_cyclic_prefix_s: 1.2e-05
    # Receiver noise figure (noise power k T0 B F) [dB]; allowed [0, 40]
    radar_noise_figure_db: 7.0
    # Gain of the transmit and of the receive antenna (monostatic: the same) [dBi]; allowed [-20, 40]
    radar_antenna_gain_dbi: 0.0
    # Bob's radar cross-section (a person or a handset) [dBsm]; allowed [-60, 40]
    radar_bob_rcs_dbsm: 0.0
    # Eve's radar cross-section [dBsm]; allowed [-60, 40]
    radar_eve_rcs_dbsm: 0.0
    # Radar cross-section of each clutter scatterer [dBsm]; allowed [-60, 40]
    radar_clutter_rcs_dbsm: 0.0
    # Design false-alarm probability of the CA-CFAR detector, per cell; allowed [1e-12, 0.1]
    radar_cfar_pfa: 1e-06
    # CFAR guard cells on each side of the cell under test, in range and in Doppler [cells]; allowed [0, 64]
    radar_cfar_guard_cells: 2
    # CFAR training cells beyond the guard cells on each side, in range and in Doppler [cells]; allowed [1, 256]
    radar_cfar_training_cells: 8
    # Most detections kept a slot (the strongest; the rest are cut and counted); allowed [1, 1024]
    radar_max_detections: 16
    # Seed of the QPSK data symbols (the transmitter and the radar receiver share them); allowed [0, 2147483647]
    radar_symbol_seed: 7
