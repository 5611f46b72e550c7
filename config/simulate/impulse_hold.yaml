# The impulse test: the motor held by a PD loop (0.2 N m/rad, 10x the chain's springs at the
# crank), an 80 ms, 0.25 N m pulse at 0.5 s, then 2.4 s of ringing.
# python -m wave_control simulate simulate/impulse_hold.yaml --out out/impulse
# python -m wave_control identify out/impulse/bag --out out/impulse/identified.yaml
rig_params_file: motor_driver.yaml
simulate:
  duration_s: 3.0
  control: hold
  hold: {stiffness_n_m_rad: 0.2, damping_n_m_s_rad: 1.6e-3}
  pulse: {amplitude_n_m: 0.25, width_s: 0.08, start_s: 0.5}
