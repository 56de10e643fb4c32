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
The multi-step differential transform method (DTM), compiled, with its RK4 fallback.

Each step about t_n takes the transforms of the state (headneck_ros.transforms.taylor), chooses
the step from their decay and the order from the tolerance (Jorba & Zou 2005, as in heyoka;
DESIGN.md section 4), ends steps exactly on load breakpoints, and evaluates the step's
polynomial at the output instants in it. A step whose coefficients are not finite or whose step
estimate is below ``min_step`` is replaced by one RK4 step (headneck_ros.rk4), counted. The
fixed-step RK4 method itself is :func:`headneck_ros.rk4.propagate`.
"""

import functools
import math

from headneck_ros import rk4
from headneck_ros.rk4 import NON_FINITE, STEP_LIMIT, SUCCESS  # noqa: F401 - outcome codes
from headneck_ros.transforms import taylor, WORK_ROWS
from numba import njit
import numpy as np


@functools.lru_cache(maxsize=64)
def order_for(tolerance):
    """Return the DTM order N = ceil(-ln(tol)/2 + 1) (Jorba & Zou 2005; DESIGN.md section 4)."""
    return max(2, int(math.ceil(-0.5 * math.log(tolerance) + 1.0)))


@njit(cache=True)
def dense_output(Q, U, order, t, samples, si, sj, C, out_x, out_a):
    """
    Evaluate the step's polynomials about t at the instants samples[si:sj] (DESIGN.md section 4).

    Rows si..sj-1 of out_x receive q and u, of out_a du/dt (the derivative of the u series),
    by Horner's rule. ``C`` (order + 1, 9) is work space: the coefficients of the nine series,
    so that the nine evaluations of an instant run side by side.
    """
    for k in range(order + 1):
        for i in range(3):
            C[k, i] = Q[i, k]
            C[k, 3 + i] = U[i, k]
            C[k, 6 + i] = (k + 1) * U[i, k + 1] if k < order else 0.0
    for j in range(si, sj):
        s = samples[j] - t
        a0, a1, a2 = C[order, 0], C[order, 1], C[order, 2]
        a3, a4, a5 = C[order, 3], C[order, 4], C[order, 5]
        a6, a7, a8 = C[order, 6], C[order, 7], C[order, 8]
        for k in range(order - 1, -1, -1):
            a0 = a0 * s + C[k, 0]
            a1 = a1 * s + C[k, 1]
            a2 = a2 * s + C[k, 2]
            a3 = a3 * s + C[k, 3]
            a4 = a4 * s + C[k, 4]
            a5 = a5 * s + C[k, 5]
            a6 = a6 * s + C[k, 6]
            a7 = a7 * s + C[k, 7]
            a8 = a8 * s + C[k, 8]
        out_x[j, 0], out_x[j, 1], out_x[j, 2] = a0, a1, a2
        out_x[j, 3], out_x[j, 4], out_x[j, 5] = a3, a4, a5
        out_a[j, 0], out_a[j, 1], out_a[j, 2] = a6, a7, a8


@njit(cache=True)
def step(x, t, target, order, safety, p, pieces, points, min_step, rk4_step, Q, U, W, F, x_new,
         d1):
    """
    One step from (t, x) toward ``target``: DTM, or RK4 when the DTM step is not usable.

    Fills Q, U with the step's transforms (:func:`headneck_ros.transforms.taylor`) and x_new
    with the state at its end; the step ends at ``target`` or earlier, where the tolerance
    (``safety``, ``order``) puts it (DESIGN.md section 4). Returns (h, end, use_rk4, ok,
    non_finite, d0): ``ok`` False when the new state is not finite, ``non_finite`` when the
    fallback was for non-finite coefficients; after an RK4 step d0 and d1 are du/dt at its
    ends (its Hermite output, :func:`headneck_ros.rk4.hermite_out`).
    """
    h = target - t
    taylor(x, t, False, order, p, pieces, points, Q, U, W, F)
    x_norm = 1.0
    for i in range(3):
        x_norm = max(x_norm, abs(Q[i, 0]), abs(U[i, 0]))
    rho = math.inf
    ok = True
    for k in (order - 1, order):
        nk = 0.0
        for i in range(3):
            # Tested one by one: max() would pass over a NaN.
            if not (math.isfinite(Q[i, k]) and math.isfinite(U[i, k])):
                ok = False
            nk = max(nk, abs(Q[i, k]), abs(U[i, k]))
        if ok and nk > 0.0:
            rho = min(rho, (x_norm / nk) ** (1.0 / k))
    h_dtm = rho * safety
    use_rk4 = not ok or not h_dtm >= min_step
    non_finite = not ok
    d0 = d1  # not read after a DTM step (an array all the same, not a view: see taylor)
    if use_rk4:
        h, target, d0 = rk4.bounded_step(x, t, target, rk4_step, p, pieces, points, Q, U, W, F,
                                         x_new, d1)
        # The end derivative enters the RK4 step's Hermite output: it must be finite too.
        ok = rk4.finite(x_new) and rk4.finite(d1)
    else:
        if h_dtm < h:
            h = h_dtm
            target = t + h
        # The six Horner chains side by side (each a chain of dependent multiply-adds).
        q0 = q1 = q2 = u0 = u1 = u2 = 0.0
        for k in range(order, -1, -1):
            q0, q1, q2 = q0 * h + Q[0, k], q1 * h + Q[1, k], q2 * h + Q[2, k]
            u0, u1, u2 = u0 * h + U[0, k], u1 * h + U[1, k], u2 * h + U[2, k]
        x_new[0], x_new[1], x_new[2] = q0, q1, q2
        x_new[3], x_new[4], x_new[5] = u0, u1, u2
        ok = rk4.finite(x_new)
    return h, target, use_rk4, ok, non_finite, d0


@njit(cache=True)
def safety_factor(order):
    """Return e^(-0.7/(N-1)) / e^2, the step's safety factor (Jorba & Zou 2005)."""
    return math.exp(-0.7 / (order - 1)) / math.e ** 2


