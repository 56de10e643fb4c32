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

:func:`step` is one RK4 step, the fixed-step method and the DTM's fallback; :func:`hermite_out`
is its dense output (cubic Hermite on q and u). The right-hand side is the order-1 transform of
:func:`headneck_ros.transforms.taylor`: the equations are written once.
"""

from headneck_ros.transforms import taylor
from numba import njit
import numpy as np


@njit(cache=True)
def rhs(x, t, left, p, pieces, points, Q, U, W, F, dx):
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
