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
    assert 'µs/sample' in result.stdout and 'at the driver' in result.stdout
