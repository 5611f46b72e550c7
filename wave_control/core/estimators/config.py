# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""Parameters of the position estimators (shared by the node and the batch tools)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from wave_control.core.chain import natural_frequencies
from wave_control.core.errors import ParameterError
from wave_control.core.params import ParamSpec, require_length, resolve, SampledChain

METHODS = ('rigid', 'modal_factoriser', 'kalman')
_DEFAULT_FREQUENCIES = [float(w) for w in natural_frequencies([0.5] * 3, [200.0] * 3)]

ESTIMATOR_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(name='rate_hz', default=1000.0, unit='Hz', low=1.0, high=20000.0,
              description='sample rate of the motor samples'),
    ParamSpec(name='method', default='kalman', choices=METHODS, runtime=True,
              description='which estimate is published on estimator/joint_states'),
    ParamSpec(name='all_methods', default=True, runtime=True,
              description='run every method on every sample, so that a change of method at '
                          'run time is seamless; false: only the chosen one (less CPU per '
                          'sample; a method chosen later starts from zero)'),
    ParamSpec(name='chain.masses_kg', default=[0.5, 0.5, 0.5], unit='kg', low=0.0,
              low_exclusive=True, high=1.0e4, runtime=True,
              description='known masses m_i including loads (change them when the load changes)'),
    ParamSpec(name='chain.stiffness_n_m', default=[200.0, 200.0, 200.0], unit='N/m', low=0.0,
              low_exclusive=True, high=1.0e9, runtime=True,
              description='stiffnesses k_i (from identification)'),
    ParamSpec(name='chain.damping_n_s_m', default=[0.2, 0.2, 0.2], unit='N s/m', low=0.0,
              high=1.0e6, runtime=True, description='dampers c_i of the model (assumed)'),
    ParamSpec(name='identification.natural_frequencies_rad_s', default=_DEFAULT_FREQUENCIES,
              unit='rad/s', low=0.0, low_exclusive=True, high=1.0e5, runtime=True,
              description='fixed-base natural frequencies the factoriser filters are built at'),
    ParamSpec(name='identification.measured_frequencies_rad_s', default=_DEFAULT_FREQUENCIES,
              unit='rad/s', low=0.0, high=1.0e5,
              description='frequencies measured by the impulse test (informational)'),
    ParamSpec(name='identification.fft_frequencies_rad_s', default=_DEFAULT_FREQUENCIES,
              unit='rad/s', low=0.0, high=1.0e5,
              description='FFT cross-check of the impulse test (informational)'),
    ParamSpec(name='identification.damping_ratios', default=[0.0, 0.0, 0.0], low=-1.0,
              high=10.0, description='modal damping ratios of the impulse test (informational)'),
    ParamSpec(name='identification.boundary', default='fixed',
              choices=('fixed', 'free', 'closed_loop'),
              description='boundary the impulse test was run under (informational)'),
    ParamSpec(name='motor.inertia_kg_m2', default=6.42e-6, unit='kg m^2', low=0.0,
              low_exclusive=True, high=1.0, runtime=True, description='nominal J_mn'),
    ParamSpec(name='motor.damping_n_m_s_rad', default=1.0e-5, unit='N m s/rad', low=0.0,
              high=1.0, runtime=True, description='nominal B_mn'),
    ParamSpec(name='crank.radius_m', default=0.01, unit='m', low=0.0, low_exclusive=True,
              high=10.0, description='crank radius r'),
    ParamSpec(name='encoder_counts_per_rev', default=4096, unit='counts/rev', low=1,
              high=2**31 - 1, description='motor encoder resolution (angle noise of the KF)'),
    ParamSpec(name='factoriser.filter_order', default=2, low=1, high=8, runtime=True,
              description='Butterworth order of each low/band/high-pass filter'),
    ParamSpec(name='factoriser.band_edges', default='geometric',
              choices=('geometric', 'arithmetic'), runtime=True,
              description='band edge between two modes: geometric or arithmetic mean'),
    ParamSpec(name='factoriser.band_to_mass', default=[1.0, 2.0, 3.0], low=1.0, high=1.0e4,
              runtime=True, description='mass (1-based) that each band (low to high) goes to'),
    ParamSpec(name='factoriser.drift_control', default='none', choices=('none', 'leak'),
              runtime=True,
              description='none: pure double integrals (eq 30); leak: leaky integrators'),
    ParamSpec(name='factoriser.leak_time_s', default=10.0, unit='s', low=0.0,
              low_exclusive=True, high=1.0e6, runtime=True,
              description='time constant of the leaky integrators'),
    ParamSpec(name='kalman.current_noise_a', default=0.005, unit='A', low=0.0,
              low_exclusive=True, high=100.0, runtime=True,
              description='current-measurement noise (enters as torque-input noise)'),
    ParamSpec(name='kalman.torque_constant_n_m_a', default=0.105, unit='N m/A', low=0.0,
              low_exclusive=True, high=100.0, runtime=True,
              description="the drive's k_tn (to convert current noise to torque)"),
    ParamSpec(name='kalman.process_force_noise_n', default=0.01, unit='N', low=0.0,
              high=1.0e6, runtime=True,
              description='unmodelled force on each mass (model error, friction)'),
    ParamSpec(name='kalman.angle_noise_rad', default=0.0, unit='rad', low=0.0, high=10.0,
              runtime=True,
              description='encoder angle noise; 0 = quantisation, step / sqrt(12)'),
    ParamSpec(name='kalman.use_reflected_torque', default=False, runtime=True,
              description='also measure tau_hat (model augmented with the observer filter)'),
    ParamSpec(name='kalman.reflected_torque_noise_n_m', default=1.0e-3, unit='N m', low=0.0,
              low_exclusive=True, high=100.0, runtime=True,
              description='noise of tau_hat as a measurement'),
    ParamSpec(name='kalman.g_dist_rad_s', default=100.0, unit='rad/s', low=0.0,
              low_exclusive=True, high=1.0e5, runtime=True,
              description="the observer's g_dist (for the augmented model)"),
)


