# Fig 8's experiment: a sine at the second mode (3.9 Hz, near a_2 sqrt(k/m)) under the hold loop,
# estimated with the paper's factoriser (eq 30, leaky integrators against drift).
# python -m wave_control simulate simulate/sine_mode2.yaml --out out/fig8
# python -m wave_control analyze out/fig8/bag --out out/fig8     # positions.png: every mass
rig_params_file: motor_driver.yaml
estimator: {method: modal_factoriser, factoriser: {drift_control: leak}}
simulate:
  duration_s: 10.0
  control: hold
  pulse: {width_s: 0.0}
  excitation: {kind: sine, amplitude_a: 0.5, frequency_hz: 3.9}
