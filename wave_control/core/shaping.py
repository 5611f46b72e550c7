# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Input shaping: ZV and ZVD shapers per mode, convolved, as a filter on a reference.

For a mode of natural frequency ω and damping ζ: ``K = exp(−ζπ/√(1−ζ²))``, half period
``T/2 = π / (ω √(1−ζ²))``. ZV: impulses ``[1, K]/(1+K)`` at ``[0, T/2]``; ZVD:
``[1, 2K, K²]/(1+K)²`` at ``[0, T/2, T]``. Impulse times are rounded to whole samples.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

SHAPERS = ('none', 'zv', 'zvd')


def mode_shaper(omega_rad_s: float, zeta: float, kind: str) -> tuple[NDArray[np.float64],
                                                                     NDArray[np.float64]]:
    """(amplitudes, times [s]) of one mode's shaper."""
    root = np.sqrt(1.0 - zeta**2)
    k = np.exp(-zeta * np.pi / root)
    half = np.pi / (omega_rad_s * root)
    if kind == 'zv':
        return np.array([1.0, k]) / (1.0 + k), np.array([0.0, half])
    if kind == 'zvd':
        return np.array([1.0, 2.0 * k, k * k]) / (1.0 + k) ** 2, np.array([0.0, half, 2 * half])
    raise ValueError(f'shaper kind {kind!r}: allowed {SHAPERS}')


def shaper_taps(omegas_rad_s: Sequence[float], zetas: Sequence[float], kind: str,
                rate_hz: float) -> NDArray[np.float64]:
    """FIR taps (one per sample) of the convolution of every mode's shaper."""
    taps = np.array([1.0])
    if kind == 'none':
        return taps
    for omega, zeta in zip(omegas_rad_s, zetas, strict=True):
        amplitudes, times = mode_shaper(omega, zeta, kind)
        mode = np.zeros(round(times[-1] * rate_hz) + 1)
        for a, t in zip(amplitudes, times, strict=True):
            mode[round(t * rate_hz)] += a
        taps = np.convolve(taps, mode)
    return taps


class ReferenceShaper:
    """The shaper as a per-sample FIR on the reference (starts as if at rest at ``initial``)."""

    def __init__(self, taps: NDArray[np.float64], initial: float = 0.0) -> None:
        self.taps = np.asarray(taps, dtype=float)
        self._history: deque[float] = deque([initial] * len(self.taps), maxlen=len(self.taps))
        self._gain = float(self.taps[0]) if len(self.taps) == 1 else None  # no shaper: a gain

    def update(self, reference: float) -> float:
        """Shaped reference for this sample."""
        self._history.appendleft(reference)
        if self._gain is not None:
            return self._gain * reference
        return float(np.dot(self.taps, np.fromiter(self._history, float, len(self.taps))))

    def run(self, reference: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return a whole record (same numbers as :meth:`update`)."""
        return np.array([self.update(float(r)) for r in reference])
