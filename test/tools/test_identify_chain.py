# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``identify --fit chain`` end to end.

The shipped test scenario, the chain file, the Kalman estimate with the identified chain.
"""

from __future__ import annotations

import json
from pathlib import Path
import subprocess
import sys

import numpy as np

from wave_control.io.chain_file import load_chain
from wave_control.io.scenario import load_scenario, scenario_from_mapping
from wave_control.tools.simulate import closed_loop_metrics, run_closed


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'wave_control', *args], capture_output=True,
                          text=True, timeout=300, check=False)


def test_identify_fit_chain_writes_a_chain_file_the_kalman_estimator_uses(tmp_path: Path):
    assert _cli('simulate', 'simulate/identify_chain.yaml', '--out',
                str(tmp_path)).returncode == 0
    out = tmp_path / 'chain.yaml'
    result = _cli('identify', str(tmp_path / 'bag'), '--fit', 'chain', '--out', str(out))
    assert result.returncode == 0, result.stderr
    assert 'masses:' in result.stdout and '±' in result.stdout
    model = load_chain(out)
    np.testing.assert_allclose(model.masses_kg, 0.5, rtol=1e-2)
    np.testing.assert_allclose(model.stiffness_n_m, 200.0, rtol=1e-2)
    sigma = model.identification['uncertainty']
    assert len(sigma['masses_kg']) == 3 and min(sigma['stiffness_n_m']) > 0.0
    assert model.identification['boundary'] == 'closed_loop'
    summary = json.loads(out.with_suffix('.json').read_text())['chain_fit']
    assert summary['window_s'][1] - summary['window_s'][0] <= 5.0
    assert max(map(abs, summary['truth']['masses_error_percent'])) < 1.0  # the plant's chain
    assert 'error against the simulated plant' in result.stdout

    # The recommended closed loop (Kalman + collocated PID, 50 mm step) on the true rig, the
    # estimator given the identified chain.
    scenario = load_scenario('simulate/step_kalman_pid.yaml')
    told = scenario_from_mapping({
        'rig_params_file': 'motor_driver.yaml',
        'chain_file': str(out),
        'estimator': {'method': 'kalman'},
        'controller': {'mode': 'pid', 'target_mass': 3,
                       'pid': {'derivative_on': 'actuator_velocity'}},
        'simulate': {'duration_s': scenario.duration_s, 'control': 'closed_loop',
                     'reference': [list(s) for s in scenario.reference_steps]}})
    metrics = closed_loop_metrics(told, run_closed(told))
    rms = metrics['estimation']['mass_3']['rms_error_m']
    print(f'last-mass RMS with the identified chain: {rms * 1e3:.4f} mm')
    assert rms <= 0.05e-3
