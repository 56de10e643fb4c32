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
``M(q, p) du/dt = F(q, u, t, r, p)`` with p the parameters and r the loads. Frames follow
REP 103 (x forward, z up; rotations about +y tip +z toward +x). The joints of q, in this order,
are :data:`headneck_ros.params.JOINT_NAMES` (``neck_flexion``, ``head_flexion``,
``torso_translation``); p is the vector of :func:`kernel_parameters`, indexed by the ``P_*``
constants of :mod:`headneck_ros.transforms`.

These numpy functions are the readable reference: the scipy solver integrates them, and the
tests check them against a sympy.physics.mechanics derivation. The DTM and RK4 kernels
(:mod:`headneck_ros.transforms`) implement the same equations as Taylor-coefficient
recurrences. The head kinematics, joint torques and upper-neck loads (DESIGN.md section 6) at
output instants are compiled (:func:`outputs`): they run at every instant the simulator
publishes.
"""

import functools

from headneck_ros import loads as loads_mod
from headneck_ros.load_transforms import inputs
from headneck_ros.transforms import (P_ACTIVE_DAMPING, P_ACTIVE_STIFFNESS, P_AXIS_ANGLE,
                                     P_DAMPING, P_GRAVITY, P_HEAD_COM, P_HEAD_INERTIA,
                                     P_HEAD_MASS, P_NECK_INERTIA, P_NECK_LENGTH, P_NECK_MASS,
                                     P_PUBLISHED, P_REST, P_ROM_MAX, P_ROM_MIN, P_ROM_MOMENT,
                                     P_ROM_RATE, P_SIZE, P_STIFFNESS, P_TOTAL_MASS)
from numba import njit
import numpy as np

KINEMATICS = ('head_ax', 'head_az', 'head_vx', 'head_vz', 'head_omega', 'head_alpha')
"""Columns of the head kinematics of :func:`head_kinematics` and :func:`outputs`."""
NECK_LOADS = ('neck_shear', 'neck_axial', 'neck_moment')
"""Columns of the upper-neck loads of :func:`outputs` (N, N, N m; DESIGN.md section 6)."""


def kernel_parameters(model):
    """
    Return the parameter vector p of ``model`` (params.ModelParams), indexed by the P_* constants.

    The head carries its load (DESIGN.md section 2). The published variant (section 3) has no
    gravity, no joint terms and alpha = 0: no spring-dampers, no range-of-motion stops and no
    muscle activation (activation scales joint terms, so it has nothing to act on there). A new
    array each call (a copy of the one built for equal parameters).
    """
    return _kernel_parameters(model).copy()


@functools.lru_cache(maxsize=64)
def _kernel_parameters(model):
    m_h, h, h_zz = model.head_with_load()
    published = model.variant == 'published'
    p = np.zeros(P_SIZE)
    p[P_HEAD_MASS], p[P_NECK_MASS], p[P_NECK_LENGTH] = m_h, model.neck_mass, model.neck_length
    p[P_HEAD_COM], p[P_HEAD_INERTIA], p[P_NECK_INERTIA] = h, h_zz, model.neck_inertia
    p[P_TOTAL_MASS] = model.total_mass
    p[P_REST:P_REST + 3] = model.rest_position
    p[P_ROM_MIN:P_ROM_MIN + 2] = model.rom_min
    p[P_ROM_MAX:P_ROM_MAX + 2] = model.rom_max
    p[P_ROM_RATE:P_ROM_RATE + 2] = model.rom_rate
    if published:
        p[P_PUBLISHED] = 1.0
    else:
        p[P_GRAVITY], p[P_AXIS_ANGLE] = model.gravity, model.torso_axis_angle
        p[P_STIFFNESS:P_STIFFNESS + 3] = model.stiffness
        p[P_DAMPING:P_DAMPING + 3] = model.damping
        p[P_ACTIVE_STIFFNESS:P_ACTIVE_STIFFNESS + 2] = model.active_stiffness
        p[P_ACTIVE_DAMPING:P_ACTIVE_DAMPING + 2] = model.active_damping
        p[P_ROM_MOMENT:P_ROM_MOMENT + 2] = model.rom_moment
    return p


def _unpack(p):
    return (p[P_HEAD_MASS], p[P_NECK_MASS], p[P_NECK_LENGTH], p[P_HEAD_COM], p[P_HEAD_INERTIA],
            p[P_NECK_INERTIA], p[P_GRAVITY], p[P_AXIS_ANGLE], p[P_TOTAL_MASS])


def mass_matrix(q, p):
    """M(q), DESIGN.md section 2 (diagonal for the published variant, eqs. 36-38)."""
    m_h, m_n, length, h, h_zz, n_zz, _, alpha, m_tot = _unpack(p)
    xi, psi = q[0], q[1]
    a = m_n * length / 2 + m_h * length
    m11 = h_zz + n_zz + m_n * length ** 2 / 4 + m_h * (length ** 2 + h ** 2
                                                       + 2 * length * h * np.cos(psi))
    m22 = h_zz + m_h * h ** 2
    if p[P_PUBLISHED] > 0.5:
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
    """
    Joint torques: visco-elastic -K (q - q0) - D u (paper eq. 18), activation and stops.

    Activation a adds -a (K_a (q - q0) + D_a u) on the neck and head joints; the range-of-motion
    stops add -a_i [exp(b_i (q_i - q_max,i)) - exp(b_i (q_min,i - q_i))] there (DESIGN.md
    section 6). ``q``, ``u`` (3,) or (n, 3), ``activation`` a number or (n,); the result has the
    shape of ``q``.
    """
    q, u = np.asarray(q, dtype=float), np.asarray(u, dtype=float)
    out = np.empty(np.broadcast_shapes(q.shape, u.shape))
    act = np.broadcast_to(np.asarray(activation, dtype=float), out.shape[:-1])
    _joint_torques(q.reshape(-1, 3), u.reshape(-1, 3), act.reshape(-1), 0, *_joint_args(p),
                   out.reshape(-1, 3))
    return out


def _joint_args(p):
    return (p[P_STIFFNESS:P_STIFFNESS + 3], p[P_DAMPING:P_DAMPING + 3], p[P_REST:P_REST + 3],
            p[P_ACTIVE_STIFFNESS:P_ACTIVE_STIFFNESS + 2],
            p[P_ACTIVE_DAMPING:P_ACTIVE_DAMPING + 2], p[P_ROM_MIN:P_ROM_MIN + 2],
            p[P_ROM_MAX:P_ROM_MAX + 2], p[P_ROM_MOMENT:P_ROM_MOMENT + 2],
            p[P_ROM_RATE:P_ROM_RATE + 2])


@njit(cache=True)
def _joint_torques(q, u, act, first, k, d, q0, k_a, d_a, q_min, q_max, a_rom, b_rom, out):
    # Rows of joint_torques, its columns from ``first`` on (those before: NaN). The parameters
    # come as arguments, not as P_* globals: numba would freeze those into this file's cache.
    for i in range(q.shape[0]):
        for j in range(first):
            out[i, j] = np.nan
        for j in range(first, 3):
            out[i, j] = -k[j] * (q[i, j] - q0[j]) - d[j] * u[i, j]
        for j in range(first, 2):
            if act[i] != 0.0:
                out[i, j] -= act[i] * (k_a[j] * (q[i, j] - q0[j]) + d_a[j] * u[i, j])
            if a_rom[j] != 0.0:
                out[i, j] -= a_rom[j] * (np.exp(b_rom[j] * (q[i, j] - q_max[j]))
                                         - np.exp(b_rom[j] * (q_min[j] - q[i, j])))


def point_jacobian(q, p, d, r):
    """
    J_p(q): d(point)/dq of a head point at (d, r) (DESIGN.md section 2), shape (2, 3).

    Rows are the x and z components; columns xi, psi, chi.
    """
    length, alpha = p[P_NECK_LENGTH], p[P_AXIS_ANGLE]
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
    out = np.empty((q.shape[0], 6))
    trig = np.empty((q.shape[0], 4))
    _trig(q, trig)
    _head_kinematics(q, u, du, trig, p[P_NECK_LENGTH], p[P_HEAD_COM], p[P_AXIS_ANGLE], out)
    return dict(zip(KINEMATICS, out.T))


def outputs(x, du, t, p, compiled):
    """
    Return (joint torques (n, 3), head kinematics (n, 6), neck loads (n, 3)) at ``t`` (n,).

    Compiled, in one pass. ``x`` (n, 6) and ``du`` (n, 3) are the solution there; the activation
    of the loads (loads.CompiledLoads) enters the joint torques, their point forces the neck
    loads. The formulas are those of :func:`joint_torques` and :func:`head_kinematics`; the
    columns are KINEMATICS and NECK_LOADS.

    Neck loads (DESIGN.md section 6): the load that the head applies to the neck at the
    head-neck joint, in head axes x_head = (cos th, -sin th), z_head = (sin th, cos th),
    th = xi + psi. R = m_H a_COM - m_H g_vec - f_ext is the force of the neck on the head
    (g_vec = (0, -g); a_COM the kinematic head COM acceleration; m_H with the carried load;
    f_ext the sum of the point loads, head-frame ones turned to world axes as in
    :func:`generalized_loads`); the neck carries -R: ``neck_shear`` = -R . x_head (N, forward
    +), ``neck_axial`` = -R . z_head (N, tension +). ``neck_moment`` = -tau_psi (N m, flexion
    +), tau_psi the joint torque on psi (column 1 of the joint torques).
    """
    n = x.shape[0]
    effort, kin, neck = np.empty((n, 3)), np.empty((n, 6)), np.empty((n, 3))
    _outputs(x, du, t, compiled.pieces, compiled.points, compiled.n_channels,
             loads_mod.ACTIVATION, loads_mod.FIRST_POINT, p[P_NECK_LENGTH], p[P_HEAD_COM],
             p[P_AXIS_ANGLE], p[P_HEAD_MASS], p[P_GRAVITY], effort, kin, neck, 0,
             *_joint_args(p))
    return effort, kin, neck


@njit(cache=True)
def _outputs(x, du, t, pieces, points, n_channels, channel, first, length, h, alpha, m_h, g,
             effort, kin, neck, first_joint, *joint):
    # ``joint``: _joint_args(p) for _joint_torques; ``first_joint`` 1: the sweep's (head only).
    q, u = x[:, :3], x[:, 3:]
    n, n_pts = t.shape[0], points.shape[0]
    act = np.zeros(n)
    force = np.zeros((n, 2))
    trig = np.empty((n, 4))  # sin and cos of xi and th = xi + psi, for the passes below
    _trig(q, trig)
    if n_pts > 0 or (pieces[:, 0] == channel).any():
        # The activation and the point forces at each instant in the pieces' span (0 outside):
        # their order-0 transforms; head-frame forces turned to world axes (generalized_loads).
        values = np.empty((n_channels, 1))
        lo, hi = (pieces[:, 1].min(), pieces[:, 2].max()) if pieces.shape[0] else (1.0, 0.0)
        for i in range(n):
            if not lo <= t[i] < hi:
                continue
            inputs(pieces, t[i], False, 0, values)
            act[i] = values[channel, 0]
            s_th, c_th = trig[i, 2], trig[i, 3]
            for j in range(n_pts):
                fx, fz = values[first + 3 * j, 0], values[first + 3 * j + 1, 0]
                if points[j, 2] > 0.5:
                    fx, fz = fx * c_th + fz * s_th, -fx * s_th + fz * c_th
                force[i, 0] += fx
                force[i, 1] += fz
    _joint_torques(q, u, act, first_joint, *joint, effort)
    _head_kinematics(q, u, du, trig, length, h, alpha, kin)
    _neck_loads(trig, kin, force, effort, m_h, g, neck)


@njit(cache=True)
def _trig(q, out):
    # Columns sin xi, cos xi, sin th, cos th of th = xi + psi.
    for i in range(q.shape[0]):
        xi, th = q[i, 0], q[i, 0] + q[i, 1]
        out[i, 0], out[i, 1] = np.sin(xi), np.cos(xi)
        out[i, 2], out[i, 3] = np.sin(th), np.cos(th)


@njit(cache=True)
def _neck_loads(trig, kin, force, effort, m_h, g, out):
    # DESIGN.md section 6 (see outputs): -R in head axes, and -tau_psi. Columns: NECK_LOADS.
    for i in range(trig.shape[0]):
        s_th, c_th = trig[i, 2], trig[i, 3]
        rx = m_h * kin[i, 0] - force[i, 0]
        rz = m_h * (kin[i, 1] + g) - force[i, 1]
        out[i, 0] = -(rx * c_th - rz * s_th)
        out[i, 1] = -(rx * s_th + rz * c_th)
        out[i, 2] = -effort[i, 1]


@njit(cache=True)
def _head_kinematics(q, u, du, trig, length, h, alpha, out):
    # Components of u(a) and u'(a) written out (trig: _trig of q); columns of out: KINEMATICS.
    n = q.shape[0]
    ex, ez = np.cos(alpha), np.sin(alpha)
    for i in range(n):
        dxi, dth = u[i, 0], u[i, 0] + u[i, 1]
        ddxi, ddth = du[i, 0], du[i, 0] + du[i, 1]
        s_xi, c_xi, s_th, c_th = trig[i, 0], trig[i, 1], trig[i, 2], trig[i, 3]
        out[i, 0] = du[i, 2] * ex + length * (ddxi * c_xi - dxi * dxi * s_xi) \
            + h * (ddth * c_th - dth * dth * s_th)
        out[i, 1] = du[i, 2] * ez - length * (ddxi * s_xi + dxi * dxi * c_xi) \
            - h * (ddth * s_th + dth * dth * c_th)
        out[i, 2] = u[i, 2] * ex + length * dxi * c_xi + h * dth * c_th
        out[i, 3] = u[i, 2] * ez - length * dxi * s_xi - h * dth * s_th
        out[i, 4] = dth
        out[i, 5] = ddth


def linkage_points(q, p):
    """
    Return the torso joint, head-neck joint and head COM of q (3,) as (x, z) pairs, m.

    DESIGN.md section 1: chi e, chi e + L u(xi), chi e + L u(xi) + h u(xi + psi).
    """
    length, h, alpha = p[P_NECK_LENGTH], p[P_HEAD_COM], p[P_AXIS_ANGLE]
    xi, th = q[0], q[0] + q[1]
    base = (q[2] * np.cos(alpha), q[2] * np.sin(alpha))
    joint = (base[0] + length * np.sin(xi), base[1] + length * np.cos(xi))
    head = (joint[0] + h * np.sin(th), joint[1] + h * np.cos(th))
    return base, joint, head


def energy(x, p):
    """Kinetic + gravity + joint-spring + stop energy of the state(s) x, (6,) or (n, 6)."""
    x = np.atleast_2d(x)
    m_h, m_n, length, h, _, _, g, alpha, m_tot = _unpack(p)
    out = np.empty(x.shape[0])
    for i, row in enumerate(x):
        q, u = row[:3], row[3:]
        kinetic = 0.5 * u @ mass_matrix(q, p) @ u
        # P of DESIGN.md section 2.
        potential = g * (m_n * length / 2 * np.cos(q[0]) + m_h * (length * np.cos(q[0])
                         + h * np.cos(q[0] + q[1])) + m_tot * q[2] * np.sin(alpha))
        spring = 0.5 * np.sum(p[P_STIFFNESS:P_STIFFNESS + 3] * (q - p[P_REST:P_REST + 3]) ** 2)
        out[i] = kinetic + potential + spring + _stop_energy(q[:2], p)
    return out


def _stop_energy(q, p):
    # (a/b) [exp(b (q - q_max)) + exp(b (q_min - q))]: its -dV/dq is the stop torque.
    a, b = p[P_ROM_MOMENT:P_ROM_MOMENT + 2], p[P_ROM_RATE:P_ROM_RATE + 2]
    on = a != 0.0
    if not on.any():
        return 0.0
    q_min, q_max = p[P_ROM_MIN:P_ROM_MIN + 2], p[P_ROM_MAX:P_ROM_MAX + 2]
    return float(np.sum((a[on] / b[on]) * (np.exp(b[on] * (q[on] - q_max[on]))
                                           + np.exp(b[on] * (q_min[on] - q[on])))))


def rom_overshoot(q, p):
    """
    Return how far (rad, >= 0) the neck and head joints of ``q`` (n, 3) went beyond their range.

    max over the rows of max(q - q_max, q_min - q, 0) per joint (model.rom_min, model.rom_max,
    DESIGN.md section 6), whether or not the stop is on; 0 for no rows. Compiled: every
    solve() result carries it.
    """
    out = np.zeros(2)
    _rom_overshoot(np.asarray(q, dtype=float).reshape(-1, 3), p[P_ROM_MIN:P_ROM_MIN + 2],
                   p[P_ROM_MAX:P_ROM_MAX + 2], out)
    return out


@njit(cache=True)
def _rom_overshoot(q, q_min, q_max, out):
    for i in range(q.shape[0]):
        for j in range(2):
            beyond = max(q[i, j] - q_max[j], q_min[j] - q[i, j])
            if beyond > out[j]:
                out[j] = beyond
