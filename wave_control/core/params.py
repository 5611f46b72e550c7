# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Parameter specifications shared by the nodes (ROS parameters) and the batch tools (YAML).

A :class:`ParamSpec` knows its name, default, unit, allowed range, where its default comes
from (the paper or an assumption), the config-dataclass field it fills and the names it had
before (accepted for one release with a :class:`~wave_control.core.errors.DeprecatedParameter`
warning). Nodes declare ROS parameters from the specs; the tools read the same names from
YAML; :func:`build` fills a config dataclass from the same table, so a parameter is written in
one place.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
import math
from typing import Any, TypeVar
import warnings

from wave_control.core.errors import DeprecatedParameter, ParameterError

ConfigT = TypeVar('ConfigT')

Value = bool | int | float | str | list


@dataclass(frozen=True, kw_only=True)
class ParamSpec:
    """One parameter: name, default, meaning and allowed values."""

    name: str
    default: Value
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    low_exclusive: bool = False
    choices: tuple[str, ...] = ()
    source: str = 'assumed'
    runtime: bool = False
    field: str = ''
    """Field of the config dataclass this parameter fills ('' = used by the node only)."""
    aliases: tuple[str, ...] = ()
    """Former names, still accepted (with a deprecation warning naming this one)."""

    @property
    def kind(self) -> type:
        """Python type of the value (float arrays are ``list``)."""
        return type(self.default)

    def range_text(self) -> str:
        """Human-readable allowed range, e.g. ``(0, 1e3]`` or ``one of: a, b``."""
        if self.choices:
            return 'one of: ' + ', '.join(self.choices)
        if self.low is None and self.high is None:
            return 'any finite value'
        left = '(' if self.low_exclusive else '['
        low = '-inf' if self.low is None else f'{self.low:g}'
        high = 'inf' if self.high is None else f'{self.high:g}'
        return f'{left}{low}, {high}]'

    def describe(self) -> str:
        """Describe with unit, range and provenance, for a ROS parameter descriptor."""
        unit = f' [{self.unit}]' if self.unit else ''
        return f'{self.description}{unit}; allowed {self.range_text()}; default from {self.source}'

    def _check_scalar(self, value: Any, where: str) -> float | int | str | bool:
        if self.choices:
            if not isinstance(value, str) or value not in self.choices:
                raise ParameterError(
                    f"parameter '{self.name}'{where} = {value!r} is not allowed: "
                    f'{self.range_text()}'
                )
            return value
        if isinstance(self.default, bool):
            if not isinstance(value, bool):
                raise ParameterError(f"parameter '{self.name}' must be a bool, got {value!r}")
            return value
        if isinstance(self.default, str):
            if not isinstance(value, str):
                raise ParameterError(f"parameter '{self.name}' must be a string, got {value!r}")
            return value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(
                f"parameter '{self.name}'{where} must be a number, got {value!r}"
            )
        if isinstance(self.default, int) and not isinstance(value, int):
            if float(value).is_integer():
                value = int(value)
            else:
                raise ParameterError(
                    f"parameter '{self.name}' must be an integer, got {value!r}"
                )
        if not math.isfinite(value):
            raise ParameterError(
                f"parameter '{self.name}'{where} = {value!r} must be finite: "
                f'allowed {self.range_text()}'
            )
        too_low = self.low is not None and (
            value <= self.low if self.low_exclusive else value < self.low
        )
        too_high = self.high is not None and value > self.high
        if too_low or too_high:
            raise ParameterError(
                f"parameter '{self.name}'{where} = {value!r} is out of range: "
                f'allowed {self.range_text()}{" " + self.unit if self.unit else ""}'
            )
        return value

    def check(self, value: Any) -> Value:
        """Return ``value`` converted to the spec's type, or raise :class:`ParameterError`."""
        if isinstance(self.default, list):
            if isinstance(value, str | bytes) or not isinstance(value, Sequence | Iterable):
                raise ParameterError(
                    f"parameter '{self.name}' must be a list of numbers, got {value!r}"
                )
            items = list(value)
            if not items:
                raise ParameterError(f"parameter '{self.name}' must not be empty")
            return [float(self._check_scalar(v, f'[{i}]')) for i, v in enumerate(items)]
        checked = self._check_scalar(value, '')
        if isinstance(self.default, float):
            return float(checked)
        return checked


