# The shipped robustness study (wave-control sweep sweeps/mass_error.yaml --out DIR; README):
# the plant's masses off the model by -20..+20 %, the three estimators and the encoder
# baseline, 8 noise seeds each.
scenario: ../simulate/step_kalman_pid.yaml
axes:
  - name: rig.plant.chain.masses_kg      # the true masses; the model (chain.yaml) stays
    scale: {linspace: [0.8, 1.2, 9]}     # x0.8, x0.85, ... x1.2
  - name: estimator                    # one line of the report each
    cases:
      - {label: rigid, set: {estimator.method: rigid}}
      - {label: modal_factoriser, set: {estimator.method: modal_factoriser}}
      - {label: kalman, set: {estimator.method: kalman}}
      - {label: encoder, set: {estimator.method: kalman, simulate.feedback: encoder}}
replicas: 8
seed: 0
chunk_size: 256
