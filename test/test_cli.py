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

"""The headneck command line: outputs, --help, and one-line errors for bad input."""

import json
import os
import re
import subprocess
import sys

from headneck_ros import cli, loads, params, run_metrics, solvers, validation
import numpy as np
import pytest

HEADER = 't,xi,psi,chi,dxi,dpsi,dchi'


def headneck(*args, cwd=None):
    return subprocess.run([sys.executable, '-m', 'headneck_ros.cli', *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def test_simulate_writes_csv_equal_to_solver(tmp_path):
    out = tmp_path / 'run.csv'
    rc = cli.main(['simulate', '--t-end', '0.3', '--rate', '500', '--impact-force', '300', '50',
                   '-o', str(out)])
    assert rc == 0
    header = out.read_text().splitlines()[0]
    assert header.startswith(HEADER + ',head_ax,head_az')
    data = np.loadtxt(out, delimiter=',', skiprows=1)
    assert data.shape == (151, len(header.split(',')))
    ref = solvers.solve(params.RunParams(), [loads.Impact(force=(300.0, 50.0))], 0.3, 500)
    np.testing.assert_allclose(data[:, 1:7], ref.x, rtol=1e-10, atol=1e-12)


def test_simulate_impact_point_frame_moment_and_set(tmp_path):
    out = tmp_path / 'run.csv'
    rc = cli.main(['simulate', '--t-end', '0.2', '--impact-force', '300', '-50',
                   '--impact-point', '0.1', '0.02', '--impact-frame', 'head',
                   '--impact-moment', '4', '--set', 'model.stiffness=[30,5,0]',
                   '--set', 'model.head_mass=4.5', '--set', 'solver.max_steps=1e6',
                   '-o', str(out)])
    assert rc == 0
    data = np.loadtxt(out, delimiter=',', skiprows=1)
    run = params.from_flat({'model.stiffness': [30, 5, 0], 'model.head_mass': 4.5,
                            'solver.max_steps': 1_000_000})
    impact = loads.Impact(force=(300.0, -50.0), moment=4.0, point=(0.1, 0.02), frame='head')
    ref = solvers.solve(run, [impact], 0.2, 1000)
    np.testing.assert_allclose(data[:, 1:7], ref.x, rtol=1e-10, atol=1e-12)
    # Each option matters: the default point and frame give another run.
    other = solvers.solve(run, [loads.Impact(force=(300.0, -50.0), moment=4.0)], 0.2, 1000)
    assert np.abs(other.x - ref.x).max() > 1e-3
    # --method and --tol apply after --set.
    assert 'rk4:' in headneck('simulate', '--t-end', '0.05', '--set', 'solver.method=scipy',
                              '--method', 'rk4', '-o', str(out)).stdout


def test_simulate_metrics_json(tmp_path):
    path = tmp_path / 'metrics.json'
    rc = cli.main(['simulate', '--t-end', '0.3', '--impact-duration', '0.003',
                   '--impact-force', '600', '0', '--set', 'model.damping=[1,0.5,0]',
                   '--metrics-json', str(path)])
    assert rc == 0 and not list(tmp_path.glob('*.csv'))
    doc = json.loads(path.read_text())
    assert list(doc) == [*run_metrics.METRIC_KEYS, 'units', 'solution']
    assert doc['units'] == run_metrics.UNITS
    run = params.from_flat({'model.damping': [1, 0.5, 0]})
    impact = loads.Impact(force=(600.0, 0.0), duration=0.003)
    dense = run_metrics.dense_metrics(run, [impact], 0.3)
    assert {k: doc[k] for k in run_metrics.METRIC_KEYS} == dense.values
    assert doc['solution'] == {'outcome': 'success', 't_start_s': 0.0, 't_end_s': 0.3,
                               't_stop_s': 0.3, 'points': dense.points,
                               'rounds': dense.rounds}
    # Neither the CSV rate nor -o changes the metrics.
    csv = tmp_path / 'run.csv'
    assert cli.main(['simulate', '--t-end', '0.3', '--impact-duration', '0.003',
                     '--impact-force', '600', '0', '--set', 'model.damping=[1,0.5,0]',
                     '--rate', '200', '-o', str(csv), '--metrics-json', str(path)]) == 0
    assert json.loads(path.read_text()) == doc
    assert np.loadtxt(csv, delimiter=',', skiprows=1).shape[0] == 61


def test_simulate_methods_agree(tmp_path):
    runs = {}
    for method in params.METHODS:
        out = tmp_path / f'{method}.csv'
        assert cli.main(['simulate', '--method', method, '--t-end', '0.2', '-o', str(out)]) == 0
        runs[method] = np.loadtxt(out, delimiter=',', skiprows=1)[:, 1:7]
    assert np.abs(runs['dtm'] - runs['scipy']).max() < 1e-9
    assert np.abs(runs['rk4'] - runs['scipy']).max() < 1e-7


ROW = re.compile(r'^ *(-?[0-9.]+) +(-?[0-9.]+) +(-?[0-9.]+) +(-?[0-9.]+)$')
MAX = re.compile(r'^max \|DTM - RK4\| = ([0-9.e+-]+)$')


def test_validate_tables_hold_the_dtm_rk4_error(tmp_path):
    """Each of the six tables: t = 0..10 s, Error = DTM - RK4, and the error within 1e-7."""
    result = headneck('validate', '--plot', str(tmp_path / 'v.png'))
    assert result.returncode == 0, result.stderr
    assert 'variant published' in result.stdout and 'variant full' in result.stdout
    tables, maxima = [], []
    for line in result.stdout.splitlines():
        if line.endswith('Error of DTM'):
            tables.append([])
        elif ROW.match(line) and tables:
            tables[-1].append([float(v) for v in ROW.match(line).groups()])
        elif MAX.match(line):
            maxima.append(float(MAX.match(line).group(1)))
    assert len(tables) == len(maxima) == 6
    initial = [*validation.CASE_POSITION] * 2
    for table, largest, start in zip(tables, maxima, initial):
        t, dtm, rk4, error = np.array(table).T
        np.testing.assert_array_equal(t, validation.TABLE_TIMES)
        assert dtm[0] == rk4[0] == pytest.approx(start, abs=5e-9)
        # Three values printed to 8 decimals: the difference within their rounding.
        np.testing.assert_allclose(error, dtm - rk4, rtol=0, atol=1.5e-8)
        # RK4 at h = 1 ms against the DTM at tol 1e-12: the RK4 error, O(h^4).
        assert np.abs(error).max() <= 1e-7
        assert 0.0 < largest <= 1e-7
        assert largest >= np.abs(dtm - rk4).max() - 1.5e-8
    assert (tmp_path / 'v.png').stat().st_size > 10_000


def test_offline_demo(tmp_path):
    result = headneck('demo', '--offline', '--output', str(tmp_path))
    assert result.returncode == 0, result.stderr
    assert 'max |DTM - RK4|' in result.stdout
    assert (tmp_path / 'dtm_vs_rk4.png').exists()


@pytest.mark.parametrize('verb', list(cli.VERBS))
def test_help(verb):
    result = headneck(verb, '--help')
    assert result.returncode == 0
    assert 'usage: headneck' in result.stdout


@pytest.mark.parametrize('args, message', [
    (['simulate', '--t-end', 'x', '-o', 'a.csv'], 'invalid float value'),
    (['simulate', '--t-end', '-1', '-o', 'a.csv'], 'must be > 0'),
    (['simulate', '--impact-force', 'nan', '0', '-o', 'a.csv'], 'not a finite number'),
    (['simulate', '--impact-duration', '0', '-o', 'a.csv'], 'duration'),
    (['simulate', '--params', 'missing.yaml', '-o', 'a.csv'], 'cannot read parameter file'),
    (['simulate', '--params', 'bad.yaml', '-o', 'a.csv'], 'model.head_mass=-4.0'),
    (['simulate', '--params', 'typo.yaml', '-o', 'a.csv'], 'model.head_mas'),
    (['simulate', '--tol', '0', '-o', 'a.csv'], 'solver.tolerance'),
    (['simulate', '-o', 'no/such/dir/a.csv'], 'cannot write'),
    (['simulate', '--set', 'model.head_mas=4', '-o', 'a.csv'], "unknown key 'model.head_mas'"),
    (['simulate', '--set', 'model.head_mass=-1', '-o', 'a.csv'], 'model.head_mass=-1'),
    (['simulate', '--set', 'model.stiffness=[1,2]', '-o', 'a.csv'], 'list of 3 finite numbers'),
    (['simulate', '--set', 'model.variant=foo', '-o', 'a.csv'], 'expected full or published'),
    (['simulate', '--set', 'model.head_mass', '-o', 'a.csv'], 'expected KEY=VALUE'),
    (['simulate', '--impact-point', '0.1', 'nan', '-o', 'a.csv'], 'impact.point'),
    (['simulate', '--impact-frame', 'torso', '-o', 'a.csv'], 'invalid choice'),
    (['simulate'], 'nothing to write'),
    (['simulate', '--metrics-json', 'no/such/dir/m.json'], 'cannot write'),
    (['nonsense'], 'invalid choice'),
])
def test_bad_input_is_one_line(tmp_path, args, message):
    (tmp_path / 'bad.yaml').write_text(
        'simulator:\n  ros__parameters:\n    model:\n      head_mass: -4.0\n')
    (tmp_path / 'typo.yaml').write_text(
        'simulator:\n  ros__parameters:\n    model:\n      head_mas: 4.0\n')
    result = headneck(*args, cwd=tmp_path)
    assert result.returncode != 0
    assert 'Traceback' not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert not os.path.exists(tmp_path / 'a.csv')


def test_impact_shape_accepts_hyphen(tmp_path):
    out = {}
    for shape in ('half-sine', 'half_sine'):
        out[shape] = tmp_path / f'{shape}.csv'
        assert cli.main(['simulate', '--t-end', '0.1', '--impact-shape', shape,
                         '-o', str(out[shape])]) == 0
    assert out['half-sine'].read_text() == out['half_sine'].read_text()
    assert loads.Impact(shape='Half-Sine').shape == 'half_sine'


def test_simulate_to_stdout_piped_into_head_ends_quietly():
    # `headneck simulate -o - | head -1`: the reader closes the pipe after one line.
    proc = subprocess.Popen([sys.executable, '-m', 'headneck_ros.cli', 'simulate', '--t-end',
                             '20', '-o', '-'], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout.readline().decode().startswith(HEADER)
    proc.stdout.close()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert err.decode() == '', err.decode()
