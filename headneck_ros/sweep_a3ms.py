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
Compiled a3ms of the sweep kernel: headneck_ros.metrics.a3ms read from few samples.

a3ms measures {|a| >= A} with the level crossings read by parabolas through the samples of a
run's DTM steps (:mod:`headneck_ros.sweep_metrics` explains the reading). ``WINDOW_SLACK``
comes from sweep_metrics: after changing it delete ``headneck_ros/__pycache__/*.nb[ic]``
(numba freezes it into this file's cache).
"""

import math

from headneck_ros.sweep_metrics import parabola, quadratic_roots, WINDOW_SLACK
from numba import njit
import numpy as np


@njit(cache=True, nogil=True)
def _measure_above(t, a, n, level):
    """Return the measure of {t: a(t) >= level} of the piecewise-linear a (exact)."""
    total = 0.0
    for i in range(n - 1):
        lo, hi = min(a[i], a[i + 1]), max(a[i], a[i + 1])
        h = t[i + 1] - t[i]
        if level <= lo:
            total += h
        elif level < hi:
            total += h * (hi - level) / (hi - lo)
    return total


@njit(cache=True, nogil=True)
def _parabola_crossing(t, a, n, first, i, level):
    """
    Return (x, |c|) of the parabola through samples first..first+2, c its curvature.

    x is where it reaches ``level`` in [t_i, t_i+1]; (NaN, NaN) where it does not there or it
    spans a jump (:func:`headneck_ros.sweep_metrics.parabola`).
    """
    d0, curv = parabola(t, a, n, first)
    if math.isnan(curv):
        return math.nan, math.nan
    # y = y0 + d0 (x - t0) + curv (x - t0) (x - t1) = level; in powers of s = x - t_i:
    # c2 s^2 + c1 s + c0.
    ti = t[i]
    u0, u1 = ti - t[first], ti - t[first + 1]
    c1 = d0 + curv * (u0 + u1)
    c0 = a[first] + d0 * u0 + curv * u0 * u1 - level
    if curv != 0.0:
        r1, r2 = quadratic_roots(curv, c1, c0)
    else:
        r1, r2 = math.nan, (-c0 / c1 if c1 != 0.0 else math.nan)
    h = t[i + 1] - ti
    for r in (r1, r2):
        if r >= 0.0 and r <= h:
            return ti + r, abs(curv)
    return math.nan, math.nan


@njit(cache=True, nogil=True)
def _crossing(t, a, n, i, level):
    """
    Return where a reaches ``level`` in [t_i, t_i+1], by the parabolas through its neighbours.

    The mean of the crossings of the parabolas through (i-1, i, i+1) and (i, i+1, i+2) that
    fall in the interval (not across a jump); the linear one where neither does. Where one
    parabola bends more than twice as much as the other, the other's alone: a = |(a_x, a_z)|
    has a corner where the vector passes near zero, and a parabola through it misplaces a
    crossing beside it (by microseconds at the foot of a 3 ms pulse: a3ms a percent off).
    """
    left, bend_left = _parabola_crossing(t, a, n, i - 1, i, level)
    right, bend_right = _parabola_crossing(t, a, n, i, i, level)
    if math.isnan(left) and math.isnan(right):
        return t[i] + (t[i + 1] - t[i]) * (level - a[i]) / (a[i + 1] - a[i])
    if math.isnan(left) or bend_left > 2.0 * bend_right:
        return right
    if math.isnan(right) or bend_right > 2.0 * bend_left:
        return left
    return 0.5 * (left + right)


@njit(cache=True, nogil=True)
def _measure_above_smooth(t, a, n, level, segments, count):
    """
    Return the measure of {a >= level}, the crossings located by :func:`_crossing`.

    Over the segments ``segments[:count]`` (in order): those that reach the level.
    """
    total = 0.0
    for r in range(count):
        i = segments[r]
        lo, hi = min(a[i], a[i + 1]), max(a[i], a[i + 1])
        h = t[i + 1] - t[i]
        if level <= lo:
            total += h
        elif level < hi:
            x = _crossing(t, a, n, i, level)
            total += (t[i + 1] - x) if a[i + 1] > a[i] else (x - t[i])
    return total


@njit(cache=True, nogil=True)
def a3ms(t, a, n, duration):
    """
    Return the largest level A with |{t : a(t) >= A}| >= duration.

    As :func:`headneck_ros.metrics.a3ms` (FMVSS 208 S6.3, cumulative): bisection on A for the
    piecewise-linear a, then secant steps with the crossings read by parabolas
    (:func:`_measure_above_smooth`). NaN when the record is shorter than ``duration``.
    """
    if n < 2 or t[n - 1] - t[0] < duration * (1.0 - WINDOW_SLACK):
        return math.nan
    target = duration * (1.0 - WINDOW_SLACK)
    lo, hi = 0.0, 0.0
    for i in range(n):
        hi = max(hi, a[i])
    if _measure_above(t, a, n, hi) >= target:
        return hi
    top = hi
    # The segments that reach lo; those below a raised lo are dropped.
    active = np.arange(n - 1)
    n_active = n - 1
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        total = 0.0
        for r in range(n_active):
            i = active[r]
            s_lo, s_hi = min(a[i], a[i + 1]), max(a[i], a[i + 1])
            if mid <= s_lo:
                total += t[i + 1] - t[i]
            elif mid < s_hi:
                total += (t[i + 1] - t[i]) * (s_hi - mid) / (s_hi - s_lo)
        if total >= target:
            lo = mid
            keep = 0
            for r in range(n_active):
                i = active[r]
                if max(a[i], a[i + 1]) > lo:
                    active[keep] = i
                    keep += 1
            n_active = keep
        else:
            hi = mid
        if hi - lo <= 1e-13 * hi:
            break
    # Secant on the smooth measure, from the linear answer, over the segments reaching half of
    # it (the others add nothing at the levels tried: a step below half of it ends the search).
    floor = 0.5 * lo
    count = 0
    for i in range(n - 1):
        if max(a[i], a[i + 1]) > floor:
            active[count] = i
            count += 1
    x0, x1 = lo, lo * (1.0 - 1e-3)
    f0 = _measure_above_smooth(t, a, n, x0, active, count) - target
    f1 = _measure_above_smooth(t, a, n, x1, active, count) - target
    for _ in range(4):
        if f1 == f0:
            break
        x2 = x1 - f1 * (x1 - x0) / (f1 - f0)
        if not (x2 > floor and x2 < top):
            break
        x0, f0 = x1, f1
        x1, f1 = x2, _measure_above_smooth(t, a, n, x2, active, count) - target
        if abs(x1 - x0) <= 1e-12 * x1:
            break
    return x1 if abs(f1) < abs(f0) or f1 == f0 else x0
