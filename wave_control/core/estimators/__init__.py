# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Position estimators: every mass from the motor's signals alone (paper eqs 27-30).

* ``rigid`` (eq 29) — the double integral of τ̂_ref / (r Σm): the chain's centre of mass.
* ``modal_factoriser`` (eq 30) — τ̂_ref split by low/band/high-pass filters at the identified
  frequencies, one component per mass, each double-integrated and divided by m_i r.
* ``kalman`` — a steady-state Kalman filter on the full model (motor + crank + chain) with the
  measured motor torque as input and the encoder angle (optionally τ̂_ref) as measurement.

:class:`PositionEstimator` runs the chosen method and, always, the factoriser's filter bank
(its components are published on ``estimator/modal_torques``).
"""

from wave_control.core.estimators.config import ESTIMATOR_PARAMS, EstimatorConfig, METHODS
from wave_control.core.estimators.estimator import PositionEstimator

__all__ = ['ESTIMATOR_PARAMS', 'METHODS', 'EstimatorConfig', 'PositionEstimator']
