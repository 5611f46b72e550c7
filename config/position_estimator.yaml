# Parameters of the position_estimator node. Add the YAML written by `wave-control identify` as a
# second --params-file (or name it in identification_file) to use the identified chain.
/**/position_estimator:
  ros__parameters:
    rate_hz: 1000.0
    method: kalman               # rigid (eq 29) | modal_factoriser (eq 30) | kalman
    all_methods: true            # every method each sample (seamless switch); false: less CPU
    identification_file: ''
    chain:
      masses_kg: [0.5, 0.5, 0.5]     # known masses incl. loads (paper: masses must be known)
      stiffness_n_m: [200.0, 200.0, 200.0]   # from identification
      damping_n_s_m: [0.2, 0.2, 0.2]         # (assumed) model dampers
    identification:
      natural_frequencies_rad_s: [8.9008, 24.9396, 36.0388]  # fixed base, a_i sqrt(k/m)
    motor:
      inertia_kg_m2: 6.42e-6     # nominal J_mn (paper)
      damping_n_m_s_rad: 1.0e-5  # nominal B_mn (assumed)
    crank:
      radius_m: 0.01
    encoder_counts_per_rev: 4096
    factoriser:
      filter_order: 2            # Butterworth order of each band filter
      band_edges: geometric      # edge between two modes: geometric | arithmetic mean
      band_to_mass: [1.0, 2.0, 3.0]  # band (low..high) -> mass (1-based); the paper gives none
      drift_control: none        # none (pure double integrals, eq 30) | leak
      leak_time_s: 10.0
    kalman:
      current_noise_a: 0.005     # current-measurement noise (as the rig's)
      torque_constant_n_m_a: 0.105
      process_force_noise_n: 0.01
      angle_noise_rad: 0.0       # 0 = encoder quantisation step / sqrt(12)
      use_reflected_torque: false
      reflected_torque_noise_n_m: 1.0e-3
      g_dist_rad_s: 100.0
    max_gap_s: 0.05
    pairing_window: 50
