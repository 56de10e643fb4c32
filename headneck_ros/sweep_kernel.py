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
The sweep's batch kernel: many runs per compiled call, each integrated and reduced to metrics.

For every row of a batch (its parameter vector p, initial state and load arrays), the kernel
integrates from t = 0 to t_end with the DTM steps of :func:`headneck_ros.dtm.step` (the same
step control as :func:`headneck_ros.dtm.propagate`, RK4 fallback included), samples each step
at ``per_step`` equally spaced instants from its own polynomial (the DTM's dense output; the
Hermite cubic of an RK4 step) plus the left limit before every load breakpoint, evaluates the
head kinematics, joint torques and neck loads there (:func:`headneck_ros.model.outputs`'
compiled core), and reduces them to the metrics of :data:`headneck_ros.run_metrics.METRIC_KEYS`
(:mod:`headneck_ros.sweep_metrics`). The steps follow the solution, so the samples crowd where
it changes fast: during an impact and where a range-of-motion stop is hit.

Nothing is returned per instant: a row costs its steps and a few samples each, and the batch
holds the GIL only while it starts (``nogil``), so threads run batches side by side.
"""

import math

from headneck_ros import dtm, loads, model, rk4, sweep_a3ms, sweep_hic, sweep_metrics
from headneck_ros.sweep_metrics import (C_A3MS, C_BRIC, C_DAMAGE_A1, C_DAMAGE_BETA,
                                        C_DAMAGE_K, C_G0, C_HIC15, C_HIC36)
from headneck_ros.transforms import (P_ACTIVE_DAMPING, P_ACTIVE_STIFFNESS, P_AXIS_ANGLE,
                                     P_DAMPING, P_GRAVITY, P_HEAD_COM, P_HEAD_MASS,
                                     P_NECK_LENGTH, P_REST, P_ROM_MAX, P_ROM_MIN, P_ROM_MOMENT,
                                     P_ROM_RATE, P_STIFFNESS, WORK_ROWS)
from numba import njit
import numpy as np

SUCCESS, STEP_LIMIT, NON_FINITE, INVALID = rk4.SUCCESS, rk4.STEP_LIMIT, rk4.NON_FINITE, 3
"""Outcome codes of a row; INVALID: its parameters were rejected before the kernel."""

OUTCOMES = {SUCCESS: 'success', STEP_LIMIT: 'step_limit', NON_FINITE: 'non_finite',
            INVALID: 'invalid'}
"""The outcome column's words."""

PER_STEP = 4
"""Samples of each step (from its polynomial) the metrics read."""

JUMP_OFFSET = 1e-9
"""s: the left limit before a load breakpoint is sampled this long before it (run_metrics)."""

N_METRICS = 15
"""The metrics of a row, in the order of run_metrics.METRIC_KEYS."""

# Where model's compiled outputs find their parameters in p, and the loads' channels: passed to
# the kernel as an array, not read as globals of another file (numba would freeze them into
# this file's cache; transforms.py).
LAYOUT = np.array([P_STIFFNESS, P_DAMPING, P_REST, P_ACTIVE_STIFFNESS, P_ACTIVE_DAMPING,
                   P_ROM_MIN, P_ROM_MAX, P_ROM_MOMENT, P_ROM_RATE, P_NECK_LENGTH, P_HEAD_COM,
                   P_AXIS_ANGLE, P_HEAD_MASS, P_GRAVITY, loads.ACTIVATION, loads.FIRST_POINT],
                  dtype=np.int64)
(L_K, L_D, L_REST, L_KA, L_DA, L_ROM_MIN, L_ROM_MAX, L_ROM_A, L_ROM_B, L_LENGTH, L_COM,
 L_ALPHA, L_MASS, L_G, L_ACT, L_FIRST) = range(16)


@njit(cache=True, nogil=True)
def _poly_point(Q, U, order, s, gx, ga, row):
    """Evaluate the step's series at s into gx[row] (q, u) and ga[row] (du/dt), by Horner."""
    # The nine evaluations side by side: each is a chain of dependent multiply-adds.
    q0, q1, q2 = Q[0, order], Q[1, order], Q[2, order]
    u0, u1, u2 = U[0, order], U[1, order], U[2, order]
    a0, a1, a2 = order * U[0, order], order * U[1, order], order * U[2, order]
    for k in range(order - 1, 0, -1):
        q0, q1, q2 = q0 * s + Q[0, k], q1 * s + Q[1, k], q2 * s + Q[2, k]
        u0, u1, u2 = u0 * s + U[0, k], u1 * s + U[1, k], u2 * s + U[2, k]
        a0, a1, a2 = a0 * s + k * U[0, k], a1 * s + k * U[1, k], a2 * s + k * U[2, k]
    gx[row, 0], gx[row, 1], gx[row, 2] = q0 * s + Q[0, 0], q1 * s + Q[1, 0], q2 * s + Q[2, 0]
    gx[row, 3], gx[row, 4], gx[row, 5] = u0 * s + U[0, 0], u1 * s + U[1, 0], u2 * s + U[2, 0]
    ga[row, 0], ga[row, 1], ga[row, 2] = a0, a1, a2


