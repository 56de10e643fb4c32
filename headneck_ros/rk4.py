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
Compiled classical RK4 (the paper's validation method) on the same right-hand side as the DTM.

:func:`propagate` integrates with fixed RK4 steps (solver method ``rk4``); :func:`step` is one
RK4 step, also the DTM's fallback (:mod:`headneck_ros.dtm`); :func:`hermite_out` is its dense
output (cubic Hermite on q and u). The right-hand side is the order-1 transform of
:func:`headneck_ros.transforms.taylor`: the equations are written once. :func:`step_end` and
:func:`samples_in` bound the steps and their output instants for both methods.
"""

import math

from headneck_ros.transforms import taylor, WORK_ROWS
from numba import njit
import numpy as np

SUCCESS, STEP_LIMIT, NON_FINITE = 0, 1, 2
"""Outcome codes of the propagate kernels (headneck_ros.solvers.Outcome)."""


@njit(cache=True)
def rhs(x, t, left, p, pieces, points, Q, U, W, F, dx):
    """Write dx/dt of the state x (6,) at t into dx (DESIGN.md section 2, via the transforms)."""
    taylor(x, t, left, 1, p, pieces, points, Q, U, W, F)
    for i in range(3):
        dx[i] = x[3 + i]
        dx[3 + i] = U[i, 1]


@njit(cache=True)
def step(x, t, h, p, pieces, points, Q, U, W, F, out):
    """Advance x over h with classical RK4, the paper's validation method; return du/dt at t."""
    k1 = np.empty(6)
    k2 = np.empty(6)
    k3 = np.empty(6)
    k4 = np.empty(6)
    y = np.empty(6)
    rhs(x, t, False, p, pieces, points, Q, U, W, F, k1)
    for i in range(6):
        y[i] = x[i] + 0.5 * h * k1[i]
    rhs(y, t + 0.5 * h, False, p, pieces, points, Q, U, W, F, k2)
    for i in range(6):
        y[i] = x[i] + 0.5 * h * k2[i]
    rhs(y, t + 0.5 * h, False, p, pieces, points, Q, U, W, F, k3)
    for i in range(6):
        y[i] = x[i] + h * k3[i]
    rhs(y, t + h, True, p, pieces, points, Q, U, W, F, k4)
    for i in range(6):
        out[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return k1


@njit(cache=True)
def hermite_out(x0, d0, x1, d1, h, s, out_x, out_a, row):
    """Cubic Hermite interpolation on an RK4 step: q from (q, u), u from (u, du/dt)."""
    tau = s / h
    h00 = (1 + 2 * tau) * (1 - tau) ** 2
    h10 = tau * (1 - tau) ** 2
    h01 = tau ** 2 * (3 - 2 * tau)
    h11 = tau ** 2 * (tau - 1)
    g00 = 6 * tau * (tau - 1) / h
    g10 = (1 - 4 * tau + 3 * tau ** 2)
    g01 = -g00
    g11 = (3 * tau ** 2 - 2 * tau)
    for i in range(6):
        out_x[row, i] = h00 * x0[i] + h * h10 * d0[i] + h01 * x1[i] + h * h11 * d1[i]
    for i in range(3):
        out_a[row, i] = g00 * x0[3 + i] + g10 * d0[3 + i] + g01 * x1[3 + i] + g11 * d1[3 + i]


@njit(cache=True)
def step_end(t, t_end, breaks, bi, max_step):
    """
    Return (end of the step from t, index of the next load breakpoint).

    A step ends at t_end, at the next breakpoint after t (``breaks`` sorted, searched from
    index ``bi``) or after ``max_step``, whichever comes first.
    """
    while bi < breaks.shape[0] and breaks[bi] <= t:
        bi += 1
    target = t_end
    if bi < breaks.shape[0] and breaks[bi] < target:
        target = breaks[bi]
    if t + max_step < target:
        target = t + max_step
    return target, bi


@njit(cache=True)
def samples_in(samples, si, target, final):
    """Return the end of the output instants si.. before ``target`` (through it when final)."""
    while si < samples.shape[0] and (samples[si] < target or (final and samples[si] <= target)):
        si += 1
    return si


@njit(cache=True)
def bounded_step(x, t, target, rk4_step, p, pieces, points, Q, U, W, F, x_new, d1):
    """
    One RK4 step from (t, x) of rk4_step, or up to ``target`` when that is nearer.

    A step within rounding of the target ends on it (no sliver step after it). Writes the new
    state into x_new and its du/dt into d1; returns (h, the step's end, du/dt at t).
    """
    h = target - t
    if rk4_step * (1.0 + 1e-9) < h:
        h = rk4_step
        target = t + h
    d0 = step(x, t, h, p, pieces, points, Q, U, W, F, x_new)
    rhs(x_new, target, True, p, pieces, points, Q, U, W, F, d1)
    return h, target, d0


@njit(cache=True)
def finite(a):
    """Return True when every element of the 1-d array ``a`` is finite."""
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return False
    return True


@njit(cache=True)
def propagate(x0, t0, t_end, samples, p, pieces, points, breaks, max_step, rk4_step, max_steps,
              out_x, out_a):
    """
    Integrate from t0 to t_end with fixed RK4 steps, writing the state at each sample time.

    Steps are ``rk4_step`` long and end on the load breakpoints and t_end. ``samples`` (n,)
    sorted times in [t0, t_end]; out_x (n, 6) and out_a (n, 3) receive x and du/dt at them
    (cubic Hermite, :func:`hermite_out`). Returns (t, x, outcome, steps, fallbacks, written,
    h_min, h_max, non_finite) like :func:`headneck_ros.dtm.propagate` (no fallbacks here).
    """
    Q = np.zeros((3, 2))
    U = np.zeros((3, 2))
    W = np.zeros((WORK_ROWS + 2 * points.shape[0], 2))
    F = np.zeros((4 + 3 * points.shape[0], 2))
    x = x0.copy()
    x_new = np.empty(6)
    d1 = np.empty(6)
    t = t0
    si = samples_in(samples, 0, t0, False)
    bi = 0
    steps = 0
    h_min = math.inf
    h_max = 0.0
    outcome = SUCCESS
    while t < t_end:
        if steps >= max_steps:
            outcome = STEP_LIMIT
            break
        target, bi = step_end(t, t_end, breaks, bi, max_step)
        h, target, d0 = bounded_step(x, t, target, rk4_step, p, pieces, points, Q, U, W, F,
                                     x_new, d1)
        steps += 1
        # The end derivative enters the Hermite output: it must be finite too.
        if not (finite(x_new) and finite(d1)):
            outcome = NON_FINITE
            break
        sj = samples_in(samples, si, target, target >= t_end)
        for j in range(si, sj):
            hermite_out(x, d0, x_new, d1, h, samples[j] - t, out_x, out_a, j)
        si = sj
        h_min = min(h_min, h)
        h_max = max(h_max, h)
        x[:] = x_new
        t = target
    return t, x, outcome, steps, 0, si, h_min, h_max, 0
