# The paper's scenario with a friendly jammer UAV (docs/jammer.md): the jammer section's defaults,
# switched on. For ros2 launch isac_bringup isac_uav.launch.py namespace:=uav1 jammer:=true
# scenario:=$(ros2 pkg prefix isac_sim)/share/isac_sim/scenarios/jammer.yaml (run builds the same
# from --set jammer.enabled=1). Fields left out take the paper defaults.
name: paper-jammer
jammer:
  enabled: 1
