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
Tests of the solvers: DTM against scipy's DOP853, the RK4 fallback, outcomes, Simulation.

The DOP853 reference integrates the numpy model (headneck_ros.model.rhs) between load
breakpoints at rtol = atol = 1e-12; the DTM kernel computes the same equations as Taylor
recurrences (DESIGN.md section 4). Agreement to 1e-9 in every state over the whole run, for
every impact shape, an eccentric impact in the head frame with a moment, and the published
variant, is the evidence that the kernel integrates the model.
"""

from dataclasses import replace
import warnings

from headneck_ros import loads, model, solvers
from headneck_ros.params import InitialState, METHODS, ModelParams, RunParams, SolverOptions
from headneck_ros.simulation import Simulation
from headneck_ros.transforms import P_HEAD_COM
import numpy as np
import pytest


def _run(model_params=None, position=(0, 0, 0), **solver):
    return RunParams(model=model_params or ModelParams(), initial=InitialState(position),
                     solver=SolverOptions(**solver))


CASES = {
    **{shape: (ModelParams(), [loads.Impact(force=(600.0, -200.0), shape=shape)])
       for shape in loads.SHAPES},
    'eccentric_head_frame_moment': (
        ModelParams(torso_axis_angle=0.3, stiffness=(20.0, 5.0, 2000.0),
                    damping=(0.6, 0.3, 100.0)),
        [loads.Impact(force=(-300.0, 500.0), moment=25.0, point=(0.12, 0.07), frame='head',
                      shape='haversine', duration=0.015)]),
    'published': (ModelParams(variant='published'),
                  [loads.Impact(force=(400.0, 0.0)),
                   loads.ConstantForcing(values=(-0.5, 0.2, 0.0))]),
    'head_load_activation': (
        ModelParams(head_load_mass=1.5),
        [loads.Impact(shape='triangle'), loads.Activation(0.6, start=0.03, end=0.2)]),
    # Deep into both range-of-motion stops (DESIGN.md section 6): flexion, then the rebound
    # into extension.
    'rom_stops_3000_n': (ModelParams(), [loads.Impact(force=(3000.0, 0.0))]),
    'rom_stops_extension': (ModelParams(rom_moment=(2.0, 0.5), rom_rate=(25.0, 35.0)),
                            [loads.Impact(force=(-1600.0, 300.0), moment=-20.0)]),
}


@pytest.fixture(scope='module')
def dop853():
    """DOP853 references of the cases at rtol = atol = 1e-12, computed once."""
    return {name: solvers.solve(_run(m, method='scipy', tolerance=1e-12), case_loads, 0.3,
                                1000.0)
            for name, (m, case_loads) in CASES.items()}


@pytest.mark.parametrize('name', sorted(CASES))
def test_dtm_matches_dop853(dop853, name):
    """DTM (tol 1e-12) equals DOP853 (rtol 1e-12) within 1e-9 on every state sample."""
    m, case_loads = CASES[name]
    ref = dop853[name]
    result = solvers.solve(_run(m), case_loads, 0.3, 1000.0)
    assert result.success and ref.success
    assert result.fallbacks == 0
    assert result.t.size == ref.t.size == 301
    np.testing.assert_array_equal(result.t, ref.t)
    assert np.max(np.abs(result.x - ref.x)) <= 1e-9
    # The motion is not trivial: the impact moves the head by more than 0.01 rad.
    assert np.max(np.abs(result.x[:, 1])) > 0.01
    # The accelerations (dense output derivative) agree too.
    np.testing.assert_allclose(result.du, ref.du, rtol=0, atol=1e-6)
    np.testing.assert_allclose(result.kinematics['head_ax'], ref.kinematics['head_ax'],
                               rtol=0, atol=1e-6)


def test_rk4_matches_dop853(dop853):
    """Fixed-step RK4 at h = 1e-4 is within its O(h^4) accuracy of the reference."""
    m, case_loads = CASES['half_sine']
    result = solvers.solve(_run(m, method='rk4', rk4_step=1e-4), case_loads, 0.3, 1000.0)
    assert result.success and result.fallbacks == 0 and result.steps == 3000
    assert result.min_step == pytest.approx(1e-4)
    assert np.max(np.abs(result.x - dop853['half_sine'].x)) < 1e-7


@pytest.mark.parametrize('min_step', (0.004, 0.5))
def test_rk4_fallback_is_counted_and_accurate(min_step):
    """A DTM step smaller than min_step is replaced by RK4 steps, counted, still accurate."""
    # Linear joints: the range-of-motion stops would shorten the steps after the pulse too.
    m, case_loads = ModelParams(rom_moment=(0.0, 0.0)), CASES['half_sine'][1]
    result = solvers.solve(_run(m, min_step=min_step, rk4_step=1e-4), case_loads, 0.3, 1000.0)
    assert result.success
    assert result.fallbacks > 0
    # The cause is the step estimate, not non-finite coefficients.
    assert result.info['non_finite_fallbacks'] == 0
    ref = solvers.solve(_run(m, method='scipy', tolerance=1e-12), case_loads, 0.3, 1000.0)
    assert np.max(np.abs(result.x - ref.x)) < 1e-7
    if min_step < 0.01:
        # Only the short steps during the 10 ms pulse fall back; the rest is DTM.
        assert result.steps > 0 and result.fallbacks <= 0.01 / 1e-4 + 1


@pytest.mark.parametrize('method', METHODS)
def test_non_finite_state_is_reported(method):
    """A huge impact overflows the state: the outcome says so, the samples stay finite."""
    impact = loads.Impact(force=(1e300, 0.0))
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        result = solvers.solve(_run(method=method), [impact], 0.3, 1000.0)
    assert result.outcome is solvers.Outcome.NON_FINITE
    assert not result.success
    if method == 'dtm':
        # The DTM step at the pulse had non-finite coefficients: its RK4 fallback says why.
        assert result.info['non_finite_fallbacks'] >= 1
    # Samples end where the solution did: before the pulse (t = 0.05 s), all finite.
    assert 0 < result.t.size <= 51
    assert result.t[-1] <= impact.start
    assert np.isfinite(result.x).all() and np.isfinite(result.du).all()
    for values in result.kinematics.values():
        assert np.isfinite(values).all()


@pytest.mark.parametrize('method', ('dtm', 'rk4'))
def test_step_limit_is_reported(method):
    """max_steps ends the run with STEP_LIMIT and the samples reached so far."""
    result = solvers.solve(_run(method=method, max_steps=20), [loads.Impact()], 0.3, 1000.0)
    assert result.outcome is solvers.Outcome.STEP_LIMIT
    assert result.steps + result.fallbacks == 20
    assert result.t.size < 301
    assert np.isfinite(result.x).all()


def test_result_columns_and_efforts():
    """Result columns follow the CSV header; effort is -K (q - q0) - D u (paper eq. 18)."""
    m = ModelParams(rest_position=(0.02, 0.0, 0.0), rom_moment=(0.0, 0.0))
    result = solvers.solve(_run(m), [loads.Impact()], 0.2, 500.0)
    cols = result.columns()
    assert list(cols)[:7] == ['t', 'xi', 'psi', 'chi', 'dxi', 'dpsi', 'dchi']
    assert all(cols[name].shape == result.t.shape for name in cols)
    expect = -np.array(m.stiffness) * (result.x[:, :3] - m.rest_position) \
        - np.array(m.damping) * result.x[:, 3:]
    np.testing.assert_allclose(result.effort, expect, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(cols['head_omega'], result.x[:, 3] + result.x[:, 4])


def test_neck_loads_follow_the_kinematics_in_columns_and_csv(tmp_path):
    """Result.neck_load (n, 3) is model.outputs'; columns() and the simulate CSV hold it."""
    from headneck_ros.commands.simulate import write_csv
    impact = loads.Impact(force=(300.0, 80.0), moment=2.0, point=(0.1, 0.02), frame='head')
    result = solvers.solve(_run(), [impact], 0.2, 500.0)
    assert result.neck_load.shape == (result.t.size, 3)
    p = model.kernel_parameters(ModelParams())
    _, _, expect = model.outputs(result.x, result.du, result.t, p,
                                 loads.compile_loads([impact], p[P_HEAD_COM]))
    np.testing.assert_array_equal(result.neck_load, expect)
    assert np.abs(expect[:, 2]).max() > 0.5   # the pulse loads the neck
    cols = result.columns()
    names = list(cols)
    k = names.index('head_alpha') + 1
    assert names[k:k + 3] == list(solvers.NECK_LOAD_NAMES) == list(model.NECK_LOADS)
    for i, name in enumerate(solvers.NECK_LOAD_NAMES):
        np.testing.assert_array_equal(cols[name], result.neck_load[:, i])
    write_csv(str(tmp_path / 'run.csv'), result)
    header = (tmp_path / 'run.csv').read_text().splitlines()[0].split(',')
    assert header[:len(names)] == names
    data = np.loadtxt(tmp_path / 'run.csv', delimiter=',', skiprows=1)
    np.testing.assert_allclose(data[:, k:k + 3], result.neck_load, rtol=1e-11, atol=1e-9)


