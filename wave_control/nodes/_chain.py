# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Declare a model node's parameters from its chain file (``chain_file``) and follow it.

Order: ``chain_file``; the model itself (``chain.*``, ``nominal.*``) with the file's values as
defaults; the node's other parameters; then the values derived from the chain (the
factoriser's frequencies, the wave impedance, …) with the derived values as defaults. A
parameter file or ``-p`` that gives a model value differing from the chain file is refused,
a derived one warned about (:func:`~wave_control.core.chain_model.reconcile`), both values
named.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any
import warnings

from rclpy.node import Node

from wave_control.core.chain_model import (
    CHAIN_FILE_SPEC,
    ChainModel,
    Derived,
    hand_written,
    rederive,
)
from wave_control.core.errors import ModelMismatch, ParameterError, WaveControlError
from wave_control.core.params import ParamSpec
from wave_control.io.chain_file import load_chain
from wave_control.nodes._params import declare

Derive = Callable[[ChainModel, Mapping[str, Any]], list[Derived]]


@dataclass
class ChainSource:
    """Where a node's chain model came from, and which derived values were hand-written."""

    chain: ChainModel
    source: str
    explicit: frozenset[str]


def chain_source_text(path: str) -> str:
    """How a chain file is named in messages."""
    return f"chain_file '{path}'"


def load_chain_parameter(path: str, base: ChainModel | None = None) -> tuple[ChainModel, str]:
    """
    Return the chain of a ``chain_file`` value set at run time.

    Errors are :class:`ParameterError`; ``base``, the node's chain, completes an old identify
    output.
    """
    try:
        return load_chain(path, base), chain_source_text(path)
    except WaveControlError as exc:
        raise ParameterError(f"parameter 'chain_file': {exc}") from exc


def declare_with_chain(node: Node, specs: Iterable[ParamSpec], derive: Derive,
                       ) -> tuple[dict[str, Any], ChainSource]:
    """Declare ``chain_file`` and ``specs`` in the order above; return values and the chain."""
    specs = tuple(s for s in specs if s is not CHAIN_FILE_SPEC)
    values = declare(node, (CHAIN_FILE_SPEC,), refuse=False)
    path = values['chain_file']
    model_specs = [s for s in specs if s.name.startswith(('chain.', 'nominal.'))]
    if path:
        chain = load_chain(path)
        source = chain_source_text(path)
        values.update(declare(node, model_specs, defaults=chain.parameters(), refuse=False))
    else:
        values.update(declare(node, model_specs, refuse=False))
        chain = ChainModel.from_parameters(values)
        source = 'the chain.* parameters'
    derived_names = {d.name for d in derive(chain, {})}
    others = [s for s in specs if s not in model_specs]
    values.update(declare(node, [s for s in others if s.name not in derived_names],
                          refuse=False))
    derived = {d.name: d.value for d in derive(chain, values)}
    values.update(declare(node, [s for s in others if s.name in derived_names],
                          defaults=derived, refuse=True))
    return values, ChainSource(chain, source, hand_written(derive(chain, values), values))


def log_warnings(node: Node, build: Callable[[], Any]) -> Any:
    """Run ``build`` and log its model-mismatch and deprecation warnings as WARNs."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        result = build()
    for warning in caught:
        if issubclass(warning.category, ModelMismatch | FutureWarning):
            node.get_logger().warn(str(warning.message))
    return result


def changed_config(node: Node, *, values: Mapping[str, Any], changes: Mapping[str, Any],
                   names: Iterable[str], source: ChainSource, config: Any, derive: Derive,
                   ) -> tuple[dict[str, Any], Any, ChainSource]:
    """
    Check run-time ``changes`` of a model node; return its new values, config and chain.

    ``config`` is the node's current configuration (a ``ModelConfig``: ``n``, ``chain()``,
    ``from_params``, ``from_values``); ``names`` the parameters it is built from. A new
    ``chain_file`` is loaded and the derived values follow it unless they were hand-written.
    The number of masses is kept at run time: a :class:`ParameterError` says so.
    """
    names = set(names)
    values = {**values, **{k: v for k, v in changes.items() if k in names}}
    kind = type(config)
    if changes.get('chain_file'):
        chain, text = load_chain_parameter(changes['chain_file'], config.chain())
        values = rederive(values, chain, derive, source.explicit)
        new = log_warnings(node, lambda: kind.from_params(values, chain, text))
        source = ChainSource(chain, text, source.explicit)
    else:
        new = kind.from_values(values)
    if new.n != config.n:
        raise ParameterError(
            f"parameter 'chain.masses_kg' must keep {config.n} entries at run time "
            '(restart the node for another chain)')
    return values, new, source
