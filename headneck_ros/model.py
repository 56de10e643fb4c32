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
The head-neck model in closed form (DESIGN.md sections 1-3).

Notation as in pydy: state x = (q, u), q = (xi, psi, chi) in (rad, rad, m), u = dq/dt;
``M(q, p) du/dt = F(q, u, t, r, p)`` with p the ModelParams and r the loads. Frames follow
REP 103 (x forward, z up; rotations about +y tip +z toward +x).

These numpy functions are the readable reference: the scipy solver integrates them, and the
tests check them against a sympy.physics.mechanics derivation. The DTM and RK4 kernels in
:mod:`headneck_ros.dtm` implement the same equations as Taylor-coefficient recurrences.
"""

from headneck_ros import loads as loads_mod
from numba import njit
import numpy as np


def kernel_parameters(model):
    """
    Return the parameter vector of the compiled kernels (layout in headneck_ros.dtm).

    The head carries its load (DESIGN.md section 2). The published variant (section 3) has no
    gravity, no joint spring-dampers and alpha = 0.
    """
    m_h, h, h_zz = model.head_with_load()
    published = model.variant == 'published'
    zero3 = (0.0, 0.0, 0.0)
    return np.array([
        m_h, model.neck_mass, model.neck_length, h, h_zz, model.neck_inertia,
        0.0 if published else model.gravity,
        0.0 if published else model.torso_axis_angle,
        model.total_mass,
        *(zero3 if published else model.stiffness),
        *(zero3 if published else model.damping),
        *model.rest_position,
        *model.active_stiffness, *model.active_damping,
        1.0 if published else 0.0,
    ], dtype=float)


def _unpack(p):
    return p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]


def mass_matrix(q, p):
    """M(q), DESIGN.md section 2 (diagonal for the published variant, eqs. 36-38)."""
    m_h, m_n, length, h, h_zz, n_zz, _, alpha, m_tot = _unpack(p)
    xi, psi = q[0], q[1]
    a = m_n * length / 2 + m_h * length
    m11 = h_zz + n_zz + m_n * length ** 2 / 4 + m_h * (length ** 2 + h ** 2
                                                       + 2 * length * h * np.cos(psi))
    m22 = h_zz + m_h * h ** 2
    if p[22] > 0.5:
        return np.diag([m11, m22, m_tot])
    m12 = h_zz + m_h * (h ** 2 + length * h * np.cos(psi))
    m23 = m_h * h * np.cos(xi + psi + alpha)
    m13 = a * np.cos(xi + alpha) + m23
    return np.array([[m11, m12, m13], [m12, m22, m23], [m13, m23, m_tot]])


def velocity_terms(q, u, p):
    """c(q, u): Coriolis and centrifugal terms, DESIGN.md section 2 (eqs. 39-41 corrected)."""
    m_h, m_n, length, h, _, _, _, alpha, _ = _unpack(p)
    xi, psi = q[0], q[1]
    dxi, dpsi = u[0], u[1]
    a = m_n * length / 2 + m_h * length
    mlh = m_h * length * h
    return np.array([
        -mlh * np.sin(psi) * (2 * dxi * dpsi + dpsi ** 2),
        mlh * np.sin(psi) * dxi ** 2,
        -a * np.sin(xi + alpha) * dxi ** 2
        - m_h * h * np.sin(xi + psi + alpha) * (dxi + dpsi) ** 2,
    ])


def gravity_terms(q, p):
    """G(q) = dP/dq, DESIGN.md section 2."""
    m_h, m_n, length, h, _, _, g, alpha, m_tot = _unpack(p)
    xi, psi = q[0], q[1]
    a = m_n * length / 2 + m_h * length
    return np.array([
        -a * g * np.sin(xi) - m_h * g * h * np.sin(xi + psi),
        -m_h * g * h * np.sin(xi + psi),
        m_tot * g * np.sin(alpha),
    ])


def joint_torques(q, u, p, activation=0.0):
    """Visco-elastic joint torques -K (q - q0) - D u (paper eq. 18) plus muscle activation."""
    k = p[9:12].copy()
    d = p[12:15].copy()
    k[:2] += activation * p[18:20]
    d[:2] += activation * p[20:22]
    return -k * (q - p[15:18]) - d * u


def point_jacobian(q, p, d, r):
    """
    J_p(q): d(point)/dq of a head point at (d, r) (DESIGN.md section 2), shape (2, 3).

    Rows are the x and z components; columns xi, psi, chi.
    """
    length, alpha = p[2], p[7]
    xi, th = q[0], q[0] + q[1]
    dpsi = np.array([d * np.cos(th) - r * np.sin(th), -d * np.sin(th) - r * np.cos(th)])
    dxi = np.array([length * np.cos(xi), -length * np.sin(xi)]) + dpsi
    return np.column_stack([dxi, dpsi, [np.cos(alpha), np.sin(alpha)]])


def generalized_loads(q, t, p, compiled):
    """
    Return (F(t) + J(q)^T f(t), activation) at t from CompiledLoads.

    Evaluates the pieces directly (not through their transforms), an independent path
    from the kernels.
    """
    values = np.zeros(compiled.n_channels)
    for ch, start, end, kind, c0, c1, c2, c3 in compiled.pieces:
        if start <= t < end:
            s = t - start
            if kind == loads_mod.POLY:
                values[int(ch)] += c0 + c1 * s + c2 * s ** 2 + c3 * s ** 3
            else:
                values[int(ch)] += c0 * np.sin(c1 * s + c2)
    tau = values[:3].copy()
    th = q[0] + q[1]
    for j, (d, r, frame) in enumerate(compiled.points):
        fx, fz, my = values[4 + 3 * j: 7 + 3 * j]
        if frame > 0.5:
            fx, fz = fx * np.cos(th) + fz * np.sin(th), -fx * np.sin(th) + fz * np.cos(th)
        tau += point_jacobian(q, p, d, r).T @ np.array([fx, fz])
        tau[:2] += my
    return tau, values[loads_mod.ACTIVATION]


def rhs(t, x, p, compiled):
    """dx/dt of the state x = (q, u): the equations of motion of DESIGN.md section 2."""
    q, u = x[:3], x[3:]
    tau, activation = generalized_loads(q, t, p, compiled)
    force = tau + joint_torques(q, u, p, activation) - velocity_terms(q, u, p) \
        - gravity_terms(q, p)
    return np.concatenate([u, np.linalg.solve(mass_matrix(q, p), force)])


def head_kinematics(q, u, du, p):
    """
    Head kinematics from q, u, du/dt (arrays (n, 3)); returns a dict of (n,) arrays.

    Head COM p_H = chi e + L u(xi) + h u(xi + psi) (DESIGN.md section 1); its acceleration is
    chi'' e + L (xi'' u'(xi) - xi'^2 u(xi)) + h (th'' u'(th) - th'^2 u(th)), th = xi + psi,
    with u(a) = (sin a, cos a), u'(a) = (cos a, -sin a). Kinematic, without gravity.
    """
    out = _head_kinematics(q, u, du, p[2], p[3], p[7])
    return dict(zip(('head_vx', 'head_vz', 'head_ax', 'head_az', 'head_omega', 'head_alpha'),
                    out.T))


@njit(cache=True)
def _head_kinematics(q, u, du, length, h, alpha):
    # Compiled: it runs at every instant the simulator publishes. Components of u(a) and u'(a)
    # written out; rows of the result: vx, vz, ax, az, omega, angular acceleration.
    n = q.shape[0]
    out = np.empty((n, 6))
    ex, ez = np.cos(alpha), np.sin(alpha)
    for i in range(n):
        xi, th = q[i, 0], q[i, 0] + q[i, 1]
        dxi, dth = u[i, 0], u[i, 0] + u[i, 1]
        ddxi, ddth = du[i, 0], du[i, 0] + du[i, 1]
        s_xi, c_xi, s_th, c_th = np.sin(xi), np.cos(xi), np.sin(th), np.cos(th)
        out[i, 0] = u[i, 2] * ex + length * dxi * c_xi + h * dth * c_th
        out[i, 1] = u[i, 2] * ez - length * dxi * s_xi - h * dth * s_th
        out[i, 2] = du[i, 2] * ex + length * (ddxi * c_xi - dxi * dxi * s_xi) \
            + h * (ddth * c_th - dth * dth * s_th)
        out[i, 3] = du[i, 2] * ez - length * (ddxi * s_xi + dxi * dxi * c_xi) \
            - h * (ddth * s_th + dth * dth * c_th)
        out[i, 4] = dth
        out[i, 5] = ddth
    return out


def linkage_points(q, p):
    """
    Return the torso joint, head-neck joint and head COM of q (3,) as (x, z) pairs, m.

    DESIGN.md section 1: chi e, chi e + L u(xi), chi e + L u(xi) + h u(xi + psi).
    """
    length, h, alpha = p[2], p[3], p[7]
    xi, th = q[0], q[0] + q[1]
    base = (q[2] * np.cos(alpha), q[2] * np.sin(alpha))
    joint = (base[0] + length * np.sin(xi), base[1] + length * np.cos(xi))
    head = (joint[0] + h * np.sin(th), joint[1] + h * np.cos(th))
    return base, joint, head


def energy(x, p):
    """Kinetic + gravity + joint-spring energy of the state(s) x, (6,) or (n, 6)."""
    x = np.atleast_2d(x)
    m_h, m_n, length, h, _, _, g, alpha, m_tot = _unpack(p)
    out = np.empty(x.shape[0])
    for i, row in enumerate(x):
        q, u = row[:3], row[3:]
        kinetic = 0.5 * u @ mass_matrix(q, p) @ u
        # P of DESIGN.md section 2.
        potential = g * (m_n * length / 2 * np.cos(q[0]) + m_h * (length * np.cos(q[0])
                         + h * np.cos(q[0] + q[1])) + m_tot * q[2] * np.sin(alpha))
        spring = 0.5 * np.sum(p[9:12] * (q - p[15:18]) ** 2)
        out[i] = kinetic + potential + spring
    return out
