# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""Declare ROS parameters from :class:`~wave_control.core.params.ParamSpec` and guard changes."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
import difflib
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from wave_control.core.errors import ParameterError
from wave_control.core.params import ParamSpec

PAIRING_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(name='max_gap_s', default=0.05, unit='s', low=0.0, low_exclusive=True,
              high=60.0, runtime=True, description='a longer gap between samples is reported'),
    ParamSpec(name='pairing_window', default=50, low=1, high=100000,
              description='unpaired samples kept while waiting for their partner'),
    ParamSpec(name='diagnostics_period_s', default=1.0, unit='s', low=0.01, high=3600.0,
              description='period of /diagnostics'),
)
"""Parameters of the nodes that pair two input topics by stamp."""

_TYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
    list: ParameterType.PARAMETER_DOUBLE_ARRAY,
}
_TYPE_NAMES = {bool: 'bool', int: 'integer', float: 'double', str: 'string',
               list: 'list of doubles'}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """ROS descriptor of a spec: type, description with unit, range, read-only flag."""
    desc = ParameterDescriptor(
        name=spec.name,
        type=_TYPES[spec.kind],
        description=spec.describe(),
        read_only=not spec.runtime,
    )
    if spec.choices:
        desc.additional_constraints = spec.range_text()
    elif spec.low is not None and spec.high is not None:
        if spec.kind is int:
            desc.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                               step=1)]
        elif spec.kind is float:
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
        desc.additional_constraints = f'allowed {spec.range_text()}'
    return desc


def _default(spec: ParamSpec) -> Any:
    return list(spec.default) if isinstance(spec.default, list) else spec.default


def declare(node: Node, specs: Iterable[ParamSpec]) -> dict[str, Any]:
    """Declare every spec on ``node``; return the checked values (flat names).

    Raises :class:`ParameterError` naming the parameter and its allowed range or type when a
    parameter file or ``-p`` override gives a bad value.
    """
    values: dict[str, Any] = {}
    for spec in specs:
        try:
            param = node.declare_parameter(spec.name, _default(spec), descriptor(spec))
            value = param.value
        except InvalidParameterTypeException as exc:
            raise ParameterError(
                f"parameter '{spec.name}' must be a {_TYPE_NAMES[spec.kind]}: {exc}"
            ) from exc
        except (InvalidParameterValueException, ParameterUninitializedException) as exc:
            raise ParameterError(
                f"parameter '{spec.name}' is out of range: allowed {spec.range_text()} "
                f'({exc})'
            ) from exc
        if isinstance(value, int) and spec.kind is float and not isinstance(value, bool):
            value = float(value)
        values[spec.name] = spec.check(list(value) if spec.kind is list else value)
    refuse_unknown(node)
    return values


def refuse_unknown(node: Node) -> None:
    """Raise :class:`ParameterError` for a parameter given to ``node`` that it does not have.

    ROS ignores undeclared parameters silently, so a misspelt gain would run with its default;
    here it stops the node and names the closest parameter it does have.
    """
    overrides = getattr(node, '_parameter_overrides', {})
    unknown = sorted(name for name in overrides if not node.has_parameter(name))
    if not unknown:
        return
    known = [name for name in node._parameters]
    hints = []
    for name in unknown:
        close = difflib.get_close_matches(name, known, n=1)
        hints.append(f"'{name}'" + (f" (did you mean '{close[0]}'?)" if close else ''))
    raise ParameterError(f"{node.get_name()} has no parameter {', '.join(hints)}; "
                         'see its parameter descriptors for the names it takes')


def guard_changes(
    node: Node,
    specs: Iterable[ParamSpec],
    apply: Callable[[Mapping[str, Any]], None],
) -> None:
    """Refuse bad run-time ``set_parameters`` with a reason; hand accepted ones to ``apply``.

    ``apply`` gets the checked new values and may raise :class:`ParameterError` to refuse a
    combination (the reason is returned to the caller).
    """
    table = {spec.name: spec for spec in specs}

    def callback(params: list[Parameter]) -> SetParametersResult:
        changes: dict[str, Any] = {}
        try:
            for param in params:
                spec = table.get(param.name)
                if spec is None:
                    continue
                value = param.value
                if spec.kind is list and value is not None:
                    value = list(value)
                if spec.kind is float and isinstance(value, int) and not isinstance(value, bool):
                    value = float(value)
                changes[spec.name] = spec.check(value)
            if changes:
                apply(changes)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(callback)
