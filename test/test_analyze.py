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
Tests of ``headneck analyze``: a bag written with headneck_ros.bag.write_bag analysed end to end.

Two runs with known motion: one carrying head_twist / head_accel (a half-sine head acceleration
pulse, so HIC is known in closed form) and one with joint_states only, whose head kinematics the
analysis must rebuild by finite differences (compared with the analytic derivatives).
"""

import io
import json
import os
import subprocess
import sys

from headneck_ros import analysis, metrics
from headneck_ros.bag import accel_stamped, joint_state, read_bag, twist_stamped, write_bag
from headneck_ros.commands import analyze
import numpy as np
import pytest
from scipy import optimize

RATE = 1000.0
PULSE_PEAK_G, PULSE_DURATION, PULSE_START = 60.0, 0.012, 0.05


def _pulse_run(path, storage='mcap'):
    """Joint states plus head_twist/head_accel; head_accel carries a half-sine pulse."""
    t = np.arange(0, 201) / RATE
    w = 2 * np.pi * 5.0
    xi, psi, chi = 0.3 * np.sin(w * t), -0.1 * np.sin(w * t), 0.02 * t
    xi_d, psi_d, chi_d = 0.3 * w * np.cos(w * t), -0.1 * w * np.cos(w * t), 0.02 + 0 * t
    tau = np.stack([-20.0 * xi, -5.0 * psi, 0.0 * t], axis=1)
    phase = (t - PULSE_START) / PULSE_DURATION
    a_g = np.where((phase >= 0) & (phase <= 1), PULSE_PEAK_G * np.sin(np.pi * phase), 0.0)
    a_g = np.maximum(a_g, 0.0)
    ax, az = 0.6 * a_g * metrics.G0, -0.8 * a_g * metrics.G0
    omega = xi_d + psi_d
    alpha = np.gradient(omega, t)
    msgs = []
    for i in range(t.size):
        msgs.append(('/joint_states', joint_state(
            t[i], [xi[i], psi[i], chi[i]], [xi_d[i], psi_d[i], chi_d[i]], tau[i])))
        msgs.append(('/head_twist', twist_stamped(t[i], [0, 0, 0], [0, omega[i], 0])))
        msgs.append(('/head_accel', accel_stamped(t[i], [ax[i], 0, az[i]],
                                                        [0, alpha[i], 0])))
    write_bag(path, msgs, storage, params={'model.head_mass': 4.0})
    return {'t': t, 'xi': xi, 'psi': psi, 'chi': chi, 'a_g': a_g, 'omega': omega,
            'alpha': alpha, 'tau': tau}


def _joint_only_run(path, geometry):
    """Joint states only: the analysis must differentiate; geometry = (L, h, alpha)."""
    length, h, tilt = geometry
    t = np.arange(0, 501) / 2000.0
    w = 2 * np.pi * 3.0
    xi, xi_d, xi_dd = 0.4 * np.sin(w * t), 0.4 * w * np.cos(w * t), -0.4 * w * w * np.sin(w * t)
    psi, psi_d, psi_dd = 0.2 * np.sin(2 * w * t), 0.4 * w * np.cos(2 * w * t), \
        -0.8 * w * w * np.sin(2 * w * t)
    chi, chi_d, chi_dd = 0.5 * t ** 2, t, np.ones_like(t)
    write_bag(path, (
        ('joint_states', joint_state(t[i], [xi[i], psi[i], chi[i]],
                                           [xi_d[i], psi_d[i], chi_d[i]], [1.0, -2.0, 0.0]))
        for i in range(t.size)), params={'model.neck_length': length,
                                         'model.head_com_offset': h,
                                         'model.torso_axis_angle': tilt})
    # Analytic head COM acceleration: p_H = chi e + L u(xi) + h u(xi + psi),
    # u(a) = (sin a, cos a) (DESIGN.md section 1), differentiated twice by hand.
    th, th_d, th_dd = xi + psi, xi_d + psi_d, xi_dd + psi_dd
    ax = chi_dd * np.cos(tilt) + length * (xi_dd * np.cos(xi) - xi_d ** 2 * np.sin(xi)) \
        + h * (th_dd * np.cos(th) - th_d ** 2 * np.sin(th))
    az = chi_dd * np.sin(tilt) + length * (-xi_dd * np.sin(xi) - xi_d ** 2 * np.cos(xi)) \
        + h * (-th_dd * np.sin(th) - th_d ** 2 * np.cos(th))
    return {'t': t, 'omega': th_d, 'alpha': th_dd, 'ax': ax, 'az': az}


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_analysis_of_topic_run(tmp_path, storage):
    truth = _pulse_run(tmp_path / 'run', storage)
    result = analysis.analyze(read_bag(tmp_path / 'run'))
    assert result['samples'] == 201 and result['storage'] == storage
    assert result['peak_abs_xi_rad'] == pytest.approx(np.abs(truth['xi']).max(), rel=1e-12)
    assert result['peak_abs_psi_rad'] == pytest.approx(np.abs(truth['psi']).max(), rel=1e-12)
    assert result['peak_abs_chi_m'] == pytest.approx(0.004, rel=1e-12)
    assert result['peak_head_linear_acceleration_g'] == pytest.approx(truth['a_g'].max(),
                                                                      rel=1e-12)
    assert result['peak_head_linear_acceleration_m_s2'] == pytest.approx(
        truth['a_g'].max() * metrics.G0, rel=1e-12)
    # The same exact search on the written samples, and near the half-sine closed form
    # (tan x = 5x/3; at 1 kHz over a 12 ms pulse the sampled value is 1.4 % low, the
    # (dt / T)^2 scaling of test_metrics).
    expect = metrics.hic(truth['t'], truth['a_g'], metrics.HIC15_WINDOW)
    assert result['hic15'] == pytest.approx(expect.value, rel=1e-12)
    assert result['hic15_window_s'] == pytest.approx([expect.t1, expect.t2], abs=1e-9)
    x = optimize.brentq(lambda x: np.tan(x) - 5 * x / 3, 0.5, 1.5, xtol=1e-15)
    d = 2 * PULSE_DURATION * x / np.pi
    closed = d ** -1.5 * (2 * PULSE_PEAK_G * PULSE_DURATION / np.pi) ** 2.5 * np.sin(x) ** 2.5
    assert result['hic15'] == pytest.approx(closed, rel=2e-2) and result['hic15'] < closed
    # d* = 0.67 T = 8.0 ms < 15 ms: the window bound is not active.
    assert result['hic36'] == pytest.approx(result['hic15'], rel=1e-12)
    assert result['bric'] == pytest.approx(np.abs(truth['omega']).max() / 56.45, rel=1e-12)
    assert result['peak_head_angular_acceleration_rad_s2'] == pytest.approx(
        np.abs(truth['alpha']).max(), rel=1e-12)
    assert result['peak_abs_neck_torque_nm'] == pytest.approx(np.abs(truth['tau'][:, 0]).max())
    assert result['peak_abs_head_torque_nm'] == pytest.approx(np.abs(truth['tau'][:, 1]).max())
    assert result['sources']['head_linear_acceleration'] == 'topic head_accel'
    assert result['params'] == {'model.head_mass': 4.0}


def test_analysis_by_finite_differences(tmp_path):
    geometry = (0.12, 0.07, 0.2)
    truth = _joint_only_run(tmp_path / 'run', geometry)
    bag = read_bag(tmp_path / 'run')
    assert bag.head_twist is None and bag.head_accel is None
    result = analysis.analyze(bag)
    assert result['sources'] == {'head_angular_velocity': analysis.FROM_VELOCITY,
                                 'head_angular_acceleration': analysis.FROM_DIFFERENCES,
                                 'head_linear_acceleration': analysis.FROM_DIFFERENCES}
    q = analysis.series(bag).quantities
    # Second-order differences at 2 kHz of motions of 3-6 Hz: relative error ~ (w dt)^2 / 6.
    scale = np.abs(truth['ax']).max()
    np.testing.assert_allclose(q['head_accel_x'][1], truth['ax'], atol=2e-3 * scale)
    np.testing.assert_allclose(q['head_accel_z'][1], truth['az'], atol=2e-3 * scale)
    np.testing.assert_allclose(q['head_angular_acceleration'][1], truth['alpha'],
                               atol=2e-3 * np.abs(truth['alpha']).max())
    assert result['bric'] == pytest.approx(np.abs(truth['omega']).max() / 56.45, rel=1e-12)
    peak = np.hypot(truth['ax'], truth['az']).max()
    assert result['peak_head_linear_acceleration_m_s2'] == pytest.approx(peak, rel=5e-3)


def test_run_table_json_csv_plot(tmp_path):
    _pulse_run(tmp_path / 'a')
    _joint_only_run(tmp_path / 'b', (0.12, 0.06, 0.0))
    out, err = io.StringIO(), io.StringIO()
    code = analyze.run([str(tmp_path / 'a'), str(tmp_path / 'b'), str(tmp_path / 'missing')],
                       as_json=True, csv=str(tmp_path / 'series.csv'),
                       plot=str(tmp_path / 'runs.png'), stdout=out, stderr=err)
    assert code == 2
    doc = json.loads(out.getvalue())
    assert len(doc['runs']) == 2 and len(doc['errors']) == 1
    assert 'missing: no such file or directory' in doc['errors'][0]
    assert err.getvalue().count('\n') == 1
    assert (tmp_path / 'runs.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    data = np.loadtxt(tmp_path / 'series_1.csv', delimiter=',', skiprows=1)
    header = (tmp_path / 'series_1.csv').read_text().splitlines()[0].split(',')
    assert tuple(header) == analysis.CSV_COLUMNS and data.shape == (201, len(header))
    assert (tmp_path / 'series_2.csv').exists()
    a_g = data[:, header.index('head_accel_g')]
    assert a_g.max() == pytest.approx(doc['runs'][0]['peak_head_linear_acceleration_g'])
    out = io.StringIO()
    assert analyze.run([str(tmp_path / 'a')], stdout=out, stderr=io.StringIO()) == 0
    table = out.getvalue()
    for label in ('HIC15', 'HIC36', 'BrIC', 'peak |xi| (rad)', 'peak head COM accel. (g)'):
        assert label in table


def test_headneck_analyze_command(tmp_path):
    _pulse_run(tmp_path / 'a')
    proc = subprocess.run([sys.executable, '-m', 'headneck_ros.cli', 'analyze', '--json',
                           str(tmp_path / 'a'), '--csv', str(tmp_path / 'a.csv')],
                          capture_output=True, text=True, timeout=120, env=dict(os.environ))
    assert proc.returncode == 0, proc.stderr
    run = json.loads(proc.stdout)['runs'][0]
    assert run['hic15'] > 0 and (tmp_path / 'a.csv').exists()
    proc = subprocess.run([sys.executable, '-m', 'headneck_ros.cli', 'analyze',
                           str(tmp_path / 'nope')], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and 'Traceback' not in proc.stderr
    assert proc.stderr.strip() == f'headneck analyze: error: {tmp_path / "nope"}: no such file ' \
                                  'or directory'


def test_duplicate_stamps_and_non_finite_values(tmp_path):
    # A message recorded twice and a damaged (inf) sample: no warning noise, JSON stays valid.
    msgs = [('/joint_states', joint_state(i * 1e-3, [0.1 * i, 0, 0], [1, 1, 0], [0, 0, 0]))
            for i in range(20)]
    msgs.insert(5, msgs[5])
    msgs.append(('/joint_states', joint_state(0.05, [np.inf, 0, 0], [np.nan, 0, 0],
                                                    [0, 0, 0])))
    write_bag(tmp_path / 'dup', msgs)
    out, err = io.StringIO(), io.StringIO()
    with np.errstate(all='raise'):
        assert analyze.run([str(tmp_path / 'dup')], as_json=True, stdout=out, stderr=err) == 0
    run = json.loads(out.getvalue())['runs'][0]
    assert run['samples'] == 21 and run['peak_abs_xi_rad'] is None
