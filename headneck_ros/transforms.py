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

The kernel parameter vector ``p`` (built by :func:`headneck_ros.model.kernel_parameters`) is
indexed by the ``P_*`` constants below, everywhere: they are its one layout.
"""

import math

from numba import njit

# Layout of the kernel parameter vector p. The constants live beside the kernels that read them:
# numba freezes a global into the compiled code, and its cache is refreshed when the file of the
# function changes, so constants imported from another file could go stale in the cache.
P_HEAD_MASS = 0          # m_H' = m_H + m_L, kg (head with its carried load, DESIGN.md section 2)
P_NECK_MASS = 1          # m_N, kg
P_NECK_LENGTH = 2        # L, m
P_HEAD_COM = 3           # h', head-neck joint to head COM, m
P_HEAD_INERTIA = 4       # H_zz', kg m^2
P_NECK_INERTIA = 5       # N_zz, kg m^2
P_GRAVITY = 6            # g, m/s^2 (0 in the published variant)
P_AXIS_ANGLE = 7         # alpha, rad (0 in the published variant)
P_TOTAL_MASS = 8         # m_B + m_N + m_H', kg
P_STIFFNESS = 9          # K of the 3 joints, 9..11 (paper eq. 18)
P_DAMPING = 12           # D of the 3 joints, 12..14 (eq. 18)
P_REST = 15              # q_0, 15..17
P_ACTIVE_STIFFNESS = 18  # K added to the neck and head joints at activation 1, 18..19
P_ACTIVE_DAMPING = 20    # D added at activation 1, 20..21
P_PUBLISHED = 22         # 1.0 for the published variant (diagonal M, DESIGN.md section 3)
P_ROM_MIN = 23           # q_min of the neck and head range-of-motion stops, rad, 23..24
P_ROM_MAX = 25           # q_max of the stops, rad, 25..26
P_ROM_MOMENT = 27        # a of the stops, N m, 27..28 (0: no stop; DESIGN.md section 6)
P_ROM_RATE = 29          # b of the stops, 1/rad, 29..30
P_SIZE = 31

WORK_ROWS = 20
"""Rows of the work array W of :func:`taylor` before the 2 rows of each load point."""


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


# The Cauchy products come in groups summed in one loop: the additions of one sum wait for each
# other, those of independent sums overlap. Each sum keeps its order (j ascending).


@njit(cache=True, inline='always')
def _conv2(a0, b0, a1, b1, k):
    """Cauchy product coefficients sum_j a_j b_(k-j) (DTM of a product) of two pairs."""
    s0 = 0.0
    s1 = 0.0
    for j in range(k + 1):
        s0 += a0[j] * b0[k - j]
        s1 += a1[j] * b1[k - j]
    return s0, s1


@njit(cache=True, inline='always')
def _conv3(a0, b0, a1, b1, a2, b2, k):
    """Cauchy product coefficients of three pairs, as :func:`_conv2`."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    for j in range(k + 1):
        s0 += a0[j] * b0[k - j]
        s1 += a1[j] * b1[k - j]
        s2 += a2[j] * b2[k - j]
    return s0, s1, s2


