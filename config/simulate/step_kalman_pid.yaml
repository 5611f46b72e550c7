# Closed loop, the recommended methods: Kalman estimate of mass_3, PID with the derivative on the
# motor's own velocity (collocated), the paper's gains. A 50 mm step at 0.5 s.
rig_params_file: motor_driver.yaml
estimator: {method: kalman}
controller: {mode: pid, target_mass: 3, pid: {derivative_on: actuator_velocity}}
simulate:
  duration_s: 6.0
  control: closed_loop
  reference: [[0.5, 0.05]]