def test_output_at_given_times():
    """Output at arbitrary sorted times equals the rate-sampled solution there."""
    run = _run()
    dense = solvers.solve(run, [loads.Impact()], 0.2, 1000.0)
    times = np.array([0.0, 0.0123, 0.05, 0.0555, 0.06, 0.2])
    some = solvers.solve(run, [loads.Impact()], 0.2, times=times)
    np.testing.assert_array_equal(some.t, times)
    for ti, xi in zip(times, some.x):
        if np.any(np.isclose(dense.t, ti, rtol=0, atol=1e-15)):
            np.testing.assert_allclose(xi, dense.x[np.argmin(np.abs(dense.t - ti))],
                                       rtol=0, atol=1e-11)


@pytest.mark.parametrize('method', ('dtm', 'rk4'))
def test_simulation_in_increments_equals_solve(method):
    """Simulation.advance in 1 ms increments equals solve() in one go."""
    run = _run(method=method, rk4_step=1e-4)
    impact = loads.Impact(force=(500.0, 100.0), shape='haversine')
    forcing = loads.FourierForcing(1, 5.0, a=(0.1,), b=(0.2,))
    whole = solvers.solve(run, [impact, forcing], 0.2, 1000.0)
    sim = Simulation(run, [impact, forcing])
    rows = []
    for i in range(1, 201):
        part = sim.advance(i / 1000.0, [i / 1000.0])
        assert part.success
        rows.append(part.x[0])
    np.testing.assert_allclose(np.array(rows), whole.x[1:], rtol=0,
                               atol=1e-11 if method == 'dtm' else 1e-13)
    assert sim.t == pytest.approx(0.2)
    # Ended loads are dropped without changing the solution.
    assert len(sim._loads) == 1