@njit(cache=True)
def propagate(x0, t0, t_end, samples, order, p, pieces, points, breaks, max_step, min_step,
              rk4_step, max_steps, out_x, out_a):
    """
    Integrate from t0 to t_end by the DTM with RK4 fallback, writing the state at each sample.

    ``samples`` (n,) sorted times in [t0, t_end]; out_x (n, 6) and out_a (n, 3) receive x and
    du/dt at them. Returns (t, x, outcome, steps, fallbacks, written, h_min, h_max,
    non_finite): fallbacks counts every RK4 fallback step, non_finite those whose Taylor
    coefficients were not finite (the others had a step estimate below min_step). Each step is
    :func:`step`.
    """
    Q = np.zeros((3, order + 1))
    U = np.zeros((3, order + 1))
    W = np.zeros((WORK_ROWS + 2 * points.shape[0], order + 1))
    F = np.zeros((4 + 3 * points.shape[0], order + 1))
    x = x0.copy()
    x_new = np.empty(6)
    d1 = np.empty(6)
    C = np.empty((order + 1, 9))
    t = t0
    si = rk4.samples_in(samples, 0, t0, False)
    bi = 0
    steps = 0
    fallbacks = 0
    non_finite = 0
    h_min = math.inf
    h_max = 0.0
    outcome = SUCCESS
    safety = safety_factor(order)
    while t < t_end:
        if steps + fallbacks >= max_steps:
            outcome = STEP_LIMIT
            break
        target, bi = rk4.step_end(t, t_end, breaks, bi, max_step)
        h, target, use_rk4, ok, bad, d0 = step(x, t, target, order, safety, p, pieces, points,
                                               min_step, rk4_step, Q, U, W, F, x_new, d1)
        if use_rk4:
            fallbacks += 1
            if bad:
                non_finite += 1
        else:
            steps += 1
        if not ok:
            outcome = NON_FINITE
            break
        sj = rk4.samples_in(samples, si, target, target >= t_end)
        if use_rk4:
            for j in range(si, sj):
                rk4.hermite_out(x, d0, x_new, d1, h, samples[j] - t, out_x, out_a, j)
        elif sj > si:
            dense_output(Q, U, order, t, samples, si, sj, C, out_x, out_a)
        si = sj
        h_min = min(h_min, h)
        h_max = max(h_max, h)
        for i in range(6):
            x[i] = x_new[i]
        t = target
    return t, x, outcome, steps, fallbacks, si, h_min, h_max, non_finite
