# Eve shadows Bob 60 m behind him and the noise at Eve is 3 dB lower: a hard case for secrecy.
name: eve-close
run:
  slots: 300
  seed: 3
system:
  noise_eve_dbm: -103.0
bob_start_xy: [350.0, 470.0]
bob_velocity_mps: [10.0, 10.0]
eve_start_xy: [310.0, 425.0]
eve_velocity_mps: [10.0, 10.0]
