# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Experiment files: the nodes' parameters and the phases to run.

An experiment YAML looks like::

    name: recommended
    mode: lockstep                  # lockstep (repeatable) | realtime (wall clock)
    graph: composed                 # composed (one process) | processes; default by mode
    recorder: inprocess             # inprocess (composed only) | process; default: inprocess
                                    # on composed, process on processes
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
      - reidentify: {duration_s: 8.0, pulse_at_s: 1.0}  # the identifier's ~/identify: hold
                                            # where it is, pulse, ring, the chain fitted from
                                            # the motor alone, estimator and controller
                                            # reloaded, the controller's mode given back

Every time is turned into an absolute schedule of :class:`Event` on the simulated clock, which
the ROS graph (``experiment``) and the batch tool (``simulate``) both follow.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wave_control.config import config_file
from wave_control.core.errors import ConfigFileError, ParameterError, WaveControlError
from wave_control.core.params import flatten, ParamSpec, resolve
from wave_control.io.yaml_params import load_yaml, node_parameters

NODES = ('motor_driver', 'torque_observer', 'position_estimator', 'controller', 'bag_recorder')
MODEL_NODES = ('torque_observer', 'position_estimator', 'controller')
"""The nodes that hold a chain model (``chain_file``)."""
PHASES = ('impulse_test', 'identify', 'closed_loop', 'reidentify')


@dataclass(frozen=True)
class Event:
    """
    At ``time_s`` (simulated): ``kind`` in identify | mode | reference | load | end.

    A ``reidentify`` phase gives two: ``reidentify_start`` (the controller to hold, its pulse
    at ``pulse_start_s``) and ``reidentify`` at its end (the chain fitted, handed on).
    """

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
    graph: str | None = None
    """``composed`` | ``processes``; None: composed in realtime, processes in lockstep."""
    recorder: str | None = None
    """``inprocess`` | ``process``; None: see :func:`default_recorder`."""

    @property
    def chosen_graph(self) -> str:
        """Return the graph this run uses (the file's, or the mode's default)."""
        return self.graph or ('composed' if self.mode == 'realtime' else 'processes')

    @property
    def chosen_recorder(self) -> str:
        """Return the recorder this run uses (the file's, or the default of its graph and mode)."""
        if self.recorder:
            return self.recorder
        # inside composed it costs less CPU and nothing on the loop (README, "Recording")
        return 'inprocess' if self.chosen_graph == 'composed' else 'process'

    def node_params(self, node: str) -> dict[str, Any]:
        """Flat parameters of ``node`` (package defaults overlaid with the experiment's)."""
        return dict(self.params.get(node, {}))

    def model_values(self) -> dict[str, dict[str, Any]]:
        """
        Return the complete values of the model nodes.

        ``torque_observer``, ``position_estimator`` and ``controller``, each completed from its
        chain file as the node completes them.
        """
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
                                      'chain_file', 'graph', 'recorder'})
    if unknown:
        raise ConfigFileError(f'unknown experiment key(s): {", ".join(unknown)}; allowed: '
                              'name, mode, graph, recorder, storage, chain_file, params, phases')
    mode = document.get('mode', 'lockstep')
    for key in ('name', 'storage', 'chain_file'):
        if key in document and not isinstance(document[key], str):
            raise ConfigFileError(f"experiment '{key}' = {document[key]!r}: allowed a string")
    if document.get('storage', 'mcap') not in ('mcap', 'sqlite3'):
        raise ConfigFileError(f"experiment 'storage' = {document['storage']!r}: allowed mcap, "
                              'sqlite3')
    if mode not in ('lockstep', 'realtime'):
        raise ConfigFileError(f"experiment 'mode' = {mode!r}: allowed lockstep, realtime")
    graph = document.get('graph')
    if graph not in (None, 'composed', 'processes'):
        raise ConfigFileError(f"experiment 'graph' = {graph!r}: allowed composed, processes")
    recorder = document.get('recorder')
    if recorder not in (None, 'inprocess', 'process'):
        raise ConfigFileError(f"experiment 'recorder' = {recorder!r}: allowed inprocess, "
                              'process')
    if recorder == 'inprocess' and graph == 'processes':
        raise ConfigFileError("experiment 'recorder' = 'inprocess' needs graph: composed")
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
        raise ConfigFileError("missing key 'phases': an experiment needs at least one phase "
                              '(impulse_test, identify, closed_loop, reidentify)')
    if not isinstance(phases, list):
        raise ConfigFileError(f"'phases' must be a list of one-key mappings, got {phases!r}")
    first_mode = None
    for index, entry in enumerate(phases):
        if not isinstance(entry, Mapping) or len(entry) != 1:
            raise ConfigFileError(f'phases[{index}]: each phase is a one-key mapping, got '
                                  f'{entry!r}')
        (kind, spec), = entry.items()
        if kind not in PHASES:
            raise ConfigFileError(f"phases[{index}]: phase '{kind}': allowed "
                                  f"{', '.join(PHASES)}")
        p = _phase_values(index, kind, spec)
        if kind == 'impulse_test':
            first_mode = first_mode or 'hold'
            events.append(Event(clock, 'mode', {'mode': 'hold', 'phase_start_s': clock}))
            clock += p['duration_s']
        elif kind == 'identify':
            events.append(Event(clock, 'identify', {'window_s': p['window_s'],
                                                    'settle_s': p['settle_s']}))
        elif kind == 'reidentify':
            if p['pulse_at_s'] >= p['duration_s']:
                raise ConfigFileError(f'phases[{index}].reidentify: pulse_at_s '
                                      f"{p['pulse_at_s']:g} must be before its duration_s "
                                      f"{p['duration_s']:g}")
            first_mode = first_mode or 'hold'
            if clock == 0.0:  # the graph starts with it (events at 0 are the start values)
                params['controller']['pulse.start_s'] = p['pulse_at_s']
            events.append(Event(clock, 'reidentify_start', {
                'phase_start_s': clock, 'pulse_start_s': clock + p['pulse_at_s'],
                'pulse_after_s': p['pulse_at_s'], 'duration_s': p['duration_s'],
                'window_s': p['window_s']}))
            clock += p['duration_s']
            events.append(Event(clock, 'reidentify', {
                'phase_start_s': clock - p['duration_s'], 'window_s': p['window_s']}))
        else:
            start = clock
            mode_name = p.get('mode') or params['controller'].get('mode', 'pid')
            first_mode = first_mode or mode_name
            events.append(Event(start, 'mode', {'mode': mode_name, 'phase_start_s': start}))
            for at, value in p['reference']:
                events.append(Event(start + at, 'reference', {'reference_m': value}))
            change = p['load_change']
            if change:
                events.append(Event(start + change['at_s'], 'load', {
                    'rig_loads_kg': change['rig_loads_kg'],
                    'estimator_masses_kg': change.get('estimator_masses_kg')}))
            clock += p['duration_s']
    events.append(Event(clock, 'end'))
    params['controller']['mode'] = first_mode or params['controller'].get('mode', 'pid')
    ordered = sorted(events, key=lambda e: (e.time_s, (
        'end', 'identify', 'reidentify', 'mode', 'reidentify_start', 'load',
        'reference').index(e.kind)))
    return ExperimentConfig(name=str(document.get('name', 'experiment')), mode=mode,
                            storage=str(document.get('storage', 'mcap')), params=params,
                            events=tuple(ordered), duration_s=clock, source=source,
                            graph=graph, recorder=recorder)


