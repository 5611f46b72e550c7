"""Figures of merit (SI): estimation errors against the encoders, step-response metrics.

Step metrics come from python-control's ``step_info`` (2 % settling band).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray


def estimation_metrics(estimate_m: NDArray[np.float64], truth_m: NDArray[np.float64],
                       names: Sequence[str], *, drift_window: int = 1000) -> dict[str, Any]:
    """Per mass: RMS and max of (estimate − encoder), and the final drift (mean error over the
    last ``drift_window`` samples minus the mean over the first)."""
    out: dict[str, Any] = {}
    error = np.asarray(estimate_m) - np.asarray(truth_m)
    window = max(1, min(drift_window, len(error) // 4))
    for i, name in enumerate(names):
        e = error[:, i]
        out[name] = {
            'rms_error_m': float(np.sqrt(np.mean(e**2))),
            'max_error_m': float(np.max(np.abs(e))),
            'final_drift_m': float(np.mean(e[-window:]) - np.mean(e[:window])),
        }
    return out


def step_metrics(time_s: NDArray[np.float64], position_m: NDArray[np.float64], *,
                 step_time_s: float, initial_m: float, final_m: float,
                 mass: str) -> dict[str, Any]:
    """Overshoot [%], 2 % settling and 10-90 % rise time [s], steady-state error [m]."""
    import control

    t = np.asarray(time_s)
    y = np.asarray(position_m)
    after = t >= step_time_s - 1e-12
    tt, yy = t[after] - t[after][0], y[after] - initial_m
    height = final_m - initial_m
    if not np.all(np.isfinite(yy)) or height == 0.0:
        return {'mass': mass, 'stable': False}
    try:
        info = control.step_info(yy, tt, yfinal=height, SettlingTimeThreshold=0.02)
    except (IndexError, ValueError):  # the response never rose through 10 % / 90 %
        return {'mass': mass, 'stable': bool(np.max(np.abs(yy)) < 10.0 * abs(height)),
                'overshoot_percent': None, 'settling_time_s': None, 'rise_time_s': None,
                'steady_state_error_m': float(np.mean(yy[-max(1, len(yy) // 10):]) - height)}
    tail = max(1, len(yy) // 10)
    settled = bool(np.all(np.abs(yy[-tail:] - height) <= 0.02 * abs(height)))
    return {
        'mass': mass,
        'overshoot_percent': float(info['Overshoot']),
        'settling_time_s': float(info['SettlingTime']) if settled else None,
        'rise_time_s': float(info['RiseTime']),
        'steady_state_error_m': float(np.mean(yy[-tail:]) - height),
        'stable': bool(np.max(np.abs(yy)) < 10.0 * abs(height)),
    }
