# Parameters of the torque_observer node (paper eqs 17-20). Works in any namespace.
/**/torque_observer:
  ros__parameters:
    rate_hz: 1000.0              # sample rate of motor/joint_states
    g_dist_rad_s: 100.0          # (paper) g_dist = 100 rad/s
    discretisation: tustin       # backward_euler | tustin
    nominal:                     # J_mn, B_mn, k_tn: set apart from the rig's to study the paper's dJ, dB, dk_t
      inertia_kg_m2: 6.42e-6     # (paper)
      damping_n_m_s_rad: 1.0e-5  # (assumed)
      torque_constant_n_m_a: 0.105   # (paper)
    drive_torque_constant_n_m_a: 0.105  # the k_tn the drive computed its effort with
    crank_radius_m: 0.01         # (assumed) f = tau / r
    max_gap_s: 0.05              # a longer gap between samples resets the observer
