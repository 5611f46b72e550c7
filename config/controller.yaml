# Parameters of the controller node. Gains in the paper's units: error [m] -> current [A].
/**/controller:
  ros__parameters:
    rate_hz: 1000.0
    mode: pid                    # hold | pid | wave | position
    target_mass: 3
    n_masses: 3
    reference_m: 0.0             # until controller/reference says otherwise
    torque_constant_n_m_a: 0.105 # the drive's k_tn: current -> torque
    torque_limit_n_m: 0.3
    crank:
      radius_m: 0.01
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
      impedance_n_s_m: 10.0      # sqrt(k m) of the chain
      correction: momentum       # momentum (pull the force integral to the estimate's momentum) | leak
      leak_time_s: 0.1
      launch_filter_s: 0.05
      masses_kg: [0.5, 0.5, 0.5] # keep equal to the estimator's masses
    inner:
      stiffness_n_m_rad: 0.2
      damping_n_m_s_rad: 1.6e-3
      reflected_feedforward: true
    shaping:
      kind: none                 # none | zv | zvd
      frequencies_rad_s: [8.9008, 24.9396, 36.0388]
      damping_ratios: [0.005, 0.013, 0.018]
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
