# The paper's chain with 1 kg on the middle and last masses (figs 11-12): what the estimator
# and controller are told when the load is announced.
chain:
  masses_kg: [0.5, 1.5, 1.5]
  stiffness_n_m: [200.0, 200.0, 200.0]
  damping_n_s_m: [0.2, 0.2, 0.2]
