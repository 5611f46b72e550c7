# The test `identify --fit chain` needs: the motor held by the PD loop (0.2 N m/rad), an
# 80 ms, 0.25 N m pulse at 0.5 s, then the ring. The fit models the chain driven by the
# measured crank motion, so neither the hold gains nor the chain need to be known; it uses six
# periods of the slowest mode after the pulse (4.4 s on the paper's chain). 10 s of record
# leave room for chains down to 0.6 Hz; give `rig:` (or rig_params_file) the rig to test.
# wave-control simulate simulate/identify_chain.yaml --out D
# wave-control identify D/bag --fit chain --out chain.yaml
rig_params_file: motor_driver.yaml
simulate:
  duration_s: 10.0
  control: hold
  hold: {stiffness_n_m_rad: 0.2, damping_n_m_s_rad: 1.6e-3}
  pulse: {amplitude_n_m: 0.25, width_s: 0.08, start_s: 0.5}
