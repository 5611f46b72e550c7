# Parameters of the torque_observer node (paper eqs 17-20). Works in any namespace.
# The nominal motor and crank (J_mn, B_mn, k_tn, r) come from chain_file's nominal block;
# set nominal.* here instead to study the paper's dJ, dB, dk_t against the rig's true values.
/**/torque_observer:
  ros__parameters:
    rate_hz: 1000.0              # sample rate of motor/joint_states
    g_dist_rad_s: 100.0          # (paper) g_dist = 100 rad/s
    discretisation: tustin       # backward_euler | tustin
    chain_file: chain.yaml       # its nominal block: J_mn, B_mn, k_tn, r
    drive:
      torque_constant_n_m_a: 0.105  # the k_tn the drive computed its effort with
    max_gap_s: 0.05              # a longer gap between samples resets the observer
