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
Compiled HIC of the sweep kernel: headneck_ros.metrics.hic read from few samples.

Read to higher order from the few samples of a run's DTM steps, as
:mod:`headneck_ros.sweep_metrics` explains: HIC integrates |a| by piecewise quadratics (the mean
of the two parabolas through each interval's neighbours, fourth order) and refines the best pair
of samples with the closed forms of :func:`headneck_ros.metrics.hic`. Samples closer than
``sweep_metrics.JUMP_GAP`` are the two sides of a load jump. ``JUMP_GAP`` and ``WINDOW_SLACK``
are defined once, in sweep_metrics; numba freezes them into this file's cache too, so after
changing them delete ``headneck_ros/__pycache__/*.nb[ic]``.
"""

import math

from headneck_ros.sweep_metrics import JUMP_GAP, quadratic_roots, WINDOW_SLACK
from numba import njit
import numpy as np


@njit(cache=True, nogil=True)
def cumulative_integral(t, a, n, out):
    """
    Write F_i = int_t0^ti a dt into out[:n], each interval by piecewise quadratics.

    An interval's integral is the mean of those of the parabolas through it and its left and
    its right neighbour (either alone where the other is missing or across a jump, the
    trapezoid where both are): fourth order on a smooth stretch.
    """
    out[0] = 0.0
    for i in range(n - 1):
        h = t[i + 1] - t[i]
        total = 0.0
        count = 0
        if h > JUMP_GAP:
            if i > 0 and t[i] - t[i - 1] > JUMP_GAP:
                h0, h1 = t[i] - t[i - 1], h
                y0, y1, y2 = a[i - 1], a[i], a[i + 1]
                total += h1 / (6.0 * h0 * (h0 + h1)) * (
                    3.0 * h0 * h0 * (y1 + y2) + 4.0 * h0 * h1 * y1 + 2.0 * h0 * h1 * y2
                    - h1 * h1 * (y0 - y1))
                count += 1
            if i + 2 < n and t[i + 2] - t[i + 1] > JUMP_GAP:
                h0, h1 = h, t[i + 2] - t[i + 1]
                y0, y1, y2 = a[i], a[i + 1], a[i + 2]
                total += h0 / (6.0 * h1 * (h0 + h1)) * (
                    h0 * h0 * (y1 - y2) + 2.0 * h0 * h1 * y0 + 4.0 * h0 * h1 * y1
                    + 3.0 * h1 * h1 * (y0 + y1))
                count += 1
        if count == 0:
            out[i + 1] = out[i] + 0.5 * h * (a[i] + a[i + 1])
        else:
            out[i + 1] = out[i] + total / count


@njit(cache=True, nogil=True)
def _hic_value(d, integral):
    """Return d (I/d)^2.5 (0 where I or d is not positive)."""
    if not (integral > 0.0 and d > 0.0):
        return 0.0
    m = integral / d
    return d * m * m * math.sqrt(m)


@njit(cache=True, nogil=True)
def _f_at(t, a, big_f, n, time, seg):
    """F at ``time`` inside segment seg (a linear there), from the sample's F."""
    x = time - t[seg]
    slope = (a[seg + 1] - a[seg]) / (t[seg + 1] - t[seg])
    return big_f[seg] + a[seg] * x + 0.5 * slope * x * x


@njit(cache=True, nogil=True)
def _refine_pair(t, a, big_f, n, limit, p, q, best):
    """
    Best HIC with t1 in segment p and t2 in segment q (p <= q), ends free (metrics.hic).

    The closed forms of headneck_ros.metrics.acceleration: one end on a sample and the other
    at a(t_end) d = 0.6 I, both inside at a(t1) = a(t2) = 0.6 I / d, and d = W with
    a(t1) = a(t1 + W).
    """
    hp, hq = t[p + 1] - t[p], t[q + 1] - t[q]
    if hp <= JUMP_GAP or hq <= JUMP_GAP:
        return best
    sp, sq = (a[p + 1] - a[p]) / hp, (a[q + 1] - a[q]) / hq
    ap, aq = a[p], a[q]
    for i in (p, p + 1):
        # t1 = t_i, t2 = t_q + x: a(t2) d = 0.6 I.
        d0, i0 = t[q] - t[i], big_f[q] - big_f[i]
        r1, r2 = quadratic_roots(0.7 * sq, 0.4 * aq + sq * d0, aq * d0 - 0.6 * i0)
        for x in (r1, r2):
            d = d0 + x
            if x > 0.0 and x < hq and d > 0.0 and d <= limit:
                best = max(best, _hic_value(d, i0 + aq * x + 0.5 * sq * x * x))
    for j in (q, q + 1):
        # t1 = t_p + x, t2 = t_j: a(t1) d = 0.6 I.
        d1, i1 = t[j] - t[p], big_f[j] - big_f[p]
        r1, r2 = quadratic_roots(-0.7 * sp, -0.4 * ap + sp * d1, ap * d1 - 0.6 * i1)
        for x in (r1, r2):
            d = d1 - x
            if x > 0.0 and x < hp and d > 0.0 and d <= limit:
                best = max(best, _hic_value(d, i1 - ap * x - 0.5 * sp * x * x))
    spq = sp * sq
    if q > p and spq != 0.0:
        dt, df = t[q] - t[p], big_f[q] - big_f[p]
        r1, r2 = quadratic_roots(0.7 * (sp - sq), dt * spq - aq * sp + ap * sq,
                                 0.3 * aq * aq * sp - 0.3 * ap * ap * sq - 0.6 * df * spq)
        for m in (r1, r2):
            x1, x2 = (m - ap) / sp, (m - aq) / sq
            d = dt + x2 - x1
            if x1 > 0.0 and x1 < hp and x2 > 0.0 and x2 < hq and d > 0.0 and d <= limit:
                integral = df + aq * x2 + 0.5 * sq * x2 * x2 - ap * x1 - 0.5 * sp * x1 * x1
                best = max(best, _hic_value(d, integral))
    return best


@njit(cache=True, nogil=True)
def _segment_of(t, n, time, start):
    """Return the segment s (t_s <= time < t_s+1) searching up from ``start``."""
    s = start
    while s < n - 2 and t[s + 1] <= time:
        s += 1
    return s


@njit(cache=True, nogil=True)
def _hic_start(t, a, big_f, n, i, limit, window, reach, best, bi, bj):
    """
    Best (HIC, i, j) of the pairs starting at sample i against (best, bi, bj) (:func:`hic`).

    A pair can beat ``best`` only if I^5 > best^2 d^3 (HIC^2 = I^5 / d^3): tested by
    products, with a margin far above their rounding, before the value itself. ``reach``
    bounds I over the window: once reach^5 <= best^2 d^3, no later end (a longer d) can beat
    it, the window of exactly W included.
    """
    ti, fi = t[i], big_f[i]
    beat = best * best * (1.0 - 1e-9)
    reach5 = reach * reach * reach * reach * reach
    j = i + 1
    while j < n and t[j] - ti <= limit:
        d, integral = t[j] - ti, big_f[j] - fi
        d3 = d * d * d
        if reach5 <= beat * d3:
            return best, bi, bj
        if integral > 0.0 and d > 0.0:
            i2 = integral * integral
            if i2 * i2 * integral > beat * d3:
                v = _hic_value(d, integral)
                if v > best:
                    best, bi, bj = v, i, j
                    beat = best * best * (1.0 - 1e-9)
        j += 1
    if j < n:
        # The window of exactly W from t_i, ending inside segment j - 1.
        end = ti + window
        if end < t[n - 1]:
            s = _segment_of(t, n, end, max(j - 1, i))
            v = _hic_value(window, _f_at(t, a, big_f, n, end, s) - fi)
            if v > best:
                best, bi, bj = v, i, s
    return best, bi, bj


@njit(cache=True, nogil=True)
def hic(t, a, big_f, n, window, floor=0.0):
    """
    HIC of |a| (g) on t[:n] with window <= ``window``: pairs of samples, then refinement.

    ``big_f`` is :func:`cumulative_integral` of a. The pairs of a start sample i are visited
    only if its bound reaches the best so far, the start of the largest bound first; windows
    of exactly W (t2 = t1 + W) are included. With A the largest a and I_W the largest F - F_i
    over the window (sliding maxima), a pair has I <= I_W and I/d <= A: HIC = I (I/d)^1.5 <=
    I_W A^1.5 bounds a start, and I_W^2.5 / d^1.5 the ends after d (:func:`_hic_start`).
    The best pair is refined with its ends free in the neighbouring segments
    (:func:`_refine_pair`). ``floor`` is a value known to be reached (HIC15 for HIC36: its
    windows are among HIC36's).
    """
    if n < 2:
        return floor
    limit = window * (1.0 + WINDOW_SLACK)
    bound = np.empty(n)
    reach = np.empty(n)
    # Sliding maxima of a and F over samples i .. J(i), J(i) the first sample past t_i + W
    # (bounds over the window: the interpolation is linear), by two monotone deques.
    dq = np.empty(n, dtype=np.int64)
    df = np.empty(n, dtype=np.int64)
    head = tail = f_head = f_tail = 0
    j = -1
    for i in range(n):
        while j < n - 1 and (j < i or t[j] - t[i] <= limit):
            j += 1
            while tail > head and a[dq[tail - 1]] <= a[j]:
                tail -= 1
            dq[tail] = j
            tail += 1
            while f_tail > f_head and big_f[df[f_tail - 1]] <= big_f[j]:
                f_tail -= 1
            df[f_tail] = j
            f_tail += 1
        while dq[head] < i:
            head += 1
        while df[f_head] < i:
            f_head += 1
        m = a[dq[head]]
        reach[i] = max(big_f[df[f_head]] - big_f[i], 0.0)
        bound[i] = reach[i] * m * math.sqrt(m)
    # The start of the largest bound first (it sets a high best at once), then every other
    # start whose bound reaches the best so far, in sample order: no sort.
    top = 0
    for i in range(1, n):
        if bound[i] > bound[top]:
            top = i
    best, bi, bj = floor, -1, -1
    for r in range(-1, n):
        i = top if r < 0 else r
        if (r >= 0 and i == top) or bound[i] < best * (1.0 - 1e-9) or bound[i] == 0.0:
            continue
        best, bi, bj = _hic_start(t, a, big_f, n, i, limit, window, reach[i], best, bi, bj)
    if bi < 0:
        return best
    for p in range(max(bi - 2, 0), min(bi + 2, n - 1)):
        for q in range(max(bj - 2, p), min(bj + 2, n - 1)):
            best = _refine_pair(t, a, big_f, n, limit, p, q, best)
    return best
