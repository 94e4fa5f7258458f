# The paper default with five clutter echoes per slot: the sensing front end's gate must pick Bob's.
name: cluttered
run:
  slots: 300
  seed: 2
  clutter_echoes: 5
bob_start_xy: [350.0, 470.0]
bob_velocity_mps: [10.0, 10.0]
bob_turns:
  - {slot: 75, velocity_mps: [14.142135623730951, 0.0]}
eve_start_xy: [650.0, 300.0]
eve_velocity_mps: [-3.0, 4.0]