_TIME = {'unit': 's', 'low': 0.0, 'high': 1.0e6}
PHASE_SPECS: dict[str, tuple[ParamSpec, ...]] = {
    'impulse_test': (ParamSpec(name='duration_s', default=3.0, low_exclusive=True,
                               description='hold, pulse and ring', **_TIME),),
    'identify': (ParamSpec(name='window_s', default=2.0, low_exclusive=True,
                           description='ring used after the pulse', **_TIME),
                 ParamSpec(name='settle_s', default=0.02, description='skipped after the pulse',
                           **_TIME)),
    'reidentify': (ParamSpec(name='duration_s', default=8.0, low_exclusive=True,
                             description='hold, pulse and ring (the fit uses six periods of '
                                         'the slowest mode after the pulse)', **_TIME),
                   ParamSpec(name='pulse_at_s', default=1.0,
                             description='the pulse, from the phase start (the chain settles '
                                         'under the hold loop before it)', **_TIME),
                   ParamSpec(name='window_s', default=0.0,
                             description='data after the pulse fitted (0 = six periods of '
                                         'the slowest mode)', **_TIME)),
    'closed_loop': (ParamSpec(name='duration_s', default=6.0, low_exclusive=True,
                              description='phase length', **_TIME),
                    ParamSpec(name='mode', default='', choices=('', 'hold', 'pid', 'wave',
                                                                'position'),
                              description="the controller's mode ('' = its parameter)")),
}
"""Keys of each phase (``reference`` and ``load_change`` of closed_loop are checked apart)."""
_LOAD_KEYS = ('at_s', 'rig_loads_kg', 'estimator_masses_kg')


