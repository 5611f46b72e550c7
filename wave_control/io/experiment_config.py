"""Experiment files: the nodes' parameters and the phases to run.

An experiment YAML looks like::

    name: recommended
    mode: lockstep                  # lockstep (repeatable) | realtime (wall clock)
    graph: composed                 # composed (one process) | processes; default by mode
    recorder: inprocess             # inprocess (composed only) | process; default: inprocess
                                    # on composed, process on processes
    storage: mcap                   # the recorder's storage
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
from wave_control.core.errors import ConfigFileError
from wave_control.core.params import flatten
from wave_control.io.yaml_params import load_yaml, node_parameters

NODES = ('motor_driver', 'torque_observer', 'position_estimator', 'controller', 'bag_recorder')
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
    graph: str | None = None
    """``composed`` | ``processes``; None: composed in realtime, processes in lockstep."""
    recorder: str | None = None
    """``inprocess`` | ``process``; None: see :func:`default_recorder`."""

    @property
    def chosen_graph(self) -> str:
        """The graph this run uses (the file's, or the mode's default)."""
        return self.graph or ('composed' if self.mode == 'realtime' else 'processes')

    @property
    def chosen_recorder(self) -> str:
        """The recorder this run uses (the file's, or the default of its graph and mode)."""
        if self.recorder:
            return self.recorder
        # inside composed it costs less CPU and nothing on the loop (README, "Recording")
        return 'inprocess' if self.chosen_graph == 'composed' else 'process'

    def node_params(self, node: str) -> dict[str, Any]:
        """Flat parameters of ``node`` (package defaults overlaid with the experiment's)."""
        return dict(self.params.get(node, {}))


def _defaults(node: str) -> dict[str, Any]:
    try:
        return node_parameters(load_yaml(config_file(f'{node}.yaml')), node)
    except ConfigFileError:
        return {}


def experiment_from_mapping(document: Mapping[str, Any], source: Path | None = None,
                            ) -> ExperimentConfig:
    """Parse an experiment document (see the module text)."""
    unknown = sorted(set(document) - {'name', 'mode', 'storage', 'params', 'phases', 'graph',
                                      'recorder'})
    if unknown:
        raise ConfigFileError(f'unknown experiment key(s): {", ".join(unknown)}')
    mode = document.get('mode', 'lockstep')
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
    for node in NODES:
        params[node] = _defaults(node)
        params[node].update(flatten(overrides.get(node) or {}))
    for node in overrides:
        if node not in NODES:
            raise ConfigFileError(f"experiment params for unknown node '{node}'")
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
                            events=tuple(ordered), duration_s=clock, source=source,
                            graph=graph, recorder=recorder)


def load_experiment(path: Path | str) -> ExperimentConfig:
    """Read an experiment file (a path, or a name in the package's config folder)."""
    resolved = config_file(path)
    return experiment_from_mapping(load_yaml(resolved), resolved)


def is_experiment(document: Mapping[str, Any]) -> bool:
    """Whether a YAML document is an experiment (it has ``phases``)."""
    return 'phases' in document