@dataclass(frozen=True, kw_only=True)
class EstimatorConfig(SampledChain):
    """Validated estimator parameters (SI units; see :data:`ESTIMATOR_PARAMS`)."""

    rate_hz: float
    method: str
    all_methods: bool
    masses_kg: tuple[float, ...]
    stiffness_n_m: tuple[float, ...]
    damping_n_s_m: tuple[float, ...]
    frequencies_rad_s: tuple[float, ...]
    inertia_kg_m2: float
    motor_damping_n_m_s_rad: float
    crank_radius_m: float
    encoder_counts_per_rev: int
    filter_order: int
    band_edges: str
    band_to_mass: tuple[int, ...]
    drift_control: str
    leak_time_s: float
    current_noise_a: float
    torque_constant_n_m_a: float
    process_force_noise_n: float
    angle_noise_rad: float
    use_reflected_torque: bool
    reflected_torque_noise_n_m: float
    g_dist_rad_s: float

    @classmethod
    def from_params(cls, values: Mapping[str, Any] | None = None) -> EstimatorConfig:
        """Build from flat parameter names; unknown ``identification.*`` keys are informational."""
        p = resolve(ESTIMATOR_PARAMS, values or {})
        n = len(p['chain.masses_kg'])
        for name in ('chain.stiffness_n_m', 'chain.damping_n_s_m',
                     'identification.natural_frequencies_rad_s', 'factoriser.band_to_mass'):
            require_length(name, p[name], n, 'chain.masses_kg')
        mapping = tuple(round(v) for v in p['factoriser.band_to_mass'])
        if any(m < 1 or m > n for m in mapping):
            raise ParameterError(
                f"parameter 'factoriser.band_to_mass' = {list(mapping)}: allowed masses 1..{n}")
        frequencies = np.sort(np.asarray(p['identification.natural_frequencies_rad_s']))
        return cls(
            rate_hz=p['rate_hz'],
            method=p['method'],
            all_methods=p['all_methods'],
            masses_kg=tuple(p['chain.masses_kg']),
            stiffness_n_m=tuple(p['chain.stiffness_n_m']),
            damping_n_s_m=tuple(p['chain.damping_n_s_m']),
            frequencies_rad_s=tuple(float(w) for w in frequencies),
            inertia_kg_m2=p['motor.inertia_kg_m2'],
            motor_damping_n_m_s_rad=p['motor.damping_n_m_s_rad'],
            crank_radius_m=p['crank.radius_m'],
            encoder_counts_per_rev=p['encoder_counts_per_rev'],
            filter_order=p['factoriser.filter_order'],
            band_edges=p['factoriser.band_edges'],
            band_to_mass=mapping,
            drift_control=p['factoriser.drift_control'],
            leak_time_s=p['factoriser.leak_time_s'],
            current_noise_a=p['kalman.current_noise_a'],
            torque_constant_n_m_a=p['kalman.torque_constant_n_m_a'],
            process_force_noise_n=p['kalman.process_force_noise_n'],
            angle_noise_rad=p['kalman.angle_noise_rad'],
            use_reflected_torque=p['kalman.use_reflected_torque'],
            reflected_torque_noise_n_m=p['kalman.reflected_torque_noise_n_m'],
            g_dist_rad_s=p['kalman.g_dist_rad_s'],
        )
