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

"""The Python API (headneck_ros.simulate) and the worked example of examples/ that uses it."""

import os
import pathlib
import subprocess
import sys

import headneck_ros
from headneck_ros import loads, params, run_metrics, solvers
from headneck_ros.errors import HeadneckError
import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_notebook_example_runs_and_prints_its_metrics():
    proc = subprocess.run([sys.executable, str(ROOT / 'examples' / 'notebook_api.py')],
                          capture_output=True, text=True, timeout=120, cwd=ROOT,
                          env={**os.environ, 'PYTHONPATH': str(ROOT)})
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith('501 samples, columns xi, psi, chi') and 'success' in lines[0]
    hic = next(ln for ln in lines if ln.split()[0] == 'hic15')
    ref = run_metrics.dense_metrics(params.RunParams(), [loads.Impact(
        force=(800.0, 0.0), duration=0.015, shape='haversine', point=(0.06, 0.02))], 0.5)
    assert float(hic.split()[1]) == pytest.approx(ref.values['hic15'], rel=1e-3)
    study = lines[lines.index('model.damping[1]  peak_head_alpha  peak_psi') + 1:]
    alphas = [float(ln.split()[1]) for ln in study]
    assert len(alphas) == 3 and alphas == sorted(alphas)  # damping turns the head harder


def test_simulate_frame_equals_the_solver_and_its_metrics_the_dense_ones():
    frame = headneck_ros.simulate({'model.body_mass': 80.0, 'impact.force_x': 600.0,
                                   'activation': 0.3}, t_end=0.2, rate=500.0)
    run = params.from_flat({'model.body_mass': 80.0})
    case_loads = [loads.Impact(force=(600.0, 0.0)), loads.Activation(0.3)]
    ref = solvers.solve(run, case_loads, 0.2, 500.0)
    np.testing.assert_array_equal(frame.index.to_numpy(), ref.t)
    assert frame.index.name == 't'
    for name, values in ref.columns().items():
        if name != 't':
            np.testing.assert_array_equal(frame[name].to_numpy(), values)
    np.testing.assert_array_equal(frame['effort_neck_flexion'].to_numpy(), ref.effort[:, 0])
    dense = run_metrics.dense_metrics(run, case_loads, 0.2).values
    assert frame.attrs['metrics'] == dense
    assert list(frame.attrs['metrics']) == list(run_metrics.METRIC_KEYS)
    assert frame.attrs['outcome'] == 'success'
    assert frame.attrs['params']['model.body_mass'] == 80.0
    assert frame.attrs['impact']['force_x'] == 600.0 and frame.attrs['activation'] == 0.3


def test_simulate_arguments():
    none = headneck_ros.simulate(impact=False, t_end=0.1, rate=100.0, metrics=False)
    assert none.attrs['impact'] is None and none.attrs['metrics'] == {}
    assert np.abs(none['xi'].to_numpy()).max() < 1e-3      # upright, unloaded: at rest
    whole = headneck_ros.simulate({'model.stiffness': [30, 5, 0]},
                                  params={'model.head_mass': 4.5}, t_end=0.1, metrics=False)
    assert whole.attrs['params']['model.stiffness'] == [30.0, 5.0, 0.0]
    assert whole.attrs['params']['model.head_mass'] == 4.5
    forced = headneck_ros.simulate(impact=False, loads=[loads.ConstantForcing((1.0, 0, 0))],
                                   t_end=0.1, metrics=False)
    assert forced['xi'].iloc[-1] > 0.0
    with pytest.raises(HeadneckError, match='model.body_mass'):
        headneck_ros.simulate({'model.body_mass': -1.0})
    with pytest.raises(HeadneckError, match='unknown key'):
        headneck_ros.simulate({'model.bodymass': 1.0})


def test_import_headneck_ros_is_light():
    code = ('import sys, headneck_ros; '
            'print(sorted(m for m in ("pandas", "numba", "numpy", "rclpy", "matplotlib") '
            'if m in sys.modules)); print(callable(headneck_ros.simulate)); '
            'print("pandas" in sys.modules, "rclpy" in sys.modules)')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120, cwd=ROOT, env={**os.environ, 'PYTHONPATH': str(ROOT)})
    assert proc.stdout.splitlines() == ['[]', 'True', 'False False'], proc.stderr
    assert 'simulate' in dir(headneck_ros)
    with pytest.raises(AttributeError):
        headneck_ros.no_such_thing
