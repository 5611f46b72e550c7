"""Scenario files for the batch tools: which rig, which excitation, for how long.

A scenario YAML looks like::

    rig_params_file: motor_driver.yaml   # optional: a ROS parameter file of motor_driver
    rig:                                 # optional overrides, nested or dotted names
      chain: {load_masses_kg: [0.0, 1.0, 1.0]}
    simulate:
      duration_s: 10.0
      storage: mcap                      # or sqlite3
      excitation: {kind: chirp, amplitude_a: 0.05, f0_hz: 0.5, f1_hz: 8.0, sweep_s: 10.0}

Relative paths are looked up next to the scenario file, then in the package's config folder.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wave_control.config import config_file
from wave_control.core.errors import ConfigFileError
from wave_control.core.excitation import Excitation
from wave_control.core.params import ParamSpec, flatten, resolve
from wave_control.core.rig import RIG_PARAMS, RigConfig
from wave_control.io.yaml_params import load_yaml, node_parameters

SIMULATE_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(name='duration_s', default=10.0, unit='s', low=0.0, low_exclusive=True,
              high=1.0e6, description='length of the simulated run'),
    ParamSpec(name='storage', default='mcap', choices=('mcap', 'sqlite3'),
              description='rosbag2 storage plugin of DIR/bag'),
)


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A validated scenario."""

    rig: RigConfig
    excitation: Excitation
    duration_s: float
    storage: str
    source: Path | None = None

    @property
    def samples(self) -> int:
        """Number of samples in the run."""
        return round(self.duration_s * self.rig.rate_hz)


def _resolve_relative(name: str, base: Path | None) -> Path:
    if base is not None and (base / name).is_file():
        return base / name
    return config_file(name)


def rig_values_from_file(path: Path) -> dict[str, Any]:
    """The rig parameters (names of :data:`RIG_PARAMS`) of motor_driver in a ROS params file."""
    known = {spec.name for spec in RIG_PARAMS}
    values = node_parameters(load_yaml(path), 'motor_driver')
    return {key: value for key, value in values.items() if key in known}


def scenario_from_mapping(document: dict[str, Any], base: Path | None = None) -> Scenario:
    """Build a :class:`Scenario` from a parsed YAML mapping."""
    unknown = sorted(set(document) - {'rig', 'rig_params_file', 'simulate'})
    if unknown:
        raise ConfigFileError(f'unknown scenario section(s): {", ".join(unknown)}')
    rig_values: dict[str, Any] = {}
    if document.get('rig_params_file'):
        rig_values.update(rig_values_from_file(
            _resolve_relative(str(document['rig_params_file']), base)))
    rig_values.update(flatten(document.get('rig') or {}))
    section = dict(document.get('simulate') or {})
    excitation = dict(section.pop('excitation', None) or {'kind': 'none'})
    if excitation.get('csv_path'):
        excitation['csv_path'] = str(_resolve_relative(str(excitation['csv_path']), base))
    sim = resolve(SIMULATE_PARAMS, section)
    return Scenario(
        rig=RigConfig.from_params(rig_values),
        excitation=Excitation.from_params(excitation),
        duration_s=float(sim['duration_s']),
        storage=str(sim['storage']),
        source=base,
    )


def load_scenario(path: Path | str) -> Scenario:
    """Read a scenario file (a path, or a name inside the package's config folder)."""
    resolved = config_file(path)
    return scenario_from_mapping(load_yaml(resolved), resolved.parent)
