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
Tests of the loads: pulse shapes, forcing, their exact transforms, and their validation.

The pulse formulas: half-sine F sin(pi s / T), haversine F (1 - cos(2 pi s / T)) / 2, triangle
rising linearly to F at T/2, rectangle F on [0, T); their impulses are 2 F T / pi, F T / 2,
F T / 2 and F T. The kernels read each piece's Taylor coefficients (DESIGN.md section 4): the
polynomial they give must equal the load itself near the expansion point.
"""

import math

from headneck_ros import load_transforms, loads
from headneck_ros.errors import LoadError
import numpy as np
import pytest
from scipy import integrate


def channel_values(compiled, channel, t):
    """Evaluate input ``channel`` of CompiledLoads at the times ``t`` (n,): sum of its pieces."""
    out = np.zeros(np.shape(t))
    for row in compiled.pieces:
        if int(row[0]) == channel:
            out += loads.piece_values(row[1:], t)
    return out


def _analytic(shape, s, f, dur):
    inside = (s >= 0) & (s < dur)
    if shape == 'half_sine':
        value = f * np.sin(np.pi * s / dur)
    elif shape == 'haversine':
        value = f * (1 - np.cos(2 * np.pi * s / dur)) / 2
    elif shape == 'triangle':
        value = f * (1 - np.abs(2 * s / dur - 1))
    else:
        value = f * np.ones_like(s)
    return np.where(inside, value, 0.0)


IMPULSE = {'half_sine': 2 / math.pi, 'haversine': 0.5, 'triangle': 0.5, 'rectangle': 1.0}


@pytest.mark.parametrize('shape', loads.SHAPES)
def test_pulse_shapes(shape):
    """Each pulse equals its formula; its impulse is the closed form above."""
    impact = loads.Impact(force=(300.0, -100.0), moment=5.0, start=0.02, duration=0.01,
                          shape=shape)
    compiled = loads.compile_loads([impact], 0.06)
    t = np.linspace(0.0, 0.05, 2001)
    for component, peak in enumerate((300.0, -100.0, 5.0)):
        values = channel_values(compiled, loads.FIRST_POINT + component, t)
        np.testing.assert_allclose(values, _analytic(shape, t - 0.02, peak, 0.01), rtol=0,
                                   atol=1e-10 * abs(peak))
        impulse = sum(integrate.quad(lambda x: channel_values(
            compiled, loads.FIRST_POINT + component, np.array([x]))[0], a, b, epsabs=1e-13)[0]
            for a, b in zip(compiled.breaks[:-1], compiled.breaks[1:]))
        assert impulse == pytest.approx(IMPULSE[shape] * peak * 0.01, rel=1e-10)
    assert compiled.breaks[0] == 0.02 and compiled.breaks[-1] == pytest.approx(0.03)


def test_fourier_forcing_is_eq_24():
    """F(t) = a0/2 + sum a_j cos(j w s) + b_j sin(j w s) on [start, end) (paper eq. 24)."""
    forcing = loads.FourierForcing('head_flexion', 3.0, a0=1.0, a=(0.5, -0.2), b=(0.3, 0.1),
                                   start=0.5, end=4.0)
    compiled = loads.compile_loads([forcing], 0.06)
    t = np.linspace(0, 5, 501)
    s = t - 0.5
    expect = 0.5 + 0.5 * np.cos(3 * s) - 0.2 * np.cos(6 * s) + 0.3 * np.sin(3 * s) \
        + 0.1 * np.sin(6 * s)
    expect = np.where((t >= 0.5) & (t < 4.0), expect, 0.0)
    np.testing.assert_allclose(channel_values(compiled, 1, t), expect, atol=1e-14)
    assert np.all(channel_values(compiled, 0, t) == 0.0)


def test_sampled_series_interpolate_linearly():
    """Sampled wrench and effort are piecewise linear and zero outside their samples."""
    times = (0.0, 0.1, 0.3)
    values = ((0.0, 1.0, 2.0), (10.0, -1.0, 0.0), (0.0, 0.0, 4.0))
    wrench = loads.SampledWrench(times, values, point=(0.1, 0.0), frame='head')
    effort = loads.SampledEffort(times, values)
    compiled = loads.compile_loads([wrench, effort], 0.06)
    t = np.array([0.05, 0.2, 0.299, 0.35])
    for c in range(3):
        expect = np.interp(t, times, np.array(values)[:, c], right=0.0)
        np.testing.assert_allclose(channel_values(compiled, c, t), expect, atol=1e-14)
        np.testing.assert_allclose(channel_values(compiled, loads.FIRST_POINT + c, t),
                                   expect, atol=1e-14)
    np.testing.assert_array_equal(compiled.points, [[0.1, 0.0, 1.0]])


def test_same_point_loads_share_channels():
    """Loads at the same point and frame share a point; others get their own."""
    compiled = loads.compile_loads([loads.Impact(), loads.Impact(start=0.2),
                                    loads.Impact(point=(0.1, 0.02)),
                                    loads.Impact(frame='head')], 0.06)
    assert compiled.points.shape == (3, 3)
    assert compiled.n_channels == loads.FIRST_POINT + 9


@pytest.mark.parametrize('load', [
    loads.Impact(shape='half_sine', start=0.0, duration=0.02),
    loads.Impact(shape='haversine', start=0.0, duration=0.02),
    loads.Impact(shape='triangle', start=0.0, duration=0.02),
    loads.FourierForcing(0, 40.0, a0=1.0, a=(0.5, 0.2), b=(0.3, -0.1)),
    loads.SampledEffort((0.0, 0.02), ((0.0, 1.0, 2.0), (3.0, 4.0, 5.0))),
])
def test_transforms_are_exact(load):
    """The kernel's transforms F_k of a piece give its Taylor polynomial (DESIGN.md section 4)."""
    compiled = loads.compile_loads([load], 0.06)
    order = 25
    out = np.zeros((compiled.n_channels, order + 1))
    t0 = 0.004
    load_transforms.inputs(compiled.pieces, t0, False, order, out)
    s = np.linspace(0.0, 0.004, 9)
    for channel in range(compiled.n_channels):
        series = np.polyval(out[channel, ::-1], s)
        np.testing.assert_allclose(series, channel_values(compiled, channel, t0 + s),
                                   rtol=0, atol=1e-12)


