# The paper's fig 12: 2 kg on the middle and last masses, the estimator told so; the paper's
# methods: the rigid estimate (eq 29) and the PID of eq 33 with kp = 2, ki = 0, kd = 1.
rig_params_file: motor_driver.yaml
rig: {plant: {chain: {load_masses_kg: [0.0, 2.0, 2.0]}}}
chain_file: chains/paper_2kg.yaml   # the estimator and controller are told the load
estimator: {method: rigid}
controller: {mode: pid, target_mass: 3, pid: {derivative_on: error}}
simulate:
  duration_s: 12.0
  control: closed_loop
  reference: [[0.5, 0.05]]
