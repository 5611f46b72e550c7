# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""Parameters of the position estimators (shared by the node and the batch tools)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from wave_control.core.chain import natural_frequencies
from wave_control.core.chain_model import (
    CHAIN_PARAMS,
    ChainModel,
    Derived,
    DRIVE_TORQUE_CONSTANT_SPEC,
    model_parameters,
    ModelConfig,
    nominal_specs,
    NominalMotor,
)
from wave_control.core.errors import ParameterError
from wave_control.core.params import (
    build,
    ParamSpec,
    RATE_SPEC,
    require_length,
    resolve,
    SampledChain,
)

METHODS = ('rigid', 'modal_factoriser', 'kalman')
_DEFAULT_FREQUENCIES = [float(w) for w in natural_frequencies([0.5] * 3, [200.0] * 3)]

ESTIMATOR_PARAMS: tuple[ParamSpec, ...] = (
    RATE_SPEC,
    ParamSpec(name='method', default='kalman', choices=METHODS, runtime=True, field='method',
              description='which estimate is published on estimator/joint_states'),
    ParamSpec(name='all_methods', default=True, runtime=True, field='all_methods',
              description='run every method on every sample, so that a change of method at '
                          'run time is seamless; false: only the chosen one (less CPU per '
                          'sample; a method chosen later starts from zero)'),
    *CHAIN_PARAMS,
    ParamSpec(name='identification.natural_frequencies_rad_s', default=_DEFAULT_FREQUENCIES,
              unit='rad/s', low=0.0, low_exclusive=True, high=1.0e5, runtime=True,
              field='frequencies_rad_s',
              description='fixed-base natural frequencies the factoriser filters are built at '
                          "(default: the chain file's identified ones, else computed)"),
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
    *nominal_specs('inertia_kg_m2', 'damping_n_m_s_rad', 'crank_radius_m'),
    ParamSpec(name='encoder_counts_per_rev', default=4096, unit='counts/rev', low=1,
              high=2**31 - 1, field='encoder_counts_per_rev',
              description='motor encoder resolution (angle noise of the KF)'),
    ParamSpec(name='factoriser.filter_order', default=2, low=1, high=8, runtime=True,
              field='filter_order',
              description='Butterworth order of each low/band/high-pass filter'),
    ParamSpec(name='factoriser.band_edges', default='geometric',
              choices=('geometric', 'arithmetic'), runtime=True, field='band_edges',
              description='band edge between two modes: geometric or arithmetic mean'),
    ParamSpec(name='factoriser.band_to_mass', default=[1.0, 2.0, 3.0], low=1.0, high=1.0e4,
              runtime=True, field='band_to_mass',
              description='mass (1-based) that each band (low to high) goes to (default 1..n)'),
    ParamSpec(name='factoriser.drift_control', default='none', choices=('none', 'leak'),
              runtime=True, field='drift_control',
              description='none: pure double integrals (eq 30); leak: leaky integrators'),
    ParamSpec(name='factoriser.leak_time_s', default=10.0, unit='s', low=0.0,
              low_exclusive=True, high=1.0e6, runtime=True, field='leak_time_s',
              description='time constant of the leaky integrators'),
    ParamSpec(name='kalman.current_noise_a', default=0.005, unit='A', low=0.0,
              low_exclusive=True, high=100.0, runtime=True, field='current_noise_a',
              description='current-measurement noise (enters as torque-input noise)'),
    replace(DRIVE_TORQUE_CONSTANT_SPEC, runtime=True, field='torque_constant_n_m_a',
            aliases=('kalman.torque_constant_n_m_a',)),
    ParamSpec(name='kalman.process_force_noise_n', default=0.01, unit='N', low=0.0,
              high=1.0e6, runtime=True, field='process_force_noise_n',
              description='unmodelled force on each mass (model error, friction)'),
    ParamSpec(name='kalman.angle_noise_rad', default=0.0, unit='rad', low=0.0, high=10.0,
              runtime=True, field='angle_noise_rad',
              description='encoder angle noise; 0 = quantisation, step / sqrt(12)'),
    ParamSpec(name='kalman.use_reflected_torque', default=False, runtime=True,
              field='use_reflected_torque',
              description='also measure tau_hat (model augmented with the observer filter)'),
    ParamSpec(name='kalman.reflected_torque_noise_n_m', default=1.0e-3, unit='N m', low=0.0,
              low_exclusive=True, high=100.0, runtime=True, field='reflected_torque_noise_n_m',
              description='noise of tau_hat as a measurement'),
    ParamSpec(name='g_dist_rad_s', default=100.0, unit='rad/s', low=0.0,
              low_exclusive=True, high=1.0e5, runtime=True, field='g_dist_rad_s',
              aliases=('kalman.g_dist_rad_s',),
              description="the observer's g_dist (for the augmented Kalman model)"),
)


def estimator_derived(chain: ChainModel, _values: Mapping[str, Any] | None = None,
                      ) -> list[Derived]:
    """
    Return what the estimator takes from the chain model (given values are checked).

    The chain and nominal motor are the model itself (a different value is refused); the
    factoriser's frequencies (identified, else computed) and band map (1..n) are warned about.
    """
    derived = model_parameters(chain, strict=True,
                               names={spec.name for spec in ESTIMATOR_PARAMS})
    frequencies = [float(w) for w in chain.natural_frequencies_rad_s()]
    derived.append(Derived('identification.natural_frequencies_rad_s', frequencies))
    found = chain.identification
    for key in ('measured_frequencies_rad_s', 'fft_frequencies_rad_s', 'damping_ratios',
                'boundary'):
        default = frequencies if key.endswith('rad_s') else (
            [0.0] * chain.n if key == 'damping_ratios' else 'fixed')
        derived.append(Derived(f'identification.{key}', found.get(key, default), strict=False))
    derived.append(Derived('factoriser.band_to_mass', [float(i + 1) for i in range(chain.n)]))
    return derived


@dataclass(frozen=True, kw_only=True)
class EstimatorConfig(ModelConfig, SampledChain):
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

    PARAMS = ESTIMATOR_PARAMS
    DERIVE = staticmethod(estimator_derived)

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> EstimatorConfig:
        """Check complete flat values against :data:`ESTIMATOR_PARAMS` (no derivation)."""
        p = resolve(ESTIMATOR_PARAMS, values)
        n = len(p['chain.masses_kg'])
        for name in ('chain.stiffness_n_m', 'chain.damping_n_s_m',
                     'identification.natural_frequencies_rad_s', 'factoriser.band_to_mass'):
            require_length(name, p[name], n, 'chain.masses_kg')
        mapping = tuple(round(v) for v in p['factoriser.band_to_mass'])
        if any(m < 1 or m > n for m in mapping):
            raise ParameterError(
                f"parameter 'factoriser.band_to_mass' = {list(mapping)}: allowed masses 1..{n}")
        p['factoriser.band_to_mass'] = list(mapping)
        p['identification.natural_frequencies_rad_s'] = sorted(
            p['identification.natural_frequencies_rad_s'])
        config = build(cls, ESTIMATOR_PARAMS, p)
        return replace(config, band_to_mass=mapping)

    def chain(self) -> ChainModel:
        """Return the chain model this configuration holds."""
        return ChainModel(masses_kg=self.masses_kg, stiffness_n_m=self.stiffness_n_m,
                          damping_n_s_m=self.damping_n_s_m,
                          nominal=NominalMotor(crank_radius_m=self.crank_radius_m,
                                               inertia_kg_m2=self.inertia_kg_m2,
                                               damping_n_m_s_rad=self.motor_damping_n_m_s_rad))
