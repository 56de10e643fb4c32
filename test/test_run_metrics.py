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
headneck_ros.run_metrics: which signal goes into which metric, and the dense grid's accuracy.

The wiring is checked against direct calls of headneck_ros.metrics on the same arrays; the
dense metrics against grids much denser than theirs (a 100x tighter bisection tolerance, and a
uniform 100 kHz grid), for a 3 ms half-sine, the shortest pulse the issue names, and for a
3 ms rectangle, whose jumps need the left limits.
"""

from dataclasses import replace

from headneck_ros import dense_grid, loads, metrics, model, params, run_metrics, solvers
import numpy as np
import pytest

RUN = params.RunParams()
PULSE_3MS = [loads.Impact(duration=0.003, start=0.05)]


def _synthetic(n=400):
    t = np.linspace(0.0, 0.2, n)
    pulse = np.where((t > 0.05) & (t < 0.06), np.sin(np.pi * (t - 0.05) / 0.01), 0.0)
    return {
        't': t, 'xi': 0.3 * np.sin(9 * t), 'psi': -0.5 * np.sin(7 * t), 'chi': 0.01 * t,
        'head_ax': 300.0 * pulse, 'head_az': -100.0 * pulse, 'head_omega': 4.0 * np.sin(20 * t),
        'head_alpha': 800.0 * pulse - 50.0, 'neck_shear': -200.0 * pulse,
        'neck_axial': 500.0 * pulse - 40.0, 'neck_moment': -60.0 * pulse + 3.0,
    }


def test_signed_peak_keeps_the_sign_of_the_largest_magnitude():
    assert run_metrics.signed_peak([1.0, -3.0, 2.0]) == -3.0
    assert run_metrics.signed_peak([np.nan, 2.0, -1.0]) == 2.0
    assert np.isnan(run_metrics.signed_peak([np.nan]))
    assert np.isnan(run_metrics.signed_peak([]))


def test_metrics_are_the_metrics_module_on_the_right_signals():
    s = _synthetic()
    got = run_metrics.compute(**s)
    assert tuple(got) == run_metrics.METRIC_KEYS == tuple(run_metrics.UNITS)
    t = s['t']
    a_g = np.hypot(s['head_ax'], s['head_az']) / metrics.G0
    assert got['hic15'] == metrics.hic(t, a_g, 0.015).value
    assert got['hic36'] == metrics.hic(t, a_g, 0.036).value
    assert got['a3ms'] == metrics.a3ms(t, a_g)
    assert got['peak_head_accel_g'] == a_g.max()
    assert got['bric'] == metrics.bric(s['head_omega'])
    assert got['damage'] == metrics.damage(t, s['head_alpha']).value
    assert got['nij'] == metrics.nij(t, s['neck_axial'], s['neck_moment']).value
    # Signed peaks: the value of largest magnitude.
    assert got['peak_head_alpha'] == s['head_alpha'].max()          # +750 beats -50
    assert got['peak_neck_shear'] == s['neck_shear'].min() < 0.0    # -200
    assert got['peak_neck_axial'] == s['neck_axial'].max() > 0.0    # tension 460
    assert got['peak_neck_moment'] == s['neck_moment'].min() < 0.0  # extension -57
    assert got['peak_head_omega'] == s['head_omega'][np.argmax(np.abs(s['head_omega']))]
    assert got['peak_psi'] == s['psi'][np.argmax(np.abs(s['psi']))] < 0.0
    assert got['peak_chi'] == s['chi'][-1]


def test_missing_histories_give_nan_and_own_times_are_kept():
    s = _synthetic()
    t = s.pop('t')
    for name in ('neck_shear', 'neck_axial', 'neck_moment'):
        s.pop(name)
    got = run_metrics.compute(t, **s)
    for key in ('nij', 'peak_neck_moment', 'peak_neck_axial', 'peak_neck_shear'):
        assert np.isnan(got[key])
    assert np.isfinite([got[k] for k in ('hic15', 'damage', 'peak_xi')]).all()
    # Each history on its own times: the rotation on every other sample.
    histories = {name: (t, v) for name, v in s.items()}
    histories['head_alpha'] = (t[::2], s['head_alpha'][::2])
    got2 = run_metrics.metrics_of_histories(histories)
    assert got2['damage'] == metrics.damage(t[::2], s['head_alpha'][::2]).value
    assert got2['hic15'] == got['hic15']


def test_result_metrics_read_the_result_columns():
    res = solvers.solve(RUN, [loads.Impact()], 0.3, 2000)
    got = run_metrics.result_metrics(res)
    assert got['peak_xi'] == run_metrics.signed_peak(res.x[:, 0])
    assert got['bric'] == metrics.bric(res.kinematics['head_omega'])
    if res.neck_load is not None:
        names = model.NECK_LOADS
        assert got['peak_neck_axial'] == run_metrics.signed_peak(
            res.neck_load[:, names.index('neck_axial')])
    later = run_metrics.result_metrics(res, t_start=0.2)
    assert later['peak_head_accel_g'] < got['peak_head_accel_g']


def _relative(a, b):
    return abs(a - b) / abs(b) if b != 0.0 else abs(a)


@pytest.mark.parametrize('shape', ['half_sine', 'rectangle'])
def test_dense_metrics_of_a_3ms_pulse_within_0_1_percent_of_a_much_denser_grid(shape):
    impact = [replace(PULSE_3MS[0], shape=shape)]
    dense = run_metrics.dense_metrics(RUN, impact, 0.3)
    tight = run_metrics.dense_metrics(RUN, impact, 0.3, rtol=dense_grid.DENSE_RTOL / 100)
    assert dense.success and tight.success and dense.t_stop == 0.3
    assert tight.points > 3 * dense.points
    for key in run_metrics.METRIC_KEYS:
        assert np.isfinite(dense.values[key]), key
        assert _relative(dense.values[key], tight.values[key]) <= 1e-3, key
    # The HIC is within 1e-4 (measured 1e-5: README "Injury metrics").
    assert _relative(dense.values['hic15'], tight.values['hic15']) <= 1e-4


def test_dense_metrics_agree_with_a_uniform_100khz_grid():
    # A uniform grid at 100 kHz has 300 samples in the pulse; its own interpolation error is
    # about (pi h / T)^2 / 12 = 1e-5 of the peak.
    t_end = 0.12
    dense = run_metrics.dense_metrics(RUN, PULSE_3MS, t_end)
    uniform = run_metrics.result_metrics(solvers.solve(RUN, PULSE_3MS, t_end, 100_000.0))
    for key in run_metrics.METRIC_KEYS:
        assert _relative(dense.values[key], uniform[key]) <= 1e-3, key
    # Sampled at 1 kHz, the same pulse's HIC15 reads far low (DESIGN.md section 6).
    sampled = run_metrics.result_metrics(solvers.solve(RUN, PULSE_3MS, t_end, 1000.0))
    assert sampled['hic15'] < 0.9 * dense.values['hic15']


def test_dense_grid_takes_the_left_limit_of_a_jump():
    impact = loads.Impact(duration=0.003, start=0.05, shape='rectangle')
    compiled = loads.compile_loads([impact], 0.06)
    t, jumps = dense_grid.initial_grid(compiled, 0.0, 0.1)
    np.testing.assert_allclose(jumps, [0.05, 0.053], rtol=1e-15)
    for b in jumps:
        k = np.searchsorted(t, b)
        assert t[k] == b and t[k - 1] == b - dense_grid.JUMP_OFFSET
    res = solvers.solve(RUN, [impact], times=t)
    a = np.hypot(res.kinematics['head_ax'], res.kinematics['head_az'])
    k = np.searchsorted(t, jumps[1])
    assert a[k - 1] > 8 * metrics.G0 > 2 * metrics.G0 > a[k]   # on the pulse, then off


def test_dense_metrics_are_pure_and_report_a_failure():
    first = run_metrics.dense_metrics(RUN, PULSE_3MS, 0.2)
    assert run_metrics.dense_metrics(RUN, PULSE_3MS, 0.2) == first
    short = replace(RUN, solver=replace(RUN.solver, max_steps=5))
    failed = run_metrics.dense_metrics(short, PULSE_3MS, 0.2)
    assert not failed.success and failed.outcome is solvers.Outcome.STEP_LIMIT
    assert failed.t_stop < 0.2
    with pytest.raises(ValueError):
        run_metrics.dense_metrics(RUN, PULSE_3MS, 0.2, t_start=0.2)


def test_dense_metrics_from_t_start():
    full = run_metrics.dense_metrics(RUN, PULSE_3MS, 0.3)
    late = run_metrics.dense_metrics(RUN, PULSE_3MS, 0.3, t_start=0.1)
    assert late.values['peak_head_accel_g'] < 0.1 * full.values['peak_head_accel_g']
    # The neck peaks after 0.1 s.
    assert late.values['peak_xi'] == pytest.approx(full.values['peak_xi'], rel=1e-9)
