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
transforms (:func:`headneck_ros.load_transforms.inputs`). With order 1 it is the right-hand
side RK4 integrates.

The kernel parameter vector ``p`` (built by :func:`headneck_ros.model.kernel_parameters`) is
indexed by the ``P_*`` constants below, everywhere: they are its one layout.
"""

import math

from headneck_ros.load_transforms import inputs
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


@njit(cache=True, inline='always')
def _exp_pair(q, b, low, high, eh, el, k):
    """
    Order-k transforms of exp(b (q - high)) into eh and exp(b (low - q)) into el.

    E_k = (b/k) sum_(j=1..k) j Q_j E_(k-j) for E = exp(b (q - c)) (DESIGN.md section 6); the
    second has the rate -b. The recurrence of the stops in :func:`taylor` (written out there
    with its other sums of the same order), on its own for its test.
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
def _live(F, row, n):
    """Return True unless F[row, 0..n] are all zero (an input without effect here)."""
    for k in range(n + 1):
        if F[row, k] != 0.0:
            return True
    return False


# Rows of the work array W of taylor. W, Q, U and F are indexed by (row, order) directly: a row
# taken as an array of its own (W[0]) is a view whose reference count numba updates, an atomic
# operation, and there were some hundred of them in a call.
(_S_XI, _C_XI, _S_PS, _C_PS, _S_TH, _C_TH, _TH, _P1, _W3, _W4, _UA0, _UA1, _UA2, _DM12, _DM13,
 _DM23, _EH0, _EL0, _EH1, _EL1) = range(WORK_ROWS)


@njit(cache=True, inline='always')
def _sums_below(k, U, W, stops0, stops1):
    """
    Return the sums of order k >= 1 of :func:`taylor` over the coefficients below k, one pass.

    sin/cos (DESIGN.md section 4) S_k = (1/k) sum_(j=1..k) j X_j C_(k-j),
    C_k = -(1/k) sum_(j=1..k) j X_j S_(k-j) of xi, psi and th; the stops' E_k = (b/k)
    sum_(j=1..k) j Q_j E_(k-j) of E = exp(b (q - c)) (section 6; the second exponential has the
    rate -b), the sums only; the velocity products u0 u1, u1 u1, u0 u0. Each sum adds its terms
    with j ascending. Inlined: constant flags give a copy of the loop without their branches.
    """
    ax = bx = ay = by = az = bz = 0.0
    sh0 = sl0 = sh1 = sl1 = 0.0
    w1 = U[0, 0] * U[1, k]
    w2 = U[1, 0] * U[1, k]
    w3 = U[0, 0] * U[0, k]
    for j in range(1, k + 1):
        i = k - j
        # j Q_j = U_(j-1) (Q is the integral of U).
        jx, jy = U[0, j - 1], U[1, j - 1]
        jz = jx + jy
        ax += jx * W[_C_XI, i]
        bx += jx * W[_S_XI, i]
        ay += jy * W[_C_PS, i]
        by += jy * W[_S_PS, i]
        az += jz * W[_C_TH, i]
        bz += jz * W[_S_TH, i]
        if stops0:
            sh0 += jx * W[_EH0, i]
            sl0 += jx * W[_EL0, i]
        if stops1:
            sh1 += jy * W[_EH1, i]
            sl1 += jy * W[_EL1, i]
        w1 += U[0, j] * U[1, i]
        w2 += U[1, j] * U[1, i]
        w3 += U[0, j] * U[0, i]
    return ax, bx, ay, by, az, bz, sh0, sl0, sh1, sl1, w1, w2, w3


