# Open-loop sine at the second fixed-base mode (a_2 sqrt(k/m) = 24.94 rad/s = 3.97 Hz), fig 8.
rig_params_file: motor_driver.yaml
simulate:
  duration_s: 10.0
  excitation: {kind: sine, amplitude_a: 0.05, frequency_hz: 3.969, phase_deg: 0.0}