def test_left_limit_at_piece_end():
    """At a piece boundary the 'left' transform is the limit from the left (RK4 end stage)."""
    compiled = loads.compile_loads([loads.Impact(shape='rectangle', force=(7.0, 0.0))], 0.06)
    out = np.zeros((compiled.n_channels, 2))
    end = compiled.breaks[-1]  # 0.05 + 0.01 in floating point
    load_transforms.inputs(compiled.pieces, end, True, 1, out)
    assert out[loads.FIRST_POINT, 0] == 7.0
    load_transforms.inputs(compiled.pieces, end, False, 1, out)
    assert out[loads.FIRST_POINT, 0] == 0.0


BAD_LOADS = [
    (lambda: loads.Impact(shape='square'), "impact shape 'square' is unknown"),
    (lambda: loads.Impact(force=(math.nan, 0.0)), 'impact.force=nan'),
    (lambda: loads.Impact(force=(1.0, 2.0, 3.0)), 'must have 2 components'),
    (lambda: loads.Impact(moment=math.inf), 'impact.moment=inf'),
    (lambda: loads.Impact(duration=0.0), 'duration=0.0 must be'),
    (lambda: loads.Impact(start=-1.0), 'start=-1.0'),
    (lambda: loads.Impact(frame='torso'), "impact frame 'torso' is unknown"),
    (lambda: loads.Impact(point=(0.1,)), r'impact.point=\(0.1,\)'),
    (lambda: loads.Impact(point=(0.1, math.nan)), 'impact.point=nan'),
    (lambda: loads.SampledWrench((0.0, 0.1), ((1, 2, 3),)), 'shapes'),
    (lambda: loads.SampledWrench((0.1, 0.0), ((1, 2, 3), (1, 2, 3))), 'strictly increasing'),
    (lambda: loads.SampledWrench((0.0, 0.1), ((1, 2, 3), (1, 2, 3)), frame='x'),
     "wrench frame 'x'"),
    (lambda: loads.SampledEffort((0.0, 0.1), ((1, 2, math.nan), (1, 2, 3))), 'NaN or inf'),
    (lambda: loads.SampledEffort((0.0,), ((1, 2, 3),)), 'at least 2'),
    (lambda: loads.ConstantForcing(values=(1.0, 2.0)), 'must have 3 components'),
    (lambda: loads.ConstantForcing(start=1.0, end=0.5), 'end=0.5 must be after start=1.0'),
    (lambda: loads.FourierForcing('neck', 1.0), "forcing coordinate 'neck' is unknown"),
    (lambda: loads.FourierForcing(3, 1.0), 'coordinate 3 must be 0, 1 or 2'),
    (lambda: loads.FourierForcing(0, 1.0, a=(1.0,), b=()), 'differ in length'),
    (lambda: loads.FourierForcing(0, -1.0, a=(1.0,), b=(0.0,)), 'omega=-1.0 must be > 0'),
    (lambda: loads.Activation(1.5), r'activation 1.5 must be in \[0, 1\]'),
    (lambda: loads.Activation(math.nan), 'activation=nan'),
]


@pytest.mark.parametrize('make, match', BAD_LOADS)
def test_bad_loads_raise_load_error(make, match):
    """A malformed load raises a one-line LoadError naming the value and what is accepted."""
    with pytest.raises(LoadError, match=match) as info:
        make()
    assert '\n' not in str(info.value)


def test_pulse_pieces_rejects_unknown_shape():
    """The helper used by nodes rejects unknown shapes the same way."""
    with pytest.raises(LoadError, match='expected one of half_sine, haversine'):
        loads.pulse_pieces('spike', 0.0, 0.01, 1.0)
