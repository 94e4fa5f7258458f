# The secrecy rate against the transmit power p_0 and the weight alpha, on the paper's scenario.
#   scripts/isac-env isac-sweep sweeps/power_alpha.yaml --out out/sweep_power_alpha
# 3 powers x 11 alphas x 3 seeds = 99 runs of 300 slots.
scenario: paper_default
slots: 300
seeds: [1, 2, 3]
axes:
  system.tx_power_dbm: [10, 20, 30]
  planner.alpha: {linspace: [0, 1, 11]}
