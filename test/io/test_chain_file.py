# Copyright 2026 wave_control maintainers
# SPDX-License-Identifier: Apache-2.0
"""Chain files: written and read back, the older identify output, errors naming file and key."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from wave_control.core.chain_model import ChainModel, DEFAULT_CHAIN, NominalMotor
from wave_control.core.errors import ConfigFileError
from wave_control.io.chain_file import load_chain, write_chain


def test_the_shipped_chain_is_the_default_one():
    assert load_chain('chain.yaml') == DEFAULT_CHAIN


def test_a_chain_file_round_trips(tmp_path: Path):
    model = ChainModel(masses_kg=(0.5, 0.7), stiffness_n_m=(150.0, 250.0),
                       damping_n_s_m=(0.1, 0.3), nominal=NominalMotor(crank_radius_m=0.02),
                       identification={'natural_frequencies_rad_s': [10.0, 30.0],
                                       'boundary': 'closed_loop',
                                       'uncertainty': {'masses_kg': [0.001, 0.002]}})
    path = write_chain(tmp_path / 'c.yaml', model, header='two masses')
    assert path.read_text().startswith('# two masses\n')
    assert load_chain(path) == model


def test_an_identification_file_from_before_chain_files_is_read(tmp_path: Path):
    path = tmp_path / 'identified.yaml'
    path.write_text(yaml.safe_dump({'/**/position_estimator': {'ros__parameters': {
        'chain': {'masses_kg': [0.5] * 3, 'stiffness_n_m': [201.0] * 3,
                  'damping_n_s_m': [0.2] * 3},
        'identification': {'natural_frequencies_rad_s': [8.9, 24.9, 36.0],
                           'boundary': 'closed_loop'}}}}))
    chain = load_chain(path)
    assert chain.stiffness_n_m == (201.0,) * 3
    assert chain.identification['boundary'] == 'closed_loop'


@pytest.mark.parametrize(('document', 'needle'), [
    ({'chain': {'masses_kg': [0.5], 'stiffness_n_m': [200.0]}},
     'missing key(s) chain.damping_n_s_m'),
    ({'chain': {'masses_kg': [0.5, 0.5], 'stiffness_n_m': [200.0], 'damping_n_s_m': [0.2, 0.2]}},
     "key 'chain.stiffness_n_m' has 1 entries but 'chain.masses_kg' has 2"),
    ({'chain': {'masses_kg': [-0.5], 'stiffness_n_m': [200.0], 'damping_n_s_m': [0.2]}},
     "key 'chain.masses_kg'[0] = -0.5 is out of range"),
    ({'chain': {'masses_kg': [0.5], 'stiffness_n_m': [200.0], 'damping_n_s_m': [0.2]},
      'nominal': {'radius_m': 0.01}}, 'unknown key(s) nominal.radius_m'),
    ({'chain': {'masses_kg': [0.5], 'stiffness_n_m': [200.0], 'damping_n_s_m': [0.2]},
      'masses': 1}, "unknown key(s) 'masses'"),
    ({'chain': {'masses_kg': 'heavy', 'stiffness_n_m': [200.0], 'damping_n_s_m': [0.2]}},
     "key 'chain.masses_kg' must be a list of numbers"),
])
def test_a_bad_chain_file_names_the_file_and_the_key(tmp_path: Path, document: dict,
                                                     needle: str):
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(document))
    with pytest.raises(ConfigFileError) as info:
        load_chain(path)
    assert str(path) in str(info.value) and needle in str(info.value)
