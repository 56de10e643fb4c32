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
Sweeps: the distribution file, the draw, the batch arrays, the kernel's metrics, the table.

The kernel's arrays and metrics are checked row by row against the per-run path
(run_keys.apply, model.kernel_parameters, loads.compile_loads, run_metrics.dense_metrics);
the table against itself across worker counts, chunkings and schedulers, a real Dask scheduler
and worker included (test_dask_cluster.py).
"""

import argparse
import math

from headneck_ros import dtm, loads, model, params, run_keys, sweep_batch, sweep_engine
from headneck_ros import sweep_kernel, sweep_metrics, sweep_spec
from headneck_ros.commands import sweep as sweep_command
from headneck_ros.errors import HeadneckError
from headneck_ros.run_metrics import dense_metrics, METRIC_KEYS
from headneck_ros.transforms import P_HEAD_COM
import numpy as np
import pandas as pd
import pytest

DIST = {'parameters': {
    'model.head_mass': {'uniform': [3.5, 5.0]},
    'model.body_mass': {'normal': [90.0, 8.0]},
    'impact.force_x': {'uniform': [200.0, 1500.0]},
    'impact.point_r': 0.02,
}}


def _spec(tree=DIST):
    return sweep_spec.parse(tree)


# --------------------------------------------------------------------------------------------
# The distribution file


@pytest.mark.parametrize('entry, message', [
    ({'model.head_mas': 1.0}, 'unknown key'),
    ({'model.stiffness': {'uniform': [1, 2]}}, 'name one element'),
    ({'model.head_mass': {'uniform': [5.0, 3.0]}}, 'lo < hi'),
    ({'model.head_mass': {'normal': [4.0, 0.0]}}, 'standard deviation'),
    ({'model.head_mass': {'beta': [1.0, 2.0]}}, 'expected {uniform'),
    ({'model.head_mass': {'uniform': [1.0]}}, 'two numbers'),
    ({'model.head_mass': {'uniform': [1.0, 'x']}}, 'not a finite number'),
    ({'model.head_mass': [1.0, 2.0]}, 'expected {uniform'),
    ({'impact.shape': {'uniform': [0, 1]}}, 'fixed value'),
    ({'solver.max_steps': {'uniform': [10, 20]}}, 'integer'),
    ({'model.head_mass': {'uniform': [-1.0, 2.0]}}, 'reaches -1'),
    ({'model.head_mass': -4.0}, 'model.head_mass'),
    ({'impact.duration': 0.0}, 'duration'),
    ({'impact.shape': 'square'}, 'square'),
    ({'solver.method': 'rk4'}, 'dtm'),
])
def test_parse_errors_are_one_line_naming_the_key(entry, message):
    with pytest.raises(HeadneckError) as info:
        sweep_spec.parse({'parameters': entry}, 'dist.yaml')
    text = str(info.value)
    assert message in text and '\n' not in text and text.startswith('dist.yaml')


@pytest.mark.parametrize('tree', [None, {}, {'parameters': {}}, {'params': {'a': 1}},
                                  {'parameters': [1, 2]}])
def test_parse_rejects_a_file_without_parameters(tree):
    with pytest.raises(HeadneckError, match='parameters'):
        sweep_spec.parse(tree, 'f.yaml')


def test_load_reads_yaml_and_reports_bad_files(tmp_path):
    path = tmp_path / 'd.yaml'
    path.write_text('parameters:\n  model.head_mass: {uniform: [3.5, 5.0]}\n'
                    '  impact.shape: haversine\n')
    spec = sweep_spec.load(path)
    assert spec.keys == ('model.head_mass', 'impact.shape')
    assert spec.fixed == {'impact.shape': 'haversine'}
    (tmp_path / 'bad.yaml').write_text('parameters: [unclosed\n')
    with pytest.raises(HeadneckError, match='not valid YAML'):
        sweep_spec.load(tmp_path / 'bad.yaml')
    with pytest.raises(HeadneckError, match='cannot read'):
        sweep_spec.load(tmp_path / 'missing.yaml')


@pytest.mark.parametrize('sampling', sweep_spec.SAMPLINGS)
def test_draw_is_reproducible_and_follows_the_distributions(sampling):
    spec = _spec()
    a = sweep_spec.draw(spec, 512, seed=7, sampling=sampling)
    b = sweep_spec.draw(spec, 512, seed=7, sampling=sampling)
    c = sweep_spec.draw(spec, 512, seed=8, sampling=sampling)
    for key in spec.keys:
        np.testing.assert_array_equal(a[key], b[key])
    assert not np.array_equal(a['model.head_mass'], c['model.head_mass'])
    mass = a['model.head_mass']
    assert mass.min() >= 3.5 and mass.max() <= 5.0
    assert np.all(a['impact.point_r'] == 0.02)
    body = a['model.body_mass']
    assert abs(body.mean() - 90.0) < 1.5 and abs(body.std() - 8.0) < 1.5
    if sampling != 'random':
        # Stratified: each of 16 equal bins of a uniform key holds 512/16 rows.
        counts = np.histogram(mass, bins=16, range=(3.5, 5.0))[0]
        assert np.all(counts == 32)


def test_draw_errors():
    with pytest.raises(HeadneckError, match='sampling'):
        sweep_spec.draw(_spec(), 4, sampling='grid')
    with pytest.raises(HeadneckError, match='samples'):
        sweep_spec.draw(_spec(), 0)


# --------------------------------------------------------------------------------------------
# The batch arrays against the per-run path

KEYS_TREE = {'parameters': {
    'model.head_mass': {'uniform': [3.0, 5.0]},
    'model.neck_length': {'uniform': [0.08, 0.16]},
    'model.head_load_mass': {'uniform': [0.0, 2.0]},
    'model.head_load_offset': {'uniform': [0.05, 0.2]},
    'model.stiffness[0]': {'uniform': [10.0, 40.0]},
    'model.damping[1]': {'normal': [0.3, 0.2]},       # its tail below 0 is invalid
    'model.rom_max[1]': {'uniform': [0.2, 0.4]},
    'initial.velocity[0]': {'uniform': [-1.0, 1.0]},
    'impact.force_z': {'uniform': [-300.0, 300.0]},
    'impact.moment': {'uniform': [-5.0, 5.0]},
    'impact.duration': {'uniform': [0.003, 0.02]},
    'impact.start': {'uniform': [0.0, 0.05]},
    'impact.point_d': {'uniform': [0.0, 0.12]},
    'impact.shape': 'haversine',
    'impact.frame': 'head',
    'activation': {'uniform': [0.0, 1.0]},
    'solver.tolerance': {'uniform': [1e-10, 1e-6]},
}}


def test_batch_rows_equal_the_per_run_path():
    spec = _spec(KEYS_TREE)
    n = 40
    columns = sweep_spec.draw(spec, n, seed=3)
    base = params.RunParams()
    case = sweep_batch.reference_case(spec.fixed, base)
    varied = {d.key.text: columns[d.key.text] for d in spec.varied}
    batch = sweep_batch.build_batch(varied, n, case)
    invalid = 0
    for i in range(n):
        row = {key: columns[key][i].item() if hasattr(columns[key][i], 'item')
               else columns[key][i] for key in spec.keys}
        try:
            ref = run_keys.apply(row, base)
        except HeadneckError:
            assert batch.outcome[i] == sweep_kernel.INVALID, row
            invalid += 1
            continue
        assert batch.outcome[i] == sweep_kernel.SUCCESS, row
        p = model.kernel_parameters(ref.run.model)
        np.testing.assert_allclose(batch.p[i], p, rtol=1e-14, atol=0.0)
        np.testing.assert_array_equal(batch.x0[i], [*ref.run.initial.position,
                                                    *ref.run.initial.velocity])
        compiled = loads.compile_loads(ref.loads(), p[P_HEAD_COM])
        # Same pieces (the batch keeps them in its own order), points and breaks.
        got = batch.pieces[i, :batch.n_pieces[i]]
        got = got[np.lexsort(got.T[::-1])]
        want = compiled.pieces[np.lexsort(compiled.pieces.T[::-1])]
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(batch.points[i], compiled.points, rtol=1e-15)
        np.testing.assert_allclose(np.unique(batch.breaks[i, :batch.n_breaks[i]]),
                                   compiled.breaks, rtol=1e-15)
        assert batch.order[i] == dtm.order_for(ref.run.solver.tolerance)
    assert 0 < invalid < n


def test_kernel_metrics_equal_the_reference_per_sample():
    """The kernel at the sweep tolerance against run_metrics.dense_metrics at tol 1e-12."""
    tree = {'parameters': {
        'model.head_mass': {'uniform': [3.5, 5.0]},
        'impact.force_x': {'uniform': [200.0, 1500.0]},
        'impact.force_z': {'uniform': [-200.0, 200.0]},
        'impact.duration': {'uniform': [0.004, 0.015]},
        'impact.point_r': 0.02,
    }}
    frame = sweep_engine.sweep(tree, 5, seed=11)
    assert (frame['outcome'] == 'success').all()
    tight = params.from_flat({'solver.tolerance': 1e-12})
    for i in range(len(frame)):
        row = {key: float(frame[key][i]) for key in tree['parameters']}
        case = sweep_batch.reference_case(row, tight)
        ref = dense_metrics(case.run, case.loads(), sweep_engine.T_END).values
        for key in METRIC_KEYS:
            assert frame[key][i] == pytest.approx(ref[key], rel=1e-3, abs=1e-9), (i, key)


def test_signed_peak_tells_a_maximum_from_a_minimum_by_their_refined_values():
    # The largest |sample| is the minimum -0.95, but the maximum between the samples 0.9, 0.9
    # is 1.0125 (the parabola through them and 0): the refined maximum is the peak.
    t = np.linspace(0.0, 0.6, 7)
    y = np.array([0.0, 0.9, 0.9, 0.0, -0.95, 0.0, 0.0])
    assert sweep_metrics.signed_peak(t, y, 7) == pytest.approx(1.0125, rel=1e-12)
    assert sweep_metrics.signed_peak(t, -y, 7) == pytest.approx(-1.0125, rel=1e-12)


def test_a3ms_at_the_foot_of_a_short_pulse():
    """
    A 3.1 ms pulse: the a3ms level is at its foot, beside the corner of |a| after it.

    The parabola through that corner placed a crossing 4 us off: a3ms was 1.5 % low with
    three samples a step (the crossings of the parabola bending less are used there now).
    """
    row = {'model.head_mass': 4.593, 'impact.force_x': 1155.03, 'impact.force_z': 365.55,
           'impact.duration': 0.0031282, 'impact.point_r': -0.0093267}
    columns = {key: np.array([value]) for key, value in row.items()}
    case = sweep_batch.reference_case(row, params.from_flat({'solver.tolerance': 1e-12}))
    ref = dense_metrics(case.run, case.loads(), sweep_engine.T_END).values['a3ms']
    batch = sweep_batch.build_batch(columns, 1, sweep_batch.reference_case(
        {}, params.from_flat({'solver.tolerance': sweep_engine.TOLERANCE}),
        sweep_spec.default_impact()))
    for per_step in (3, 4):
        outcome, _, metrics = sweep_engine.run_chunk(batch, sweep_engine.T_END, per_step)
        assert outcome[0] == sweep_kernel.SUCCESS
        assert metrics[0, METRIC_KEYS.index('a3ms')] == pytest.approx(ref, rel=2.5e-3)


# --------------------------------------------------------------------------------------------
# The table


def test_table_columns_and_determinism_across_workers_and_chunks():
    spec = _spec()
    one = sweep_engine.run(spec, 300, seed=5, workers=1)
    two = sweep_engine.run(spec, 300, seed=5, workers=2, chunk=7)
    pd.testing.assert_frame_equal(one, two)
    assert list(one.columns) == ['sample', *spec.keys, *METRIC_KEYS, 'outcome']
    np.testing.assert_array_equal(one['sample'], np.arange(300))
    assert one.attrs['seed'] == 5 and one.attrs['tolerance'] == sweep_engine.TOLERANCE


def test_failed_samples_are_rows_with_nan_metrics():
    tree = {'parameters': {'model.head_mass': {'normal': [0.6, 0.5]},
                           'solver.max_steps': 20}}
    frame = sweep_engine.sweep(tree, 60, seed=2)
    outcome = frame['outcome']
    assert set(outcome) <= {'invalid', 'step_limit', 'success'}
    assert (outcome == 'invalid').sum() == (frame['model.head_mass'] <= 0.0).sum() > 0
    assert (outcome == 'step_limit').sum() > 0
    failed = frame[outcome != 'success']
    assert failed[list(METRIC_KEYS)].isna().all().all()
    # Without the step limit the valid rows succeed.
    tree['parameters']['solver.max_steps'] = 100000
    frame = sweep_engine.sweep(tree, 60, seed=2)
    assert set(frame['outcome']) == {'invalid', 'success'}
    assert frame.loc[frame['outcome'] == 'success', list(METRIC_KEYS)].notna().all().all()


def test_local_cluster_gives_the_same_table():
    spec = _spec()
    threads = sweep_engine.run(spec, 64, seed=9, chunk=16)
    cluster = sweep_engine.run(spec, 64, seed=9, chunk=16, scheduler='local', workers=1)
    pd.testing.assert_frame_equal(threads, cluster)


def test_command_writes_parquet(tmp_path, capsys):
    dist = tmp_path / 'd.yaml'
    dist.write_text('parameters:\n  model.head_mass: {normal: [1.0, 1.0]}\n'
                    '  impact.force_x: {uniform: [200.0, 800.0]}\n')
    out = tmp_path / 'out.parquet'
    args = argparse.Namespace(dist=str(dist), samples=40, seed=1, sampling='lhs', params=None,
                              t_end=0.2, tol=None, scheduler=None, workers=None,
                              no_progress=True, output=str(out))
    assert sweep_command.main(args) == 0
    captured = capsys.readouterr()
    assert 'wrote' in captured.out and 'invalid rows' in captured.err
    table = pd.read_parquet(out)
    assert list(table.columns) == ['sample', 'model.head_mass', 'impact.force_x',
                                   *METRIC_KEYS, 'outcome']
    assert len(table) == 40 and set(table['outcome']) == {'success', 'invalid'}
    again = sweep_engine.sweep(str(dist), 40, seed=1, sampling='lhs', t_end=0.2)
    pd.testing.assert_frame_equal(table, again, check_like=False)
    assert math.isnan(table.loc[table['outcome'] == 'invalid', 'hic15'].iloc[0])


def test_package_exports_sweep_lazily():
    import subprocess
    import sys
    code = ('import sys, headneck_ros; assert "headneck_ros.sweep_engine" not in sys.modules; '
            'frame = headneck_ros.sweep({"parameters": {"impact.force_x": '
            '{"uniform": [200.0, 400.0]}}}, 4, seed=1); '
            'assert list(frame["outcome"]) == ["success"] * 4; assert "rclpy" not in sys.modules')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
