# Parameters of the position_estimator node. The chain model (masses, stiffnesses, dampers,
# the nominal motor and crank, identified modes) comes from chain_file: the file that
# `wave-control identify` writes, or config/chain.yaml. What follows from the chain (the
# factoriser's frequencies and band map) is derived unless given here.
/**/position_estimator:
  ros__parameters:
    rate_hz: 1000.0
    method: kalman               # rigid (eq 29) | modal_factoriser (eq 30) | kalman
    all_methods: true            # every method each sample (seamless switch); false: less CPU
    chain_file: chain.yaml       # the chain model (a name in the config folder, or a path)
    encoder_counts_per_rev: 4096
    g_dist_rad_s: 100.0          # the observer's g_dist (augmented Kalman model)
    drive:
      torque_constant_n_m_a: 0.105   # the drive's k_tn (current noise -> torque noise)
    factoriser:
      filter_order: 2            # Butterworth order of each band filter
      band_edges: geometric      # edge between two modes: geometric | arithmetic mean
      drift_control: none        # none (pure double integrals, eq 30) | leak
      leak_time_s: 10.0
    kalman:
      current_noise_a: 0.005     # current-measurement noise (as the rig's)
      process_force_noise_n: 0.01
      angle_noise_rad: 0.0       # 0 = encoder quantisation step / sqrt(12)
      use_reflected_torque: false
      reflected_torque_noise_n_m: 1.0e-3
    max_gap_s: 0.05
    pairing_window: 50
