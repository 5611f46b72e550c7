# Copyright 2026 wave_control maintainers  # noqa: A005 - a package module, not the stdlib's
# SPDX-License-Identifier: Apache-2.0
"""
Wave-based control after O'Connor, fed by the observer instead of a force sensor.

The actuator position ``x_0 = r θ`` is the sum of a launched wave ``a`` and a returning wave
``b``. With the chain's wave impedance ``Z`` [N s/m] (the wave-transfer-function
approximation for a lumped chain at low frequency, ``Z ≈ √(k m)``) the interface force
``f = Z (ȧ − ḃ)``, so from the measured ``x_0`` and the observer's ``f̂ = τ̂_ref / r``:

    a − b = (1/Z) ∫ f̂ dt,   b = ½ (x_0 − (1/Z) ∫ f̂ dt)

The controller launches ``a = x_ref / 2`` (smoothed by a critically damped launch filter) and
commands the actuator to ``x_0,ref = a + b``; an inner position loop on the motor tracks it.
At rest ``f = 0`` and ``x_0 = 2a − (1/Z)∫f̂``: the chain stops at the reference when the force
integral — the chain's momentum, ``∫ f dt = Σ m_i ẋ_i`` — has returned to zero.

Current noise makes ``∫ f̂`` a random walk, which would leave a steady-state error. Two cures
(``correction``): ``leak`` makes the integral leaky, ``1/(s + 1/τ)`` (simple, but a short τ
spoils the absorption of the returning wave: more overshoot); ``momentum`` pulls the integral
towards the chain momentum ``Σ m_i ẋ̂_i`` of the position estimator with time constant τ (a
complementary filter: f̂ at high frequency, the estimate — anchored by the encoder — at low
frequency), so the rest position is set by the encoder-anchored estimate.
"""

from __future__ import annotations

from dataclasses import dataclass

from wave_control.core.filters import trapezoid_integrator


@dataclass(frozen=True, kw_only=True)
class WaveConfig:
    """Impedance [N s/m], force-integral leak [s], launch smoothing [s], sample period [s]."""

    impedance_n_s_m: float
    leak_time_s: float
    launch_filter_s: float
    period_s: float
    correction: str = 'momentum'


class WaveController:
    """Per-sample wave-based outer loop: (x_ref, x_0, f̂, momentum) → x_0,ref [m]."""

    def __init__(self, config: WaveConfig) -> None:
        self.config = config
        self._leaky = trapezoid_integrator(config.period_s, config.leak_time_s)
        self.reset(0.0)

    def reset(self, reference_m: float) -> None:
        """Start at rest at ``reference_m`` (no wave in flight)."""
        self._launch = [reference_m, reference_m]
        self._leaky.state = 0.0
        self.momentum_n_s = 0.0
        self._last_force = 0.0
        self.returning_m = 0.5 * reference_m
        self.launched_m = 0.5 * reference_m

    def _integrate(self, force_n: float, momentum_n_s: float) -> float:
        c = self.config
        if c.correction == 'leak':
            return self._leaky.update(force_n)
        integral = self.momentum_n_s + 0.5 * c.period_s * (force_n + self._last_force)
        self._last_force = force_n
        return integral + (momentum_n_s - self.momentum_n_s) * c.period_s / c.leak_time_s

    def update(self, reference_m: float, actuator_m: float, force_n: float,
               momentum_n_s: float = 0.0) -> float:
        """Actuator position command [m]; ``momentum_n_s`` = Σ m_i ẋ̂_i (``momentum``)."""
        c = self.config
        alpha = c.period_s / (c.launch_filter_s + c.period_s) if c.launch_filter_s > 0 else 1.0
        self._launch[0] += alpha * (reference_m - self._launch[0])
        self._launch[1] += alpha * (self._launch[0] - self._launch[1])
        self.launched_m = 0.5 * self._launch[1]
        self.momentum_n_s = self._integrate(force_n, momentum_n_s)
        self.returning_m = 0.5 * (actuator_m - self.momentum_n_s / c.impedance_n_s_m)
        return self.launched_m + self.returning_m
