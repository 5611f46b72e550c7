"""The per-sample loop shared by the batch tool and the tests: rig → observer → command.

Sample ``k``: the rig is measured, the observer (if any) updates from the motor sample, the
command function answers with a torque, and the rig advances one period with it. This is the
order the ROS graph follows, so a lockstep run and :func:`run_pipeline` compute the same thing.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from wave_control.core.observer import TorqueObserver
from wave_control.core.record import RunRecord
from wave_control.core.rig import MotorSample, Rig

CommandFn = Callable[[int, MotorSample, float], float]
"""``(sample index, motor sample, τ̂_ref or NaN) → torque command [N m]``."""


def run_pipeline(rig: Rig, count: int, command: CommandFn,
                 observer: TorqueObserver | None = None) -> RunRecord:
    """Run ``count`` samples; returns every signal as arrays."""
    n = rig.config.n
    rows = np.zeros((count, 8))
    positions = np.zeros((count, n))
    velocities = np.zeros((count, n))
    for k in range(count):
        t = rig.time_s
        motor, truth = rig.sample()
        tau_hat = (observer.update(motor.effort_n_m, motor.velocity_rad_s)
                   if observer is not None else float('nan'))
        torque = command(k, motor, tau_hat)
        rows[k] = (t, motor.position_rad, motor.velocity_rad_s, motor.current_a,
                   motor.effort_n_m, truth.reflected_torque_n_m, tau_hat, torque)
        positions[k] = truth.positions_m
        velocities[k] = truth.velocities_m_s
        rig.advance(torque)
    return RunRecord(
        time_s=rows[:, 0],
        motor_position_rad=rows[:, 1],
        motor_velocity_rad_s=rows[:, 2],
        motor_current_a=rows[:, 3],
        motor_effort_n_m=rows[:, 4],
        torque_command_n_m=rows[:, 7],
        mass_positions_m=positions,
        mass_velocities_m_s=velocities,
        reflected_torque_n_m=rows[:, 5],
        reflected_torque_estimate_n_m=rows[:, 6] if observer is not None else np.zeros(0),
    )


def run_open_loop(rig: Rig, torque_commands_n_m: Sequence[float],
                  observer: TorqueObserver | None = None) -> RunRecord:
    """Run the rig with a precomputed torque-command sequence [N m]."""
    commands = np.asarray(torque_commands_n_m, dtype=float)
    return run_pipeline(rig, len(commands), lambda k, _motor, _tau: float(commands[k]), observer)
