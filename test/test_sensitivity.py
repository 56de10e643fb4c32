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

"""
Sobol' indices: an input without effect, a dominant one, an analytic case, the files, errors.

The analytic case is a linear system: for a small impact, a peak response is F g(T), the peak
force F times a function of the duration T, so with F and T independent its indices follow
from the moments of F and of g(T) (g by Gauss-Legendre quadrature over T).
"""

import math

from headneck_ros import cli, params, sensitivity, sweep_engine, sweep_spec
from headneck_ros.errors import HeadneckError
import numpy as np
import pandas as pd
import pytest

# head_load_offset moves a carried mass of 0 kg: the runs do not depend on it at all.
NULL_DIST = """parameters:
  impact.force_x: {uniform: [200.0, 1500.0]}
  model.head_load_offset: {uniform: [0.05, 0.2]}
  model.head_load_mass: 0.0
"""


def _command(tmp_path, name, *extra, dist=NULL_DIST, samples=256):
    path = tmp_path / 'dist.yaml'
    path.write_text(dist)
    out = tmp_path / name
    code = cli.main(['sensitivity', '--dist', str(path), '--samples', str(samples),
                     '--metric', 'peak_head_alpha', '--metric', 'hic15', '--no-progress',
                     '-o', str(out), *extra])
    return code, out


def test_input_without_effect_has_no_index_and_the_force_dominates(tmp_path, capsys):
    code, out = _command(tmp_path, 'a', '--seed', '3')
    assert code == 0
    text = capsys.readouterr().out
    assert 'N = 256 base samples x (2*2+2) = 1536 runs' in text
    with open(out / 'sobol.csv', encoding='utf-8') as stream:
        assert stream.readline().strip() == 'metric,parameter,S1,S1_conf,ST,ST_conf'
    table = pd.read_csv(out / 'sobol.csv')
    assert list(table.columns) == list(sensitivity.COLUMNS)
    assert list(table['metric']) == ['peak_head_alpha'] * 2 + ['hic15'] * 2
    assert list(table['parameter']) == ['impact.force_x', 'model.head_load_offset'] * 2
    rows = table.set_index(['metric', 'parameter'])
    for metric in ('peak_head_alpha', 'hic15'):
        null = rows.loc[(metric, 'model.head_load_offset')]
        assert abs(null['ST']) <= null['ST_conf'] + 1e-12 and abs(null['ST']) < 0.01
        assert abs(null['S1']) <= null['S1_conf'] + 1e-12
        force = rows.loc[(metric, 'impact.force_x')]
        assert force['ST'] > 0.8 and force['ST'] - force['ST_conf'] > 0.5
    # Sanity: a total index is not below the first-order one, beyond the intervals.
    assert np.all(table['ST'] >= table['S1'] - table['S1_conf'])
    assert np.all(table[['S1_conf', 'ST_conf']] >= 0.0)
    assert (out / 'sobol.png').stat().st_size > 10_000


def test_same_seed_same_csv_on_threads_and_a_local_cluster(tmp_path, capsys):
    _, one = _command(tmp_path, 'one', '--seed', '5', samples=64)
    _, two = _command(tmp_path, 'two', '--seed', '5', '--workers', '1', samples=64)
    _, dask = _command(tmp_path, 'dask', '--seed', '5', '--scheduler', 'local', '--workers',
                       '1', samples=64)
    _, other = _command(tmp_path, 'other', '--seed', '6', samples=64)
    text = (one / 'sobol.csv').read_bytes()
    assert (two / 'sobol.csv').read_bytes() == text
    assert (dask / 'sobol.csv').read_bytes() == text
    assert (other / 'sobol.csv').read_bytes() != text


def test_seed_zero_is_deterministic_too():
    # SALib's analyze falls back to an unseeded generator for seed 0 (its bootstrap).
    spec = sweep_spec.parse({'parameters': {'impact.force_x': {'uniform': [200.0, 800.0]},
                                            'model.head_mass': {'normal': [4.2, 0.3]}}})
    a = sensitivity.run(spec, 32, ['peak_xi'], seed=0)
    b = sensitivity.run(spec, 32, ['peak_xi'], seed=0)
    pd.testing.assert_frame_equal(a.table, b.table)


def test_indices_of_a_product_match_the_analytic_values():
    run = params.RunParams(model=params.ModelParams(rom_moment=(0.0, 0.0)))  # linear joints
    force, duration = (2.0, 20.0), (0.002, 0.05)
    spec = sweep_spec.parse({'parameters': {'impact.force_x': {'uniform': list(force)},
                                            'impact.duration': {'uniform': list(duration)}}},
                            run=run)
    metrics = ('peak_xi', 'peak_psi')
    result = sensitivity.run(spec, 512, metrics, seed=3, run_params=run)
    assert result.n_runs == 512 * 6 and result.used == dict.fromkeys(metrics, 512)
    # g(T) at unit and double force: the response is linear in the force.
    x, w = np.polynomial.legendre.leggauss(24)
    t = 0.5 * (duration[0] + duration[1]) + 0.5 * (duration[1] - duration[0]) * x
    g = {}
    for peak in (1.0, 2.0):
        one = sweep_spec.parse({'parameters': {'impact.force_x': peak,
                                               'impact.duration': {'uniform': list(duration)}}},
                               run=run)
        values = sweep_spec.values_at(one, ((t - duration[0]) / np.ptp(duration))[:, None])
        g[peak] = sweep_engine.run_values(one, values, run)
    mean_f, var_f = np.mean(force), np.ptp(force) ** 2 / 12.0
    rows = result.table.set_index(['metric', 'parameter'])
    for metric in metrics:
        gt = g[1.0][metric].to_numpy()
        np.testing.assert_allclose(g[2.0][metric].to_numpy(), 2.0 * gt, rtol=1e-3)
        mean_g, mean_g2 = w @ gt / 2.0, w @ gt ** 2 / 2.0
        var_g = mean_g2 - mean_g ** 2
        var = (var_f + mean_f ** 2) * mean_g2 - mean_f ** 2 * mean_g ** 2
        expected = {('impact.force_x', 'S1'): var_f * mean_g ** 2 / var,
                    ('impact.force_x', 'ST'): var_f * mean_g2 / var,
                    ('impact.duration', 'S1'): mean_f ** 2 * var_g / var,
                    ('impact.duration', 'ST'): (var_f + mean_f ** 2) * var_g / var}
        # The interaction F x T is a tenth of the variance: ST - S1 shows it.
        assert expected[('impact.force_x', 'ST')] - expected[('impact.force_x', 'S1')] > 0.1
        for (key, index), value in expected.items():
            row = rows.loc[(metric, key)]
            assert abs(row[index] - value) <= min(row[f'{index}_conf'], 0.02), \
                (metric, key, index, row[index], value)


