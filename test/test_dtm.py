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
Tests of the compiled DTM and RK4 kernels (DESIGN.md section 4).

- The order-1 transform (the right-hand side) equals the numpy reference model.rhs.
- With the torso axis vertical (alpha = pi/2) and xi = psi = 0 the chain reduces exactly to
  m chi'' = -K3 chi - D3 chi' - m g + F3(t) (DESIGN.md section 2: M13 = M23 = 0, G1 = G2 = 0,
  c = 0 there), whose solutions are closed forms: an exponential velocity decay when K3 = 0, a
  damped oscillator about the gravity offset -m g / K3, and that oscillator driven by the
  Fourier term b1 sin(w t) of paper eq. 24.
- Energy is conserved without damping and loads; the upright head falls below the critical
  stiffness of DESIGN.md section 2 and stays above it; RK4 converges with order 4.
"""

from dataclasses import replace
import math

from headneck_ros import dtm, loads, model, rk4, solvers
from headneck_ros.params import InitialState, ModelParams, RunParams, SolverOptions
from headneck_ros.transforms import WORK_ROWS
import numpy as np
import pytest


def _run(model_params=None, position=(0, 0, 0), velocity=(0, 0, 0), **solver):
    return RunParams(model=model_params or ModelParams(),
                     initial=InitialState(position, velocity), solver=SolverOptions(**solver))


def _kernel_rhs(x, t, p, compiled):
    n = 1
    q = np.zeros((3, n + 1))
    u = np.zeros((3, n + 1))
    w = np.zeros((WORK_ROWS + 2 * compiled.points.shape[0], n + 1))
    f = np.zeros((compiled.n_channels, n + 1))
    dx = np.empty(6)
    rk4.rhs(np.asarray(x, dtype=float), t, False, p, compiled.pieces, compiled.points, q, u,
            w, f, dx)
    return dx


@pytest.mark.parametrize('variant', ('full', 'published'))
def test_kernel_rhs_equals_numpy_model(variant):
    """The order-1 transform is the right-hand side of the numpy reference, with all loads."""
    rng = np.random.default_rng(1)
    m = ModelParams(torso_axis_angle=0.6, stiffness=(20, 5, 300), damping=(0.6, 0.3, 40),
                    rest_position=(0.05, -0.02, 0.01), head_load_mass=1.0, variant=variant)
    p = model.kernel_parameters(m)
    load_list = [
        loads.Impact(force=(400, -100), moment=20, start=0.0, duration=1.0),
        loads.Impact(force=(-150, 250), start=0.0, duration=1.0, shape='haversine',
                     point=(0.1, 0.05), frame='head'),
        loads.FourierForcing(0, 3.0, a0=1.0, a=(0.5, 0.2), b=(0.3, -0.1)),
        loads.ConstantForcing(values=(0.0, 0.3, 20.0)),
        loads.Activation(0.7),
    ]
    compiled = loads.compile_loads(load_list, p[3])
    for _ in range(10):
        x = rng.uniform(-1, 1, 6)
        t = rng.uniform(0, 0.9)
        np.testing.assert_allclose(_kernel_rhs(x, t, p, compiled),
                                   model.rhs(t, x, p, compiled), rtol=1e-12, atol=1e-11)


def test_order_follows_tolerance():
    """N = ceil(-ln(tol)/2 + 1) (Jorba & Zou 2005, DESIGN.md section 4)."""
    assert dtm.order_for(1e-12) == math.ceil(-0.5 * math.log(1e-12) + 1)
    assert dtm.order_for(1e-16) == 20
    assert dtm.order_for(1e-2) == 4


# The vertical-torso reduction: alpha = pi/2, xi = psi = 0.
M_TOT = ModelParams().total_mass


def _vertical(stiffness3, damping3, gravity=9.81):
    # Linear joints (no range-of-motion stops): the head stays exactly upright, so chi obeys
    # the closed forms below.
    return ModelParams(torso_axis_angle=math.pi / 2, gravity=gravity,
                       stiffness=(20.0, 5.0, stiffness3), damping=(0.6, 0.3, damping3),
                       rom_moment=(0.0, 0.0))


def _check_chi(result, chi, dchi, tol=1e-10):
    assert result.success
    # cos(pi/2) is 6e-17 in floating point, not 0: the coupling is at rounding level.
    np.testing.assert_allclose(result.x[:, [0, 1, 3, 4]], 0.0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(result.x[:, 2], chi(result.t), rtol=0, atol=tol)
    np.testing.assert_allclose(result.x[:, 5], dchi(result.t), rtol=0, atol=tol)


@pytest.mark.parametrize('gravity', (0.0, 9.81))
def test_dtm_exponential_decay(gravity):
    """K3 = 0: m v' = -D v - m g, v = -m g / D + (v0 + m g / D) exp(-D t / m)."""
    d3, v0 = 80.0, 1.5
    vinf = -M_TOT * gravity / d3
    lam = d3 / M_TOT
    result = solvers.solve(_run(_vertical(0.0, d3, gravity), velocity=(0, 0, v0)), (), 5.0,
                           50.0)
    _check_chi(result, lambda t: vinf * t + (v0 - vinf) / lam * (1 - np.exp(-lam * t)),
               lambda t: vinf + (v0 - vinf) * np.exp(-lam * t))
    assert result.fallbacks == 0