@njit(cache=True, nogil=True)
def _grow(a, need):
    """Return ``a`` or a copy with at least ``need`` rows (doubling)."""
    if a.shape[0] >= need:
        return a
    size = a.shape[0]
    while size < need:
        size *= 2
    out = np.empty((size,) + a.shape[1:])
    out[:a.shape[0]] = a
    return out


@njit(cache=True, nogil=True)
def _advance(x, t, bi, steps, fallbacks, m, p, pieces, points, breaks, t_end, order, safety,
             max_step, min_step, rk4_step, max_steps, per_step, Q, U, W, F, x_new, d1, gt, gx,
             ga):
    """
    Step and sample from (t, x) until t_end, a failure, or the buffers are full.

    Returns (t, bi, steps, fallbacks, m, outcome, done); ``done`` False: grow the buffers and
    call again. The buffers are arguments that are never reassigned here: an array variable
    reassigned inside the loop would have its reference count updated (atomically) at every
    step.
    """
    outcome = SUCCESS
    while t < t_end:
        if steps + fallbacks >= max_steps:
            return t, bi, steps, fallbacks, m, STEP_LIMIT, True
        if m + per_step + 1 > gt.shape[0]:
            return t, bi, steps, fallbacks, m, outcome, False
        target, bi = rk4.step_end(t, t_end, breaks, bi, max_step)
        h, target, use_rk4, ok, _, d0 = dtm.step(x, t, target, order, safety, p, pieces, points,
                                                 min_step, rk4_step, Q, U, W, F, x_new, d1)
        if use_rk4:
            fallbacks += 1
        else:
            steps += 1
        if not ok:
            return t, bi, steps, fallbacks, m, NON_FINITE, True
        last = target >= t_end
        at_break = bi < breaks.shape[0] and breaks[bi] == target
        for j in range(per_step + 1):
            if j == per_step:
                if not (last or at_break):
                    break
                s = h if last else h - JUMP_OFFSET
            else:
                s = h * j / per_step
            gt[m, 0] = t_end if (j == per_step and last) else t + s
            if use_rk4:
                rk4.hermite_out(x, d0, x_new, d1, h, s, gx, ga, m)
            elif j == 0:
                # The step's start: the series' first coefficients (Horner at 0, exactly).
                for i in range(3):
                    gx[m, i], gx[m, 3 + i], ga[m, i] = Q[i, 0], U[i, 0], U[i, 1]
            else:
                _poly_point(Q, U, order, s, gx, ga, m)
            m += 1
        for i in range(6):
            x[i] = x_new[i]
        t = target
    return t, bi, steps, fallbacks, m, outcome, True


@njit(cache=True, nogil=True)
def trajectory(x0, p, pieces, points, breaks, t_end, order, max_step, min_step, rk4_step,
               max_steps, per_step, gt, gx, ga):
    """
    Integrate one run from t = 0 to t_end, sampling each step; return the samples and counters.

    ``gt`` (cap, 1), ``gx`` (cap, 6), ``ga`` (cap, 3) are the buffers (grown as needed).
    Returns (gt, gx, ga, written, outcome, steps, fallbacks).
    """
    n_pts = points.shape[0]
    Q = np.zeros((3, order + 1))
    U = np.zeros((3, order + 1))
    W = np.zeros((WORK_ROWS + 2 * n_pts, order + 1))
    F = np.zeros((4 + 3 * n_pts, order + 1))
    x = x0.copy()
    x_new = np.empty(6)
    d1 = np.empty(6)
    safety = dtm.safety_factor(order)
    t = 0.0
    bi = 0
    steps = fallbacks = 0
    m = 0
    while True:
        t, bi, steps, fallbacks, m, outcome, done = _advance(
            x, t, bi, steps, fallbacks, m, p, pieces, points, breaks, t_end, order, safety,
            max_step, min_step, rk4_step, max_steps, per_step, Q, U, W, F, x_new, d1, gt, gx,
            ga)
        if done:
            return gt, gx, ga, m, outcome, steps, fallbacks
        need = m + per_step + 1
        gt, gx, ga = _grow(gt, need), _grow(gx, need), _grow(ga, need)


