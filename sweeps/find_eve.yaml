# Finding Eve (planner.sensing: eve searches for her while her track is not usable; none is the
# paper's planner against her track) with Eve tracked from her echoes and no prior, against the
# search's budget, for ranges alone and with the Doppler.
#   scripts/isac-env isac-sweep sweeps/find_eve.yaml --out runs/sweep_find_eve
# 2 modes x 2 measurements x 3 shares x 3 seeds = 36 runs of 300 slots (the share is inert with none).
scenario: paper_default
slots: 300
seeds: [1, 2, 3]
axes:
  eve.source: [tracked]
  eve.path_fallback: [0]
  tracker.measurement: [range, range_doppler]
  planner.sensing: [none, eve]
  planner.eve_search_share: [0.01, 0.03, 0.1]
