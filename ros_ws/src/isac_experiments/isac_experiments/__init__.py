"""isac_experiments: what is done with the simulated closed loop (isac_sim's loop and world)
rather than the loop itself: batch Monte-Carlo runs (batch.py) on Dask (engine.py), the paper's
figures (reproduce.py), the studies (planner_study.py, and doppler_study.py, association_study.py,
eve_study.py run by studies.py), parameter sweeps (sweep.py) and the plots (plots.py). No rclpy."""
