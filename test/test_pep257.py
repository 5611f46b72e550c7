# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""ament_pep257 (its 'ament' convention), as ``colcon test`` runs it in an ament_python package."""

from __future__ import annotations

from pathlib import Path

from ament_pep257.main import main
import pytest

REPO = Path(__file__).resolve().parents[1]
PATHS = ('wave_control', 'test', 'launch', 'setup.py')


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(monkeypatch):
    monkeypatch.chdir(REPO)
    rc = main(argv=[*PATHS])
    assert rc == 0, 'Found code style errors / warnings'
