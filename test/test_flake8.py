# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
ament_flake8, as ``colcon test`` runs it in an ament_python package (line length 99).

The configuration is ament_flake8's own plus this package's name (test/ament_flake8.ini).
"""

from __future__ import annotations

from pathlib import Path

from ament_flake8.main import main_with_errors
import pytest

REPO = Path(__file__).resolve().parents[1]
PATHS = ('wave_control', 'test', 'launch', 'setup.py')


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(monkeypatch):
    monkeypatch.chdir(REPO)  # ament_flake8 walks the working directory for AMENT_IGNORE
    rc, errors = main_with_errors(argv=['--config', str(REPO / 'test' / 'ament_flake8.ini'),
                                        *PATHS])
    assert rc == 0, f'Found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)
