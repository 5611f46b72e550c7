# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
A PID controller that knows no ROS (after control_toolbox's ``Pid``).

``u = p e + i ∫e dt + d ė`` with: integral clamp ``[i_min, i_max]`` (on the integral *term*,
so gain changes are bumpless), output clamp ``[u_min, u_max]``, anti-windup ``none``,
``back_calculation`` (the integral is driven by ``(u_sat − u)/T_t``, tracking time constant
``tracking_time_s``) or ``conditional_integration`` (no integration while the output is
saturated in the direction of the error), an error deadband, and a first-order filter on the
derivative (time constant ``derivative_filter_s``; 0 = none).

As control_toolbox does, ``dt ≤ 0`` or a non-finite error (or error rate) returns 0 and
leaves the state untouched.

Units are the caller's; wave_control uses the paper's: error in metres, output a current
reference in amperes (kp [A/m], ki [A/(m s)], kd [A s/m]).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
import math
from typing import Any

from wave_control.core.errors import ParameterError

ANTIWINDUP = ('none', 'back_calculation', 'conditional_integration')


@dataclass(frozen=True, kw_only=True)
class PidGains:
    """Gains and limits of :class:`Pid` (see the module text for their meaning)."""

    p: float = 0.0
    i: float = 0.0
    d: float = 0.0
    i_min: float = -math.inf
    i_max: float = math.inf
    u_min: float = -math.inf
    u_max: float = math.inf
    antiwindup: str = 'none'
    tracking_time_s: float = 0.0
    deadband: float = 0.0
    derivative_filter_s: float = 0.0

    def __post_init__(self) -> None:
        if self.antiwindup not in ANTIWINDUP:
            raise ParameterError(f'antiwindup {self.antiwindup!r}: allowed one of {ANTIWINDUP}')
        if self.i_min > self.i_max or self.u_min > self.u_max:
            raise ParameterError('PID limits: need i_min <= i_max and u_min <= u_max')
        if self.deadband < 0 or self.derivative_filter_s < 0 or self.tracking_time_s < 0:
            raise ParameterError('PID: deadband, derivative_filter_s, tracking_time_s >= 0')

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> PidGains:
        """From a mapping of field names (missing ones keep their defaults)."""
        return cls(**{k: values[k] for k in cls.__dataclass_fields__ if k in values})


class Pid:
    """Per-sample PID; :meth:`compute` with an error and a time step."""

    def __init__(self, gains: PidGains) -> None:
        self.gains = gains
        self.reset()

    def reset(self) -> None:
        """Zero the integral, derivative filter and memory of the last error."""
        self.integral_term = 0.0
        self.derivative = 0.0
        self._last_error: float | None = None
        self.command = 0.0
        self.terms = (0.0, 0.0, 0.0)  # the last sample's (p, i, d) terms, their sum unclamped

    def set_gains(self, gains: PidGains) -> None:
        """Take new gains from the next sample on; the integral term is kept (bumpless)."""
        self.gains = gains
        self.integral_term = min(max(self.integral_term, gains.i_min), gains.i_max)

    def _deadband(self, error: float) -> float:
        band = self.gains.deadband
        if abs(error) <= band:
            return 0.0
        return error - math.copysign(band, error)

    def compute(self, error: float, dt: float, error_dot: float | None = None) -> float:
        """Command for one sample; ``error_dot`` replaces the differenced error if given."""
        if not dt > 0.0 or not math.isfinite(error) or (
                error_dot is not None and not math.isfinite(error_dot)):
            self.terms = (0.0, 0.0, 0.0)
            return 0.0
        g = self.gains
        error = self._deadband(error)
        if error_dot is None:
            raw = 0.0 if self._last_error is None else (error - self._last_error) / dt
        else:
            raw = error_dot
        self._last_error = error
        if g.derivative_filter_s > 0.0:
            alpha = dt / (g.derivative_filter_s + dt)
            self.derivative += alpha * (raw - self.derivative)
        else:
            self.derivative = raw
        p_term = g.p * error
        d_term = g.d * self.derivative
        candidate = self.integral_term + g.i * error * dt
        if g.antiwindup == 'conditional_integration':
            unclamped = p_term + candidate + d_term
            saturating = (unclamped > g.u_max and error > 0) or (unclamped < g.u_min and error < 0)
            if not saturating:
                self.integral_term = candidate
        else:
            self.integral_term = candidate
        self.integral_term = min(max(self.integral_term, g.i_min), g.i_max)
        unsaturated = p_term + self.integral_term + d_term
        self.terms = (p_term, self.integral_term, d_term)
        command = min(max(unsaturated, g.u_min), g.u_max)
        if g.antiwindup == 'back_calculation' and g.i != 0.0:
            tracking = g.tracking_time_s or (math.sqrt(g.d / g.i) if g.d > 0 and g.i > 0
                                             else 1.0)
            self.integral_term += dt * (command - unsaturated) / tracking
            self.integral_term = min(max(self.integral_term, g.i_min), g.i_max)
        self.command = command
        return command
