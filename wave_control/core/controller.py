"""The controller's core: modes, phases and the conversion to a torque command.

Modes: ``hold`` (a stiff PD loop on the motor angle, plus the impulse-test pulse), ``pid``
(eqs 32-33 on the estimated position of ``target_mass``), ``wave`` (O'Connor's wave-based
control with the observer's force), ``position`` (the inner motor loop following the
reference directly: an open-loop position move of the chain).

Phases: with ``startup.impulse`` the controller first holds the motor for
``startup.hold_s``, launches the pulse (the paper's start-up impulse) and lets it ring for
``startup.ring_s``; then the chosen mode runs. The optional ZV/ZVD shaper filters the
reference of every mode.

The PID works in the paper's units (error [m] → current [A]); its output is converted to
torque with the drive's nominal torque constant and clipped to ``torque_limit_n_m``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

from wave_control.core.controller_state import ControllerTerms, terms
from wave_control.core.errors import ParameterError
from wave_control.core.hold import HOLD_PARAMS, HoldConfig, HoldLoop
from wave_control.core.params import ParamSpec, resolve
from wave_control.core.pid import ANTIWINDUP, Pid, PidGains
from wave_control.core.shaping import SHAPERS, ReferenceShaper, shaper_taps
from wave_control.core.wave import WaveConfig, WaveController

MODES = ('hold', 'pid', 'wave', 'position')
DERIVATIVE_ON = ('error', 'measurement', 'actuator_velocity')

CONTROLLER_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(name='rate_hz', default=1000.0, unit='Hz', low=1.0, high=20000.0,
              description='sample rate (the PID time step is taken from the stamps)'),
    ParamSpec(name='mode', default='pid', choices=MODES, runtime=True,
              description='control law'),
    ParamSpec(name='target_mass', default=3, low=1, high=1000, runtime=True,
              description='mass (1-based) whose estimated position is controlled'),
    ParamSpec(name='torque_constant_n_m_a', default=0.105, unit='N m/A', low=0.0,
              low_exclusive=True, high=100.0, description="the drive's nominal k_tn"),
    ParamSpec(name='torque_limit_n_m', default=0.3, unit='N m', low=0.0, high=1000.0,
              runtime=True, description='commands are clipped to +-this'),
    ParamSpec(name='crank.radius_m', default=0.01, unit='m', low=0.0, low_exclusive=True,
              high=10.0, description='crank radius r (x_0 = r theta)'),
    ParamSpec(name='pid.p', default=2.0, unit='A/m', low=-1.0e6, high=1.0e6, runtime=True,
              source='the paper (kp = 2)', description='proportional gain'),
    ParamSpec(name='pid.i', default=0.0, unit='A/(m s)', low=-1.0e6, high=1.0e6, runtime=True,
              source='the paper (ki = 0)', description='integral gain'),
    ParamSpec(name='pid.d', default=1.0, unit='A s/m', low=-1.0e6, high=1.0e6, runtime=True,
              source='the paper (kd = 1)', description='derivative gain'),
    ParamSpec(name='pid.i_clamp_a', default=1.0, unit='A', low=0.0, high=1.0e3, runtime=True,
              description='integral term clamped to +-this'),
    ParamSpec(name='pid.output_clamp_a', default=3.0, unit='A', low=0.0, high=1.0e3,
              runtime=True, description='PID output clamped to +-this'),
    ParamSpec(name='pid.antiwindup', default='back_calculation', choices=ANTIWINDUP,
              runtime=True, description='anti-windup strategy'),
    ParamSpec(name='pid.tracking_time_s', default=0.0, unit='s', low=0.0, high=1.0e3,
              runtime=True,
              description='back-calculation time constant (0 = sqrt(kd/ki))'),
    ParamSpec(name='pid.deadband_m', default=0.0, unit='m', low=0.0, high=1.0, runtime=True,
              description='error deadband'),
    ParamSpec(name='pid.derivative_filter_s', default=0.002, unit='s', low=0.0, high=10.0,
              runtime=True, description='first-order filter on the derivative (0 = none)'),
    ParamSpec(name='pid.derivative_on', default='actuator_velocity', choices=DERIVATIVE_ON,
              runtime=True,
              description='error (eq 33), measurement (estimate) or actuator_velocity (r omega)'),
    ParamSpec(name='wave.impedance_n_s_m', default=10.0, unit='N s/m', low=0.0,
              low_exclusive=True, high=1.0e6, runtime=True,
              description='wave impedance Z of the chain (sqrt(k m) for a uniform chain)'),
    ParamSpec(name='wave.correction', default='momentum', choices=('momentum', 'leak'),
              runtime=True,
              description='how the force integral is kept from drifting (see core/wave.py)'),
    ParamSpec(name='wave.leak_time_s', default=0.1, unit='s', low=0.0, low_exclusive=True,
              high=1.0e4, runtime=True,
              description='time constant of the drift correction of the force integral'),
    ParamSpec(name='wave.masses_kg', default=[0.5, 0.5, 0.5], unit='kg', low=0.0,
              low_exclusive=True, high=1.0e4, runtime=True,
              description='masses for the momentum correction (keep equal to the estimator)'),
    ParamSpec(name='wave.launch_filter_s', default=0.05, unit='s', low=0.0, high=10.0,
              runtime=True, description='critically damped smoothing of the launched wave'),
    ParamSpec(name='inner.stiffness_n_m_rad', default=0.2, unit='N m/rad', low=0.0,
              high=1.0e4, runtime=True,
              description='inner motor position loop (wave, position modes)'),
    ParamSpec(name='inner.damping_n_m_s_rad', default=1.6e-3, unit='N m s/rad', low=0.0,
              high=1.0e3, runtime=True, description='inner loop damping'),
    ParamSpec(name='inner.reflected_feedforward', default=True, runtime=True,
              description='add tau_hat to the inner loop (the motor as a position source)'),
    ParamSpec(name='shaping.kind', default='none', choices=SHAPERS, runtime=True,
              description='input shaper on the reference'),
    ParamSpec(name='shaping.frequencies_rad_s', default=[8.6773, 24.5356, 35.8730],
              unit='rad/s', low=0.0, low_exclusive=True, high=1.0e5, runtime=True,
              description='modes to shape for (the impulse test, under the hold loop)'),
    ParamSpec(name='shaping.damping_ratios', default=[0.006, 0.014, 0.019], low=0.0,
              high=0.99, runtime=True, description='their damping ratios'),
    ParamSpec(name='startup.impulse', default=False, runtime=True,
              description='hold, launch the start-up pulse, ring, then run the mode'),
    ParamSpec(name='startup.hold_s', default=0.5, unit='s', low=0.0, high=1.0e4,
              description='hold before the start-up pulse'),
    ParamSpec(name='startup.ring_s', default=2.5, unit='s', low=0.0, high=1.0e4,
              description='hold after the pulse before the mode starts'),
    *HOLD_PARAMS,
)


@dataclass(frozen=True, kw_only=True)
class ControllerConfig:
    """Validated controller parameters (flat names kept in ``values``)."""

    values: Mapping[str, Any]

    @classmethod
    def from_params(cls, values: Mapping[str, Any] | None = None) -> ControllerConfig:
        """Check every value against :data:`CONTROLLER_PARAMS`."""
        p = resolve(CONTROLLER_PARAMS, values or {})
        if len(p['shaping.frequencies_rad_s']) != len(p['shaping.damping_ratios']):
            raise ParameterError("parameter 'shaping.damping_ratios' needs one entry per "
                                 "'shaping.frequencies_rad_s'")
        return cls(values=p)

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def pid_gains(self) -> PidGains:
        """The PID's gains and limits."""
        v = self.values
        return PidGains(p=v['pid.p'], i=v['pid.i'], d=v['pid.d'],
                        i_min=-v['pid.i_clamp_a'], i_max=v['pid.i_clamp_a'],
                        u_min=-v['pid.output_clamp_a'], u_max=v['pid.output_clamp_a'],
                        antiwindup=v['pid.antiwindup'], tracking_time_s=v['pid.tracking_time_s'],
                        deadband=v['pid.deadband_m'],
                        derivative_filter_s=v['pid.derivative_filter_s'])


