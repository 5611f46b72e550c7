# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Re-identification at run time: the last impulse test in a rolling motor record, fitted.

A node keeps the motor's own samples (stamp, angle θ [rad], effort k_tn i [N m]) of the last
``record_s`` seconds in a :class:`MotorRecord`. When asked, :func:`reidentify` finds the last
test pulse in them (:func:`last_pulse`: the last pair of opposite steps of the effort as large
as the largest, so an earlier impulse test in the record is passed over), and fits the whole
chain with :func:`~wave_control.core.chain_fit.fit_chain`
from the ring after it: masses, stiffnesses and dampers from the motor alone, with the nominal
motor (``J_mn``, ``B_mn``, ``r``) as the only constants. The chain must be at rest before the
pulse (the impulse test in ``hold`` gives that) and the record must hold the ring the fit uses
(by default six periods of the slowest mode after the pulse).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from wave_control.core.chain_fit import ChainFit, fit_chain
from wave_control.core.chain_model import ChainModel, NominalMotor
from wave_control.core.identification import IdentificationError, pulse_interval
from wave_control.core.params import ParamSpec

Array = NDArray[np.float64]

IDENTIFIER_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(name='chain_file', default='chain.yaml',
              description='the chain the graph runs with: the number of masses and the '
                          'nominal motor (J_mn, B_mn, k_tn, r) the fit takes as known'),
    ParamSpec(name='output_dir', default='reidentified', runtime=True,
              description='where ~/identify writes its chain files (chain_1.yaml, ...)'),
    ParamSpec(name='record_s', default=30.0, unit='s', low=1.0, high=600.0,
              description='motor samples kept (the impulse test and its ring must fit)'),
    ParamSpec(name='window_s', default=0.0, unit='s', low=0.0, high=60.0, runtime=True,
              description='data after the pulse the fit uses (0 = six periods of the '
                          'slowest mode)'),
    ParamSpec(name='rate_hz', default=1000.0, unit='Hz', low=1.0, high=100000.0,
              description='the motor sample rate (sizes the record)'),
)
"""Parameters of the ``identifier`` node (``~/identify``)."""


class MotorRecord:
    """The last ``capacity`` motor samples (stamp [ns], θ [rad], effort [N m]), a ring buffer."""

    def __init__(self, capacity: int) -> None:
        if capacity < 2:
            raise ValueError(f'a motor record needs at least 2 samples, got {capacity}')
        self.capacity = int(capacity)
        self._stamp = np.zeros(self.capacity, dtype=np.int64)
        self._data = np.zeros((self.capacity, 2))
        self._next = 0
        self.count = 0
        self.last_stamp_ns: int | None = None

    def append(self, stamp_ns: int, position_rad: float, effort_n_m: float) -> None:
        """Add one sample; a stamp that goes backwards (a restarted clock) clears the record."""
        if self.last_stamp_ns is not None and stamp_ns <= self.last_stamp_ns:
            self.clear()
        i = self._next
        self._stamp[i] = stamp_ns
        self._data[i, 0] = position_rad
        self._data[i, 1] = effort_n_m
        self._next = (i + 1) % self.capacity
        self.count = min(self.count + 1, self.capacity)
        self.last_stamp_ns = stamp_ns

    def clear(self) -> None:
        """Forget every sample."""
        self._next = 0
        self.count = 0
        self.last_stamp_ns = None

    def arrays(self) -> tuple[NDArray[np.int64], Array, Array]:
        """Return (stamps [ns], θ [rad], effort [N m]) in time order, copies."""
        order = (np.arange(self.count) + (self._next - self.count)) % self.capacity
        return self._stamp[order].copy(), self._data[order, 0].copy(), self._data[order, 1].copy()


@dataclass(frozen=True)
class Reidentification:
    """A run-time fit: the chain, the pulse found and the data used."""

    fit: ChainFit
    pulse_start_ns: int
    pulse_end_ns: int
    rate_hz: float
    samples: int
    gaps: int = 0
    """Gaps in the record (lost samples, filled on the grid before the fit)."""


