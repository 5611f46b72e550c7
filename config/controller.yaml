# Parameters of the controller node. Gains in the paper's units: error [m] -> current [A].
# The chain (wave momentum, impedance sqrt(k_1 m_1), the shaper's modes) comes from chain_file;
# give wave.impedance_n_s_m or shaping.frequencies_rad_s here only to override the derived ones.
/**/controller:
  ros__parameters:
    rate_hz: 1000.0
    mode: pid                    # hold | pid | wave | position
    target_mass: 3
    chain_file: chain.yaml       # the chain model (the same file as the estimator's)
    reference_m: 0.0             # until controller/reference says otherwise
    drive:
      torque_constant_n_m_a: 0.105 # the drive's k_tn: current -> torque
      torque_limit_n_m: 0.3      # keep at the drive's limit
    pid:
      p: 2.0                     # (paper) kp [A/m]
      i: 0.0                     # (paper) ki [A/(m s)]
      d: 1.0                     # (paper) kd [A s/m]
      i_clamp_a: 1.0
      output_clamp_a: 3.0
      antiwindup: back_calculation   # none | back_calculation | conditional_integration
      tracking_time_s: 0.0       # 0 = sqrt(kd/ki)
      deadband_m: 0.0
      derivative_filter_s: 0.002
      derivative_on: actuator_velocity   # error (eq 33, unstable on an accurate estimate) | measurement | actuator_velocity
    wave:
      correction: momentum       # momentum (pull the force integral to the estimate's momentum) | leak
      leak_time_s: 0.1
      launch_filter_s: 0.05
    inner:
      stiffness_n_m_rad: 0.2
      damping_n_m_s_rad: 1.6e-3
      reflected_feedforward: true
    shaping:
      kind: none                 # none | zv | zvd; its modes: the chain under the inner loop
    startup:
      impulse: false             # the paper's start-up impulse before closed loop
      hold_s: 0.5
      ring_s: 2.5
    hold:
      stiffness_n_m_rad: 0.2
      damping_n_m_s_rad: 1.6e-3
    pulse:
      amplitude_n_m: 0.25
      width_s: 0.08
      start_s: 0.5
