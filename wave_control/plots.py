"""Figures (matplotlib, headless Agg backend) shared by the tools."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt

from wave_control.core.record import RunRecord
from wave_control.io.topics import mass_names


def plot_rig_record(record: RunRecord, path: Path, *, crank_radius_m: float,
                    title: str = '') -> Path:
    """Mass positions (encoders), crank position r θ and measured current over time."""
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
    t = record.time_s
    for i, name in enumerate(mass_names(record.mass_positions_m.shape[1])):
        top.plot(t, record.mass_positions_m[:, i] * 1e3, label=f'{name} (encoder)')
    top.plot(t, record.motor_position_rad * crank_radius_m * 1e3, 'k--', lw=0.8,
             label='crank r·θ')
    top.set_ylabel('position [mm]')
    top.legend(loc='best', fontsize='small')
    top.grid(True, alpha=0.3)
    bottom.plot(t, record.motor_current_a, lw=0.6, label='measured current')
    bottom.set_ylabel('current [A]')
    bottom.set_xlabel('time [s]')
    bottom.grid(True, alpha=0.3)
    if title:
        top.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
