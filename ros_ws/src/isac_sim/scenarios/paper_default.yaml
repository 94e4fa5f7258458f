# The paper's Section V setting. Values the paper does not state are chosen here (see README):
# N = 300 slots (30 s), Eve's path, p_0 (system.tx_power_dbm), the turn of Bob's road.
name: paper-default
run:
  slots: 300
  seed: 1
  bob_process_noise: 1
  # The truth's motion noise per slot and axis: the paper's sigma_x and sigma_v, as the tracker
  # assumes (tracker.sigma_*); set one without the other to study a filter that is wrong.
  bob_position_noise_std_m: 1.0
  bob_velocity_noise_std_mps: 0.5
  echo_noise_std_m: 2.0
  feedback_position_std_m: 1.0
  feedback_velocity_std_mps: 0.5
  clutter_echoes: 0
bob_start_xy: [350.0, 470.0]
bob_velocity_mps: [10.0, 10.0]
# Bob's road turns right by 45 degrees at slot 75: the RMSE spike the paper shows near slot 79.
bob_turns:
  - {slot: 75, velocity_mps: [14.142135623730951, 0.0]}
# Eve walks north-west from (650, 300) at 5 m/s: a fixed path the UAV knows in advance.
eve_start_xy: [650.0, 300.0]
eve_velocity_mps: [-3.0, 4.0]
# uav_start_xy left out: the midpoint between Bob and Eve, as in the paper.
planner:
  alpha: 0.5
