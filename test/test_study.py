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

"""headneck study: the CSV against a direct computation, options, errors, the figure."""

import csv
import math

from headneck_ros import cli, loads, param_files, params, run_keys, run_metrics, study
import pytest


def read_csv(path):
    with open(path, newline='', encoding='utf-8') as stream:
        return list(csv.reader(stream))


def direct(run, case_loads, t_end):
    return run_metrics.dense_metrics(run, case_loads, t_end).values


def test_study_csv_has_the_param_then_the_metrics_and_equals_a_direct_run(tmp_path, capsys):
    rc = cli.main(['study', 'model.body_mass', '--values', '50', '150', '--t-end', '0.3',
                   '-o', str(tmp_path)])
    assert rc == 0
    rows = read_csv(tmp_path / 'study.csv')
    assert rows[0] == ['model.body_mass', *run_metrics.METRIC_KEYS, 'outcome']
    assert [r[0] for r in rows[1:]] == ['50.0', '150.0']
    ref = direct(params.from_flat({'model.body_mass': 150.0}), [loads.Impact()], 0.3)
    got = dict(zip(rows[0], rows[2]))
    for key in run_metrics.METRIC_KEYS:
        assert float(got[key]) == pytest.approx(ref[key], rel=1e-12, abs=1e-15), key
    assert got['outcome'] == 'success'
    # Lighter body, larger torso drift (momentum): the columns are not all equal.
    assert float(rows[1][rows[0].index('peak_chi')]) > float(got['peak_chi'])
    assert (tmp_path / 'study.png').stat().st_size > 10_000
    out = capsys.readouterr().out
    assert 'model.body_mass=50: peak_head_alpha' in out and 'study.csv' in out


def test_impact_options_set_and_activation_reach_the_runs(tmp_path):
    rc = cli.main(['study', 'impact.force_x', '--values', '200', '--impact-duration', '0.005',
                   '--impact-shape', 'haversine', '--impact-point', '0.1', '0.02',
                   '--impact-moment', '1.5', '--set', 'model.stiffness[0]=30',
                   '--set', 'model.damping=[1.0, 0.5, 0.0]', '--set', 'activation=0.5',
                   '--t-end', '0.2', '-o', str(tmp_path)])
    assert rc == 0
    rows = read_csv(tmp_path / 'study.csv')
    run = params.from_flat({'model.stiffness': [30.0, 5.0, 0.0],
                            'model.damping': [1.0, 0.5, 0.0]})
    impact = loads.Impact(force=(200.0, 0.0), moment=1.5, duration=0.005, shape='haversine',
                          point=(0.1, 0.02))
    ref = direct(run, [impact, loads.Activation(0.5)], 0.2)
    got = dict(zip(rows[0], rows[1]))
    for key in ('peak_head_alpha', 'peak_xi', 'hic15', 'peak_neck_moment'):
        assert float(got[key]) == pytest.approx(ref[key], rel=1e-12), key


def test_element_and_word_keys(tmp_path):
    s = study.run_study('impact.shape', ['half_sine', 'rectangle'], t_end=0.2, rate=500)
    assert [r.case.impact.shape for r in s.runs] == ['half_sine', 'rectangle']
    # Same peak force, a rectangle carries 4/pi the impulse of a half-sine.
    assert s.metric('peak_head_omega')[1] > s.metric('peak_head_omega')[0]
    study.write_csv(tmp_path / 's.csv', s)
    assert [r[0] for r in read_csv(tmp_path / 's.csv')[1:]] == ['half_sine', 'rectangle']
    fig = study.plot_study(tmp_path / 's.png', s, metrics=('hic15', 'peak_xi'))
    axes = fig.axes
    assert [len(ax.lines) for ax in axes[:4]] == [2, 2, 2, 2]
    assert axes[0].get_ylabel().startswith('ξ') and axes[3].get_ylabel().startswith('head α')
    s = study.run_study('model.stiffness[0]', [10.0, 40.0], t_end=0.3, rate=500)
    assert [r.case.run.model.stiffness[0] for r in s.runs] == [10.0, 40.0]
    assert abs(s.metric('peak_xi')[0]) > abs(s.metric('peak_xi')[1])


@pytest.mark.parametrize('argv, words', [
    (['study', 'model.bodymass', '--values', '1'], 'unknown key'),
    (['study', 'model.stiffness', '--values', '1'], 'model.stiffness[0]'),
    (['study', 'model.body_mass', '--values', '-5'], 'model.body_mass=-5.0'),
    (['study', 'model.body_mass', '--values', 'heavy'], 'not a number'),
    (['study', 'activation', '--values', '2'], 'activation 2.0 must be in [0, 1]'),
    (['study', '--values', '1'], 'give PARAM'),
    (['study', 'model.body_mass', '--values', '1', '--only', 'fig08_force'], '--paper'),
    (['study', '--paper', '--only', 'fig99'], 'unknown claim fig99'),
    (['study', 'model.body_mass', '--values', '1', '--set', 'model.body_mass'], 'KEY=VALUE'),
    (['study', 'model.body_mass', '--values', '1', '--set', 'impact.duration=0'],
     'duration'),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, words):
    assert cli.main([*argv, '-o', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err
    assert err.startswith('headneck study: error: ') and err.count('\n') == 1
    assert words in err
    assert not (tmp_path / 'out' / 'study.csv').exists()


def test_argparse_errors_are_one_line(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(['study', 'model.body_mass', '--values', '1', '--t-end', '-1', '-o', 'x'])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.count('\n') == 1


def test_a_failed_run_is_a_row_with_its_outcome(tmp_path, capsys):
    rc = cli.main(['study', 'solver.max_steps', '--values', '5', '100000', '--t-end', '0.3',
                   '-o', str(tmp_path)])
    assert rc == 1
    rows = read_csv(tmp_path / 'study.csv')
    assert [r[-1] for r in rows[1:]] == ['step_limit', 'success']
    assert 'stopped early at solver.max_steps=5' in capsys.readouterr().err


def test_base_case_applies_params_file_then_impact_options_then_set(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text(param_files.to_yaml(params.from_flat({'model.body_mass': 70.0,
                                                          'model.neck_mass': 1.0})))
    from headneck_ros.commands import run_options
    import argparse
    parser = argparse.ArgumentParser()
    run_options.add_run_arguments(parser)
    run_options.add_impact_arguments(parser)
    args = parser.parse_args(['--params', str(path), '--impact-force', '300', '10',
                              '--set', 'model.neck_mass=1.5', '--set', 'impact.force_z=20'])
    case = run_options.base_case(args)
    assert (case.run.model.body_mass, case.run.model.neck_mass) == (70.0, 1.5)
    assert case.impact.force == (300.0, 20.0)
    assert run_keys.value_of(case, 'impact.point_d') == pytest.approx(0.06)
    assert math.isclose(case.activation, 0.0)
