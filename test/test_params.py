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

"""Tests of the parameter dataclasses, their validation and the ROS 2 parameter-file layout."""

import math

from headneck_ros import params
from headneck_ros.errors import ParameterError
import pytest


def test_defaults_are_table_1():
    """Geometry and masses default to Table 1 of the paper (DESIGN.md section 1)."""
    m = params.ModelParams()
    assert (m.head_mass, m.neck_length, m.head_com_offset, m.neck_mass) == (4.0, 0.12, 0.06, 1.2)
    assert (m.head_inertia, m.neck_inertia, m.body_mass) == (0.025, 0.003, 100.0)
    assert m.variant == 'full' and m.torso_axis_angle == 0.0
    assert m.total_mass == pytest.approx(105.2)


BAD_MODEL = [
    ('head_mass', 0.0), ('head_mass', -4.0), ('neck_mass', -1.0), ('body_mass', 0.0),
    ('neck_length', -0.12), ('neck_length', 0.0), ('head_com_offset', 0.0),
    ('head_inertia', 0.0), ('neck_inertia', -0.003), ('head_mass', math.nan),
    ('neck_length', math.inf), ('gravity', -9.81), ('gravity', math.nan),
    ('torso_axis_angle', 4.0), ('head_load_mass', -1.0), ('head_mass', 'heavy'),
    ('head_mass', True),
    ('stiffness', (20.0, 5.0)), ('stiffness', (20.0, 5.0, 0.0, 1.0)),
    ('stiffness', (20.0, -5.0, 0.0)), ('damping', (0.6, math.nan, 0.0)),
    ('rest_position', (0.0, 0.0)), ('rest_position', 'abc'), ('active_stiffness', (1.0,)),
    ('active_damping', (1.0, -1.0)), ('stiffness', 3.0),
    ('rom_min', (-0.7,)), ('rom_max', (0.7, math.inf)), ('rom_moment', (1.0, -1.0)),
    ('rom_rate', (-30.0, 30.0)), ('rom_rate', (30.0, 0.0)), ('rom_min', (0.8, -0.5)),
]


@pytest.mark.parametrize('name, value', BAD_MODEL)
def test_bad_model_parameter_names_value_and_range(name, value):
    """A bad parameter raises ParameterError naming the parameter, its value and the range."""
    with pytest.raises(ParameterError) as info:
        params.ModelParams(**{name: value})
    error = info.value
    assert error.name == f'model.{name}'
    message = str(error)
    assert f'model.{name}=' in message
    assert 'expected' in message and error.accepted in message
    assert repr(error.value) in message
    assert '\n' not in message


def test_range_of_motion_rules_name_the_joint():
    """A range with min >= max, or a stop without a rate, names the joint; a = 0 needs no b."""
    with pytest.raises(ParameterError, match=r'model\.rom_min=.*below model\.rom_max.*'
                                             r'head_flexion'):
        params.ModelParams(rom_min=(-0.7, 0.3))
    with pytest.raises(ParameterError, match=r'model\.rom_rate=.*neck_flexion'):
        params.ModelParams(rom_rate=(0.0, 30.0))
    assert params.ModelParams(rom_moment=(0.0, 1.0), rom_rate=(0.0, 30.0)).rom_rate[0] == 0.0


def test_positive_parameter_range_is_stated():
    """The accepted range of a mass is an open interval starting at 0."""
    with pytest.raises(ParameterError, match=r'model\.head_mass=-4\.0 .*\(0, ') as info:
        params.ModelParams(head_mass=-4.0)
    assert info.value.value == -4.0


def test_unknown_variant():
    """The variant must be full or published."""
    with pytest.raises(ParameterError, match='model.variant=.*simplified.*full or published'):
        params.ModelParams(variant='simplified')


@pytest.mark.parametrize('cls, name, value', [
    (params.InitialState, 'position', (0.0, 0.0)),
    (params.InitialState, 'velocity', (0.0, math.nan, 0.0)),
    (params.SolverOptions, 'method', 'euler'),
    (params.SolverOptions, 'tolerance', 0.0),
    (params.SolverOptions, 'tolerance', 1.0),
    (params.SolverOptions, 'rk4_step', -1e-4),
    (params.SolverOptions, 'min_step', 0.0),
    (params.SolverOptions, 'max_step', math.nan),
    (params.SolverOptions, 'max_steps', 0),
    (params.SolverOptions, 'max_steps', 2.5),
])
def test_bad_initial_and_solver_parameters(cls, name, value):
    """Initial state and solver options are validated the same way."""
    group = 'initial' if cls is params.InitialState else 'solver'
    with pytest.raises(ParameterError, match=rf'{group}\.{name}=') as info:
        cls(**{name: value})
    assert info.value.name == f'{group}.{name}'


def test_head_with_load_is_composite_body():
    """m_H', h', H_zz' of DESIGN.md section 2: mass sum, COM, parallel-axis inertia."""
    m = params.ModelParams(head_load_mass=2.0, head_load_offset=0.15)
    mass, com, inertia = m.head_with_load()
    assert mass == 6.0
    assert com == pytest.approx((4.0 * 0.06 + 2.0 * 0.15) / 6.0)
    # Inertia about the joint, then moved to the new COM (parallel axis theorem).
    about_joint = 0.025 + 4.0 * 0.06 ** 2 + 2.0 * 0.15 ** 2
    assert inertia == pytest.approx(about_joint - mass * com ** 2)
    assert m.total_mass == pytest.approx(107.2)
    assert params.ModelParams().head_with_load() == (4.0, 0.06, 0.025)


def test_flat_round_trip():
    """to_flat and from_flat invert each other; lists become tuples."""
    run = params.RunParams(model=params.ModelParams(head_mass=4.5, stiffness=(30, 6, 1)),
                           solver=params.SolverOptions(method='rk4'))
    flat = run.to_flat()
    assert flat['model.head_mass'] == 4.5
    assert flat['model.stiffness'] == [30.0, 6.0, 1.0]
    assert params.from_flat(flat) == run


def test_from_flat_rejects_unknown_and_bad_names():
    """A typo in a parameter name is an error, not silently ignored."""
    with pytest.raises(ParameterError, match='model.head_mas='):
        params.from_flat({'model.head_mas': 4.0})
    with pytest.raises(ParameterError, match='solverr.method'):
        params.from_flat({'solverr.method': 'dtm'})
    with pytest.raises(ParameterError, match='model.neck_length=-1'):
        params.from_flat({'model.neck_length': -1})


def test_from_flat_known_keeps_the_valid_entries():
    """Stored parameters of a run: unknown names and rejected values give way to defaults."""
    run = params.from_flat_known({'model.head_mass': 4.5, 'model.neck_length': -1.0,
                                  'model.stiffness': [30, 6, 1], 'solver.method': 'euler',
                                  'model.head_mas': 4.0, 'publish_rate': 500.0})
    expect = params.RunParams(model=params.ModelParams(head_mass=4.5, stiffness=(30, 6, 1)))
    assert run == expect
    assert params.from_flat_known(None) == params.from_flat_known({}) == params.RunParams()
