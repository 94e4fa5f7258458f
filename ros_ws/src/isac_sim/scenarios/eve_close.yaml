# Eve shadows Bob 60 m behind him and the noise at Eve is 3 dB lower: a hard case for secrecy.
# Fields left out take the paper defaults (isac_sim/world.py, the same values as paper_default.yaml).
name: eve-close
run:
  seed: 3
system:
  noise_eve_dbm: -103.0
eve_start_xy: [310.0, 425.0]
eve_velocity_mps: [10.0, 10.0]
