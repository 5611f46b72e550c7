# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""
package.xml names only real rosdep keys, so ``rosdep install --from-paths`` resolves it.

Each key was looked up in ros/rosdistro at commit 8468e88ccd523427f9131e39d2af0938f1c298b2
(2026-08-22); the comment gives the file and line where it is defined. ROS packages resolve
through ``jazzy/distribution.yaml`` (the line of the package in its repository's release list),
system and pip packages through ``rosdep/python.yaml``. pip keys end in ``-pip``.
"""

from __future__ import annotations

import ast
from pathlib import Path
import re
import xml.etree.ElementTree as ET

REPO = Path(__file__).resolve().parents[1]

ROSDEP_KEYS = {
    # ROS 2 Jazzy packages: jazzy/distribution.yaml
    'rclpy': 'jazzy/distribution.yaml:8959 (repository rclpy, one package)',
    'builtin_interfaces': 'jazzy/distribution.yaml:8851 (rcl_interfaces)',
    'rcl_interfaces': 'jazzy/distribution.yaml:8854 (rcl_interfaces)',
    'rosgraph_msgs': 'jazzy/distribution.yaml:8855 (rcl_interfaces)',
    'diagnostic_msgs': 'jazzy/distribution.yaml:1821 (common_interfaces)',
    'sensor_msgs': 'jazzy/distribution.yaml:1824 (common_interfaces)',
    'std_msgs': 'jazzy/distribution.yaml:1827 (common_interfaces)',
    'std_srvs': 'jazzy/distribution.yaml:1828 (common_interfaces)',
    'ament_index_python': 'jazzy/distribution.yaml:359 (ament_index)',
    'launch': 'jazzy/distribution.yaml:5101 (launch)',
    'launch_ros': 'jazzy/distribution.yaml:5169 (launch_ros)',
    'ament_copyright': 'jazzy/distribution.yaml:393 (ament_lint)',
    'ament_flake8': 'jazzy/distribution.yaml:396 (ament_lint)',
    'ament_pep257': 'jazzy/distribution.yaml:403 (ament_lint)',
    # system packages: rosdep/python.yaml
    'python3-numpy': 'rosdep/python.yaml:5923',
    'python3-scipy': 'rosdep/python.yaml:8194',
    'python3-yaml': 'rosdep/python.yaml:9553',
    'python3-matplotlib': 'rosdep/python.yaml:5437',
    'python3-can': 'rosdep/python.yaml:3303',
    'python3-pytest': 'rosdep/python.yaml:7446',
    # pip packages: rosdep/python.yaml
    'python3-rosbags-pip': 'rosdep/python.yaml:7996 (pip: rosbags)',
    'python-control-pip': 'rosdep/python.yaml:840 (pip: control)',
    'canopen-pip': 'rosdep/python.yaml:126 (pip: canopen)',
    'mcap-ros2-support': 'rosdep/python.yaml:328 (pip: mcap-ros2-support, which needs mcap)',
}
# Keys that are pip packages although their names do not end in -pip.
PIP_WITHOUT_SUFFIX = {'mcap-ros2-support'}
# Not keys (python.yaml of the same commit has none): python3-rosbags, python3-control,
# python3-mcap, python3-canopen.
NOT_KEYS = {'python3-rosbags', 'python3-control', 'python3-mcap', 'python3-canopen'}

# setup.py's install_requires (pip names) -> the key that installs each on a full ROS install.
PIP_TO_KEY = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'pyyaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'rosbags': 'python3-rosbags-pip',
    'control': 'python-control-pip',
    'mcap': 'mcap-ros2-support',
    'canopen': 'canopen-pip',
    'python-can': 'python3-can',
}


def _dependencies() -> dict[str, list[str]]:
    root = ET.parse(REPO / 'package.xml').getroot()
    deps: dict[str, list[str]] = {}
    for element in root:
        if isinstance(element.tag, str) and element.tag.endswith('depend'):
            deps.setdefault(element.tag, []).append((element.text or '').strip())
    return deps


def _setup_keyword(name: str) -> object:
    tree = ast.parse((REPO / 'setup.py').read_text(encoding='utf-8'))
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, 'id', '') == 'setup':
            for keyword in node.keywords:
                if keyword.arg == name:
                    return ast.literal_eval(keyword.value)
    raise AssertionError(f'setup() has no {name}')


def _pip_name(requirement: str) -> str:
    return re.split(r'[<>=!~\[; ]', requirement, maxsplit=1)[0].lower()


def test_package_xml_is_format_3_with_a_license_file():
    root = ET.parse(REPO / 'package.xml').getroot()
    assert root.get('format') == '3'
    assert root.findtext('license') == 'Apache-2.0'
    assert root.find('export/build_type').text == 'ament_python'


def test_every_dependency_is_a_rosdep_key():
    deps = _dependencies()
    assert deps, 'package.xml declares no dependencies'
    for tag, keys in deps.items():
        for key in keys:
            assert key in ROSDEP_KEYS, f'<{tag}>{key}</{tag}> is not a known rosdep key'
            assert key not in NOT_KEYS
    declared = {key for keys in deps.values() for key in keys}
    assert declared == set(ROSDEP_KEYS), 'a key of the list is no longer used: drop it'


def test_pip_keys_are_named_as_rosdistro_names_them():
    for key, source in ROSDEP_KEYS.items():
        if '(pip:' in source and key not in PIP_WITHOUT_SUFFIX:
            assert key.endswith('-pip'), key


def test_every_runtime_requirement_has_its_key():
    deps = _dependencies()
    runtime = set(deps.get('exec_depend', [])) | set(deps.get('depend', []))
    extras = _setup_keyword('extras_require')
    requirements = [*_setup_keyword('install_requires'), *extras['canopen']]
    for requirement in requirements:
        name = _pip_name(requirement)
        assert name in PIP_TO_KEY, f'{name}: which rosdep key installs it?'
        assert PIP_TO_KEY[name] in runtime, f'{name}: <exec_depend>{PIP_TO_KEY[name]}'


def test_launch_files_have_their_exec_depend():
    deps = _dependencies()
    if list((REPO / 'launch').glob('*.launch.py')):
        assert {'launch', 'launch_ros'} <= set(deps['exec_depend'])