def test_simulation_advance_with_uneven_increments():
    """Increments that straddle the pulse still equal the one-shot solution."""
    run = _run()
    impact = loads.Impact()
    whole = solvers.solve(run, [impact], 0.3, 1000.0)
    sim = Simulation(run)
    sim.add_load(impact)
    rows = []
    edges = [0.0, 0.0333, 0.052, 0.0555, 0.1, 0.3]
    for a, b in zip(edges[:-1], edges[1:]):
        times = whole.t[(whole.t > a) & (whole.t <= b + 1e-12)]
        rows.append(sim.advance(b, times).x)
    np.testing.assert_allclose(np.concatenate(rows), whole.x[1:], rtol=0, atol=1e-11)
    # reset() returns to the initial state without loads.
    sim.reset()
    assert sim.t == 0.0 and not sim.compiled().pieces.size
    rest = sim.advance(0.1, [0.1])
    np.testing.assert_array_equal(rest.x, solvers.solve(run, [], 0.1, 10.0).x[-1:])


def test_scipy_method_reports_steps():
    """The reference method counts its steps and function evaluations."""
    result = solvers.solve(_run(method='scipy', tolerance=1e-8), [loads.Impact()], 0.2, 100.0)
    assert result.success and result.steps > 0
    assert result.info['nfev'] >= 12 * result.steps


def test_dtm_step_control_follows_tolerance():
    """
    Looser tolerance: lower order, about the same step (Jorba & Zou 2005, DESIGN.md section 4).

    The step estimate rho e^(-0.7/(N-1)) / e^2 tracks the radius of convergence, which does not
    depend on N; the tolerance sets the order.
    """
    m = ModelParams()
    results = [solvers.solve(_run(m, tolerance=tol, max_step=10.0), [loads.Impact()], 1.0,
                             100.0) for tol in (1e-6, 1e-12)]
    assert results[0].info['order'] < results[1].info['order']
    assert 0.5 < results[0].steps / results[1].steps < 2.0
    assert results[1].max_step > 0.05  # a step longer than the default cap was taken
    np.testing.assert_allclose(results[0].x, results[1].x, rtol=0, atol=1e-5)


def test_solver_does_not_modify_run():
    """solve() is a pure function of its arguments."""
    run = _run()
    before = replace(run)
    solvers.solve(run, [loads.Impact()], 0.1, 100.0)
    assert run == before


def _peak_flexion_deg(model_params, force):
    result = solvers.solve(_run(model_params), [loads.Impact(force=(force, 0.0))], 1.0, 10000.0)
    assert result.success
    return np.degrees(np.max(result.x[:, 0] + result.x[:, 1])), result


@pytest.mark.parametrize('force, limit', ((1600.0, 85.0), (3000.0, 95.0)))
def test_range_of_motion_stops_limit_flexion(force, limit):
    """Default stops: a 10 ms half-sine at the head COM flexes the head at most 85 / 95 deg."""
    stopped, result = _peak_flexion_deg(ModelParams(), force)
    free, _ = _peak_flexion_deg(ModelParams(rom_moment=(0.0, 0.0)), force)
    assert stopped <= limit
    # Without the stops the head swings far past its range (issue 9: 106.6 and 174 deg).
    assert free > limit + 15.0
    assert result.fallbacks == 0
    # The result records how far each joint went beyond its range.
    m = ModelParams()
    over = [max(0.0, np.max(result.x[:, j] - m.rom_max[j]), np.max(m.rom_min[j] - result.x[:, j]))
            for j in range(2)]
    assert min(over) > 0.0
    np.testing.assert_array_equal(result.info['rom_overshoot'], over)


def test_stops_off_is_the_linear_model():
    """rom_moment 0 gives exactly the joint torques of paper eq. 18 (the previous model)."""
    m = ModelParams(rom_moment=(0.0, 0.0))
    p = model.kernel_parameters(m)
    rng = np.random.default_rng(3)
    q, u = rng.uniform(-3.0, 3.0, (50, 3)), rng.uniform(-20.0, 20.0, (50, 3))
    linear = -np.array(m.stiffness) * q - np.array(m.damping) * u
    np.testing.assert_array_equal(model.joint_torques(q, u, p), linear)
