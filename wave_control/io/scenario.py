"""Scenario files for the batch tools: which rig, observer, control and excitation, how long.

A scenario YAML looks like::

    rig_params_file: motor_driver.yaml        # optional: a ROS parameter file of motor_driver
    rig:                                      # optional overrides, nested or dotted names
      chain: {load_masses_kg: [0.0, 1.0, 1.0]}
    observer_params_file: torque_observer.yaml  # optional (this is the default)
    observer: {g_dist_rad_s: 100.0}
    simulate:
      duration_s: 10.0
      storage: mcap                           # or sqlite3
      control: open_loop                      # open_loop | hold (impulse test) | closed_loop
      excitation: {kind: chirp, amplitude_a: 0.05, f0_hz: 0.5, f1_hz: 8.0, sweep_s: 10.0}
      hold: {stiffness_n_m_rad: 1.0, damping_n_m_s_rad: 3.5e-3}
      pulse: {amplitude_n_m: 0.25, width_s: 0.08, start_s: 0.5}
      feedback: estimate                      # closed_loop: estimate | encoder (baseline)
      reference: [[0.5, 0.05]]                # closed_loop: steps of (time s, x_ref m)
      load_changes: [{time_s: 5.0, rig_loads_kg: [0, 1, 1], estimator_masses_kg: [0.5, 1.5, 1.5]}]
    estimator: {method: kalman}               # position_estimator parameters (+ _params_file)
    controller: {mode: pid}                   # controller parameters (+ _params_file)

Relative paths are looked up next to the scenario file, then in the package's config folder.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wave_control.config import config_file
from wave_control.core.controller import CONTROLLER_PARAMS, ControllerConfig
from wave_control.core.delay import (
    DELAY_COMPENSATION_PARAMS,
    DelayCompensationConfig,
    split_delay_params,
)
from wave_control.core.errors import ConfigFileError
from wave_control.core.estimators import ESTIMATOR_PARAMS, EstimatorConfig
from wave_control.core.excitation import Excitation
from wave_control.core.hold import HoldConfig
from wave_control.core.observer import OBSERVER_PARAMS, ObserverConfig
from wave_control.core.params import ParamSpec, flatten, resolve
from wave_control.core.pipeline import LoadChange
from wave_control.core.rig import RIG_PARAMS, RigConfig
from wave_control.io.yaml_params import load_yaml, node_parameters

SIMULATE_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(name='duration_s', default=10.0, unit='s', low=0.0, low_exclusive=True,
              high=1.0e6, description='length of the simulated run'),
    ParamSpec(name='storage', default='mcap', choices=('mcap', 'sqlite3'),
              description='rosbag2 storage plugin of DIR/bag'),
    ParamSpec(name='control', default='open_loop', choices=('open_loop', 'hold', 'closed_loop'),
              description='open-loop excitation, the hold loop with a pulse (impulse test), '
                          'or the controller (its mode in the controller section)'),
    ParamSpec(name='feedback', default='estimate', choices=('estimate', 'encoder'),
              description='closed loop: the estimate, or (a baseline only here) the encoders'),
    ParamSpec(name='transport_delay_periods', default=0.0, unit='periods', low=0.0,
              high=1000.0, description='commands reach the rig this many sample periods after '
              'the sample they answer (fractions act within the period)'),
    ParamSpec(name='jitter_periods', default=0.0, unit='periods', low=0.0, high=1000.0,
              description='plus a seeded uniform random delay in [0, this] per command'),
    ParamSpec(name='delay_seed', default=0, low=0, high=2**31 - 1,
              description='seed of the jitter'),
)
_SECTIONS = {'rig', 'rig_params_file', 'observer', 'observer_params_file', 'estimator',
             'estimator_params_file', 'controller', 'controller_params_file', 'simulate'}


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A validated scenario."""

    rig: RigConfig
    observer: ObserverConfig
    estimator: EstimatorConfig
    controller: ControllerConfig
    excitation: Excitation
    hold: HoldConfig
    control: str
    feedback: str
    duration_s: float
    storage: str
    reference_steps: tuple[tuple[float, float], ...] = ()
    load_changes: tuple[LoadChange, ...] = ()
    transport_delay_periods: float = 0.0
    jitter_periods: float = 0.0
    delay_seed: int = 0
    delay_compensation: DelayCompensationConfig = field(default_factory=DelayCompensationConfig)

    @property
    def samples(self) -> int:
        """Number of samples in the run."""
        return round(self.duration_s * self.rig.rate_hz)

    @property
    def boundary(self) -> str:
        """The chain's boundary at the motor during this run (for identification)."""
        return 'closed_loop' if self.control == 'hold' else 'free'