def test_design_is_saltellis_blocks_mapped_by_the_sweep_spec():
    spec = sweep_spec.parse({'parameters': {'model.body_mass': {'normal': [90.0, 8.0]},
                                            'impact.point_r': 0.02,
                                            'impact.force_x': {'uniform': [200.0, 1500.0]}}})
    values = sensitivity.design(spec, 16, seed=1)
    assert list(values) == list(spec.keys)
    assert all(len(v) == sensitivity.runs_for(16, 2) == 96 for v in values.values())
    assert np.all(values['impact.point_r'] == 0.02)
    blocks = np.stack([values['model.body_mass'], values['impact.force_x']], 1).reshape(16, 6, 2)
    a, b = blocks[:, 0], blocks[:, 5]
    for j in range(2):
        ab = blocks[:, 1 + j]         # A with column j from B
        ba = blocks[:, 3 + j]         # B with column j from A
        np.testing.assert_array_equal(ab[:, j], b[:, j])
        np.testing.assert_array_equal(ab[:, 1 - j], a[:, 1 - j])
        np.testing.assert_array_equal(ba[:, j], a[:, j])
        np.testing.assert_array_equal(ba[:, 1 - j], b[:, 1 - j])
    force = values['impact.force_x']
    assert force.min() >= 200.0 and force.max() <= 1500.0
    from scipy.special import ndtr
    u = ndtr((values['model.body_mass'] - 90.0) / 8.0)
    assert 0.0 < u.min() and u.max() < 1.0 and abs(np.mean(u) - 0.5) < 0.05


def test_failed_runs_are_an_error_unless_their_base_samples_are_dropped(tmp_path, capsys):
    # A normal head mass of mean 0.6 kg and sd 0.5 kg reaches negative masses: invalid rows.
    dist = """parameters:
  model.head_mass: {normal: [0.6, 0.5]}
  impact.force_x: {uniform: [200.0, 400.0]}
"""
    code, out = _command(tmp_path, 'fail', dist=dist, samples=32)
    assert code == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'invalid' in err and '--drop-failed' in err
    assert 'model.head_mass' in err and not (out / 'sobol.csv').exists()
    code, out = _command(tmp_path, 'drop', '--drop-failed', dist=dist, samples=32)
    assert code == 0
    err = capsys.readouterr().err
    assert 'left out their base samples' in err
    spec = sweep_spec.parse(__import__('yaml').safe_load(dist))
    result = sensitivity.run(spec, 32, ['hic15'], seed=0, drop_failed=True)
    failed_blocks = np.unique(np.flatnonzero(result.runs['outcome'] != 'success') // 6).size
    assert result.failed['invalid'] > 0
    assert result.used == {'hic15': 32 - failed_blocks} and 0 < failed_blocks < 32
    table = pd.read_csv(out / 'sobol.csv')
    assert table[['S1', 'ST']].notna().all().all()


def test_a_constant_metric_has_nan_indices_and_is_reported(tmp_path, capsys):
    dist = 'parameters:\n  model.head_load_offset: {uniform: [0.05, 0.2]}\n'
    code, out = _command(tmp_path, 'const', dist=dist, samples=8)
    assert code == 0
    assert 'constant over the runs' in capsys.readouterr().err
    table = pd.read_csv(out / 'sobol.csv')
    assert table[['S1', 'S1_conf', 'ST', 'ST_conf']].isna().all().all()


@pytest.mark.parametrize('extra, message', [
    (['--metric', 'hic_15'], "unknown metric 'hic_15'"),
    (['--samples', '1'], 'the base sample N) must be an integer >= 2'),
    (['--seed', '-1'], '--seed must be >= 0'),
])
def test_bad_input_is_one_line(tmp_path, capsys, extra, message):
    path = tmp_path / 'dist.yaml'
    path.write_text(NULL_DIST)
    argv = ['sensitivity', '--dist', str(path), '--samples', '8', '--metric', 'hic15',
            '-o', str(tmp_path / 'o'), *extra]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith('headneck sensitivity: error: ') and err.count('\n') == 1
    assert message in err


def test_a_file_without_a_distribution_is_an_error():
    spec = sweep_spec.parse({'parameters': {'impact.force_x': 300.0}})
    with pytest.raises(HeadneckError, match='no key has a distribution'):
        sensitivity.run(spec, 8, ['hic15'])
    with pytest.raises(HeadneckError, match='give at least one metric'):
        sensitivity.check_metrics([])
    assert sensitivity.check_metrics(['hic15', 'bric', 'hic15']) == ('hic15', 'bric')
    assert math.isclose(sensitivity.CONF_LEVEL, 0.95)
