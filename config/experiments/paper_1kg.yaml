# The paper's fig 11 with its own methods: 1 kg on the middle and last masses (the estimator is
# told), the start-up impulse test, the rigid estimate (eq 29) and the PID of eq 33 (derivative
# of the error), kp = 2, ki = 0, kd = 1, a 50 mm step of the last mass.
name: paper fig 11 (1 kg, rigid estimate, eq 33)
mode: lockstep
chain_file: chains/paper_1kg.yaml   # the estimator and controller are told the load
params:
  motor_driver: {plant: {chain: {load_masses_kg: [0.0, 1.0, 1.0]}}}
  position_estimator: {method: rigid}
  controller: {target_mass: 3, pid: {p: 2.0, i: 0.0, d: 1.0, derivative_on: error}}
phases:
  - impulse_test: {duration_s: 3.0}
  - identify: {window_s: 2.0}
  - closed_loop: {duration_s: 12.0, mode: pid, reference: [[0.5, 0.05]]}
