# Generated from the parameter specs in isac_common/params.py; the tests check it matches.
# Every value here is the default. Copy this file and pass it with --params-file to change one.
planner_node:
  ros__parameters:
    # Weight of Bob's rate against Eve's leakage (paper alpha); allowed [0, 1]; may be changed while running
    alpha: 0.5
    # SCA stop: change of the true objective (17) between iterations (paper epsilon) [bit/s]; allowed (0, 1e+09]
    sca_tolerance_bps: 1.0
    # SCA stop: most iterations per slot (paper r_max); allowed [1, 1000]
    sca_max_iterations: 20
    # Solver of the convex subproblem (30): 'exact' solves its optimality conditions directly (isac_planner.subproblem); 'ipopt' and 'sqpmethod' (qrqp) are CasADi NLP solvers; allowed one of 'exact', 'ipopt', 'sqpmethod'
    solver: 'exact'
    # Global check of each slot (isac_planner.certificate): branch and bound over the feasible disk for an upper bound on the optimum of (17), at most this many boxes; the gap to the flown point goes to /diagnostics as optimality_gap_bps, and where it finds a point better by more than certificate_tolerance_bps, SCA runs again from there (the greedy planner's problem (17) only; a horizon mode reports NaN). 0: off (the paper's planner) [boxes]; allowed [0, 1000000]; may be changed while running
    certificate_max_boxes: 0
    # The global check stops once its bound is within this of the best point found (1e-3 Mbit/s) [bit/s]; allowed (0, 1e+09]; may be changed while running
    certificate_tolerance_bps: 1000.0
    # Receding horizon: plan q[n+1..n+H] at once, maximising the sum of the slots' objectives, and fly the first (1: the paper's greedy slot) [slots]; allowed [1, 50]; may be changed while running
    horizon_slots: 1
    # SCA stop with horizon_slots > 1: most iterations per slot. The plan carries over to the next slot as its start, so each slot goes on with the last one's optimisation (20 instead of 5: p99 solve time 3x, secrecy the same within its noise; docs/benchmarks.md); allowed [1, 1000]; may be changed while running
    horizon_sca_max_iterations: 5
    # Bob's rate term: 'mean' at his predicted mean (the paper); 'expected' over his Gaussian prediction (5 unscented points of its position covariance); allowed one of 'mean', 'expected'; may be changed while running
    objective: 'mean'
    # The planner's assumed std of Eve's position about her known path, per axis (0: the path is exact, as in the paper) [m]; allowed [0, 1000]; may be changed while running
    eve_position_std_m: 0.0
    # With eve_position_std_m > 0: 'expected' leakage over her Gaussian (5 unscented points) or 'worst_case' over her 95 % confidence disk (radius 2.45 eve_position_std_m: the leakage at its nearest point); allowed one of 'expected', 'worst_case'; may be changed while running
    eve_model: 'expected'
    # Failsafe: once Bob's newest prediction is more than this many slots old, the planner stops waiting for it, holds position and reports ERROR until a fresh one arrives [slots]; allowed [1, 100000]; may be changed while running
    max_prediction_age_slots: 3
    # Longest Eve path accepted on /isac/eve/path (a longer one is refused before it is read; the simulator sends run.slots + 1 poses) [poses]; allowed [1, 10000000]
    max_eve_path_poses: 50000
    # 'none': the paper's planner, as if its radar did not depend on where it flies; 'bob': each waypoint kept where the next range measurement (its information at the SNR the radar equation gives there, under radar.model: waveform) holds Bob's predicted position error under max_bob_position_std_m; 'eve' (with eve.source: tracked): while Eve's track is not usable, the waypoint whose next echo tells most of her, within eve_search_share of the slot's expected objective (isac_planner.find_eve); 'both': the two together (each needs solver exact and the greedy mean mode); allowed one of 'none', 'bob', 'eve', 'both'; may be changed while running
    sensing: 'none'
    # With sensing: eve or both: the share of the slot's best expected objective (17), over Eve's particle cloud, that the planner may give up to fly where her next echo tells most; allowed [0, 1]; may be changed while running
    eve_search_share: 0.01
    # With sensing: bob: the bound on Bob's position error (square root of the trace of his position covariance) after the next measurement, from its least favourable direction [m]; allowed (0, 10000]; may be changed while running
    max_bob_position_std_m: 3.0
    # With sensing: bob or both and tracker.measurement: range_doppler: 1 counts the range rate's information on Bob too (a second plan, taken where the two together hold the bound and its objective is no lower, isac_planner.keep_sensing); 0: the range's alone; allowed [0, 1]; may be changed while running
    bob_range_rate: 1
