"""Experiment files: the nodes' parameters and the phases to run.

An experiment YAML looks like::

    name: recommended
    mode: lockstep                  # lockstep (repeatable) | realtime (wall clock)
    storage: mcap                   # the recorder's storage
    chain_file: chains/paper_1kg.yaml   # the model of estimator, controller and observer
    params:                         # overrides of the package's config/<node>.yaml
      position_estimator: {method: kalman}
      controller: {mode: pid, pid: {derivative_on: actuator_velocity}}
    phases:
      - impulse_test: {duration_s: 3.0}       # controller in hold; pulse at pulse.start_s
      - identify: {window_s: 2.0}             # identify from that ring; the estimator reloads
      - closed_loop:
          duration_s: 8.0
          mode: pid                           # the controller's mode in this phase
          reference: [[0.5, 0.05]]            # (time from the phase start [s], x_ref [m])
          load_change: {at_s: 4.0, rig_loads_kg: [0, 1, 1], estimator_masses_kg: [0.5, 1.5, 1.5]}

Every time is turned into an absolute schedule of :class:`Event` on the simulated clock, which
the ROS graph (``experiment``) and the batch tool (``simulate``) both follow.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wave_control.config import config_file
from wave_control.core.errors import ConfigFileError, WaveControlError
from wave_control.core.params import flatten
from wave_control.io.yaml_params import load_yaml, node_parameters

NODES = ('motor_driver', 'torque_observer', 'position_estimator', 'controller', 'bag_recorder')
MODEL_NODES = ('torque_observer', 'position_estimator', 'controller')
"""The nodes that hold a chain model (``chain_file``)."""
PHASES = ('impulse_test', 'identify', 'closed_loop')


@dataclass(frozen=True)
class Event:
    """At ``time_s`` (simulated): ``kind`` in identify | mode | reference | load | end."""

    time_s: float
    kind: str
    data: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, kw_only=True)
class ExperimentConfig:
    """A validated experiment: per-node flat parameters and the event schedule."""

    name: str
    mode: str
    storage: str
    params: Mapping[str, dict[str, Any]]
    events: tuple[Event, ...]
    duration_s: float
    source: Path | None = None

    def node_params(self, node: str) -> dict[str, Any]:
        """Flat parameters of ``node`` (package defaults overlaid with the experiment's)."""
        return dict(self.params.get(node, {}))

    def model_values(self) -> dict[str, dict[str, Any]]:
        """Complete values of the model nodes (``torque_observer``, ``position_estimator``,
        ``controller``), each completed from its chain file as the node completes them."""
        return complete_model_values(self.params, self.source.parent if self.source else None)


def _defaults(node: str) -> dict[str, Any]:
    try:
        return node_parameters(load_yaml(config_file(f'{node}.yaml')), node)
    except ConfigFileError:
        return {}


def experiment_from_mapping(document: Mapping[str, Any], source: Path | None = None,
                            ) -> ExperimentConfig:
    """Parse an experiment document (see the module text)."""
    unknown = sorted(set(document) - {'name', 'mode', 'storage', 'params', 'phases',
                                      'chain_file'})
    if unknown:
        raise ConfigFileError(f'unknown experiment key(s): {", ".join(unknown)}; allowed: '
                              'name, mode, storage, chain_file, params, phases')
    mode = document.get('mode', 'lockstep')
    if mode not in ('lockstep', 'realtime'):
        raise ConfigFileError(f"experiment 'mode' = {mode!r}: allowed lockstep, realtime")
    params: dict[str, dict[str, Any]] = {}
    overrides = document.get('params') or {}
    if not isinstance(overrides, Mapping):
        raise ConfigFileError(f"experiment 'params' must be a mapping of node names, got "
                              f'{overrides!r}')
    for node in NODES:
        params[node] = _defaults(node)
        if document.get('chain_file') and node in MODEL_NODES:
            params[node]['chain_file'] = document['chain_file']
        section = overrides.get(node) or {}
        if not isinstance(section, Mapping):
            raise ConfigFileError(f"experiment params for '{node}' must be a mapping, got "
                                  f'{section!r}')
        params[node].update(flatten(section))
    for node in overrides:
        if node not in NODES:
            raise ConfigFileError(f"experiment params for unknown node '{node}'")
    base = source.parent if source is not None else None
    for node in MODEL_NODES:  # a chain file next to the experiment file, as a full path
        name = params[node].get('chain_file')
        if isinstance(name, str) and name and base is not None and (base / name).is_file():
            params[node]['chain_file'] = str((base / name).resolve())
    events: list[Event] = []
    clock = 0.0
    phases = document.get('phases') or []
    if not phases:
        raise ConfigFileError('an experiment needs at least one phase')
    first_mode = None
    for entry in phases:
        if not isinstance(entry, Mapping) or len(entry) != 1:
            raise ConfigFileError(f'each phase is a one-key mapping, got {entry!r}')
        (kind, spec), = entry.items()
        spec = dict(spec or {})
        if kind not in PHASES:
            raise ConfigFileError(f"phase '{kind}': allowed {', '.join(PHASES)}")
        if kind == 'impulse_test':
            first_mode = first_mode or 'hold'
            events.append(Event(clock, 'mode', {'mode': 'hold', 'phase_start_s': clock}))
            clock += float(spec.get('duration_s', 3.0))
        elif kind == 'identify':
            events.append(Event(clock, 'identify', {'window_s': float(spec.get('window_s', 2.0)),
                                                    'settle_s': float(spec.get('settle_s', 0.02))}))
        else:
            start = clock
            mode_name = spec.get('mode', params['controller'].get('mode', 'pid'))
            first_mode = first_mode or mode_name
            events.append(Event(start, 'mode', {'mode': mode_name, 'phase_start_s': start}))
            for at, value in spec.get('reference') or []:
                events.append(Event(start + float(at), 'reference', {'reference_m': float(value)}))
            change = spec.get('load_change')
            if change:
                events.append(Event(start + float(change['at_s']), 'load', {
                    'rig_loads_kg': [float(v) for v in change['rig_loads_kg']],
                    'estimator_masses_kg': [float(v) for v in change['estimator_masses_kg']]
                    if change.get('estimator_masses_kg') else None}))
            clock += float(spec.get('duration_s', 6.0))
    events.append(Event(clock, 'end'))
    params['controller']['mode'] = first_mode or params['controller'].get('mode', 'pid')
    ordered = sorted(events, key=lambda e: (e.time_s, ('end', 'identify', 'mode', 'load',
                                                       'reference').index(e.kind)))
    return ExperimentConfig(name=str(document.get('name', 'experiment')), mode=mode,
                            storage=str(document.get('storage', 'mcap')), params=params,
                            events=tuple(ordered), duration_s=clock, source=source)


def complete_model_values(params: Mapping[str, Mapping[str, Any]], base: Path | None,
                          ) -> dict[str, dict[str, Any]]:
    """Complete flat values of each model node (its chain file applied, as the node does)."""
    from wave_control.core.chain_model import CHAIN_FILE_SPEC
    from wave_control.core.controller import CONTROLLER_PARAMS, ControllerConfig
    from wave_control.core.errors import ParameterError
    from wave_control.core.estimators import ESTIMATOR_PARAMS, EstimatorConfig
    from wave_control.core.observer import OBSERVER_PARAMS, ObserverConfig
    from wave_control.core.params import subset
    from wave_control.io.scenario import model_chain

    out = {}
    for node, cls, specs in (('torque_observer', ObserverConfig, OBSERVER_PARAMS),
                             ('position_estimator', EstimatorConfig, ESTIMATOR_PARAMS),
                             ('controller', ControllerConfig, CONTROLLER_PARAMS)):
        values = subset(params.get(node, {}), (CHAIN_FILE_SPEC, *specs))
        rest, chain, source = model_chain(values, base)
        try:
            out[node] = cls.complete(rest, chain, source)
            cls.from_values(out[node])
        except ParameterError as exc:
            raise ConfigFileError(f'{node}: {exc}') from exc
    return out


def validate_experiment(config: ExperimentConfig) -> None:
    """Check every node's parameters before anything starts; raise :class:`ConfigFileError`
    naming the node and the parameter (and both chain models when they differ)."""
    from wave_control.core.controller import ControllerConfig
    from wave_control.core.errors import ParameterError
    from wave_control.core.estimators import EstimatorConfig
    from wave_control.core.params import subset
    from wave_control.core.rig import RIG_PARAMS, RigConfig
    from wave_control.io.scenario import check_models_agree, check_plant_size

    try:
        rig = RigConfig.from_params(subset(config.node_params('motor_driver'), RIG_PARAMS))
    except ParameterError as exc:
        raise ConfigFileError(f'motor_driver: {exc}') from exc
    values = config.model_values()
    estimator = EstimatorConfig.from_values(values['position_estimator'])
    controller = ControllerConfig.from_values(values['controller'])
    check_models_agree(estimator, controller)
    check_plant_size(rig, estimator)


def load_experiment(path: Path | str) -> ExperimentConfig:
    """Read and check an experiment file (a path, or a name in the package's config folder).

    Every error (:class:`ConfigFileError`) names the file and the key.
    """
    resolved = config_file(path)
    try:
        config = experiment_from_mapping(load_yaml(resolved), resolved)
        validate_experiment(config)
    except WaveControlError as exc:
        raise ConfigFileError(f"experiment '{resolved}': {exc}") from exc
    return config


def is_experiment(document: Mapping[str, Any]) -> bool:
    """Whether a YAML document is an experiment (it has ``phases``)."""
    return 'phases' in document