def _phase_values(index: int, kind: str, spec: Any) -> dict[str, Any]:
    """Return a phase's checked values; errors name ``phases[i].<kind>.<key>``."""
    where = f'phases[{index}].{kind}'
    if spec is None:
        spec = {}
    if not isinstance(spec, Mapping):
        raise ConfigFileError(f'{where} must be a mapping, got {spec!r}')
    spec = dict(spec)
    extra = {'reference', 'load_change'} if kind == 'closed_loop' else set()
    specs = PHASE_SPECS[kind]
    unknown = sorted(set(spec) - {s.name for s in specs} - extra)
    if unknown:
        raise ConfigFileError(f"{where}: unknown key(s) {', '.join(unknown)}: allowed "
                              + ', '.join(sorted({s.name for s in specs} | extra)))
    try:
        values = resolve(specs, {k: v for k, v in spec.items() if k not in extra})
    except ParameterError as exc:
        raise ConfigFileError(f'{where}: {exc}') from exc
    if kind != 'closed_loop':
        return values
    from wave_control.io.scenario import reference_steps

    steps = list(reference_steps(spec.get('reference'), f'{where}.reference'))
    values['reference'] = steps
    change = spec.get('load_change')
    if change is not None:
        if not isinstance(change, Mapping) or 'at_s' not in change or \
                'rig_loads_kg' not in change or set(change) - set(_LOAD_KEYS):
            raise ConfigFileError(f'{where}.load_change = {change!r}: allowed a mapping of '
                                  'at_s, rig_loads_kg and optionally estimator_masses_kg')
        loads = ParamSpec(name=f'{where}.load_change.rig_loads_kg', default=[0.0], low=0.0,
                          high=1.0e4, unit='kg', description='loads')
        masses = ParamSpec(name=f'{where}.load_change.estimator_masses_kg', default=[1.0],
                           low=0.0, low_exclusive=True, high=1.0e4, unit='kg',
                           description='masses')
        at = ParamSpec(name=f'{where}.load_change.at_s', default=0.0, description='time',
                       **_TIME)
        try:
            change = {'at_s': at.check(change['at_s']),
                      'rig_loads_kg': loads.check(change['rig_loads_kg']),
                      'estimator_masses_kg': masses.check(change['estimator_masses_kg'])
                      if change.get('estimator_masses_kg') is not None else None}
        except ParameterError as exc:
            raise ConfigFileError(str(exc)) from exc
    values['load_change'] = change
    return values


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
    """
    Check every node's parameters before anything starts.

    Raises :class:`ConfigFileError` naming the node and the parameter (and both chain models
    when they differ).
    """
    from wave_control.core.controller import ControllerConfig
    from wave_control.core.errors import ParameterError
    from wave_control.core.estimators import EstimatorConfig
    from wave_control.core.params import resolve, subset
    from wave_control.core.rig import RIG_PARAMS, RigConfig
    from wave_control.io.scenario import check_models_agree, check_plant_size
    from wave_control.nodes.specs import NODE_SPECS

    for node in NODES:
        try:
            resolve(NODE_SPECS[node], config.node_params(node))
        except ParameterError as exc:
            raise ConfigFileError(f'params of {node}: {exc}') from exc
    try:
        rig = RigConfig.from_params(subset(config.node_params('motor_driver'), RIG_PARAMS))
    except ParameterError as exc:
        raise ConfigFileError(f'motor_driver: {exc}') from exc
    values = config.model_values()
    estimator = EstimatorConfig.from_values(values['position_estimator'])
    controller = ControllerConfig.from_values(values['controller'])
    check_models_agree(estimator, controller)
    check_plant_size(rig, estimator)
    for event in config.events:
        for key in ('rig_loads_kg', 'estimator_masses_kg'):
            given = event.data.get(key) if event.kind == 'load' else None
            if given is not None and len(given) != rig.n:
                raise ConfigFileError(f'phase closed_loop: load_change.{key} has {len(given)} '
                                      f'entries but the chain has {rig.n} masses: allowed '
                                      f'exactly {rig.n}')


def load_experiment(path: Path | str) -> ExperimentConfig:
    """
    Read and check an experiment file (a path, or a name in the package's config folder).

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
