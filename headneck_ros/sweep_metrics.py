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
Compiled injury metrics of the sweep kernel, on the few samples of a run's DTM steps.

The definitions are those of :mod:`headneck_ros.metrics` and :mod:`headneck_ros.run_metrics`
(the reference, evaluated there on a dense grid that makes them exact). The sweep kernel
(:mod:`headneck_ros.sweep_kernel`) samples each DTM step at a few instants only, so the
piecewise-linear reading of the reference would be a few 1e-3 off; these functions read the
same samples to higher order instead:

- a signed peak is the larger in magnitude of the largest and the smallest sample, each
  refined by the parabola through it and its neighbours;
- HIC (:mod:`headneck_ros.sweep_hic`) integrates |a| by piecewise quadratics (the mean of the
  two parabolas through each interval's neighbours, fourth order) and refines the best pair of
  samples with the closed forms of :func:`headneck_ros.metrics.hic` (an end inside a
  neighbouring interval);
- a3ms (:mod:`headneck_ros.sweep_a3ms`) measures {|a| >= A} with the level crossings read by
  parabolas (bisection on the level for the piecewise-linear |a|, then secant steps);
- DAMAGE solves the oscillator of :func:`headneck_ros.metrics.damage` exactly for a
  piecewise-quadratic input through the samples, its peak refined where d' changes sign;
- Nij is the peak of N(t) = F_z/F_zc + M_y/M_yc with the intercepts of the signs at t
  (continuous, zero terms at the crossings), which is the largest of NTE, NTF, NCE and NCF.

Two samples less than ``JUMP_GAP`` apart are the two sides of a load jump: no parabola and no
interval neighbour reaches across them (:func:`parabola`; sweep_hic reads it from here). No
constant of headneck_ros.metrics is read as a global (numba would freeze it into this file's
cache): the kernel passes them in ``consts`` (:data:`CONSTS`).
"""

import math

from headneck_ros import metrics
from numba import njit
import numpy as np

JUMP_GAP = 1e-8
"""s: samples closer than this are the left and right limits of a load jump."""

WINDOW_SLACK = 1e-9
"""As headneck_ros.metrics.acceleration: a window (or duration) of exactly W counts."""

(C_G0, C_BRIC, C_NIJ_T, C_NIJ_C, C_NIJ_F, C_NIJ_E, C_DAMAGE_K, C_DAMAGE_A1, C_DAMAGE_BETA,
 C_HIC15, C_HIC36, C_A3MS) = range(12)

CONSTS = np.array([metrics.G0, metrics.BRIC_CRITICAL_WY, metrics.NIJ_TENSION,
                   metrics.NIJ_COMPRESSION, metrics.NIJ_FLEXION, metrics.NIJ_EXTENSION,
                   metrics.DAMAGE_KYY, metrics.DAMAGE_A1, metrics.DAMAGE_BETA,
                   metrics.HIC15_WINDOW, metrics.HIC36_WINDOW, metrics.A3MS_DURATION])
"""The metric constants, indexed by the C_* numbers, from headneck_ros.metrics."""

_NEWTON = 40  # iterations at most locating a DAMAGE extremum (about 5 are used)


@njit(cache=True, nogil=True)
def quadratic_roots(qa, qb, qc):
    """Both real roots of qa x^2 + qb x + qc (NaN where none), the stable form of metrics."""
    disc = qb * qb - 4.0 * qa * qc
    if not disc >= 0.0:
        return math.nan, math.nan
    q = -0.5 * (qb + (1.0 if qb >= 0.0 else -1.0) * math.sqrt(disc))
    r1 = q / qa if qa != 0.0 else math.nan
    r2 = qc / q if q != 0.0 else math.nan
    return r1, r2


@njit(cache=True, nogil=True)
def parabola(t, y, n, first):
    """
    Return (d0, c) of the parabola through samples first..first+2 of y[:n].

    d0 is the slope of its first interval, c its leading coefficient: y = y0 + d0 (x - t0)
    + c (x - t0) (x - t1). (NaN, NaN) where there is no such parabola or it spans a jump.
    """
    if first < 0 or first + 2 >= n:
        return math.nan, math.nan
    h0, h1 = t[first + 1] - t[first], t[first + 2] - t[first + 1]
    if h0 <= JUMP_GAP or h1 <= JUMP_GAP:
        return math.nan, math.nan
    d0 = (y[first + 1] - y[first]) / h0
    return d0, ((y[first + 2] - y[first + 1]) / h1 - d0) / (h0 + h1)


@njit(cache=True, nogil=True)
def _vertex(t, y, n, j):
    """Return the parabola's vertex value through samples j-1..j+1 if between them, else y[j]."""
    d0, curv = parabola(t, y, n, j - 1)
    if not curv != 0.0:  # none (NaN) or a line
        return y[j]
    h0, h1 = t[j] - t[j - 1], t[j + 1] - t[j]
    # y = y_j + b (t - t_j) + curv (t - t_j)^2, b the slope at t_j.
    b = d0 + curv * h0
    s = -b / (2.0 * curv)
    if s < -h0 or s > h1:
        return y[j]
    return y[j] + b * s + curv * s * s


@njit(cache=True, nogil=True)
def _refined(t, y, n, j):
    """Return y[j], or the vertex of the parabola through it and its neighbours if further out."""
    best = y[j]
    v = _vertex(t, y, n, j)
    if abs(v) > abs(best) and v * best > 0.0:
        best = v
    return best


@njit(cache=True, nogil=True)
def signed_peak(t, y, n):
    """
    Return the value of largest magnitude of y[:n] with its sign, refined between samples.

    The largest and the smallest sample are each refined by the parabola through them and
    their neighbours (when not across a jump; its vertex when it lies between the neighbours
    and is further from zero); the one of larger magnitude is the peak. Both, as a maximum and
    a minimum of nearly equal magnitude are told apart only by the refinement. NaN for n = 0.
    """
    if n == 0:
        return math.nan
    hi = lo = 0
    top = bottom = y[0]
    for i in range(1, n):
        v = y[i]
        if v > top:
            top, hi = v, i
        elif v < bottom:
            bottom, lo = v, i
    top, bottom = _refined(t, y, n, hi), _refined(t, y, n, lo)
    return top if abs(top) >= abs(bottom) else bottom


@njit(cache=True, nogil=True)
def _transition(k, c, tau):
    """Entries (p11, p12, p21, p22) of e^(A tau), A = [[0, 1], [-k, -c]] (metrics.brain)."""
    q = 0.25 * c * c - k
    if q < 0.0:
        w = math.sqrt(-q)
        cc, ss = math.cos(w * tau), math.sin(w * tau) / w
    elif q > 0.0:
        w = math.sqrt(q)
        cc, ss = math.cosh(w * tau), math.sinh(w * tau) / w
    else:
        cc, ss = 1.0, tau
    e = math.exp(-0.5 * c * tau)
    return e * (cc + 0.5 * c * ss), e * ss, -k * e * ss, e * (cc - 0.5 * c * ss)


@njit(cache=True, nogil=True)
def _osc_state(k, c, d0, v0, u0, u1, u2, tau):
    """
    (d, d') at tau into a step from (d0, v0) with the input u0 + u1 tau + u2 tau^2 (exact).

    The particular solution A + B tau + C tau^2 (C = u2/k, B = (u1 - 2 c C)/k,
    A = (u0 - c B - 2 C)/k) plus e^(A tau) times the initial difference.
    """
    cc = u2 / k
    bb = (u1 - 2.0 * c * cc) / k
    aa = (u0 - c * bb - 2.0 * cc) / k
    p11, p12, p21, p22 = _transition(k, c, tau)
    hd, hv = d0 - aa, v0 - bb
    return (p11 * hd + p12 * hv + aa + tau * (bb + tau * cc),
            p21 * hd + p22 * hv + bb + 2.0 * cc * tau)


@njit(cache=True, nogil=True)
def damage(t, alpha, n, k, a1, beta):
    """
    DAMAGE of alpha on t[:n]: beta max|d| of d'' + a1 k d' + k d = alpha (metrics.damage).

    From rest at t[0], solved exactly for a piecewise-quadratic alpha through the samples
    (each interval's parabola has the mean curvature of its neighbours' parabolas: third
    order on a smooth stretch, where metrics.damage's first-order hold needs denser samples);
    steps longer than a quarter of the damped period are split. The largest |d| is refined
    where d' changes sign near it (Newton's method on the closed form).
    """
    if n < 2:
        return 0.0
    c = a1 * k
    q = 0.25 * c * c - k
    max_h = 0.5 * math.pi / math.sqrt(-q) if q < 0.0 else math.inf
    d = v = 0.0
    peak = 0.0
    last_h = -1.0
    p11 = p12 = p21 = p22 = 0.0
    # The curvature of the parabola through samples i-1..i+1 (each serves two intervals).
    left = parabola(t, alpha, n, -1)[1]
    for i in range(n - 1):
        right = parabola(t, alpha, n, i)[1]
        # The mean of the curvatures of the interval's two parabolas (0 with none).
        u2 = 0.0
        if not (math.isnan(left) and math.isnan(right)):
            u2 = right if math.isnan(left) else left if math.isnan(right) \
                else 0.5 * (left + right)
        left = right
        h_all = t[i + 1] - t[i]
        if h_all <= 0.0:
            continue
        if h_all <= JUMP_GAP:
            u2 = 0.0
        pieces = 1 if h_all <= max_h else int(math.ceil(h_all / max_h))
        h = h_all / pieces
        u1 = (alpha[i + 1] - alpha[i]) / h_all - u2 * h_all
        # The intervals of one DTM step differ by the rounding of their ends only: their
        # transition is computed once (an error of 1e-13 h in its interval, far below the
        # sampling's).
        if abs(h - last_h) > 1e-13 * h:
            p11, p12, p21, p22 = _transition(k, c, h)
            last_h = h
        for sub in range(pieces):
            tau0 = h * sub
            w0 = alpha[i] + tau0 * (u1 + tau0 * u2)
            w1 = u1 + 2.0 * u2 * tau0
            cc = u2 / k
            bb = (w1 - 2.0 * c * cc) / k
            aa = (w0 - c * bb - 2.0 * cc) / k
            d_start, v_start = d, v
            hd, hv = d - aa, v - bb
            d = p11 * hd + p12 * hv + aa + h * (bb + h * cc)
            v = p21 * hd + p22 * hv + bb + 2.0 * cc * h
            peak = max(peak, abs(d))
            if v_start * v < 0.0 and max(abs(d), abs(d_start)) > 0.8 * peak:
                # An extremum of d inside this piece, near the largest so far: d' = 0 by
                # Newton's method on the closed form (d'' = alpha - c d' - k d), safeguarded:
                # a halving of the bracket of the sign change where a step leaves it or does
                # not halve the previous one.
                lo, hi = 0.0, h
                tau = 0.5 * h
                last = h
                for _ in range(_NEWTON):
                    dm, vm = _osc_state(k, c, d_start, v_start, w0, w1, u2, tau)
                    if (vm > 0.0) == (v_start > 0.0):
                        lo = tau
                    else:
                        hi = tau
                    am = w0 + tau * (w1 + tau * u2) - c * vm - k * dm
                    nxt = tau - vm / am if am != 0.0 else math.nan
                    if not (lo < nxt < hi) or abs(nxt - tau) > 0.5 * last:
                        nxt = 0.5 * (lo + hi)
                    last = abs(nxt - tau)
                    tau = nxt
                    if last <= 1e-13 * h:
                        break
                de, _ = _osc_state(k, c, d_start, v_start, w0, w1, u2, tau)
                peak = max(peak, abs(de))
    return beta * peak


@njit(cache=True, nogil=True)
def nij_series(fz, my, n, consts, out):
    """Write N(t) = F_z/F_zc + M_y/M_yc, intercepts by sign (metrics.nij), into out[:n]."""
    for i in range(n):
        f = fz[i] / consts[C_NIJ_T] if fz[i] >= 0.0 else -fz[i] / consts[C_NIJ_C]
        m = my[i] / consts[C_NIJ_F] if my[i] >= 0.0 else -my[i] / consts[C_NIJ_E]
        out[i] = f + m


@njit(cache=True, nogil=True)
def nij_peak(t, fz, my, nij, n):
    """
    Return max N(t): the largest sample, refined by a parabola where fz and my keep their signs.

    N is continuous and, between crossings of fz and my, smooth: its maximum over the four
    combinations is the Nij of metrics.nij.
    """
    if n == 0:
        return math.nan
    j = 0
    for i in range(1, n):
        if nij[i] > nij[j]:
            j = i
    best = nij[j]
    if 0 < j < n - 1:
        same = (fz[j - 1] >= 0.0) == (fz[j] >= 0.0) == (fz[j + 1] >= 0.0) and \
            (my[j - 1] >= 0.0) == (my[j] >= 0.0) == (my[j + 1] >= 0.0)
        if same:
            best = max(best, _vertex(t, nij, n, j))
    return best
