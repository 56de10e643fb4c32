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

"""Keys of one run input (run_keys): parsing, values, and what they set."""

from headneck_ros import loads, params, run_keys, solvers, sweep_spec
from headneck_ros.errors import HeadneckError
import numpy as np
import pytest


def test_run_parameter_element_and_impact_keys_set_what_they_name():
    case = run_keys.apply({'model.body_mass': 50.0, 'model.stiffness[0]': 30.0,
                           'impact.force_x': 800.0, 'impact.force_z': -20.0,
                           'impact.moment': 2.0, 'impact.duration': 0.005,
                           'impact.start': 0.1, 'impact.shape': 'haversine',
                           'impact.frame': 'head', 'activation': 0.5})
    assert case.run.model.body_mass == 50.0
    assert case.run.model.stiffness == (30.0, 5.0, 0.0)
    assert case.impact == loads.Impact(force=(800.0, -20.0), moment=2.0, start=0.1,
                                       duration=0.005, shape='haversine', frame='head')
    assert case.activation == 0.5
    assert case.loads() == [case.impact, loads.Activation(0.5)]
    for key, value in (('model.stiffness[0]', 30.0), ('impact.force_z', -20.0),
                       ('activation', 0.5), ('impact.shape', 'haversine')):
        assert run_keys.value_of(case, key) == value


def test_a_point_key_moves_the_impact_off_the_com_of_the_new_head():
    # The other coordinate keeps its COM value, h' of the run the keys set (with its load).
    case = run_keys.apply({'impact.point_r': 0.02, 'model.head_load_mass': 4.0})
    h_loaded = case.run.model.head_with_load()[1]
    assert h_loaded == pytest.approx((4.0 * 0.06 + 4.0 * 0.15) / 8.0)
    assert case.impact.point == (h_loaded, 0.02)
    assert run_keys.apply({'impact.point_d': 0.1}).impact.point == (0.1, 0.0)
    assert run_keys.value_of(run_keys.apply({}), 'impact.point_d') == 0.06


def test_defaults_and_no_load_cases():
    case = run_keys.apply({})
    assert case.run == params.RunParams()
    assert case.impact == loads.Impact()
    assert case.loads() == [loads.Impact()]
    assert run_keys.apply({'impact.force_x': 0.0}).loads() == []
    base = loads.Impact(force=(0.0, 0.0))
    assert run_keys.apply({'impact.moment': 1.0}, impact=base).loads()[0].moment == 1.0


@pytest.mark.parametrize('text, words', [
    ('model.stiffness', 'model.stiffness[0] .. model.stiffness[2]'),
    ('model.rom_max[2]', 'model.rom_max has 2 elements'),
    ('model.body_mass[0]', 'not an array'),
    ('model.bodymass', 'unknown key'),
    ('impact.force', 'unknown key'),
])
def test_bad_keys_are_one_line_errors(text, words):
    with pytest.raises(HeadneckError, match=words.replace('[', r'\[').replace(']', r'\]')):
        run_keys.parse_key(text)


@pytest.mark.parametrize('values, words', [
    ({'model.body_mass': -1.0}, 'model.body_mass'),
    ({'model.stiffness[1]': -5.0}, 'model.stiffness'),
    ({'activation': 1.5}, 'activation'),
    ({'impact.duration': 0.0}, 'duration'),
    ({'impact.shape': 'square'}, 'square'),
    ({'impact.frame': 'torso'}, 'torso'),
    ({'model.variant': 'other'}, 'full or published'),
])
def test_bad_values_name_what_they_set(values, words):
    with pytest.raises(HeadneckError, match=words):
        run_keys.apply(values)


def test_parse_value_follows_the_rule_of_the_key():
    assert run_keys.parse_value('model.body_mass', '80') == 80.0
    assert run_keys.parse_value('solver.max_steps', '1e3') == 1000
    assert isinstance(run_keys.parse_value('solver.max_steps', '1e3'), int)
    assert run_keys.parse_value('impact.shape', 'half-sine') == 'half-sine'
    assert run_keys.apply({'impact.shape': 'half-sine'}).impact.shape == 'half_sine'
    assert not run_keys.is_numeric('model.variant')
    assert run_keys.is_numeric('model.stiffness[2]')
    with pytest.raises(HeadneckError, match='not a number'):
        run_keys.parse_value('model.body_mass', 'heavy')
    with pytest.raises(HeadneckError, match='not an integer'):
        run_keys.parse_value('solver.max_steps', '10.5')


@pytest.mark.parametrize('posture', [(0.3, 0.0), (-0.3, 0.1), (0.0, 0.0)])
def test_a_posture_is_held_still_by_the_rest_positions(posture):
    # Gravity and the stops against the joints: with the rest positions of run_keys.held the
    # posture is a static equilibrium, so the run without loads does not move from it.
    case = run_keys.apply({'posture[0]': posture[0], 'posture[1]': posture[1]},
                          impact=loads.Impact(force=(0.0, 0.0)))
    assert case.run.initial.position[:2] == posture
    assert run_keys.value_of(case, 'posture[0]') == posture[0]
    assert case.loads() == []
    result = solvers.solve(case.run, [], t_end=0.5, rate=100.0)
    np.testing.assert_allclose(result.x[:, :3], np.tile([*posture, 0.0], (51, 1)), atol=1e-12)
    # Without the rest positions the tilted neck falls.
    loose = run_keys.apply({'initial.position[0]': posture[0],
                            'initial.position[1]': posture[1]})
    moved = solvers.solve(loose.run, [], t_end=0.5, rate=100.0).x[:, 0] - posture[0]
    assert np.abs(moved).max() > (1e-3 if posture != (0.0, 0.0) else 0.0)


def test_posture_keys_are_checked_and_not_for_sweeps():
    for text in ('posture', 'posture[3]'):
        with pytest.raises(HeadneckError, match=r'posture\[0\] \.\. posture\[2\]'):
            run_keys.parse_key(text)
    with pytest.raises(HeadneckError, match='a study key'):
        sweep_spec.parse({'parameters': {'posture[0]': {'uniform': [0.0, 0.1]}}})
