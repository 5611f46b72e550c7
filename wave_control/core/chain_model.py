# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The chain model: what the observer, estimator and controller assume about the rig.

One :class:`ChainModel` (masses, stiffnesses, dampers, the nominal motor and crank, and what an
identification found) is read from one chain file (``io/chain_file.py``) by every node that
models the chain. Everything else those nodes need is derived from it unless given by hand —
the fixed-base frequencies, the factoriser's band map, the wave impedance, the shaper's modes
(:class:`Derived`, :func:`reconcile`); a hand-written value that contradicts the model is
refused or warned about with both values.

The simulated rig is the plant, not a model: it keeps its own true chain (``plant.*``).
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass, field, replace
import hashlib
import json
import math
from typing import Any
import warnings

import numpy as np
from numpy.typing import NDArray

from wave_control.core.chain import chain_matrices, natural_frequencies
from wave_control.core.errors import ModelMismatch, ParameterError
from wave_control.core.params import ParamSpec

PAPER = 'the paper (Khalil & Sabanovic)'


@dataclass(frozen=True, kw_only=True)
class NominalMotor:
    """Nominal motor and crank the model nodes assume (SI units)."""

    crank_radius_m: float = 0.01
    inertia_kg_m2: float = 6.42e-6
    damping_n_m_s_rad: float = 1.0e-5
    torque_constant_n_m_a: float = 0.105


