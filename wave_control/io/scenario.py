# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Scenario files for the batch tools: which rig, observer, control and excitation, how long.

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
    chain_file: chains/paper_1kg.yaml         # the model of the estimator, controller, observer
    estimator: {method: kalman}               # position_estimator parameters (+ _params_file)
    controller: {mode: pid}                   # controller parameters (+ _params_file)

The rig (the plant) keeps its own true chain (``rig: {plant: {chain: …}}``); ``chain_file``
(top level, or per section) is what the model nodes assume.

Relative paths are looked up next to the scenario file, then in the package's config folder.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wave_control.config import config_file
from wave_control.core.chain_model import CHAIN_FILE_SPEC, ChainModel
from wave_control.core.controller import CONTROLLER_PARAMS, ControllerConfig
from wave_control.core.delay import (
    DELAY_COMPENSATION_PARAMS,
    DelayCompensationConfig,
    split_delay_params,
)
from wave_control.core.errors import ConfigFileError, ParameterError, WaveControlError
from wave_control.core.estimators import ESTIMATOR_PARAMS, EstimatorConfig
from wave_control.core.excitation import Excitation
from wave_control.core.hold import HoldConfig
from wave_control.core.observer import OBSERVER_PARAMS, ObserverConfig
from wave_control.core.params import canonical, flatten, ParamSpec, resolve, subset
from wave_control.core.pipeline import LoadChange
from wave_control.core.rig import RIG_PARAMS, RigConfig
from wave_control.io.chain_file import load_chain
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
_ESTIMATOR_SPECS = (CHAIN_FILE_SPEC, *ESTIMATOR_PARAMS)
_CONTROLLER_SPECS = (CHAIN_FILE_SPEC, *CONTROLLER_PARAMS)
_OBSERVER_SPECS = (CHAIN_FILE_SPEC, *OBSERVER_PARAMS)
_SECTIONS = {'rig', 'rig_params_file', 'observer', 'observer_params_file', 'estimator',
             'estimator_params_file', 'controller', 'controller_params_file', 'simulate',
             'chain_file'}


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
        """Return the number of samples in the run."""
        return round(self.duration_s * self.rig.rate_hz)

    @property
    def boundary(self) -> str:
        """Return the chain's boundary at the motor during this run (for identification)."""
        return 'closed_loop' if self.control == 'hold' else 'free'


def _resolve_relative(name: str, base: Path | None) -> Path:
    if base is not None and (base / name).is_file():
        return base / name
    return config_file(name)


def params_from_file(path: Path, node_name: str, specs: tuple[ParamSpec, ...]) -> dict[str, Any]:
    """
    Return the parameters of ``specs`` that a ROS params file gives ``node_name``.

    A parameter may be named there by a former name.
    """
    return subset(node_parameters(load_yaml(path), node_name), specs)


def _section(document: Mapping[str, Any], name: str, node: str, specs: tuple[ParamSpec, ...],
             base: Path | None, default_file: str | None = None) -> dict[str, Any]:
    values: dict[str, Any] = {}
    file_name = document.get(f'{name}_params_file', default_file)
    if file_name and not isinstance(file_name, str):
        raise ConfigFileError(f"'{name}_params_file' = {file_name!r}: allowed a file name")
    if file_name:
        values.update(params_from_file(_resolve_relative(str(file_name), base), node, specs))
    if 'chain_file' in document and any(spec.name == 'chain_file' for spec in specs):
        values['chain_file'] = document['chain_file']
    section = document.get(name) or {}
    if not isinstance(section, Mapping):
        raise ConfigFileError(f"section '{name}' must be a mapping, got {section!r}")
    values.update(flatten(section))
    return values


def model_chain(values: Mapping[str, Any], base: Path | None,
                ) -> tuple[dict[str, Any], ChainModel | None, str]:
    """
    Return a model node's values without ``chain_file``, and the chain it names.

    The chain (or None) comes with how it is named in messages.
    """
    values = canonical((CHAIN_FILE_SPEC,), values)
    name = values.pop('chain_file', '')
    if not name:
        return values, None, 'the chain.* parameters'
    if not isinstance(name, str):
        raise ConfigFileError(f"'chain_file' must be a file name, got {name!r}")
    return values, load_chain(_resolve_relative(name, base)), f"chain_file '{name}'"


def observer_from_file(name: str | Path) -> ObserverConfig:
    """Return the observer configuration of a torque_observer parameter file (and chain)."""
    path = config_file(name)
    values = params_from_file(path, 'torque_observer', _OBSERVER_SPECS)
    rest, chain, source = model_chain(values, path.parent)
    return ObserverConfig.from_params(rest, chain, source)


def model_configs(estimator: Mapping[str, Any], controller: Mapping[str, Any],
                  observer: Mapping[str, Any], base: Path | None,
                  ) -> tuple[EstimatorConfig, ControllerConfig, ObserverConfig]:
    """
    Return the three model nodes' configs, each completed from its chain file.

    Their chain models must agree (a :class:`ConfigFileError` names both).
    """
    configs = []
    for section, cls, values in (('estimator', EstimatorConfig, estimator),
                                 ('controller', ControllerConfig, controller),
                                 ('observer', ObserverConfig, observer)):
        try:
            rest, chain, source = model_chain(values, base)
            configs.append(cls.from_params(rest, chain, source))
        except ParameterError as exc:
            raise ConfigFileError(f'section {section!r}: {exc}') from exc
    estimator_config, controller_config, observer_config = configs
    check_models_agree(estimator_config, controller_config)
    return estimator_config, controller_config, observer_config