@njit(cache=True, inline='always')
def _sums_new(k, W, tilted, coupled):
    """
    Return the sums of order k of :func:`taylor` with the new coefficients, in one pass.

    The velocity terms of c1..c3 (DESIGN.md section 2; e5 and e6 only for a tilted axis,
    sin alpha != 0) and sum_(m=1..k) M_m A_(k-m) of M(q) q'' from the higher coefficients of M
    (A_n the coefficients of du/dt; those of M12, M13 and M23 only when ``coupled``: not the
    published variant). Inlined as :func:`_sums_below`.
    """
    e1 = W[_S_PS, 0] * W[_P1, k]
    e2 = W[_S_PS, 0] * W[_W3, k]
    e3 = W[_S_XI, 0] * W[_W3, k]
    e4 = W[_S_TH, 0] * W[_W4, k]
    e5 = W[_C_XI, 0] * W[_W3, k]
    e6 = W[_C_TH, 0] * W[_W4, k]
    m0 = m1 = m2 = 0.0
    for j in range(1, k + 1):
        i = k - j
        e1 += W[_S_PS, j] * W[_P1, i]
        e2 += W[_S_PS, j] * W[_W3, i]
        e3 += W[_S_XI, j] * W[_W3, i]
        e4 += W[_S_TH, j] * W[_W4, i]
        if tilted:
            e5 += W[_C_XI, j] * W[_W3, i]
            e6 += W[_C_TH, j] * W[_W4, i]
        a0, a1, a2 = W[_UA0, i + 1], W[_UA1, i + 1], W[_UA2, i + 1]
        m0 += 2.0 * W[_DM12, j] * a0
        if coupled:
            m0 += W[_DM12, j] * a1 + W[_DM13, j] * a2
            m1 += W[_DM12, j] * a0 + W[_DM23, j] * a2
            m2 += W[_DM13, j] * a0 + W[_DM23, j] * a1
    return e1, e2, e3, e4, e5, e6, m0, m1, m2


