# Closed loop, O'Connor's wave-based control with the observer's force: a 50 mm step at 0.5 s.
rig_params_file: motor_driver.yaml
controller: {mode: wave, target_mass: 3}
simulate:
  duration_s: 6.0
  control: closed_loop
  reference: [[0.5, 0.05]]