class ControlInput(NamedTuple):
    """One sample for the controller (SI): time, motor, τ̂_ref, estimates, reference.

    A named tuple: immutable like a frozen dataclass, built in a third of the time (it is
    built once a sample).
    """

    time_s: float
    motor_position_rad: float
    motor_velocity_rad_s: float
    reflected_torque_n_m: float
    positions_m: Sequence[float]
    velocities_m_s: Sequence[float]
    reference_m: float


class Controller:
    """Per-sample controller: :meth:`update` returns the torque command [N m]."""

    def __init__(self, config: ControllerConfig) -> None:
        self.pid = Pid(config.pid_gains())
        self.start_time_s: float | None = None
        self.phase = 'hold'
        self._last_time: float | None = None
        self.terms: ControllerTerms | None = None  # the last sample's (controller/state)
        self.configure(config)

    def configure(self, config: ControllerConfig) -> None:
        """New parameters from the next sample (PID integral and wave state kept)."""
        previous = getattr(self, 'config', None)
        self.config = config
        # What every sample reads, looked up once (the per-sample path is plain attributes).
        self._mode = config['mode']
        self._period_s = 1.0 / config['rate_hz']
        self._radius_m = config['crank.radius_m']
        self._torque_limit = config['torque_limit_n_m']
        self._torque_constant = config['torque_constant_n_m_a']
        self._target_index = config['target_mass'] - 1
        self._derivative_on = config['pid.derivative_on']
        self.pid.set_gains(config.pid_gains())
        reference = getattr(getattr(self, 'hold', None), 'reference_rad', None)
        self.hold = HoldLoop(HoldConfig.from_params(
            {k: config[k] for k in config.values if k.startswith(('hold.', 'pulse.'))}),
            reference)
        period = 1.0 / config['rate_hz']
        wave = WaveConfig(impedance_n_s_m=config['wave.impedance_n_s_m'],
                          leak_time_s=config['wave.leak_time_s'],
                          launch_filter_s=config['wave.launch_filter_s'], period_s=period,
                          correction=config['wave.correction'])
        if previous is None or getattr(self, 'wave', None) is None:
            self.wave = WaveController(wave)
            self._wave_started = False
        else:
            self.wave.config = wave
        shaping = (config['shaping.kind'], tuple(config['shaping.frequencies_rad_s']),
                   tuple(config['shaping.damping_ratios']))
        if previous is None or shaping != self._shaping:
            self._shaping = shaping
            self.shaper = ReferenceShaper(shaper_taps(shaping[1], shaping[2], shaping[0],
                                                      config['rate_hz']),
                                          getattr(self, '_last_reference', 0.0))

    def _phase(self, time_s: float) -> str:
        c = self.config
        if self.start_time_s is None:
            self.start_time_s = time_s
        if self._mode == 'hold':
            return 'hold'
        if not c['startup.impulse']:
            return 'closed_loop'
        elapsed = time_s - self.start_time_s
        pulse_end = c['startup.hold_s'] + c['pulse.width_s']
        if elapsed < c['startup.hold_s']:
            return 'hold'
        if elapsed < pulse_end:
            return 'impulse'
        if elapsed < pulse_end + c['startup.ring_s']:
            return 'hold'
        return 'closed_loop'

    def _limit(self, torque: float) -> float:
        limit = self._torque_limit
        return min(max(torque, -limit), limit)

    def update(self, sample: ControlInput) -> float:
        """Torque command [N m] for one sample (0 for non-finite inputs)."""
        c = self.config
        isfinite = math.isfinite
        if not (isfinite(sample.motor_position_rad) and isfinite(sample.motor_velocity_rad_s)
                and isfinite(sample.reflected_torque_n_m) and isfinite(sample.reference_m)):
            self.terms = terms(self._mode, self.phase, sample.reference_m, math.nan, 0.0, 0.0,
                               0.0, 0.0, 0.0)
            return 0.0
        dt = (sample.time_s - self._last_time) if self._last_time is not None else (
            self._period_s)
        self._last_time = sample.time_s
        self.phase = self._phase(sample.time_s)
        self._last_reference = sample.reference_m
        reference = self.shaper.update(sample.reference_m)
        r = self._radius_m
        if self.phase in ('hold', 'impulse'):
            if self.hold.reference_rad is None:
                self.hold.reference_rad = sample.motor_position_rad
            elapsed = sample.time_s - (self.start_time_s or 0.0)
            # In mode hold the pulse comes at pulse.start_s; otherwise in the impulse phase.
            torque = self.hold.torque_n_m(elapsed if c['mode'] == 'hold' else -1.0,
                                          sample.motor_position_rad, sample.motor_velocity_rad_s)
            if self.phase == 'impulse':
                torque += c['pulse.amplitude_n_m']
            hold = self.hold.config
            p = -hold.stiffness_n_m_rad * (sample.motor_position_rad - self.hold.reference_rad)
            d = -hold.damping_n_m_s_rad * sample.motor_velocity_rad_s
            command = self._limit(torque)
            self.terms = terms(self._mode, self.phase, reference, self._estimate(sample), p,
                               0.0, d, torque - p - d, command, torque)
            return command
        mode = self._mode
        if mode == 'pid':
            command = self._limit(self._torque_constant * self._pid(sample, reference, dt))
            k_tn = self._torque_constant
            p, i, d = self.pid.terms
            self.terms = terms(mode, self.phase, reference, self._estimate(sample), k_tn * p,
                               k_tn * i, k_tn * d, 0.0, command, k_tn * (p + i + d))
            return command
        actuator = r * sample.motor_position_rad
        if mode == 'wave':
            if not self._wave_started:
                self.wave.reset(actuator)
                self._wave_started = True
            momentum = sum(m * v for m, v in zip(c['wave.masses_kg'], sample.velocities_m_s,
                                                 strict=False))
            target = self.wave.update(reference, actuator, sample.reflected_torque_n_m / r,
                                      momentum)
        else:
            target = reference
        p = c['inner.stiffness_n_m_rad'] * (target / r - sample.motor_position_rad)
        d = -c['inner.damping_n_m_s_rad'] * sample.motor_velocity_rad_s
        feedforward = sample.reflected_torque_n_m if c['inner.reflected_feedforward'] else 0.0
        command = self._limit(p + d + feedforward)
        self.terms = terms(mode, self.phase, reference, self._estimate(sample), p, 0.0, d,
                           feedforward, command)
        return command

    def _estimate(self, sample: ControlInput) -> float:
        """The estimated position of the target mass [m] (NaN when it is not given)."""
        index = self._target_index
        return float(sample.positions_m[index]) if index < len(sample.positions_m) else math.nan

    def _pid(self, sample: ControlInput, reference: float, dt: float) -> float:
        index = self._target_index
        if index >= len(sample.positions_m):
            raise ParameterError(f"parameter 'target_mass' = {index + 1}: the chain has "
                                 f'{len(sample.positions_m)} masses')
        position = sample.positions_m[index]
        if not math.isfinite(position):
            self.pid.terms = (0.0, 0.0, 0.0)
            return 0.0
        error = reference - position
        where = self._derivative_on
        if where == 'error':
            return self.pid.compute(error, dt)
        if where == 'measurement':
            velocity = sample.velocities_m_s[index]
            return self.pid.compute(error, dt, error_dot=-velocity)
        return self.pid.compute(error, dt, error_dot=-self._radius_m * sample.motor_velocity_rad_s)
