# The paper default with five clutter echoes per slot: the sensing front end's gate must pick Bob's.
# Fields left out take the paper defaults (isac_sim/world.py, the same values as paper_default.yaml).
name: cluttered
run:
  seed: 2
  clutter_echoes: 5