@dataclass(frozen=True, kw_only=True)
class ChainModel:
    """
    Masses [kg], stiffnesses [N/m] and dampers [N s/m] of the chain, with the nominal motor.

    ``identification`` holds what an impulse test found (``natural_frequencies_rad_s`` =
    fixed-base modes, ``measured_frequencies_rad_s``, ``damping_ratios``, ``boundary``, …),
    or is empty.
    """

    masses_kg: tuple[float, ...]
    stiffness_n_m: tuple[float, ...]
    damping_n_s_m: tuple[float, ...]
    nominal: NominalMotor = field(default_factory=NominalMotor)
    identification: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.masses_kg)
        if n < 1:
            raise ParameterError("parameter 'chain.masses_kg' needs at least one mass")
        for name in ('stiffness_n_m', 'damping_n_s_m'):
            if len(getattr(self, name)) != n:
                raise ParameterError(
                    f"parameter 'chain.{name}' has {len(getattr(self, name))} entries but "
                    f"'chain.masses_kg' has {n}: allowed exactly {n} entries (one per mass)")

    @property
    def n(self) -> int:
        """Return the number of masses."""
        return len(self.masses_kg)

    def with_masses(self, masses_kg: Iterable[float]) -> ChainModel:
        """Return the same chain with other masses (a load change), without identification."""
        return replace(self, masses_kg=tuple(float(m) for m in masses_kg), identification={})

    def fingerprint(self) -> str:
        """12 hex digits identifying masses, stiffnesses, dampers and the nominal motor."""
        nominal = self.nominal
        numbers = [*self.masses_kg, *self.stiffness_n_m, *self.damping_n_s_m,
                   nominal.crank_radius_m, nominal.inertia_kg_m2, nominal.damping_n_m_s_rad]
        text = json.dumps([self.n, [f'{v:.10g}' for v in numbers]])
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    def fixed_base_frequencies_rad_s(self) -> NDArray[np.float64]:
        """Undamped modes with the crank pin clamped (the paper's ``a_i √(k/m)``) [rad/s]."""
        return natural_frequencies(self.masses_kg, self.stiffness_n_m, boundary='fixed')

    def natural_frequencies_rad_s(self) -> NDArray[np.float64]:
        """Return the identified fixed-base modes if the model has them, else the computed ones."""
        found = self.identification.get('natural_frequencies_rad_s')
        if found is not None and len(found) == self.n:
            return np.sort(np.asarray(found, dtype=float))
        return self.fixed_base_frequencies_rad_s()

    def wave_impedance_n_s_m(self) -> float:
        """Wave impedance ``Z = √(k_1 m_1)`` the chain presents at the crank [N s/m]."""
        return math.sqrt(self.stiffness_n_m[0] * self.masses_kg[0])

    def held_modes(self, stiffness_n_m_rad: float, damping_n_m_s_rad: float,
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """
        Modes [rad/s] and damping ratios with the motor held by a PD loop (the inner loop).

        From the damped eigenvalues of motor + crank + chain with a torsional spring and
        damper to ground at the motor; the ``n`` slowest pairs are returned.
        """
        nominal = self.nominal
        mass, damping, stiffness = chain_matrices(
            np.asarray(self.masses_kg), np.asarray(self.stiffness_n_m),
            np.asarray(self.damping_n_s_m), motor_inertia_kg_m2=nominal.inertia_kg_m2,
            motor_damping_n_m_s=nominal.damping_n_m_s_rad, crank_radius_m=nominal.crank_radius_m)
        stiffness[0, 0] += stiffness_n_m_rad
        damping[0, 0] += damping_n_m_s_rad
        q = self.n + 1
        inv_m = np.diag(1.0 / np.diag(mass))
        a = np.block([[np.zeros((q, q)), np.eye(q)], [-inv_m @ stiffness, -inv_m @ damping]])
        poles = np.linalg.eigvals(a)
        poles = poles[poles.imag > 1e-9]
        poles = poles[np.argsort(np.abs(poles))][:self.n]
        omega = np.abs(poles)
        return omega, -poles.real / omega

    def parameters(self) -> dict[str, Any]:
        """Return the model as flat names (``chain.*``, ``nominal.*``, ``identification.*``)."""
        values: dict[str, Any] = {
            'chain.masses_kg': list(self.masses_kg),
            'chain.stiffness_n_m': list(self.stiffness_n_m),
            'chain.damping_n_s_m': list(self.damping_n_s_m),
            'nominal.crank_radius_m': self.nominal.crank_radius_m,
            'nominal.inertia_kg_m2': self.nominal.inertia_kg_m2,
            'nominal.damping_n_m_s_rad': self.nominal.damping_n_m_s_rad,
            'nominal.torque_constant_n_m_a': self.nominal.torque_constant_n_m_a,
        }
        values.update({f'identification.{k}': v for k, v in self.identification.items()
                       if k != 'uncertainty'})
        return values

    def parameters_for(self, names: Collection[str]) -> dict[str, Any]:
        """Return the model's ``chain.*``/``nominal.*`` values among ``names``."""
        return {k: v for k, v in self.parameters().items()
                if k in names and k.startswith(('chain.', 'nominal.'))}

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any],
                        base: ChainModel | None = None) -> ChainModel:
        """Overlay ``base`` (default: the paper's chain) with flat ``chain.*``/``nominal.*``."""
        base = base or DEFAULT_CHAIN
        nominal = base.nominal
        table = {spec.name: spec for spec in (*CHAIN_PARAMS, *NOMINAL_PARAMS)}
        values = {k: table[k].check(v) for k, v in values.items() if k in table}
        fields = {name: values[f'nominal.{name}'] for name in
                  ('crank_radius_m', 'inertia_kg_m2', 'damping_n_m_s_rad',
                   'torque_constant_n_m_a') if f'nominal.{name}' in values}
        masses = tuple(float(v) for v in values.get('chain.masses_kg', base.masses_kg))
        return cls(
            masses_kg=masses,
            stiffness_n_m=tuple(float(v) for v in values.get('chain.stiffness_n_m',
                                                             base.stiffness_n_m)),
            damping_n_s_m=tuple(float(v) for v in values.get('chain.damping_n_s_m',
                                                             base.damping_n_s_m)),
            nominal=replace(nominal, **fields),
            identification=base.identification if masses == base.masses_kg else {},
        )


DEFAULT_CHAIN = ChainModel(masses_kg=(0.5, 0.5, 0.5), stiffness_n_m=(200.0, 200.0, 200.0),
                           damping_n_s_m=(0.2, 0.2, 0.2))
"""The paper's analysis chain (n = 3) with our assumed values; ``config/chain.yaml``."""

CHAIN_FILE_SPEC = ParamSpec(
    name='chain_file', default='', runtime=True, aliases=('identification_file',),
    description='chain model YAML (`wave-control identify` writes one; a name in the '
                "package's config folder or a path); empty: the chain.* parameters")
