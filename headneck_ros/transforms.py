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
Differential transforms of the equations of motion: the recurrences every DTM step runs.

The state is x = (q, u) with q = (xi, psi, chi) and u = dq/dt. The equations are those of
DESIGN.md section 2 (variant ``full``) or section 3 (``published``):
M(q) du/dt = F(t) + J(q)^T f(t) + tau_joint - c(q, u) - G(q).
:func:`taylor` computes the transforms X_k = x^(k)(t_n) / k!, k = 0..N, about t_n (DESIGN.md
section 4): products by Cauchy convolution, sin/cos of a series by the coupled recurrences
S_k = (1/k) sum_j j U_j C_(k-j), C_k = -(1/k) sum_j j U_j S_(k-j), and M(q) q'' = rhs solved
for the newest coefficient with M(q(t_n)) inverted once. The loads enter as their own exact
transforms (:func:`inputs`). With order 1 it is the right-hand side RK4 integrates.

Kernel parameter vector ``p`` (see :func:`headneck_ros.model.kernel_parameters`):
0 m_H, 1 m_N, 2 L, 3 h, 4 H_zz, 5 N_zz, 6 g, 7 alpha, 8 m_B + m_N + m_H, 9-11 K, 12-14 D,
15-17 q_0, 18-19 active K, 20-21 active D, 22 published flag.
"""

import math

from numba import njit


@njit(cache=True)
def inputs(pieces, t, left, order, out):
    """
    Fill out[c, k] with the transforms of every input channel about t (loads.py pieces).

    ``left`` takes the limit from the left at a piece boundary (the end stage of an RK4 step).
    """
    out[:, :order + 1] = 0.0
    for i in range(pieces.shape[0]):
        start, end = pieces[i, 1], pieces[i, 2]
        if left:
            active = start < t <= end
        else:
            active = start <= t < end
        if not active:
            continue
        ch = int(pieces[i, 0])
        s = t - start
        c0, c1, c2, c3 = pieces[i, 4], pieces[i, 5], pieces[i, 6], pieces[i, 7]
        if pieces[i, 3] == 0.0:
            # Taylor shift of c0 + c1 s + c2 s^2 + c3 s^3.
            out[ch, 0] += c0 + s * (c1 + s * (c2 + s * c3))
            if order >= 1:
                out[ch, 1] += c1 + s * (2.0 * c2 + 3.0 * s * c3)
            if order >= 2:
                out[ch, 2] += c2 + 3.0 * s * c3
            if order >= 3:
                out[ch, 3] += c3
        else:
            # d^k/dt^k sin(w s + phi) = w^k sin(w s + phi + k pi/2).
            arg = c1 * s + c2
            sn, cs = math.sin(arg), math.cos(arg)
            fac = c0
            for k in range(order + 1):
                m = k % 4
                val = sn if m == 0 else cs if m == 1 else -sn if m == 2 else -cs
                out[ch, k] += fac * val
                fac *= c1 / (k + 1)


@njit(cache=True, inline='always')
def _conv(a, b, k):
    """Cauchy product coefficient sum_j a_j b_(k-j) (DTM of a product)."""
    acc = 0.0
    for j in range(k + 1):
        acc += a[j] * b[k - j]
    return acc


@njit(cache=True, inline='always')
def _sincos(arg, s, c, k):
    """Order-k transforms of sin and cos of the series ``arg`` (DESIGN.md section 4)."""
    if k == 0:
        s[0] = math.sin(arg[0])
        c[0] = math.cos(arg[0])
        return
    acc_s = 0.0
    acc_c = 0.0
    for j in range(1, k + 1):
        acc_s += j * arg[j] * c[k - j]
        acc_c += j * arg[j] * s[k - j]
    s[k] = acc_s / k
    c[k] = -acc_c / k


@njit(cache=True)
def taylor(x, t, left, order, p, pieces, points, Q, U, W, F):
    """
    Compute the transforms Q[i, 0..order], U[i, 0..order] of q and u about t.

    Shapes: x (6,), Q and U (3, order+1), W work (16 + 2 P, order+1), F (channels, order+1).
    With order 1, U[:, 1] is du/dt: the right-hand side the RK4 steps use.
    """
    m_h, m_n, length, h, h_zz, n_zz, g, alpha, m_tot = p[0], p[1], p[2], p[3], p[4], p[5], \
        p[6], p[7], p[8]
    published = p[22] > 0.5
    a = m_n * length / 2.0 + m_h * length
    mlh = m_h * length * h
    mh = m_h * h
    ca, sa = math.cos(alpha), math.sin(alpha)
    inputs(pieces, t, left, order, F)
    for i in range(3):
        Q[i, 0] = x[i]
        U[i, 0] = x[3 + i]
    s_xi, c_xi, s_ps, c_ps, s_th, c_th = W[0], W[1], W[2], W[3], W[4], W[5]
    th, p1, w3, w4 = W[6], W[7], W[8], W[9]
    act = F[3]
    n_pts = points.shape[0]
    for k in range(order):
        th[k] = Q[0, k] + Q[1, k]
        _sincos(Q[0], s_xi, c_xi, k)
        _sincos(Q[1], s_ps, c_ps, k)
        _sincos(th, s_th, c_th, k)
        if k == 0:
            # M(q(t_n)), DESIGN.md section 2, and its inverse (symmetric 3x3 by cofactors).
            m11 = h_zz + n_zz + m_n * length ** 2 / 4.0 + m_h * (length ** 2 + h ** 2) \
                + 2.0 * mlh * c_ps[0]
            m22 = h_zz + m_h * h ** 2
            m33 = m_tot
            if published:
                m12 = m13 = m23 = 0.0
            else:
                m12 = h_zz + m_h * h ** 2 + mlh * c_ps[0]
                m13 = a * (c_xi[0] * ca - s_xi[0] * sa) + mh * (c_th[0] * ca - s_th[0] * sa)
                m23 = mh * (c_th[0] * ca - s_th[0] * sa)
            i11 = m22 * m33 - m23 * m23
            i12 = m13 * m23 - m12 * m33
            i13 = m12 * m23 - m13 * m22
            i22 = m11 * m33 - m13 * m13
            i23 = m12 * m13 - m11 * m23
            i33 = m11 * m22 - m12 * m12
            det = m11 * i11 + m12 * i12 + m13 * i13
            i11 /= det
            i12 /= det
            i13 /= det
            i22 /= det
            i23 /= det
            i33 /= det
        # Velocity products (DESIGN.md section 2, c1..c3).
        w1 = _conv(U[0], U[1], k)
        w2 = _conv(U[1], U[1], k)
        w3[k] = _conv(U[0], U[0], k)
        p1[k] = 2.0 * w1 + w2
        w4[k] = w3[k] + p1[k]
        c1 = -mlh * _conv(s_ps, p1, k)
        c2 = mlh * _conv(s_ps, w3, k)
        # sin(x + alpha) = sin x cos alpha + cos x sin alpha, coefficient-wise.
        c3 = -a * (ca * _conv(s_xi, w3, k) + sa * _conv(c_xi, w3, k)) \
            - mh * (ca * _conv(s_th, w4, k) + sa * _conv(c_th, w4, k))
        delta = 1.0 if k == 0 else 0.0
        # Gravity (DESIGN.md section 2, G) and joints (paper eq. 18), both absent when published.
        r0 = F[0, k] - c1 + a * g * s_xi[k] + mh * g * s_th[k]
        r1 = F[1, k] - c2 + mh * g * s_th[k]
        r2 = F[2, k] - c3 - delta * m_tot * g * math.sin(alpha)
        r0 -= p[9] * (Q[0, k] - delta * p[15]) + p[12] * U[0, k]
        r1 -= p[10] * (Q[1, k] - delta * p[16]) + p[13] * U[1, k]
        r2 -= p[11] * (Q[2, k] - delta * p[17]) + p[14] * U[2, k]
        # Muscle activation u(t) adds u K_a (q - q0) + u D_a qdot on the two neck joints.
        r0 -= p[18] * (_conv(act, Q[0], k) - p[15] * act[k]) + p[20] * _conv(act, U[0], k)
        r1 -= p[19] * (_conv(act, Q[1], k) - p[16] * act[k]) + p[21] * _conv(act, U[1], k)
        # Point loads through J(q)^T f (paper eq. 20, DESIGN.md section 2).
        for j in range(n_pts):
            base = 4 + 3 * j
            fx, fz, my = F[base], F[base + 1], F[base + 2]
            d, r = points[j, 0], points[j, 1]
            fwx, fwz = W[16 + 2 * j], W[17 + 2 * j]
            if points[j, 2] > 0.5:
                # head frame axes in (x, z): x_h = (cos th, -sin th), z_h = (sin th, cos th)
                fwx[k] = _conv(fx, c_th, k) + _conv(fz, s_th, k)
                fwz[k] = -_conv(fx, s_th, k) + _conv(fz, c_th, k)
            else:
                fwx[k] = fx[k]
                fwz[k] = fz[k]
            head = d * (_conv(fwx, c_th, k) - _conv(fwz, s_th, k)) \
                - r * (_conv(fwx, s_th, k) + _conv(fwz, c_th, k)) + my[k]
            r0 += length * (_conv(fwx, c_xi, k) - _conv(fwz, s_xi, k)) + head
            r1 += head
            r2 += ca * fwx[k] + sa * fwz[k]
        # Terms of M(q) q'' from the higher coefficients of M: sum_(m>=1) M_m A_(k-m).
        for m in range(1, k + 1):
            a0 = U[0, k - m + 1] * (k - m + 1)
            a1 = U[1, k - m + 1] * (k - m + 1)
            a2 = U[2, k - m + 1] * (k - m + 1)
            dm11 = 2.0 * mlh * c_ps[m]
            if published:
                r0 -= dm11 * a0
            else:
                dm12 = mlh * c_ps[m]
                dm23 = mh * (c_th[m] * ca - s_th[m] * sa)
                dm13 = a * (c_xi[m] * ca - s_xi[m] * sa) + dm23
                r0 -= dm11 * a0 + dm12 * a1 + dm13 * a2
                r1 -= dm12 * a0 + dm23 * a2
                r2 -= dm13 * a0 + dm23 * a1
        acc0 = i11 * r0 + i12 * r1 + i13 * r2
        acc1 = i12 * r0 + i22 * r1 + i23 * r2
        acc2 = i13 * r0 + i23 * r1 + i33 * r2
        Q[0, k + 1] = U[0, k] / (k + 1)
        Q[1, k + 1] = U[1, k] / (k + 1)
        Q[2, k + 1] = U[2, k] / (k + 1)
        U[0, k + 1] = acc0 / (k + 1)
        U[1, k + 1] = acc1 / (k + 1)
        U[2, k + 1] = acc2 / (k + 1)