def check_models_agree(estimator: EstimatorConfig, controller: ControllerConfig) -> None:
    """Raise :class:`ConfigFileError` when the estimator's and controller's chains differ."""
    ours, theirs = estimator.chain(), controller.chain()
    if ours.fingerprint() != theirs.fingerprint():
        raise ConfigFileError(
            f'the estimator and the controller assume different chain models: estimator '
            f'masses {list(ours.masses_kg)} kg, stiffness {list(ours.stiffness_n_m)} N/m '
            f'(fingerprint {ours.fingerprint()}); controller masses {list(theirs.masses_kg)} kg, '
            f'stiffness {list(theirs.stiffness_n_m)} N/m (fingerprint {theirs.fingerprint()}): '
            'give both the same chain_file')


def check_plant_size(rig: RigConfig, estimator: EstimatorConfig) -> None:
    """Raise :class:`ConfigFileError` when the model's chain has another size than the rig's."""
    if rig.n != estimator.n:
        raise ConfigFileError(
            f"the estimator's chain model has {estimator.n} masses but the rig "
            f"('plant.chain.masses_kg') has {rig.n}: give a chain_file with {rig.n} masses "
            'or another rig')


def scenario_from_mapping(document: Mapping[str, Any], base: Path | None = None) -> Scenario:
    """Build a :class:`Scenario` from a parsed YAML mapping."""
    unknown = sorted(set(document) - _SECTIONS)
    if unknown:
        raise ConfigFileError(f'unknown scenario section(s): {", ".join(unknown)}; '
                              f'known: {", ".join(sorted(_SECTIONS))}')
    try:
        rig = RigConfig.from_params(_section(document, 'rig', 'motor_driver', RIG_PARAMS, base))
    except ParameterError as exc:
        raise ConfigFileError(f"section 'rig': {exc}") from exc
    observer_values = _section(document, 'observer', 'torque_observer', _OBSERVER_SPECS, base,
                               'torque_observer.yaml')
    observer_values.setdefault('rate_hz', rig.rate_hz)
    section = document.get('simulate') or {}
    if not isinstance(section, Mapping):
        raise ConfigFileError(f"section 'simulate' must be a mapping, got {section!r}")
    section = dict(section)
    try:
        excitation = dict(section.pop('excitation', None) or {'kind': 'none'})
        if excitation.get('csv_path'):
            excitation['csv_path'] = str(_resolve_relative(str(excitation['csv_path']), base))
        hold_values = flatten({'hold': section.pop('hold', None) or {},
                               'pulse': section.pop('pulse', None) or {}})
        steps = reference_steps(section.pop('reference', None), 'simulate.reference')
        entries = section.pop('load_changes', None) or ()
        if not isinstance(entries, list | tuple):
            raise ConfigFileError(f'simulate.load_changes = {entries!r}: allowed a list of '
                                  'mappings')
        changes = tuple(_load_change(c, rig.n) for c in entries)
        sim = resolve(SIMULATE_PARAMS, section)
        excitation_config = Excitation.from_params(excitation)
        hold = HoldConfig.from_params(hold_values)
    except (ParameterError, TypeError, ValueError, AttributeError) as exc:
        raise ConfigFileError(f"section 'simulate': {exc}") from exc
    estimator_values = _section(document, 'estimator', 'position_estimator', _ESTIMATOR_SPECS,
                                base, 'position_estimator.yaml')
    controller_values, compensation = split_delay_params(_section(
        document, 'controller', 'controller', _CONTROLLER_SPECS + DELAY_COMPENSATION_PARAMS,
        base, 'controller.yaml'))
    estimator, controller, observer = model_configs(estimator_values, controller_values,
                                                    observer_values, base)
    check_plant_size(rig, estimator)
    return Scenario(
        rig=rig,
        observer=observer,
        estimator=estimator,
        controller=controller,
        excitation=excitation_config,
        hold=hold,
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


def reference_steps(value: Any, where: str) -> tuple[tuple[float, float], ...]:
    """Return the reference steps ``[[time_s, x_ref_m], …]``; errors name ``where``."""
    if value is None:
        return ()
    if not isinstance(value, list | tuple):
        raise ConfigFileError(f'{where} = {value!r}: allowed a list of [time_s, x_ref_m]')
    steps = []
    for i, step in enumerate(value):
        if (not isinstance(step, list | tuple) or len(step) != 2
                or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in step)):
            raise ConfigFileError(f'{where}[{i}] = {step!r}: allowed [time_s, x_ref_m] (two '
                                  'numbers: seconds, metres)')
        steps.append((float(step[0]), float(step[1])))
    return tuple(steps)


def _load_change(entry: Mapping[str, Any], n: int) -> LoadChange:
    if not isinstance(entry, Mapping) or set(entry) - {'time_s', 'rig_loads_kg',
                                                       'estimator_masses_kg'}:
        raise ConfigFileError(f'simulate.load_changes entry {entry!r}: allowed a mapping of '
                              'time_s, rig_loads_kg and optionally estimator_masses_kg')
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
    """
    Read a scenario file (a path, or a name inside the package's config folder).

    Every error (:class:`ConfigFileError`) names the file, the section and the key.
    """
    resolved = config_file(path)
    try:
        return scenario_from_mapping(load_yaml(resolved), resolved.parent)
    except WaveControlError as exc:
        raise ConfigFileError(f"scenario '{resolved}': {exc}") from exc
