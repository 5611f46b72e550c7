# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Licence: LICENSE holds the Apache-2.0 text and every Python file names it (SPDX).

ament_copyright has no PyPI wheel; this test checks what it would: a copyright line and the
licence identifier at the top of every file, matching package.xml and setup.py.
"""

from __future__ import annotations

import ast
from pathlib import Path
import re
import xml.etree.ElementTree as ET

REPO = Path(__file__).resolve().parents[1]
SKIP = {'.venv', '.git', 'build', 'install', 'log', 'out', '__pycache__'}
COPYRIGHT = re.compile(r'^# Copyright (\d{4})(-\d{4})? \S.*$')
SPDX = '# SPDX-License-Identifier: Apache-2.0'


def _python_files() -> list[Path]:
    return sorted(p for p in REPO.rglob('*.py') if not SKIP & set(p.relative_to(REPO).parts))


def test_license_file_is_the_apache_2_text():
    text = (REPO / 'LICENSE').read_text(encoding='utf-8')
    assert 'Apache License' in text and 'Version 2.0, January 2004' in text
    assert 'END OF TERMS AND CONDITIONS' in text
    assert len(text.splitlines()) > 150  # the full text, not a pointer to it


def test_package_metadata_names_the_same_license():
    assert ET.parse(REPO / 'package.xml').getroot().findtext('license') == 'Apache-2.0'
    tree = ast.parse((REPO / 'setup.py').read_text(encoding='utf-8'))
    licences = [ast.literal_eval(k.value) for node in ast.walk(tree)
                if isinstance(node, ast.Call) for k in node.keywords if k.arg == 'license']
    assert licences == ['Apache-2.0']


def test_every_python_file_has_a_copyright_line_and_the_spdx_identifier():
    files = _python_files()
    assert len(files) > 50
    missing = []
    for path in files:
        lines = path.read_text(encoding='utf-8').splitlines()[:3]
        if lines and lines[0].startswith('#!'):
            lines = lines[1:]
        if len(lines) < 2 or not COPYRIGHT.match(lines[0]) or lines[1] != SPDX:
            missing.append(str(path.relative_to(REPO)))
    assert not missing, f'no copyright + SPDX header: {missing}'
