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
Tests of the head-injury metrics against closed forms and hand computations.

HIC of a half-sine pulse: for ``a(t) = A sin(pi t / T)`` on [0, T] the optimal window of
duration d is centred on the peak (the pulse is symmetric and unimodal), its integral is
``(2 A T / pi) sin(pi d / (2 T))``, so ``HIC(d) = d^-1.5 (2 A T / pi)^2.5 sin(x)^2.5`` with
``x = pi d / (2 T)``; dHIC/dd = 0 gives ``tan x = 5 x / 3`` (x* = 1.0528...), and when the
optimal d* = 2 T x* / pi exceeds the window W the maximum sits at d = W. The reference below does
not assume the symmetry: scipy maximises the analytic integral over (t1, d) at tight tolerance,
and the closed form is checked against it too.
"""

from headneck_ros import metrics
import numpy as np
import pytest
from scipy import optimize


def _half_sine_integral(t1, t2, amplitude, duration):
    """Return the analytic integral of A sin(pi t / T) on [0, T], zero outside, over [t1, t2]."""
    lo, hi = np.clip([t1, t2], 0.0, duration)
    return amplitude * duration / np.pi * (np.cos(np.pi * lo / duration)
                                           - np.cos(np.pi * hi / duration))


def _reference_hic(amplitude, duration, window):
    """Maximise the analytic HIC over (t1, d), d <= min(W, T), with scipy (no symmetry used)."""
    dmax = min(window, duration)

    def negative_hic(x):
        t1, d = x
        return -d * (_half_sine_integral(t1, t1 + d, amplitude, duration) / d) ** 2.5

    best = None
    for start in ((0.1 * duration, 0.5 * dmax), (0.3 * duration, 0.9 * dmax)):
        res = optimize.minimize(negative_hic, start, method='L-BFGS-B',
                                bounds=[(0.0, duration), (1e-6 * duration, dmax)],
                                options={'ftol': 1e-15, 'gtol': 1e-12, 'maxiter': 10000})
        if best is None or res.fun < best.fun:
            best = res
    return -best.fun, best.x


def _closed_form_hic(amplitude, duration, window):
    """Return the closed-form HIC of the half-sine (see the module docstring)."""
    x_star = optimize.brentq(lambda x: np.tan(x) - 5.0 * x / 3.0, 0.5, 1.5, xtol=1e-15)
    d = min(2.0 * duration * x_star / np.pi, window)
    x = np.pi * d / (2.0 * duration)
    return d ** -1.5 * (2.0 * amplitude * duration / np.pi) ** 2.5 * np.sin(x) ** 2.5, d


def _sampled_half_sine(amplitude, duration, rate):
    """Return the half-sine sampled at rate Hz with 5 ms of zeros either side."""
    steps = int(round(duration * rate))
    margin = int(round(0.005 * rate))
    t = np.arange(-margin, steps + margin + 1) / rate
    a = np.where((t >= 0.0) & (t <= duration), amplitude * np.sin(np.pi * t / duration), 0.0)
    return t, np.maximum(a, 0.0)


@pytest.mark.parametrize('amplitude, duration', [(80.0, 0.010), (60.0, 0.030), (120.0, 0.006)])
@pytest.mark.parametrize('window', [metrics.HIC15_WINDOW, metrics.HIC36_WINDOW])
def test_hic_closed_form_matches_scipy_reference(amplitude, duration, window):
    reference, (t1, d) = _reference_hic(amplitude, duration, window)
    closed, d_closed = _closed_form_hic(amplitude, duration, window)
    assert closed == pytest.approx(reference, rel=1e-9)
    assert d == pytest.approx(d_closed, rel=1e-5)
    assert t1 + d / 2 == pytest.approx(duration / 2, rel=1e-5)  # centred on the peak


# Sampling error of the exact search: window end points on the sample grid and the trapezoid
# rule are both second order in dt (the optimum is flat), so the relative error is about
# (dt / T)^2: measured 6.0e-4 at 10 kHz and 5.8e-6 at 100 kHz for the 6 ms pulse (the worst
# here); the tolerances are 1e-3 and 1e-5.
@pytest.mark.parametrize('rate, rel', [(10_000.0, 1e-3), (100_000.0, 1e-5)])
@pytest.mark.parametrize('amplitude, duration', [(80.0, 0.010), (60.0, 0.030), (120.0, 0.006)])
@pytest.mark.parametrize('window', [metrics.HIC15_WINDOW, metrics.HIC36_WINDOW])
def test_hic_of_sampled_half_sine(rate, rel, amplitude, duration, window):
    closed, d = _closed_form_hic(amplitude, duration, window)
    t, a = _sampled_half_sine(amplitude, duration, rate)
    result = metrics.hic(t, a, window)
    assert result.value == pytest.approx(closed, rel=rel)
    assert result.t2 - result.t1 <= window * (1 + 1e-9)
    assert result.t2 - result.t1 == pytest.approx(d, abs=2.0 / rate)
    # The trapezoid under-estimates the integral of the concave pulse: never above the truth.
    assert result.value <= closed * (1 + 1e-12)


@pytest.mark.parametrize('amplitude, duration', [(80.0, 0.010), (120.0, 0.006)])
def test_hic_sampling_error_is_second_order(amplitude, duration):
    closed, _ = _closed_form_hic(amplitude, duration, metrics.HIC15_WINDOW)
    errors = []
    for rate in (10_000.0, 100_000.0):
        t, a = _sampled_half_sine(amplitude, duration, rate)
        errors.append(closed - metrics.hic(t, a, metrics.HIC15_WINDOW).value)
    assert 50.0 < errors[0] / errors[1] < 200.0  # 10x the rate, ~100x smaller error


def test_hic_of_constant_pulse_is_a_to_the_2_5_times_w():
    # a = A on a pulse longer than W: every W-window inside gives W A^2.5, shorter ones less.
    amplitude, rate = 50.0, 10_000.0
    t = np.arange(0, 1001) / rate          # 100 ms
    a = np.full_like(t, amplitude)
    for window in (metrics.HIC15_WINDOW, metrics.HIC36_WINDOW):
        result = metrics.hic(t, a, window)
        assert result.value == pytest.approx(amplitude ** 2.5 * window, rel=1e-12)
        assert result.t2 - result.t1 == pytest.approx(window, rel=1e-9)


def test_hic_constant_pulse_shorter_than_window():
    # A pulse of duration D < W alone: HIC = A^2.5 D (the zero tails only lower the mean).
    amplitude, rate, width = 40.0, 10_000.0, 0.008
    t = np.arange(-100, 181) / rate
    a = np.where((t >= 0.0) & (t <= width + 1e-12), amplitude, 0.0)
    result = metrics.hic(t, a, metrics.HIC15_WINDOW)
    # Taking in a ramp sample of the interpolation lowers the value ((1 + e/2)^2.5 / (1 + e)^1.5
    # < 1 for e = dt / D), so the optimum is exactly the pulse.
    assert result.value == pytest.approx(amplitude ** 2.5 * width, rel=1e-12)
    assert (result.t1, result.t2) == pytest.approx((0.0, width), abs=1e-12)


def test_hic_non_uniform_sampling_and_degenerate_input():
    t = np.array([0.0, 0.001, 0.003, 0.004, 0.010])
    a = np.array([0.0, 10.0, 10.0, 10.0, 0.0])
    # Hand computation: window [0.001, 0.004] has mean 10 g over 3 ms -> 0.003 * 10^2.5.
    # Wider windows take in the ramps; check the exact search did not miss a better pair.
    best = 0.0
    integral = np.concatenate(([0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(t))))
    for i in range(5):
        for j in range(i + 1, 5):
            d = t[j] - t[i]
            if d <= 0.015:
                best = max(best, d * ((integral[j] - integral[i]) / d) ** 2.5)
    assert best >= 0.003 * 10 ** 2.5
    assert metrics.hic(t, a, 0.015).value == pytest.approx(best, rel=1e-14)
    assert metrics.hic([0.0], [5.0]).value == 0.0
    assert metrics.hic([0.0, 1.0], [0.0, 0.0]).value == 0.0
    with pytest.raises(ValueError):
        metrics.hic([0.0, 0.0], [1.0, 1.0])


def test_bric_hand_computation():
    # Peak |w_y| = 28.225 rad/s (the negative sample) -> BrIC = 28.225 / 56.45 = 0.5 exactly.
    omega_y = np.array([0.0, 10.0, -28.225, 5.0, np.nan])
    assert metrics.bric(omega_y) == pytest.approx(0.5, rel=1e-15)
    # With the other axes zero, the general formula of Takhounts 2013 reduces to the same.
    general = np.sqrt((0.0 / 66.25) ** 2 + (28.225 / 56.45) ** 2 + (0.0 / 42.87) ** 2)
    assert metrics.bric(omega_y) == pytest.approx(general, rel=1e-15)


def test_peak_abs_and_resultant():
    assert metrics.peak_abs([1.0, -3.0, 2.0]) == 3.0
    assert np.isnan(metrics.peak_abs([np.nan]))
    assert metrics.peak_abs([1.0, np.nan, -np.inf]) == np.inf
    np.testing.assert_allclose(metrics.resultant([[3.0, 4.0], [0.0, 0.0]]), [5.0, 0.0])
