# Generated from the parameter specs in isac_common/params.py; the tests check it matches.
# Every value here is the default. Copy this file and pass it with --params-file to change one.
tracker_node:
  ros__parameters:
    # 'known_path': Eve's trajectory is known (isac/eve/path, the paper); 'tracked': she is tracked from her echoes and the planner uses her predicted position (isac/eve/predicted); the simulator then gives her an echo; allowed one of 'known_path', 'tracked'
    eve_source: 'known_path'
    # Centre of a prior region for Eve's start, x (with prior_std_m > 0) [m]; allowed [-1e+06, 1e+06]
    eve_prior_x_m: 0.0
    # Centre of a prior region for Eve's start, y [m]; allowed [-1e+06, 1e+06]
    eve_prior_y_m: 0.0
    # Std per axis of the prior region for Eve's start; 0: none, she may be anywhere in the area [m]; allowed [0, 1e+06]
    eve_prior_std_m: 0.0
    # Particles of Eve's track: a single moving radar sees her on a ring of ranges, which a Gaussian cannot hold; allowed [100, 100000]
    eve_particles: 2000
    # Seed of the particle filter's draws (graph and batch loop alike); allowed [0, 2147483647]
    eve_particle_seed: 0
    # Std per axis of Eve's velocity at the start (a pedestrian) [m/s]; allowed (0, 100]
    eve_init_velocity_std_mps: 2.0
    # Std per axis and slot of Eve's position in the track's motion model [m]; allowed (0, 100]
    eve_position_noise_std_m: 0.3
    # Std per axis and slot of Eve's velocity in the track's motion model [m/s]; allowed (0, 100]
    eve_velocity_noise_std_mps: 0.2
    # Probability that Eve's echo is among a slot's other echoes; allowed (0, 1)
    eve_detection_probability: 0.9
    # Eve's track is used while its position std (largest axis) is at most this [m]; allowed (0, 10000]
    eve_max_position_std_m: 10.0
    # Eve's track is dropped (reported) and started again from the next echoes after this many slots in a row whose echoes it does not explain (the density it predicts for her echo at each of them below the clutter's): a wide track is kept, a wrong one is not [slots]; allowed [1, 100000]
    eve_lost_slots: 10
    # 1: while Eve's track is not usable, the planner takes her known path if it has one; 0 (or no path): her last usable estimate, held; allowed [0, 1]
    eve_path_fallback: 1
planner_node:
  ros__parameters:
    # 'known_path': Eve's trajectory is known (isac/eve/path, the paper); 'tracked': she is tracked from her echoes and the planner uses her predicted position (isac/eve/predicted); the simulator then gives her an echo; allowed one of 'known_path', 'tracked'
    eve_source: 'known_path'
    # Centre of a prior region for Eve's start, x (with prior_std_m > 0) [m]; allowed [-1e+06, 1e+06]
    eve_prior_x_m: 0.0
    # Centre of a prior region for Eve's start, y [m]; allowed [-1e+06, 1e+06]
    eve_prior_y_m: 0.0
    # Std per axis of the prior region for Eve's start; 0: none, she may be anywhere in the area [m]; allowed [0, 1e+06]
    eve_prior_std_m: 0.0
    # Particles of Eve's track: a single moving radar sees her on a ring of ranges, which a Gaussian cannot hold; allowed [100, 100000]
    eve_particles: 2000
    # Seed of the particle filter's draws (graph and batch loop alike); allowed [0, 2147483647]
    eve_particle_seed: 0
    # Std per axis of Eve's velocity at the start (a pedestrian) [m/s]; allowed (0, 100]
    eve_init_velocity_std_mps: 2.0
    # Std per axis and slot of Eve's position in the track's motion model [m]; allowed (0, 100]
    eve_position_noise_std_m: 0.3
    # Std per axis and slot of Eve's velocity in the track's motion model [m/s]; allowed (0, 100]
    eve_velocity_noise_std_mps: 0.2
    # Probability that Eve's echo is among a slot's other echoes; allowed (0, 1)
    eve_detection_probability: 0.9
    # Eve's track is used while its position std (largest axis) is at most this [m]; allowed (0, 10000]
    eve_max_position_std_m: 10.0
    # Eve's track is dropped (reported) and started again from the next echoes after this many slots in a row whose echoes it does not explain (the density it predicts for her echo at each of them below the clutter's): a wide track is kept, a wrong one is not [slots]; allowed [1, 100000]
    eve_lost_slots: 10
    # 1: while Eve's track is not usable, the planner takes her known path if it has one; 0 (or no path): her last usable estimate, held; allowed [0, 1]
    eve_path_fallback: 1
