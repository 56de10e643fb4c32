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
estimate is below ``min_step`` is replaced by one RK4 step (headneck_ros.rk4), counted.
"""

import math

from headneck_ros import rk4
from headneck_ros.transforms import taylor
from numba import njit
import numpy as np

SUCCESS, STEP_LIMIT, NON_FINITE = 0, 1, 2


def order_for(tolerance):
    """Return the DTM order N = ceil(-ln(tol)/2 + 1) (Jorba & Zou 2005; DESIGN.md section 4)."""
    return max(2, int(math.ceil(-0.5 * math.log(tolerance) + 1.0)))


@njit(cache=True)
def propagate(x0, t0, t_end, samples, method, order, p, pieces, points, breaks, max_step,
              min_step, rk4_step, max_steps, out_x, out_a):
    """
    Integrate from t0 to t_end, writing the state at each sample time.

    method 0 is DTM with RK4 fallback, 1 is fixed-step RK4. ``samples`` (n,) sorted times in
    [t0, t_end]; out_x (n, 6) and out_a (n, 3) receive x and du/dt at them.
    Returns (t, x, outcome, steps, fallbacks, written, h_min, h_max, non_finite): fallbacks
    counts every RK4 fallback step, non_finite those whose Taylor coefficients were not finite
    (the others had a step estimate below min_step).
    """
    n_ord = order if method == 0 else 1
    Q = np.zeros((3, n_ord + 1))
    U = np.zeros((3, n_ord + 1))
    W = np.zeros((16 + 2 * points.shape[0], n_ord + 1))
    F = np.zeros((4 + 3 * points.shape[0], n_ord + 1))
    x = x0.copy()
    x_new = np.empty(6)
    d1 = np.empty(6)
    t = t0
    n_s = samples.shape[0]
    si = 0
    bi = 0
    steps = 0
    fallbacks = 0
    non_finite = 0
    h_min = math.inf
    h_max = 0.0
    outcome = SUCCESS
    safety = math.exp(-0.7 / (order - 1)) / math.e ** 2
    d0 = np.zeros(6)
    while si < n_s and samples[si] < t0:
        si += 1
    while True:
        last = t >= t_end
        if last:
            break
        if steps + fallbacks >= max_steps:
            outcome = STEP_LIMIT
            break
        while bi < breaks.shape[0] and breaks[bi] <= t:
            bi += 1
        target = t_end
        if bi < breaks.shape[0] and breaks[bi] < target:
            target = breaks[bi]
        if t + max_step < target:
            target = t + max_step
        h_cap = target - t
        use_rk4 = method == 1
        h = h_cap
        if not use_rk4:
            taylor(x, t, False, order, p, pieces, points, Q, U, W, F)
            x_norm = 1.0
            for i in range(3):
                x_norm = max(x_norm, abs(Q[i, 0]), abs(U[i, 0]))
            rho = math.inf
            finite = True
            for k in (order - 1, order):
                nk = 0.0
                for i in range(3):
                    # Tested one by one: max() would pass over a NaN.
                    if not (math.isfinite(Q[i, k]) and math.isfinite(U[i, k])):
                        finite = False
                    nk = max(nk, abs(Q[i, k]), abs(U[i, k]))
                if finite and nk > 0.0:
                    rho = min(rho, (x_norm / nk) ** (1.0 / k))
            h_dtm = rho * safety
            if not finite or not h_dtm >= min_step:
                use_rk4 = True
                if not finite:
                    non_finite += 1
            elif h_dtm < h_cap:
                h = h_dtm
                target = t + h
        if use_rk4:
            # A step within rounding of the target ends on it (no sliver step after it).
            if rk4_step * (1.0 + 1e-9) < h_cap:
                h = rk4_step
                target = t + h
            d0 = rk4.step(x, t, h, p, pieces, points, Q, U, W, F, x_new)
            rk4.rhs(x_new, target, True, p, pieces, points, Q, U, W, F, d1)
            if method == 0:
                fallbacks += 1
            else:
                steps += 1
        else:
            steps += 1
            for i in range(3):
                qv = 0.0
                uv = 0.0
                for k in range(order, -1, -1):
                    qv = qv * h + Q[i, k]
                    uv = uv * h + U[i, k]
                x_new[i] = qv
                x_new[3 + i] = uv
        ok = True
        for i in range(6):
            # The end derivative enters the RK4 step's Hermite output: it must be finite too.
            if not math.isfinite(x_new[i]) or (use_rk4 and not math.isfinite(d1[i])):
                ok = False
        if not ok:
            outcome = NON_FINITE
            break
        final = target >= t_end
        while si < n_s and (samples[si] < target or (final and samples[si] <= target)):
            s = samples[si] - t
            if use_rk4:
                rk4.hermite_out(x, d0, x_new, d1, h, s, out_x, out_a, si)
            else:
                for i in range(3):
                    qv = 0.0
                    uv = 0.0
                    av = 0.0
                    for k in range(order, -1, -1):
                        qv = qv * s + Q[i, k]
                        uv = uv * s + U[i, k]
                        if k >= 1:
                            av = av * s + k * U[i, k]
                    out_x[si, i] = qv
                    out_x[si, 3 + i] = uv
                    out_a[si, i] = av
            si += 1
        h_min = min(h_min, h)
        h_max = max(h_max, h)
        x[:] = x_new
        t = target
    return t, x, outcome, steps, fallbacks, si, h_min, h_max, non_finite
