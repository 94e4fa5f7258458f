# Planning that keeps sensing (planner.sensing: none is the paper's planner, bob the tracking-aware
# one at the default 3 m bound) against alpha, on the waveform model at the paper's 1 MHz.
#   scripts/isac-env isac-sweep sweeps/sensing_alpha.yaml --out runs/sweep_sensing_alpha
# 2 modes x 5 alphas x 3 seeds = 30 runs of 300 slots.
scenario: paper_default
slots: 300
seeds: [1, 2, 3]
axes:
  radar.model: [waveform]
  planner.sensing: [none, bob]
  planner.alpha: {linspace: [0, 1, 5]}