def alias_table(specs: Iterable[ParamSpec]) -> dict[str, str]:
    """Former name → current name, for every spec with aliases."""
    return {old: spec.name for spec in specs for old in spec.aliases}


def canonical(specs: Iterable[ParamSpec], values: Mapping[str, Any]) -> dict[str, Any]:
    """
    ``values`` with former names replaced by current ones (warning once for each).

    Raises :class:`ParameterError` when a former and the current name are both given with
    different values.
    """
    aliases = alias_table(specs)
    out = {k: v for k, v in values.items() if k not in aliases}
    for old, value in values.items():
        new = aliases.get(old)
        if new is None:
            continue
        warnings.warn(f"parameter '{old}' is deprecated: use '{new}'", DeprecatedParameter,
                      stacklevel=3)
        if new in out and out[new] != value:
            raise ParameterError(f"parameter '{old}' (deprecated) = {value!r} and '{new}' = "
                                 f'{out[new]!r} are both given and differ: give only {new!r}')
        out[new] = value
    return out


def resolve(specs: Iterable[ParamSpec], values: Mapping[str, Any]) -> dict[str, Value]:
    """
    Defaults overlaid with ``values`` (flat, dotted names), each checked against its spec.

    Former names (aliases) are mapped to current ones with a warning. Unknown names are
    rejected so that a typo in a YAML file is not silently ignored.
    """
    specs = tuple(specs)
    values = canonical(specs, values)
    table = {spec.name: spec for spec in specs}
    unknown = sorted(set(values) - set(table))
    if unknown:
        raise ParameterError(
            f'unknown parameter(s) {", ".join(unknown)}; known: {", ".join(sorted(table))}'
        )
    out: dict[str, Value] = {}
    for name, spec in table.items():
        out[name] = spec.check(values[name]) if name in values else spec.check(spec.default)
    return out


def build(cls: type[ConfigT], specs: Iterable[ParamSpec], values: Mapping[str, Any],
          **extra: Any) -> ConfigT:
    """
    Return a config dataclass ``cls`` from the specs' fields: defaults overlaid with ``values``.

    Lists become tuples; ``extra`` gives fields that no spec fills (derived ones).
    """
    specs = tuple(specs)
    checked = resolve(specs, values)
    fields = {spec.field: tuple(checked[spec.name]) if isinstance(checked[spec.name], list)
              else checked[spec.name] for spec in specs if spec.field}
    return cls(**fields, **extra)


def subset(values: Mapping[str, Any], specs: Iterable[ParamSpec]) -> dict[str, Any]:
    """Return the entries of ``values`` named by ``specs`` (current or former names)."""
    names = set()
    for spec in specs:
        names.add(spec.name)
        names.update(spec.aliases)
    return {k: v for k, v in values.items() if k in names}


RATE_SPEC = ParamSpec(name='rate_hz', default=1000.0, unit='Hz', low=1.0, high=20000.0,
                      field='rate_hz', description='sample rate: one motor sample per period')
"""The sample rate, shared by every node of the control path."""
DIAGNOSTICS_PERIOD_SPEC = ParamSpec(name='diagnostics_period_s', default=1.0, unit='s',
                                    low=0.01, high=3600.0, description='period of /diagnostics')
MAX_GAP_SPEC = ParamSpec(name='max_gap_s', default=0.05, unit='s', low=0.0, low_exclusive=True,
                         high=60.0, runtime=True,
                         description='a longer gap between samples is reported')


def flatten(tree: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    """Nested YAML mapping to dotted names, as ROS 2 does for ``ros__parameters``."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            flat.update(flatten(value, f'{name}.'))
        else:
            flat[name] = value
    return flat


def require_length(name: str, values: Sequence[float], n: int, reference: str) -> None:
    """Raise unless ``values`` has ``n`` entries (the length of parameter ``reference``)."""
    if len(values) != n:
        raise ParameterError(
            f"parameter '{name}' has {len(values)} entries but '{reference}' has {n}: "
            f'allowed exactly {n} entries (one per mass)'
        )


class SampledChain:
    """Mixin for configs with ``masses_kg`` and ``rate_hz``: the chain size and sample period."""

    masses_kg: tuple[float, ...]
    rate_hz: float

    @property
    def n(self) -> int:
        """Return the number of masses."""
        return len(self.masses_kg)

    @property
    def period_s(self) -> float:
        """Sample period [s]."""
        return 1.0 / self.rate_hz
