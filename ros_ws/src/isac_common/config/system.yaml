# Generated from the parameter specs in isac_common/params.py; the tests check it matches.
# Every value here is the default. Copy this file and pass it with --params-file to change one.
/**:
  ros__parameters:
    # Side of the flight area along x (paper L_x) [m]; allowed (0, 1e+06]
    area_x_m: 1000.0
    # Side of the flight area along y (paper L_y) [m]; allowed (0, 1e+06]
    area_y_m: 1000.0
    # Duration of one time slot (paper Delta t) [s]; allowed (0, 10]
    slot_s: 0.1
    # Constant UAV altitude (paper H) [m]; allowed (0, 10000]
    altitude_m: 50.0
    # Largest UAV ground speed (paper V_max) [m/s]; allowed (0, 1000]
    v_max_mps: 50.0
    # Channel power gain at 1 m (paper rho_0) [dB]; allowed [-200, 0]
    rho0_db: -60.0
    # Noise power at Bob (paper sigma^2) [dBm]; allowed [-250, 50]
    noise_bob_dbm: -100.0
    # Noise power at Eve (paper sigma_e^2) [dBm]; allowed [-250, 50]
    noise_eve_dbm: -100.0
    # Channel bandwidth (paper B) [Hz]; allowed (0, 1e+12]
    bandwidth_hz: 1000000.0
    # UAV transmit power (paper p_0; not stated there, chosen) [dBm]; allowed [-100, 60]
    tx_power_dbm: 20.0
    # Carrier frequency, for Doppler (not stated in the paper, chosen) [Hz]; allowed (0, 1e+12]
    carrier_hz: 2400000000.0
