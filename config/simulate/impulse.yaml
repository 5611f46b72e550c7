# Open-loop impulse (motor free): a 10 ms, 1 A pulse launches a wave into the chain.
rig_params_file: motor_driver.yaml
simulate:
  duration_s: 5.0
  excitation: {kind: impulse, amplitude_a: 1.0, width_s: 0.01, start_s: 0.1}