def _oscillator(k, d, chi0, v0, offset):
    """Return the closed form of m x'' + d x' + k x = 0 about ``offset`` (underdamped)."""
    wn = math.sqrt(k / M_TOT)
    zeta = d / (2 * math.sqrt(k * M_TOT))
    wd = wn * math.sqrt(1 - zeta ** 2)
    sigma = zeta * wn
    a = chi0 - offset
    b = (v0 + sigma * a) / wd

    def chi(t):
        return offset + np.exp(-sigma * t) * (a * np.cos(wd * t) + b * np.sin(wd * t))

    def dchi(t):
        return np.exp(-sigma * t) * ((b * wd - sigma * a) * np.cos(wd * t)
                                     - (a * wd + sigma * b) * np.sin(wd * t))
    return chi, dchi


def test_dtm_harmonic_oscillator_with_gravity_offset():
    """K3 > 0: damped oscillation about chi_e = -m g / K3."""
    k3, d3, chi0, v0 = 2000.0, 50.0, 0.1, -0.4
    m = _vertical(k3, d3)
    chi, dchi = _oscillator(k3, d3, chi0, v0, -M_TOT * m.gravity / k3)
    result = solvers.solve(_run(m, position=(0, 0, chi0), velocity=(0, 0, v0)), (), 5.0, 50.0)
    _check_chi(result, chi, dchi)


def test_dtm_undamped_oscillator():
    """D3 = 0, g = 0: x = x0 cos(wn t) + v0 / wn sin(wn t)."""
    k3, chi0, v0 = 5000.0, 0.05, 0.3
    wn = math.sqrt(k3 / M_TOT)
    result = solvers.solve(_run(_vertical(k3, 0.0, 0.0), position=(0, 0, chi0),
                                velocity=(0, 0, v0)), (), 10.0, 20.0)
    _check_chi(result, lambda t: chi0 * np.cos(wn * t) + v0 / wn * np.sin(wn * t),
               lambda t: -chi0 * wn * np.sin(wn * t) + v0 * np.cos(wn * t))


def test_dtm_fourier_forced_oscillator():
    """F3 = b1 sin(w t) (paper eq. 24): particular + homogeneous solution of the oscillator."""
    k3, d3, b1, w = 2000.0, 50.0, 300.0, 7.0
    m = _vertical(k3, d3, 0.0)
    # Particular solution X sin(w t) + Y cos(w t) of m x'' + d x' + k x = b1 sin(w t).
    det = (k3 - M_TOT * w ** 2) ** 2 + (d3 * w) ** 2
    big_x = b1 * (k3 - M_TOT * w ** 2) / det
    big_y = -b1 * d3 * w / det
    # The homogeneous part makes x(0) = x'(0) = 0.
    hom, dhom = _oscillator(k3, d3, -big_y, -big_x * w, 0.0)
    forcing = loads.FourierForcing('torso_translation', w, a=(0.0,), b=(b1,))
    result = solvers.solve(_run(m), [forcing], 5.0, 50.0)
    _check_chi(result, lambda t: big_x * np.sin(w * t) + big_y * np.cos(w * t) + hom(t),
               lambda t: w * (big_x * np.cos(w * t) - big_y * np.sin(w * t)) + dhom(t))


@pytest.mark.parametrize('alpha', (0.0, 0.5))
def test_energy_conserved_without_damping(alpha):
    """Undamped, unforced, gravity only: DTM energy drift <= 1e-10 (relative) over 10 s."""
    m = ModelParams(torso_axis_angle=alpha, damping=(0.0, 0.0, 0.0),
                    stiffness=(20.0, 5.0, 0.0 if alpha == 0.0 else 500.0))
    run = _run(m, position=(0.3, -0.2, 0.01), velocity=(0.5, -1.0, 0.05))
    result = solvers.solve(run, (), 10.0, 100.0)
    assert result.success and result.fallbacks == 0
    energy = model.energy(result.x, model.kernel_parameters(m))
    drift = np.max(np.abs(energy - energy[0])) / abs(energy[0])
    assert drift <= 1e-10
    # It moves: the test is not passing on a state at rest.
    assert np.ptp(result.x[:, 0]) > 0.3


def _critical_neck_stiffness(m):
    """
    Neck stiffness below which upright is unstable (DESIGN.md section 2).

    Linearised at q = 0, the potential's Hessian is [[K1 - (a + m_H h) g, -m_H h g],
    [-m_H h g, K2 - m_H h g]]; it is positive definite iff K2 > m_H h g and
    K1 > (a + m_H h) g + (m_H h g)^2 / (K2 - m_H h g).
    """
    a = m.neck_mass * m.neck_length / 2 + m.head_mass * m.neck_length
    mhg = m.head_mass * m.head_com_offset * m.gravity
    return (a * m.gravity + mhg) + mhg ** 2 / (m.stiffness[1] - mhg)