@njit(cache=True, nogil=True)
def signals(gt, gx, ga, m, p, pieces, points, layout, consts, sig):
    """
    Fill sig[:, :m] with the signals the metrics read at the samples (model.outputs' formulas).

    Of the joint torques only the head's is computed: the neck moment is its negative.

    Rows: xi, psi, chi, head_omega, head_alpha, |a| in g, neck_shear, neck_axial,
    neck_moment, N(t) of Nij.
    """
    effort = np.empty((m, 3))
    kin = np.empty((m, 6))
    neck = np.empty((m, 3))
    lk = layout
    model._outputs(gx[:m], ga[:m], gt[:m, 0], pieces, points, 4 + 3 * points.shape[0],
                   lk[L_ACT], lk[L_FIRST], p[lk[L_LENGTH]], p[lk[L_COM]], p[lk[L_ALPHA]],
                   p[lk[L_MASS]], p[lk[L_G]], effort, kin, neck, 1,
                   p[lk[L_K]:lk[L_K] + 3], p[lk[L_D]:lk[L_D] + 3], p[lk[L_REST]:lk[L_REST] + 3],
                   p[lk[L_KA]:lk[L_KA] + 2], p[lk[L_DA]:lk[L_DA] + 2],
                   p[lk[L_ROM_MIN]:lk[L_ROM_MIN] + 2], p[lk[L_ROM_MAX]:lk[L_ROM_MAX] + 2],
                   p[lk[L_ROM_A]:lk[L_ROM_A] + 2], p[lk[L_ROM_B]:lk[L_ROM_B] + 2])
    g0 = consts[C_G0]
    for i in range(m):
        sig[0, i], sig[1, i], sig[2, i] = gx[i, 0], gx[i, 1], gx[i, 2]
        sig[3, i], sig[4, i] = kin[i, 4], kin[i, 5]
        sig[5, i] = math.sqrt(kin[i, 0] * kin[i, 0] + kin[i, 1] * kin[i, 1]) / g0
        sig[6, i], sig[7, i], sig[8, i] = neck[i, 0], neck[i, 1], neck[i, 2]
    sweep_metrics.nij_series(sig[7], sig[8], m, consts, sig[9])


@njit(cache=True, nogil=True)
def reduce(t, sig, m, consts, work, out):
    """Write the metrics (METRIC_KEYS order) of the signals sig[:, :m] at t[:m] into out."""
    a = sig[5]
    sweep_hic.cumulative_integral(t, a, m, work)
    out[0] = sweep_hic.hic(t, a, work, m, consts[C_HIC15])
    out[1] = sweep_hic.hic(t, a, work, m, consts[C_HIC36], out[0])
    omega = sweep_metrics.signed_peak(t, sig[3], m)
    out[2] = abs(omega) / consts[C_BRIC]
    out[3] = sweep_metrics.damage(t, sig[4], m, consts[C_DAMAGE_K], consts[C_DAMAGE_A1],
                                  consts[C_DAMAGE_BETA])
    out[4] = sweep_metrics.nij_peak(t, sig[7], sig[8], sig[9], m)
    out[5] = sweep_a3ms.a3ms(t, a, m, consts[C_A3MS])
    out[6] = sweep_metrics.signed_peak(t, sig[4], m)
    out[7] = omega
    out[8] = sweep_metrics.signed_peak(t, a, m)
    out[9] = sweep_metrics.signed_peak(t, sig[8], m)
    out[10] = sweep_metrics.signed_peak(t, sig[7], m)
    out[11] = sweep_metrics.signed_peak(t, sig[6], m)
    out[12] = sweep_metrics.signed_peak(t, sig[0], m)
    out[13] = sweep_metrics.signed_peak(t, sig[1], m)
    out[14] = sweep_metrics.signed_peak(t, sig[2], m)


@njit(cache=True, nogil=True)
def run_batch(x0, p, pieces, n_pieces, points, breaks, n_breaks, t_end, order, max_step,
              min_step, rk4_step, max_steps, per_step, layout, consts, outcome, steps,
              metrics):
    """
    Integrate and reduce every row of a batch whose ``outcome`` is SUCCESS on entry.

    Shapes (n rows): x0 (n, 6); p (n, P_SIZE); pieces (n, m, 8) with n_pieces (n,) rows used;
    points (n, k, 3); breaks (n, b) with n_breaks (n,) used; t_end a float; order,
    max_steps (n,) int; max_step, min_step, rk4_step (n,). Writes outcome (n,) (rows entering
    with another outcome are skipped), steps (n, 2) (DTM steps, RK4 fallbacks) and metrics
    (n, N_METRICS), NaN unless the row reached t_end.
    """
    cap = 256
    gt = np.empty((cap, 1))
    gx = np.empty((cap, 6))
    ga = np.empty((cap, 3))
    for r in range(x0.shape[0]):
        metrics[r, :] = math.nan
        if outcome[r] != SUCCESS:
            continue
        pc = pieces[r, :n_pieces[r]]
        br = breaks[r, :n_breaks[r]]
        gt, gx, ga, m, code, n_steps, n_fallbacks = trajectory(
            x0[r], p[r], pc, points[r], br, t_end, order[r], max_step[r], min_step[r],
            rk4_step[r], max_steps[r], per_step, gt, gx, ga)
        outcome[r] = code
        steps[r, 0], steps[r, 1] = n_steps, n_fallbacks
        if code != SUCCESS:
            continue
        t = gt[:m, 0].copy()
        sig = np.empty((10, m))
        signals(gt, gx, ga, m, p[r], pc, points[r], layout, consts, sig)
        work = np.empty(m)
        reduce(t, sig, m, consts, work, metrics[r])
