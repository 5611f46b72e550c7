"""``python -m wave_control simulate CONFIG --out DIR``: the rig and pipeline without a graph.

Writes ``DIR/bag`` (rosbag2 with the contract topics and stamps, as the nodes would publish
them) and ``DIR/metrics.json``.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from wave_control.core.hold import HoldLoop
from wave_control.core.observer import TorqueObserver
from wave_control.core.pipeline import CommandFn, run_pipeline
from wave_control.core.record import RunRecord
from wave_control.core.rig import Rig
from wave_control.io.bag import BagWriter, float_array, joint_state
from wave_control.io.scenario import Scenario, load_scenario
from wave_control.io.topics import (
    EFFORT_COMMAND,
    ENCODER_STATES,
    MOTOR_JOINT,
    MOTOR_STATES,
    OBSERVER_STATES,
    absolute,
    mass_names,
)


def stamp_label(stamp_ns: int) -> str:
    """``layout.dim[0].label`` of a command answering the sample stamped ``stamp_ns``."""
    return f'stamp={stamp_ns}'


def open_loop_commands(scenario: Scenario) -> np.ndarray:
    """Torque commands [N m] of the excitation: ``k_tn × i(t_k)``, as the drive expects."""
    times = np.arange(scenario.samples) * scenario.rig.period_s
    return scenario.rig.nominal_torque_constant_n_m_a * scenario.excitation.current_a(times)


def command_function(scenario: Scenario) -> CommandFn:
    """The per-sample command: the excitation, plus the hold loop and pulse under ``hold``."""
    commands = open_loop_commands(scenario)
    if scenario.control == 'hold':
        hold = HoldLoop(scenario.hold)
        period = scenario.rig.period_s
        return lambda k, motor, _tau: float(commands[k]) + hold.torque_n_m(
            k * period, motor.position_rad, motor.velocity_rad_s)
    return lambda k, _motor, _tau: float(commands[k])


def run(scenario: Scenario) -> RunRecord:
    """Run the scenario on a fresh rig, with the observer."""
    return run_pipeline(Rig(scenario.rig), scenario.samples, command_function(scenario),
                        TorqueObserver(scenario.observer))


def sample_stamps_ns(count: int, period_ns: int) -> np.ndarray:
    """Integer-nanosecond stamps ``k × period_ns`` of ``count`` samples."""
    return np.arange(count, dtype=np.int64) * period_ns


def write_bag(record: RunRecord, path: Path, *, period_ns: int, storage: str = 'mcap',
              namespace: str = '/', custom: dict[str, str] | None = None) -> dict[str, int]:
    """Write a record as the graph would publish it; returns message counts per topic."""
    names = mass_names(record.mass_positions_m.shape[1])
    keys = [MOTOR_STATES, ENCODER_STATES, EFFORT_COMMAND]
    if record.has_observer:
        keys.append(OBSERVER_STATES)
    topics = {key: absolute(key, namespace) for key in keys}
    stamps = sample_stamps_ns(len(record.time_s), period_ns)
    with BagWriter(path, storage=storage) as bag:
        bag.set_custom_data('wave_control.writer', 'simulate')
        for key, value in (custom or {}).items():
            bag.set_custom_data(key, value)
        for k, stamp in enumerate(stamps.tolist()):
            theta = record.motor_position_rad[k]
            omega = record.motor_velocity_rad_s[k]
            bag.write(topics[MOTOR_STATES], joint_state(
                stamp, [MOTOR_JOINT], [theta], [omega], [record.motor_effort_n_m[k]]), stamp)
            bag.write(topics[ENCODER_STATES], joint_state(
                stamp, names, record.mass_positions_m[k], record.mass_velocities_m_s[k]), stamp)
            if record.has_observer:
                bag.write(topics[OBSERVER_STATES], joint_state(
                    stamp, [MOTOR_JOINT], [theta], [omega],
                    [record.reflected_torque_estimate_n_m[k]]), stamp)
            bag.write(topics[EFFORT_COMMAND], float_array(
                [record.torque_command_n_m[k]], [stamp_label(stamp)]), stamp)
    return dict.fromkeys(topics.values(), len(stamps))


def scenario_metadata(scenario: Scenario) -> dict[str, str]:
    """Custom bag metadata that lets ``identify`` know how the data was taken."""
    data = {'wave_control.boundary': scenario.boundary,
            'wave_control.control': scenario.control}
    if scenario.control == 'hold':
        hold = scenario.hold
        data.update({
            'wave_control.hold_stiffness_n_m_rad': repr(hold.stiffness_n_m_rad),
            'wave_control.pulse_start_s': repr(hold.pulse_start_s),
            'wave_control.pulse_width_s': repr(hold.pulse_width_s),
        })
    return data


def simulate(config: Path | str, out_dir: Path | str, *, plot: bool = False) -> dict[str, Any]:
    """Run a scenario file, write ``out_dir/bag`` and ``out_dir/metrics.json``; return metrics.

    With ``plot``, also ``out_dir/positions.png``.
    """
    scenario = load_scenario(config)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bag_path = out / 'bag'
    if bag_path.exists():
        shutil.rmtree(bag_path)
    started = time.perf_counter()
    record = run(scenario)
    computed = time.perf_counter() - started
    counts = write_bag(record, bag_path, period_ns=scenario.rig.period_ns,
                       storage=scenario.storage, custom=scenario_metadata(scenario))
    metrics: dict[str, Any] = {
        'simulation': {
            'samples': len(record.time_s),
            'rate_hz': scenario.rig.rate_hz,
            'duration_s': scenario.duration_s,
            'control': scenario.control,
            'excitation': scenario.excitation.kind,
            'compute_time_s': computed,
            'samples_per_s': len(record.time_s) / computed if computed > 0 else None,
            'max_abs_position_m': {
                name: float(np.max(np.abs(record.mass_positions_m[:, i])))
                for i, name in enumerate(mass_names(scenario.rig.n))
            },
        },
        'loop': {'rate_hz': scenario.rig.rate_hz, 'missed_cycles': 0},
        'recording': {'messages': counts, 'gaps': dict.fromkeys(counts, 0)},
    }
    if plot:
        from wave_control.plots import plot_rig_record

        plot_rig_record(record, out / 'positions.png', crank_radius_m=scenario.rig.crank_radius_m,
                        title=f'simulate: {scenario.control}, {scenario.excitation.kind}')
    (out / 'metrics.json').write_text(json.dumps(metrics, indent=2) + '\n', encoding='utf-8')
    return metrics