def test_gravity_stiffness_with_head_joint_locked():
    """The gravity stiffness at upright is (a + m_H h) g ~ 7.8 N m/rad (DESIGN.md section 2)."""
    m = ModelParams()
    p = model.kernel_parameters(m)
    eps = 1e-6
    # G enters M q'' + c + G = tau: dG1/dxi < 0 is a negative (destabilising) stiffness.
    stiff = (model.gravity_terms(np.array([eps, 0, 0]), p)[0]
             - model.gravity_terms(np.array([-eps, 0, 0]), p)[0]) / (2 * eps)
    assert stiff == pytest.approx(-7.8, abs=0.05)
    assert 9.0 < _critical_neck_stiffness(m) < 11.0


@pytest.mark.parametrize('factor, falls', ((0.8, True), (1.25, False)))
def test_upright_head_falls_below_critical_stiffness(factor, falls):
    """Below the critical neck stiffness the upright head falls; above it, it stays."""
    base = ModelParams()
    k1 = factor * _critical_neck_stiffness(base)
    m = replace(base, stiffness=(k1, base.stiffness[1], base.stiffness[2]))
    result = solvers.solve(_run(m, position=(0.01, 0.0, 0.0)), (), 10.0, 100.0)
    assert result.success
    peak = np.max(np.abs(result.x[:, 0]))
    if falls:
        assert peak > 0.5
    else:
        assert peak < 0.011
        assert abs(result.x[-1, 0]) < 0.005


def test_default_parameters_are_stable():
    """The default stiffness keeps the upright head up (README's parameter table)."""
    m = ModelParams()
    assert m.stiffness[0] > _critical_neck_stiffness(m)


def test_rk4_convergence_order_is_four():
    """Halving the RK4 step divides the error by ~16 with smooth loads."""
    m = ModelParams(stiffness=(20.0, 5.0, 400.0), damping=(0.6, 0.3, 20.0))
    load_list = [loads.FourierForcing(0, 6.0, a0=0.5, a=(1.0,), b=(0.5,)),
                 loads.FourierForcing(2, 4.0, b=(50.0,), a=(0.0,))]
    initial = {'position': (0.2, -0.1, 0.0), 'velocity': (1.0, 0.0, 0.1)}
    ref = solvers.solve(_run(m, tolerance=1e-15, **initial), load_list, 1.0, 1.0)
    errors = []
    for step in (8e-3, 4e-3, 2e-3, 1e-3):
        result = solvers.solve(_run(m, method='rk4', rk4_step=step, **initial), load_list, 1.0,
                               1.0)
        assert result.steps == round(1.0 / step)
        errors.append(np.max(np.abs(result.x[-1] - ref.x[-1])))
    orders = np.log2(np.array(errors[:-1]) / errors[1:])
    assert np.all(np.abs(orders - 4.0) < 0.15), orders


def test_rk4_dense_output_is_hermite_accurate():
    """RK4 samples between steps come from cubic Hermite interpolation, O(h^4) too."""
    m = ModelParams()
    ref = solvers.solve(_run(m, tolerance=1e-15), [loads.Impact()], 0.3, 1000.0)
    rk4 = solvers.solve(_run(m, method='rk4', rk4_step=3e-4), [loads.Impact()], 0.3, 1000.0)
    assert np.max(np.abs(rk4.x - ref.x)) < 1e-6


def test_dtm_dense_output_between_steps():
    """Samples inside a DTM step equal the polynomial of a solve that stops there."""
    run = _run(tolerance=1e-13)
    dense = solvers.solve(run, [loads.Impact()], 0.5, 1000.0)
    assert dense.steps < 100  # far fewer steps than the 500 samples
    sparse = solvers.solve(run, [loads.Impact()], 0.5, times=dense.t[::37])
    np.testing.assert_allclose(sparse.x, dense.x[::37], rtol=0, atol=1e-11)
    np.testing.assert_allclose(sparse.du, dense.du[::37], rtol=0, atol=1e-9)


def test_exp_transform_equals_taylor_series():
    """E_k = (b/k) sum_j j Q_j E_(k-j) (DESIGN.md section 6) is the series of exp(b(q - c))."""
    import mpmath

    from headneck_ros.transforms import _exp_pair
    b, low, high, order = 30.0, -0.56, 0.26, 12
    mpmath.mp.dps = 40

    def q_of(s):
        return 0.3 + 0.8 * mpmath.sin(2 * s) - 0.1 * s ** 2

    # Taylor coefficients by mpmath's high-precision differentiation: an independent path.
    q = np.array([float(c) for c in mpmath.taylor(q_of, 0, order)])
    eh, el = np.zeros(order + 1), np.zeros(order + 1)
    for k in range(order + 1):
        _exp_pair(q, b, low, high, eh, el, k)
    for f, got in ((lambda s: mpmath.exp(b * (q_of(s) - high)), eh),
                   (lambda s: mpmath.exp(b * (low - q_of(s))), el)):
        want = np.array([float(c) for c in mpmath.taylor(f, 0, order)])
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
