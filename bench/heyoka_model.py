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
The full model of DESIGN.md sections 2 and 6 as heyoka expressions, for the benchmarks.

One set of equations for bench/solvers.py (the parameters as numbers) and bench/sweeps.py
(every quantity a runtime parameter, ``hy.par``): M(q) u' = J_p^T f - K (q - q0) - D u +
tau_stop(q) - c(q, u) - G(q), solved for u' with the cofactor inverse of the symmetric 3x3 M as
in headneck_ros.transforms.taylor.
"""

import math

from headneck_ros.transforms import (P_AXIS_ANGLE, P_DAMPING, P_GRAVITY, P_HEAD_COM,
                                     P_HEAD_INERTIA, P_HEAD_MASS, P_NECK_INERTIA, P_NECK_LENGTH,
                                     P_NECK_MASS, P_REST, P_ROM_MAX, P_ROM_MIN, P_ROM_MOMENT,
                                     P_ROM_RATE, P_STIFFNESS, P_TOTAL_MASS)
import heyoka as hy
import numpy as np


def _sin(x):
    return hy.sin(x) if isinstance(x, hy.expression) else math.sin(x)


def _cos(x):
    return hy.cos(x) if isinstance(x, hy.expression) else math.cos(x)


def _stop(par, q, j):
    """Return the stop torque of joint j (DESIGN.md section 6); 0 when its a is the number 0."""
    a = par[P_ROM_MOMENT + j]
    if not isinstance(a, hy.expression) and a == 0.0:
        return 0.0
    b, low, high = par[P_ROM_RATE + j], par[P_ROM_MIN + j], par[P_ROM_MAX + j]
    return -a * (hy.exp(b * (q - high)) - hy.exp(b * (low - q)))


def equations(par, fx, fz, my, point):
    """
    Return the heyoka system [(x_i, dx_i/dt)] of the state (xi, psi, chi, dxi, dpsi, dchi).

    Parameters
    ----------
    par : sequence
        Indexed by the P_* layout of headneck_ros.transforms: a kernel parameter vector (floats)
        or ``hy.par`` (runtime parameters).
    fx, fz, my : heyoka expressions
        The world-frame force (N) and the moment (N m) on the head, functions of ``hy.time``.
    point : tuple
        (d, r) of the head point the force acts at (numbers or expressions), m.

    """
    if isinstance(par, np.ndarray):
        par = par.tolist()    # Python floats: numpy scalars do not mix with expressions
    xi, psi, chi, dxi, dpsi, dchi = hy.make_vars('xi', 'psi', 'chi', 'dxi', 'dpsi', 'dchi')
    m_h, m_n, length, h = (par[i] for i in (P_HEAD_MASS, P_NECK_MASS, P_NECK_LENGTH, P_HEAD_COM))
    h_zz, n_zz, g, alpha = (par[i] for i in (P_HEAD_INERTIA, P_NECK_INERTIA, P_GRAVITY,
                                             P_AXIS_ANGLE))
    m_tot = par[P_TOTAL_MASS]
    k, d, q0 = P_STIFFNESS, P_DAMPING, P_REST
    a = m_n * length / 2 + m_h * length
    th = xi + psi
    m11 = h_zz + n_zz + m_n * length ** 2 / 4 + m_h * (length ** 2 + h ** 2) \
        + 2 * m_h * length * h * hy.cos(psi)
    m22 = h_zz + m_h * h ** 2
    m12 = m22 + m_h * length * h * hy.cos(psi)
    m23 = m_h * h * hy.cos(th + alpha)
    m13 = a * hy.cos(xi + alpha) + m23
    m33 = m_tot
    c1 = -m_h * length * h * hy.sin(psi) * (2 * dxi * dpsi + dpsi ** 2)
    c2 = m_h * length * h * hy.sin(psi) * dxi ** 2
    c3 = -a * hy.sin(xi + alpha) * dxi ** 2 - m_h * h * hy.sin(th + alpha) * (dxi + dpsi) ** 2
    g1 = -a * g * hy.sin(xi) - m_h * g * h * hy.sin(th)
    g2 = -m_h * g * h * hy.sin(th)
    g3 = m_tot * g * _sin(alpha)
    dd, rr = point
    # J_p of DESIGN.md section 2 for the point (d, r) on the head.
    jx_psi = dd * hy.cos(th) - rr * hy.sin(th)
    jz_psi = -dd * hy.sin(th) - rr * hy.cos(th)
    jx_xi = length * hy.cos(xi) + jx_psi
    jz_xi = -length * hy.sin(xi) + jz_psi
    r1 = jx_xi * fx + jz_xi * fz + my - par[k] * (xi - par[q0]) - par[d] * dxi \
        + _stop(par, xi, 0) - c1 - g1
    r2 = jx_psi * fx + jz_psi * fz + my - par[k + 1] * (psi - par[q0 + 1]) - par[d + 1] * dpsi \
        + _stop(par, psi, 1) - c2 - g2
    r3 = _cos(alpha) * fx + _sin(alpha) * fz - par[k + 2] * (chi - par[q0 + 2]) \
        - par[d + 2] * dchi - c3 - g3
    i11 = m22 * m33 - m23 * m23
    i12 = m13 * m23 - m12 * m33
    i13 = m12 * m23 - m13 * m22
    i22 = m11 * m33 - m13 * m13
    i23 = m12 * m13 - m11 * m23
    i33 = m11 * m22 - m12 * m12
    det = m11 * i11 + m12 * i12 + m13 * i13
    return [(xi, dxi), (psi, dpsi), (chi, dchi),
            (dxi, (i11 * r1 + i12 * r2 + i13 * r3) / det),
            (dpsi, (i12 * r1 + i22 * r2 + i23 * r3) / det),
            (dchi, (i13 * r1 + i23 * r2 + i33 * r3) / det)]