def _resolve_relative(name: str, base: Path | None) -> Path:
    if base is not None and (base / name).is_file():
        return base / name
    return config_file(name)


def params_from_file(path: Path, node_name: str, specs: tuple[ParamSpec, ...]) -> dict[str, Any]:
    """The parameters named in ``specs`` that a ROS params file gives ``node_name``."""
    known = {spec.name for spec in specs}
    values = node_parameters(load_yaml(path), node_name)
    return {key: value for key, value in values.items() if key in known}


def _section(document: Mapping[str, Any], name: str, node: str, specs: tuple[ParamSpec, ...],
             base: Path | None, default_file: str | None = None) -> dict[str, Any]:
    values: dict[str, Any] = {}
    file_name = document.get(f'{name}_params_file', default_file)
    if file_name:
        values.update(params_from_file(_resolve_relative(str(file_name), base), node, specs))
    values.update(flatten(document.get(name) or {}))
    return values


def scenario_from_mapping(document: Mapping[str, Any], base: Path | None = None) -> Scenario:
    """Build a :class:`Scenario` from a parsed YAML mapping."""
    unknown = sorted(set(document) - _SECTIONS)
    if unknown:
        raise ConfigFileError(f'unknown scenario section(s): {", ".join(unknown)}; '
                              f'known: {", ".join(sorted(_SECTIONS))}')
    rig = RigConfig.from_params(_section(document, 'rig', 'motor_driver', RIG_PARAMS, base))
    observer_values = _section(document, 'observer', 'torque_observer', OBSERVER_PARAMS, base,
                               'torque_observer.yaml')
    observer_values.setdefault('rate_hz', rig.rate_hz)
    section = dict(document.get('simulate') or {})
    excitation = dict(section.pop('excitation', None) or {'kind': 'none'})
    if excitation.get('csv_path'):
        excitation['csv_path'] = str(_resolve_relative(str(excitation['csv_path']), base))
    hold_values = flatten({'hold': section.pop('hold', None) or {},
                           'pulse': section.pop('pulse', None) or {}})
    steps = tuple((float(t), float(x)) for t, x in section.pop('reference', None) or ())
    changes = tuple(_load_change(c, rig.n) for c in section.pop('load_changes', None) or ())
    sim = resolve(SIMULATE_PARAMS, section)
    estimator_values = _section(document, 'estimator', 'position_estimator', ESTIMATOR_PARAMS,
                                base, 'position_estimator.yaml')
    controller_values, compensation = split_delay_params(_section(
        document, 'controller', 'controller', CONTROLLER_PARAMS + DELAY_COMPENSATION_PARAMS,
        base, 'controller.yaml'))
    return Scenario(
        rig=rig,
        observer=ObserverConfig.from_params(observer_values),
        estimator=EstimatorConfig.from_params(estimator_values),
        controller=ControllerConfig.from_params(controller_values),
        excitation=Excitation.from_params(excitation),
        hold=HoldConfig.from_params(hold_values),
        control=str(sim['control']),
        feedback=str(sim['feedback']),
        duration_s=float(sim['duration_s']),
        storage=str(sim['storage']),
        reference_steps=steps,
        load_changes=changes,
        transport_delay_periods=float(sim['transport_delay_periods']),
        jitter_periods=float(sim['jitter_periods']),
        delay_seed=int(sim['delay_seed']),
        delay_compensation=DelayCompensationConfig.from_params(compensation),
    )


def _load_change(entry: Mapping[str, Any], n: int) -> LoadChange:
    try:
        loads = tuple(float(v) for v in entry['rig_loads_kg'])
        masses = entry.get('estimator_masses_kg')
        change = LoadChange(float(entry['time_s']), loads,
                            tuple(float(v) for v in masses) if masses is not None else None)
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigFileError(
            'simulate.load_changes entries need time_s, rig_loads_kg and optionally '
            f'estimator_masses_kg: {exc}') from exc
    if len(change.rig_loads_kg) != n or (masses is not None and len(masses) != n):
        raise ConfigFileError(f'simulate.load_changes: need {n} values per list')
    return change


def load_scenario(path: Path | str) -> Scenario:
    """Read a scenario file (a path, or a name inside the package's config folder)."""
    resolved = config_file(path)
    return scenario_from_mapping(load_yaml(resolved), resolved.parent)