def last_pulse(effort_n_m: Array) -> tuple[int, int]:
    """
    ``(start, end)`` sample indices of the last test pulse in an effort record.

    The record may hold several (the first impulse test, a run-time one): the pulse edges are
    the steps of at least half the largest one; the last two of opposite signs are the last
    pulse (``end`` is the first sample after it). With fewer edges, as
    :func:`~wave_control.core.identification.pulse_interval`.
    """
    steps = np.diff(np.asarray(effort_n_m, dtype=float))
    if steps.size < 2 or not np.any(steps):
        return pulse_interval(effort_n_m)
    edges = np.flatnonzero(np.abs(steps) >= 0.5 * np.max(np.abs(steps)))
    for i in range(len(edges) - 1, 0, -1):
        first, second = edges[i - 1], edges[i]
        if np.sign(steps[first]) != np.sign(steps[second]):
            return int(first) + 1, int(second) + 1
    return pulse_interval(effort_n_m)


def reidentify(stamps_ns: NDArray[np.int64], position_rad: Array, effort_n_m: Array, *, n: int,
               nominal: NominalMotor, window_s: float | None = None,
               since_ns: int | None = None) -> Reidentification:
    """
    Fit the chain to the last impulse test of a motor record.

    ``since_ns``: only the samples stamped at or after it are searched and used (the start
    of the hold phase, when known). A pulse must leave at least 0.5 s of ring; lost samples
    are filled (θ linearly, the effort held). Raises :class:`IdentificationError` when there
    is no pulse, or too little ring after it.
    """
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    theta = np.asarray(position_rad, dtype=float)
    effort = np.asarray(effort_n_m, dtype=float)
    if since_ns is not None:
        keep = stamps >= since_ns
        stamps, theta, effort = stamps[keep], theta[keep], effort[keep]
    if len(stamps) < 100:
        raise IdentificationError(f'only {len(stamps)} motor samples recorded')
    steps = np.diff(stamps)
    period_ns = float(np.median(steps))
    rate_hz = 1e9 / period_ns
    gaps = int(np.sum(steps > 1.5 * period_ns))
    if gaps:  # samples lost (a best-effort link): back on the sample grid, θ interpolated
        grid = np.arange(stamps[0], stamps[-1] + 1, round(period_ns), dtype=np.int64)
        theta = np.interp(grid, stamps, theta)
        effort = effort[np.clip(np.searchsorted(stamps, grid, side='right') - 1, 0, None)]
        stamps = grid
    start, end = last_pulse(effort[:max(2, len(effort) - round(0.5 * rate_hz))])
    fit = fit_chain(effort, theta, rate_hz, n=n, pulse_start=start, pulse_end=end,
                    inertia_kg_m2=nominal.inertia_kg_m2,
                    damping_n_m_s_rad=nominal.damping_n_m_s_rad,
                    crank_radius_m=nominal.crank_radius_m, window_s=window_s)
    return Reidentification(fit=fit, pulse_start_ns=int(stamps[start]),
                            pulse_end_ns=int(stamps[min(end, len(stamps) - 1)]),
                            rate_hz=rate_hz, samples=len(stamps), gaps=gaps)


def fitted_chain(fit: ChainFit, nominal: NominalMotor, *, boundary: str = 'closed_loop',
                 ) -> ChainModel:
    """Return the chain file's model of a fit, with its identification block and 1-sigmas."""
    def floats(values: Array) -> list[float]:
        return [float(v) for v in values]

    return ChainModel(
        masses_kg=tuple(floats(fit.masses_kg)), stiffness_n_m=tuple(floats(fit.stiffness_n_m)),
        damping_n_s_m=tuple(floats(fit.damping_n_s_m)), nominal=nominal,
        identification={
            'natural_frequencies_rad_s': floats(fit.fixed_base_rad_s),
            'measured_frequencies_rad_s': floats(fit.clamped_rad_s),
            'damping_ratios': floats(fit.damping_ratio),
            'boundary': boundary, 'method': 'chain', 'window_s': list(fit.window_s),
            'uncertainty': {'masses_kg': floats(fit.masses_sigma_kg),
                            'stiffness_n_m': floats(fit.stiffness_sigma_n_m),
                            'damping_n_s_m': floats(fit.damping_sigma_n_s_m)}})
