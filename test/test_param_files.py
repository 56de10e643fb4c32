# Copyright 2026 headneck_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Tests of headneck_ros.param_files: ROS 2 parameter files read and written."""

import pathlib

from headneck_ros import param_files, params
from headneck_ros.errors import HeadneckError
import pytest


def test_yaml_file_round_trip(tmp_path):
    """A ROS 2 parameter file (simulator: ros__parameters: ...) round-trips."""
    run = params.RunParams(model=params.ModelParams(variant='published', head_load_mass=1.0),
                           initial=params.InitialState(position=(0.1, 0.0, 0.0)))
    path = tmp_path / 'p.yaml'
    path.write_text(param_files.to_yaml(run, extra={'publish_rate': 500.0}))
    loaded, rest = param_files.load_file(path)
    assert loaded == run
    assert rest == {'publish_rate': 500.0}
    assert path.read_text().startswith('simulator:\n  ros__parameters:\n')


def test_read_file_takes_a_node_or_the_first(tmp_path):
    """read_file gives the flat parameters of a node (the first with node=None); nest inverts."""
    path = tmp_path / 'p.yaml'
    path.write_text(param_files.to_yaml(params.RunParams(), node='recorder',
                                        extra={'publish_rate': 500.0}))
    flat = param_files.read_file(path, node=None)
    assert flat == param_files.read_file(path, node='recorder')
    assert flat == {**params.RunParams().to_flat(), 'publish_rate': 500.0}
    assert param_files.nest(flat, 'recorder') == {'recorder': {'ros__parameters': param_files.nest(
        flat)['simulator']['ros__parameters']}}
    with pytest.raises(HeadneckError, match='no "simulator: ros__parameters:" section'):
        param_files.read_file(path)
    path.write_text('{}\n')
    with pytest.raises(HeadneckError, match='no "<node>: ros__parameters:" section'):
        param_files.read_file(path, node=None)


@pytest.mark.parametrize('text, match', [
    ('simulator: [unclosed', 'not valid YAML'),
    ('other_node:\n  ros__parameters: {}\n', 'no "simulator: ros__parameters:" section'),
    ('simulator:\n  ros__parameters:\n    model:\n      head_mass: -2.0\n',
     'model.head_mass=-2.0'),
])
def test_bad_files(tmp_path, text, match):
    """Bad parameter files raise a one-line HeadneckError."""
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(HeadneckError, match=match) as info:
        param_files.load_file(path)
    assert '\n' not in str(info.value)


def test_missing_file(tmp_path):
    """A missing file names the path."""
    with pytest.raises(HeadneckError, match='cannot read parameter file .*missing.yaml'):
        param_files.load_file(tmp_path / 'missing.yaml')


def test_config_file_holds_the_defaults():
    """config/headneck.yaml (installed for the nodes) loads to the defaults of the dataclasses."""
    path = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'headneck.yaml'
    assert path.is_file()
    loaded, _ = param_files.load_file(path)
    assert loaded == params.RunParams()
