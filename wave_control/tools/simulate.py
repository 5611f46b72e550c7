"""``python -m wave_control simulate CONFIG --out DIR``: the rig without a ROS graph.

Writes ``DIR/bag`` (rosbag2 with the contract topics and stamps) and ``DIR/metrics.json``.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from wave_control.core.rig import Rig, RigRecord, run_open_loop
from wave_control.io.bag import BagWriter, float_array, joint_state
from wave_control.io.scenario import Scenario, load_scenario
from wave_control.io.topics import (
    EFFORT_COMMAND,
    ENCODER_STATES,
    MOTOR_JOINT,
    MOTOR_STATES,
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


def run(scenario: Scenario) -> RigRecord:
    """Run the open-loop scenario on a fresh rig."""
    return run_open_loop(Rig(scenario.rig), open_loop_commands(scenario))


def sample_stamps_ns(count: int, period_ns: int) -> np.ndarray:
    """Integer-nanosecond stamps ``k × period_ns`` of ``count`` samples."""
    return np.arange(count, dtype=np.int64) * period_ns


def write_bag(record: RigRecord, path: Path, *, period_ns: int, storage: str = 'mcap',
              namespace: str = '/') -> dict[str, int]:
    """Write a rig record as the driver would publish it; returns message counts per topic."""
    names = mass_names(record.mass_positions_m.shape[1])
    topics = {key: absolute(key, namespace)
              for key in (MOTOR_STATES, ENCODER_STATES, EFFORT_COMMAND)}
    counts = dict.fromkeys(topics.values(), 0)
    stamps = sample_stamps_ns(len(record.time_s), period_ns)
    with BagWriter(path, storage=storage) as bag:
        bag.set_custom_data('wave_control.writer', 'simulate')
        for k, stamp in enumerate(stamps.tolist()):
            bag.write(topics[MOTOR_STATES], joint_state(
                stamp, [MOTOR_JOINT], [record.motor_position_rad[k]],
                [record.motor_velocity_rad_s[k]], [record.motor_effort_n_m[k]]), stamp)
            bag.write(topics[ENCODER_STATES], joint_state(
                stamp, names, record.mass_positions_m[k], record.mass_velocities_m_s[k]), stamp)
            bag.write(topics[EFFORT_COMMAND], float_array(
                [record.torque_command_n_m[k]], [stamp_label(stamp)]), stamp)
        for topic in topics.values():
            counts[topic] = len(stamps)
    return counts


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
    counts = write_bag(record, bag_path, period_ns=scenario.rig.period_ns, storage=scenario.storage)
    metrics: dict[str, Any] = {
        'simulation': {
            'samples': len(record.time_s),
            'rate_hz': scenario.rig.rate_hz,
            'duration_s': scenario.duration_s,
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
                        title=f'simulate: {scenario.excitation.kind}')
    (out / 'metrics.json').write_text(json.dumps(metrics, indent=2) + '\n', encoding='utf-8')
    return metrics
