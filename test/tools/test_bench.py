# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""``bench`` runs and reports (its figures are the benchmark's, never asserted as timings)."""

from __future__ import annotations

import json
import subprocess
import sys


def test_bench_runs_and_reports(tmp_path):
    result = subprocess.run([sys.executable, '-m', 'wave_control', 'bench', '--duration', '4',
                             '--rates', '1000', '--out', str(tmp_path)], capture_output=True,
                            text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stdout + result.stderr
    print(result.stdout)
    figures = json.loads((tmp_path / 'bench.json').read_text())
    modes = {row['mode'] for row in figures['graph']}
    assert modes == {'4 processes', 'composed'}
    for row in figures['graph']:
        assert row['samples'] > 500 and row['latency_p50_s'] is not None
        assert row['driver_latency_p50_s'] is not None  # the driver's own summary was read
        assert set(row['cpu_fraction'])
    assert figures['batch_samples_per_s'] > 0 and figures['per_sample_cost_us'] > 0
    assert figures['wakeup_cpu_us'] > 0 and len(figures['runs']) == 1
    assert 'µs/sample' in result.stdout and 'at the driver' in result.stdout


def test_several_runs_report_medians_and_ranges():
    from wave_control.tools.bench import median_row

    rows = [{'mode': 'composed', 'samples': n, 'on_time_fraction': f, 'latency_p99_s': 1e-3 * n,
             'driver_latency_p99_s': None, 'cpu_fraction': {'composed': c}}
            for n, f, c in ((10, 0.99, 0.5), (30, 0.97, 0.7), (20, 0.98, 0.6))]
    row = median_row(rows)
    assert row['mode'] == 'composed' and row['samples'] == 20
    assert row['on_time_fraction'] == 0.98 and row['cpu_fraction'] == {'composed': 0.6}
    assert row['driver_latency_p99_s'] is None  # a figure missing in a run has no median
    assert row['range'] == {'on_time_fraction': [0.97, 0.99], 'latency_p99_s': [0.01, 0.03]}