"""The one place a model node's chain comes from."""

_M = {'unit': 'kg', 'low': 0.0, 'low_exclusive': True, 'high': 1.0e4, 'runtime': True}
CHAIN_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(name='chain.masses_kg', default=list(DEFAULT_CHAIN.masses_kg), field='masses_kg',
              description='masses m_i of the model incl. known loads (a load change sets them)',
              **_M),
    ParamSpec(name='chain.stiffness_n_m', default=list(DEFAULT_CHAIN.stiffness_n_m),
              field='stiffness_n_m', unit='N/m', low=0.0, low_exclusive=True, high=1.0e9,
              runtime=True, description='stiffnesses k_i of the model (from identification)'),
    ParamSpec(name='chain.damping_n_s_m', default=list(DEFAULT_CHAIN.damping_n_s_m),
              field='damping_n_s_m', unit='N s/m', low=0.0, high=1.0e6, runtime=True,
              description='dampers c_i of the model'),
)
"""The chain of a model node (estimator, controller); from ``chain_file`` by default."""

NOMINAL_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(name='nominal.crank_radius_m', default=0.01, unit='m', low=0.0,
              low_exclusive=True, high=10.0, field='crank_radius_m',
              aliases=('crank.radius_m', 'crank_radius_m'),
              description='crank radius r of x_0 = r theta; f = tau / r'),
    ParamSpec(name='nominal.inertia_kg_m2', default=6.42e-6, unit='kg m^2', low=0.0,
              low_exclusive=True, high=1.0, runtime=True, source=PAPER, field='inertia_kg_m2',
              aliases=('motor.inertia_kg_m2',), description='nominal rotor inertia J_mn'),
    ParamSpec(name='nominal.damping_n_m_s_rad', default=1.0e-5, unit='N m s/rad', low=0.0,
              high=1.0, runtime=True, field='motor_damping_n_m_s_rad',
              aliases=('motor.damping_n_m_s_rad',), description='nominal viscous friction B_mn'),
    ParamSpec(name='nominal.torque_constant_n_m_a', default=0.105, unit='N m/A', low=0.0,
              low_exclusive=True, high=100.0, runtime=True, source=PAPER,
              field='torque_constant_n_m_a',
              description='nominal torque constant k_tn the observer assumes'),
)
"""The nominal motor and crank (``nominal`` block of the chain file)."""

DRIVE_TORQUE_CONSTANT_SPEC = ParamSpec(
    name='drive.torque_constant_n_m_a', default=0.105, unit='N m/A', low=0.0,
    low_exclusive=True, high=100.0, source=PAPER,
    description="the drive's k_tn: effort = k_tn i_meas, current command = tau / k_tn")
"""The drive's k_tn, by one name in every node (the driver, observer, estimator, controller)."""


def nominal_specs(*names: str, fields: Mapping[str, str] | None = None,
                  aliases: Mapping[str, tuple[str, ...]] | None = None) -> tuple[ParamSpec, ...]:
    """Return the :data:`NOMINAL_PARAMS` named (short names), with other fields or aliases."""
    table = {spec.name.removeprefix('nominal.'): spec for spec in NOMINAL_PARAMS}
    out = []
    for name in names:
        spec = table[name]
        changes: dict[str, Any] = {}
        if fields and name in fields:
            changes['field'] = fields[name]
        if aliases is not None:
            changes['aliases'] = aliases.get(name, ())
        out.append(replace(spec, **changes))
    return tuple(out)


@dataclass(frozen=True)
class Derived:
    """
    A parameter value that follows from the chain model.

    ``strict``: a hand-written value that differs is refused (it is the model itself);
    otherwise it is used, with a :class:`~wave_control.core.errors.ModelMismatch` warning.
    """

    name: str
    value: Any
    strict: bool = False


def model_parameters(chain: ChainModel, *, strict: bool,
                     names: Collection[str] | None = None) -> list[Derived]:
    """``chain.*`` and ``nominal.*`` of ``chain`` as :class:`Derived` values."""
    return [Derived(name, value, strict) for name, value in chain.parameters().items()
            if name.startswith(('chain.', 'nominal.')) and (names is None or name in names)]