@njit(cache=True, inline='always')
def _conv4(a0, b0, a1, b1, a2, b2, a3, b3, k):
    """Cauchy product coefficients of four pairs, as :func:`_conv2`."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    for j in range(k + 1):
        s0 += a0[j] * b0[k - j]
        s1 += a1[j] * b1[k - j]
        s2 += a2[j] * b2[k - j]
        s3 += a3[j] * b3[k - j]
    return s0, s1, s2, s3


@njit(cache=True, inline='always')
def _sincos3(x, sx, cx, y, sy, cy, z, sz, cz, k):
    """
    Order-k transforms of sin and cos of the series x, y and z (DESIGN.md section 4).

    S_k = (1/k) sum_(j=1..k) j X_j C_(k-j), C_k = -(1/k) sum_(j=1..k) j X_j S_(k-j).
    """
    if k == 0:
        sx[0], cx[0] = math.sin(x[0]), math.cos(x[0])
        sy[0], cy[0] = math.sin(y[0]), math.cos(y[0])
        sz[0], cz[0] = math.sin(z[0]), math.cos(z[0])
        return
    ax = bx = ay = by = az = bz = 0.0
    for j in range(1, k + 1):
        ax += j * x[j] * cx[k - j]
        bx += j * x[j] * sx[k - j]
        ay += j * y[j] * cy[k - j]
        by += j * y[j] * sy[k - j]
        az += j * z[j] * cz[k - j]
        bz += j * z[j] * sz[k - j]
    sx[k], cx[k] = ax / k, -bx / k
    sy[k], cy[k] = ay / k, -by / k
    sz[k], cz[k] = az / k, -bz / k


@njit(cache=True, inline='always')
def _exp_pair(q, b, low, high, eh, el, k):
    """
    Order-k transforms of exp(b (q - high)) into eh and exp(b (low - q)) into el.

    E_k = (b/k) sum_(j=1..k) j Q_j E_(k-j) for E = exp(b (q - c)) (DESIGN.md section 6); the
    second has the rate -b.
    """
    if k == 0:
        eh[0] = math.exp(b * (q[0] - high))
        el[0] = math.exp(b * (low - q[0]))
        return
    sh = sl = 0.0
    for j in range(1, k + 1):
        sh += j * q[j] * eh[k - j]
        sl += j * q[j] * el[k - j]
    eh[k] = b * sh / k
    el[k] = -b * sl / k


_MASKED_POINTS = 21


@njit(cache=True, inline='always')
def _live(row, n):
    """Return True unless row[0..n] are all zero (an input without effect on this expansion)."""
    for k in range(n + 1):
        if row[k] != 0.0:
            return True
    return False


@njit(cache=True)
def taylor(x, t, left, order, p, pieces, points, Q, U, W, F):
    """
    Compute the transforms Q[i, 0..order], U[i, 0..order] of q and u about t.

    Shapes: x (6,), Q and U (3, order+1), W work (WORK_ROWS + 2 P, order+1), F (channels,
    order+1).
    With order 1, U[:, 1] is du/dt: the right-hand side the RK4 steps use.

    Products with an input that is zero over the whole expansion (no activation, no force on a
    point, sin alpha = 0) are skipped: with finite coefficients they add exactly zero.
    """
    m_h, m_n, length, h = p[P_HEAD_MASS], p[P_NECK_MASS], p[P_NECK_LENGTH], p[P_HEAD_COM]
    h_zz, n_zz, g, alpha = p[P_HEAD_INERTIA], p[P_NECK_INERTIA], p[P_GRAVITY], p[P_AXIS_ANGLE]
    m_tot = p[P_TOTAL_MASS]
    k0, k1, k2 = p[P_STIFFNESS], p[P_STIFFNESS + 1], p[P_STIFFNESS + 2]
    d0, d1, d2 = p[P_DAMPING], p[P_DAMPING + 1], p[P_DAMPING + 2]
    q00, q01, q02 = p[P_REST], p[P_REST + 1], p[P_REST + 2]
    ka0, ka1 = p[P_ACTIVE_STIFFNESS], p[P_ACTIVE_STIFFNESS + 1]
    da0, da1 = p[P_ACTIVE_DAMPING], p[P_ACTIVE_DAMPING + 1]
    published = p[P_PUBLISHED] > 0.5
    lo0, lo1, hi0, hi1 = p[P_ROM_MIN], p[P_ROM_MIN + 1], p[P_ROM_MAX], p[P_ROM_MAX + 1]
    am0, am1, b0, b1 = p[P_ROM_MOMENT], p[P_ROM_MOMENT + 1], p[P_ROM_RATE], p[P_ROM_RATE + 1]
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
    # n A_n of u (the coefficients of du/dt) and the coefficients of M12, M13, M23 for the
    # terms of M(q) q'' below.
    ua0, ua1, ua2, dm12, dm13, dm23 = W[10], W[11], W[12], W[13], W[14], W[15]
    # exp(b (q - q_max)) and exp(b (q_min - q)) of the neck and head range-of-motion stops.
    eh0, el0, eh1, el1 = W[16], W[17], W[18], W[19]
    act = F[3]
    act_live = _live(act, order)
    n_pts = points.shape[0]
    # Bits 3j, 3j+1, 3j+2: force x, force z, moment of point j act in this expansion (tested
    # once here, not at every order; points past the 21st count as acting).
    live_mask = 0
    for j in range(min(n_pts, _MASKED_POINTS)):
        for c in range(3):
            if _live(F[4 + 3 * j + c], order):
                live_mask |= 1 << (3 * j + c)
    for k in range(order):
        th[k] = Q[0, k] + Q[1, k]
        _sincos3(Q[0], s_xi, c_xi, Q[1], s_ps, c_ps, th, s_th, c_th, k)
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
        else:
            dm12[k] = mlh * c_ps[k]
            if not published:
                dm23[k] = mh * (c_th[k] * ca - s_th[k] * sa)
                dm13[k] = a * (c_xi[k] * ca - s_xi[k] * sa) + dm23[k]
        # Velocity products (DESIGN.md section 2, c1..c3).
        w1, w2, w3[k] = _conv3(U[0], U[1], U[1], U[1], U[0], U[0], k)
        p1[k] = 2.0 * w1 + w2
        w4[k] = w3[k] + p1[k]
        e1, e2, e3, e4 = _conv4(s_ps, p1, s_ps, w3, s_xi, w3, s_th, w4, k)
        c1 = -mlh * e1
        c2 = mlh * e2
        # sin(x + alpha) = sin x cos alpha + cos x sin alpha, coefficient-wise.
        if sa != 0.0:
            e5, e6 = _conv2(c_xi, w3, c_th, w4, k)
            c3 = -a * (ca * e3 + sa * e5) - mh * (ca * e4 + sa * e6)
        else:
            c3 = -a * (ca * e3) - mh * (ca * e4)
        delta = 1.0 if k == 0 else 0.0
        # Gravity (DESIGN.md section 2, G) and joints (paper eq. 18), both absent when published.
        r0 = F[0, k] - c1 + a * g * s_xi[k] + mh * g * s_th[k]
        r1 = F[1, k] - c2 + mh * g * s_th[k]
        r2 = F[2, k] - c3 - delta * m_tot * g * math.sin(alpha)
        r0 -= k0 * (Q[0, k] - delta * q00) + d0 * U[0, k]
        r1 -= k1 * (Q[1, k] - delta * q01) + d1 * U[1, k]
        r2 -= k2 * (Q[2, k] - delta * q02) + d2 * U[2, k]
        # Range-of-motion stops (DESIGN.md section 6): tau = -a [exp(b (q - q_max))
        # - exp(b (q_min - q))]; E = exp(b (q - c)) has E_k = (b/k) sum_(j=1..k) j Q_j E_(k-j).
        if am0 != 0.0:
            _exp_pair(Q[0], b0, lo0, hi0, eh0, el0, k)
            r0 -= am0 * (eh0[k] - el0[k])
        if am1 != 0.0:
            _exp_pair(Q[1], b1, lo1, hi1, eh1, el1, k)
            r1 -= am1 * (eh1[k] - el1[k])
        # Muscle activation u(t) adds u K_a (q - q0) + u D_a qdot on the two neck joints.
        if act_live:
            aq0, au0, aq1, au1 = _conv4(act, Q[0], act, U[0], act, Q[1], act, U[1], k)
            r0 -= ka0 * (aq0 - q00 * act[k]) + da0 * au0
            r1 -= ka1 * (aq1 - q01 * act[k]) + da1 * au1
        # Point loads through J(q)^T f (paper eq. 20, DESIGN.md section 2).
        for j in range(n_pts):
            base = 4 + 3 * j
            fx, fz, my = F[base], F[base + 1], F[base + 2]
            live = 7 if j >= _MASKED_POINTS else (live_mask >> (3 * j)) & 7
            if live == 0:
                continue
            live_x, live_z = (live & 1) != 0, (live & 2) != 0
            d, r = points[j, 0], points[j, 1]
            fwx, fwz = W[WORK_ROWS + 2 * j], W[WORK_ROWS + 1 + 2 * j]
            if points[j, 2] > 0.5:
                # head frame axes in (x, z): x_h = (cos th, -sin th), z_h = (sin th, cos th)
                xc, zs, xs, zc = _conv4(fx, c_th, fz, s_th, fx, s_th, fz, c_th, k)
                fwx[k] = xc + zs
                fwz[k] = -xs + zc
                live_x = live_z = True
            else:
                fwx[k] = fx[k]
                fwz[k] = fz[k]
            # The world-frame force against the head axis and the neck (J(q)^T f).
            xc = xs = zs = zc = xn = zn = 0.0
            if live_x and live_z:
                xc, zs, xn, zn = _conv4(fwx, c_th, fwz, s_th, fwx, c_xi, fwz, s_xi, k)
                if r != 0.0:
                    xs, zc = _conv2(fwx, s_th, fwz, c_th, k)
            elif live_x:
                xc, xn = _conv2(fwx, c_th, fwx, c_xi, k)
                if r != 0.0:
                    xs, _ = _conv2(fwx, s_th, fwx, s_th, k)
            elif live_z:
                zs, zn = _conv2(fwz, s_th, fwz, s_xi, k)
                if r != 0.0:
                    zc, _ = _conv2(fwz, c_th, fwz, c_th, k)
            head = d * (xc - zs) - r * (xs + zc) + my[k]
            r0 += length * (xn - zn) + head
            r1 += head
            r2 += ca * fwx[k] + sa * fwz[k]
        # Terms of M(q) q'' from the higher coefficients of M: sum_(m>=1) M_m A_(k-m).
        if published:
            for m in range(1, k + 1):
                r0 -= 2.0 * dm12[m] * ua0[k - m + 1]
        else:
            for m in range(1, k + 1):
                a0, a1, a2 = ua0[k - m + 1], ua1[k - m + 1], ua2[k - m + 1]
                r0 -= 2.0 * dm12[m] * a0 + dm12[m] * a1 + dm13[m] * a2
                r1 -= dm12[m] * a0 + dm23[m] * a2
                r2 -= dm13[m] * a0 + dm23[m] * a1
        acc0 = i11 * r0 + i12 * r1 + i13 * r2
        acc1 = i12 * r0 + i22 * r1 + i23 * r2
        acc2 = i13 * r0 + i23 * r1 + i33 * r2
        Q[0, k + 1] = U[0, k] / (k + 1)
        Q[1, k + 1] = U[1, k] / (k + 1)
        Q[2, k + 1] = U[2, k] / (k + 1)
        U[0, k + 1] = acc0 / (k + 1)
        U[1, k + 1] = acc1 / (k + 1)
        U[2, k + 1] = acc2 / (k + 1)
        ua0[k + 1] = U[0, k + 1] * (k + 1)
        ua1[k + 1] = U[1, k + 1] * (k + 1)
        ua2[k + 1] = U[2, k + 1] * (k + 1)