@njit(cache=True)
def taylor(x, t, left, order, p, pieces, points, Q, U, W, F):
    """
    Compute the transforms Q[i, 0..order], U[i, 0..order] of q and u about t.

    Shapes: x (6,), Q and U (3, order+1), W work (WORK_ROWS + 2 P, order+1), F (channels,
    order+1).
    With order 1, U[:, 1] is du/dt: the right-hand side the RK4 steps use.

    Products with an input that is zero over the whole expansion (no activation, no force on a
    point, sin alpha = 0) are skipped: with finite coefficients they add exactly zero. The sums
    of one order are grouped in two passes over j (each sum still adds its terms with j
    ascending): those over the coefficients below the order, then those with the new ones.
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
    stops0, stops1 = am0 != 0.0, am1 != 0.0
    a = m_n * length / 2.0 + m_h * length
    mlh = m_h * length * h
    mh = m_h * h
    ca, sa = math.cos(alpha), math.sin(alpha)
    # sin alpha = 0 and a full M (the defaults) as a constant: no branch in _sums_new's loop.
    plain = sa == 0.0 and not published
    inputs(pieces, t, left, order, F)
    for i in range(3):
        Q[i, 0] = x[i]
        U[i, 0] = x[3 + i]
    act_live = _live(F, 3, order)
    n_pts = points.shape[0]
    # Bits 3j, 3j+1, 3j+2: force x, force z, moment of point j act in this expansion (tested
    # once here, not at every order; points past the 21st count as acting).
    live_mask = 0
    for j in range(min(n_pts, _MASKED_POINTS)):
        for c in range(3):
            if _live(F, 4 + 3 * j + c, order):
                live_mask |= 1 << (3 * j + c)
    for k in range(order):
        W[_TH, k] = Q[0, k] + Q[1, k]
        if k == 0:
            # sin, cos and the stops' exponentials of the series' first terms.
            q0, q1 = Q[0, 0], Q[1, 0]
            W[_S_XI, 0], W[_C_XI, 0] = math.sin(q0), math.cos(q0)
            W[_S_PS, 0], W[_C_PS, 0] = math.sin(q1), math.cos(q1)
            # sin and cos of th = xi + psi by the addition formulas (to rounding).
            W[_S_TH, 0] = W[_S_XI, 0] * W[_C_PS, 0] + W[_C_XI, 0] * W[_S_PS, 0]
            W[_C_TH, 0] = W[_C_XI, 0] * W[_C_PS, 0] - W[_S_XI, 0] * W[_S_PS, 0]
            if stops0:
                W[_EH0, 0] = math.exp(b0 * (q0 - hi0))
                W[_EL0, 0] = math.exp(b0 * (lo0 - q0))
            if stops1:
                W[_EH1, 0] = math.exp(b1 * (q1 - hi1))
                W[_EL1, 0] = math.exp(b1 * (lo1 - q1))
            w1 = U[0, 0] * U[1, 0]
            w2 = U[1, 0] * U[1, 0]
            w3 = U[0, 0] * U[0, 0]
        else:
            # The sums over the coefficients below k (sin/cos, stops, velocity products); both
            # stops on (the usual case) as a constant: its copy of the loop has no branch.
            if stops0 and stops1:
                ax, bx, ay, by, az, bz, sh0, sl0, sh1, sl1, w1, w2, w3 = _sums_below(
                    k, U, W, True, True)
            else:
                ax, bx, ay, by, az, bz, sh0, sl0, sh1, sl1, w1, w2, w3 = _sums_below(
                    k, U, W, stops0, stops1)
            inv = 1.0 / k
            W[_S_XI, k], W[_C_XI, k] = ax * inv, -bx * inv
            W[_S_PS, k], W[_C_PS, k] = ay * inv, -by * inv
            W[_S_TH, k], W[_C_TH, k] = az * inv, -bz * inv
            if stops0:
                W[_EH0, k] = b0 * inv * sh0
                W[_EL0, k] = -b0 * inv * sl0
            if stops1:
                W[_EH1, k] = b1 * inv * sh1
                W[_EL1, k] = -b1 * inv * sl1
        W[_W3, k] = w3
        W[_P1, k] = 2.0 * w1 + w2
        W[_W4, k] = w3 + W[_P1, k]
        if k == 0:
            # M(q(t_n)), DESIGN.md section 2, and its inverse (symmetric 3x3 by cofactors).
            c_ps0 = W[_C_PS, 0]
            m11 = h_zz + n_zz + m_n * length ** 2 / 4.0 + m_h * (length ** 2 + h ** 2) \
                + 2.0 * mlh * c_ps0
            m22 = h_zz + m_h * h ** 2
            m33 = m_tot
            if published:
                m12 = m13 = m23 = 0.0
            else:
                m12 = h_zz + m_h * h ** 2 + mlh * c_ps0
                m23 = mh * (W[_C_TH, 0] * ca - W[_S_TH, 0] * sa)
                m13 = a * (W[_C_XI, 0] * ca - W[_S_XI, 0] * sa) + m23
            i11 = m22 * m33 - m23 * m23
            i12 = m13 * m23 - m12 * m33
            i13 = m12 * m23 - m13 * m22
            i22 = m11 * m33 - m13 * m13
            i23 = m12 * m13 - m11 * m23
            i33 = m11 * m22 - m12 * m12
            det = m11 * i11 + m12 * i12 + m13 * i13
            inv_det = 1.0 / det
            i11 *= inv_det
            i12 *= inv_det
            i13 *= inv_det
            i22 *= inv_det
            i23 *= inv_det
            i33 *= inv_det
        else:
            W[_DM12, k] = mlh * W[_C_PS, k]
            if not published:
                W[_DM23, k] = mh * (W[_C_TH, k] * ca - W[_S_TH, k] * sa)
                W[_DM13, k] = a * (W[_C_XI, k] * ca - W[_S_XI, k] * sa) + W[_DM23, k]
        # The sums with the new coefficients: the velocity terms c1..c3 (DESIGN.md section 2)
        # and sum_(m=1..k) M_m A_(k-m) of M(q) q'' from the higher coefficients of M (A_n the
        # coefficients of du/dt).
        if plain:
            e1, e2, e3, e4, e5, e6, m0, m1, m2 = _sums_new(k, W, False, True)
        else:
            e1, e2, e3, e4, e5, e6, m0, m1, m2 = _sums_new(k, W, sa != 0.0, not published)
        c1 = -mlh * e1
        c2 = mlh * e2
        # sin(x + alpha) = sin x cos alpha + cos x sin alpha, coefficient-wise.
        if sa != 0.0:
            c3 = -a * (ca * e3 + sa * e5) - mh * (ca * e4 + sa * e6)
        else:
            c3 = -a * (ca * e3) - mh * (ca * e4)
        delta = 1.0 if k == 0 else 0.0
        # Gravity (DESIGN.md section 2, G) and joints (paper eq. 18), both absent when published.
        r0 = F[0, k] - c1 + a * g * W[_S_XI, k] + mh * g * W[_S_TH, k]
        r1 = F[1, k] - c2 + mh * g * W[_S_TH, k]
        r2 = F[2, k] - c3 - delta * m_tot * g * sa
        r0 -= k0 * (Q[0, k] - delta * q00) + d0 * U[0, k]
        r1 -= k1 * (Q[1, k] - delta * q01) + d1 * U[1, k]
        r2 -= k2 * (Q[2, k] - delta * q02) + d2 * U[2, k]
        # Range-of-motion stops (DESIGN.md section 6): tau = -a [exp(b (q - q_max))
        # - exp(b (q_min - q))].
        if stops0:
            r0 -= am0 * (W[_EH0, k] - W[_EL0, k])
        if stops1:
            r1 -= am1 * (W[_EH1, k] - W[_EL1, k])
        # Muscle activation u(t) adds u K_a (q - q0) + u D_a qdot on the two neck joints.
        if act_live:
            aq0 = au0 = aq1 = au1 = 0.0
            for j in range(k + 1):
                i = k - j
                aq0 += F[3, j] * Q[0, i]
                au0 += F[3, j] * U[0, i]
                aq1 += F[3, j] * Q[1, i]
                au1 += F[3, j] * U[1, i]
            r0 -= ka0 * (aq0 - q00 * F[3, k]) + da0 * au0
            r1 -= ka1 * (aq1 - q01 * F[3, k]) + da1 * au1
        # Point loads through J(q)^T f (paper eq. 20, DESIGN.md section 2).
        for j in range(n_pts):
            base = 4 + 3 * j
            live = 7 if j >= _MASKED_POINTS else (live_mask >> (3 * j)) & 7
            if live == 0:
                continue
            d, r = points[j, 0], points[j, 1]
            fwx, fwz = WORK_ROWS + 2 * j, WORK_ROWS + 1 + 2 * j
            if points[j, 2] > 0.5:
                # head frame axes in (x, z): x_h = (cos th, -sin th), z_h = (sin th, cos th)
                xc = zs = xs = zc = 0.0
                for n in range(k + 1):
                    i = k - n
                    xc += F[base, n] * W[_C_TH, i]
                    zs += F[base + 1, n] * W[_S_TH, i]
                    xs += F[base, n] * W[_S_TH, i]
                    zc += F[base + 1, n] * W[_C_TH, i]
                W[fwx, k] = xc + zs
                W[fwz, k] = -xs + zc
                live = live | 3
            else:
                W[fwx, k] = F[base, k]
                W[fwz, k] = F[base + 1, k]
            # The world-frame force against the head axis and the neck (J(q)^T f); a force
            # component that is zero over the expansion adds exactly zero.
            xc = xs = zs = zc = xn = zn = 0.0
            if live & 1:
                for n in range(k + 1):
                    i = k - n
                    xc += W[fwx, n] * W[_C_TH, i]
                    xs += W[fwx, n] * W[_S_TH, i]
                    xn += W[fwx, n] * W[_C_XI, i]
            if live & 2:
                for n in range(k + 1):
                    i = k - n
                    zs += W[fwz, n] * W[_S_TH, i]
                    zc += W[fwz, n] * W[_C_TH, i]
                    zn += W[fwz, n] * W[_S_XI, i]
            if r == 0.0:
                xs = zc = 0.0
            head = d * (xc - zs) - r * (xs + zc) + F[base + 2, k]
            r0 += length * (xn - zn) + head
            r1 += head
            r2 += ca * W[fwx, k] + sa * W[fwz, k]
        r0 -= m0
        r1 -= m1
        r2 -= m2
        acc0 = i11 * r0 + i12 * r1 + i13 * r2
        acc1 = i12 * r0 + i22 * r1 + i23 * r2
        acc2 = i13 * r0 + i23 * r1 + i33 * r2
        inv = 1.0 / (k + 1)
        Q[0, k + 1] = U[0, k] * inv
        Q[1, k + 1] = U[1, k] * inv
        Q[2, k + 1] = U[2, k] * inv
        U[0, k + 1] = acc0 * inv
        U[1, k + 1] = acc1 * inv
        U[2, k + 1] = acc2 * inv
        W[_UA0, k + 1] = acc0
        W[_UA1, k + 1] = acc1
        W[_UA2, k + 1] = acc2