def values_agree(a: Any, b: Any) -> bool:
    if isinstance(a, list | tuple) or isinstance(b, list | tuple):
        if not isinstance(a, list | tuple) or not isinstance(b, list | tuple) or len(a) != len(b):
            return False
        return all(values_agree(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float | int) and isinstance(b, float | int) and not isinstance(a, bool):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def _show(value: Any) -> str:
    if isinstance(value, list | tuple):
        return '[' + ', '.join(_show(v) for v in value) + ']'
    if isinstance(value, float):
        return f'{value:.6g}'
    return repr(value)


def reconcile(derived: Iterable[Derived], values: Mapping[str, Any], source: str,
              ) -> dict[str, Any]:
    """
    ``values`` completed with the derived ones that were not given.

    A given value that differs from its derived one is refused (strict: :class:`ParameterError`
    naming both values and ``source``) or kept with a :class:`ModelMismatch` warning.
    """
    out = dict(values)
    for item in derived:
        if item.name not in values:
            out[item.name] = list(item.value) if isinstance(item.value, tuple) else item.value
            continue
        given = values[item.name]
        if values_agree(given, item.value):
            continue
        text = (f"parameter '{item.name}' = {_show(given)} contradicts {source}, which gives "
                f'{_show(item.value)}')
        if item.strict:
            raise ParameterError(text + ': remove the parameter or change the chain file')
        warnings.warn(text + ': the hand-written value is used', ModelMismatch, stacklevel=2)
    return out


def complete(specs: Iterable[ParamSpec], derive: Any, values: Mapping[str, Any],
             chain: ChainModel | None = None, source: str = 'the chain model',
             ) -> dict[str, Any]:
    """
    Flat values (current names) completed from the chain model, ready for ``from_values``.

    ``derive(chain, values)`` lists the :class:`Derived` values; without ``chain`` the model is
    the ``chain.*``/``nominal.*`` values given (over the paper's chain).
    """
    from wave_control.core.params import canonical

    values = canonical(tuple(specs), values)
    if chain is None:
        chain = ChainModel.from_parameters(values)
        source = 'the chain.* parameters'
    return reconcile(derive(chain, values), values, source)


def hand_written(derived: Iterable[Derived], values: Mapping[str, Any]) -> frozenset[str]:
    """Return the derived names whose value in (complete) ``values`` is not the derived one."""
    return frozenset(item.name for item in derived
                     if item.name in values and not values_agree(values[item.name], item.value))


def rederive(values: Mapping[str, Any], chain: ChainModel, derive: Any,
             explicit: Iterable[str]) -> dict[str, Any]:
    """
    Complete ``values`` for a new ``chain``.

    Its model values, and every derived value taken from it except the hand-written
    (``explicit``) ones.
    """
    out = dict(values)
    keep = set(explicit)
    out.update(chain.parameters_for(set(values)))
    for item in derive(chain, out):
        if item.name not in keep:
            out[item.name] = list(item.value) if isinstance(item.value, tuple) else item.value
    return out


class ModelConfig:
    """
    Mixin of the config dataclasses completed from the chain model (estimator, controller).

    A subclass sets ``PARAMS`` (its ParamSpec table) and ``DERIVE`` (what follows from the
    chain) and defines ``from_values`` (the checks of complete values).
    """

    PARAMS: tuple[ParamSpec, ...] = ()
    DERIVE: Any = None

    @classmethod
    def complete(cls, values: Mapping[str, Any] | None = None, chain: ChainModel | None = None,
                 source: str = 'the chain model') -> dict[str, Any]:
        """
        Complete flat values from ``chain`` (see the subclass's ``DERIVE``).

        Without a chain the ``chain.*`` values given are the model.
        """
        return complete(cls.PARAMS, cls.DERIVE, values or {}, chain, source)

    @classmethod
    def from_params(cls, values: Mapping[str, Any] | None = None,
                    chain: ChainModel | None = None, source: str = 'the chain model') -> Any:
        """Return the config of values completed from the chain model, then checked."""
        return cls.from_values(cls.complete(values, chain, source))

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> Any:
        """Check complete flat values (no derivation)."""
        raise NotImplementedError
