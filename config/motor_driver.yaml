# Parameters of the motor_driver node (backend: sim). Works in any namespace (/**/motor_driver).
# (paper) = value from Khalil & Sabanovic; (assumed) = our choice where the paper is silent.
/**/motor_driver:
  ros__parameters:
    backend: sim                 # sim (this package's simulated rig)
    mode: realtime               # realtime (wall-clock loop) | lockstep (/clock, repeatable)
    autostart: true              # configure + activate at start (false: wait for the lifecycle services)
    command_source: ""           # node whose commands are accepted ("" = the first after activation)
    command_timeout_periods: 3   # no new command for more periods -> zero torque (assumed)
    command_max_age_s: 0.25      # realtime: reject a command answering an older sample (resent after an outage)
    lockstep_timeout_s: 10.0     # lockstep: wait this long for a command, then count a miss
    start_min_subscribers: 0     # first sample once this many nodes subscribe motor/joint_states (lockstep: >= 1)
    duration_s: 0.0              # stop after this much (simulated) time; 0 = run until stopped
    publish_encoders: true       # verification data on encoders/joint_states
    diagnostics_period_s: 1.0
    rate_hz: 1000.0              # (assumed) drive sample rate
    drive:
      torque_constant_n_m_a: 0.105  # k_tn the drive reports effort with (paper's k_t)
      torque_limit_n_m: 0.3      # (assumed) commands are clipped to +-0.3 N m
      position_limit_rad: 50.0   # (assumed) soft limit: beyond +-50 rad brake, then inward torque only
    plant:                       # backend sim: the simulated rig's TRUE values (the plant, not a model)
      motor:
        inertia_kg_m2: 6.42e-6   # (paper) J_m = 64.2 g cm^2
        damping_n_m_s_rad: 1.0e-5  # (assumed) B_m
        torque_constant_n_m_a: 0.105   # (paper) k_t = 105 mN m/A (true value of the rig)
        back_emf_rpm_v: 90.9     # (paper) k_b = 90.9 rpm/V, informational (current drive)
        inductance_h: 1.68e-3    # (paper) L = 1.68 mH, informational (see bandwidth)
        current_limit_a: 3.0     # (assumed)
        current_loop_bandwidth_rad_s: 0.0  # (assumed) 0 = ideal current loop
      crank_radius_m: 0.01       # (assumed) r of the linear map x_0 = r theta
      chain:                     # (assumed) n = 3 as in the paper's analysis
        masses_kg: [0.5, 0.5, 0.5]
        stiffness_n_m: [200.0, 200.0, 200.0]
        damping_n_s_m: [0.2, 0.2, 0.2]
        coulomb_friction_n: [0.0, 0.0, 0.0]
        load_masses_kg: [0.0, 0.0, 0.0]   # paper: 1 kg / 2 kg on the middle and last masses
      sensors:
        encoder_counts_per_rev: 4096      # (assumed)
        current_noise_a: 0.005            # (assumed) 5 mA rms
        seed: 0
        linear_encoder_resolution_m: 0.0  # 0 = exact verification encoders
