# Open-loop chirp of the default rig: python -m wave_control simulate simulate/chirp.yaml --out out/chirp
rig_params_file: motor_driver.yaml
simulate:
  duration_s: 10.0
  storage: mcap
  excitation: {kind: chirp, amplitude_a: 0.05, f0_hz: 0.5, f1_hz: 8.0, sweep_s: 10.0,
               phase_deg: 0.0}
