# The chain model every model node reads by default (chain_file: chain.yaml): the paper's
# analysis chain, n = 3, with our assumed values (the paper gives no masses or springs).
# `wave-control identify` writes files of this form; name yours in chain_file.
chain:
  masses_kg: [0.5, 0.5, 0.5]            # (assumed) incl. known loads
  stiffness_n_m: [200.0, 200.0, 200.0]  # (assumed) k_1 joins the crank and mass 1
  damping_n_s_m: [0.2, 0.2, 0.2]        # (assumed)
nominal:                                # what the observer, estimator and controller assume
  crank_radius_m: 0.01                  # (assumed) r of x_0 = r theta
  inertia_kg_m2: 6.42e-6                # (paper) J_mn = 64.2 g cm^2
  damping_n_m_s_rad: 1.0e-5             # (assumed) B_mn
  torque_constant_n_m_a: 0.105          # (paper) k_tn = 105 mN m/A
