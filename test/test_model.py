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
Tests of the closed-form model against an independent Lagrangian derivation.

The reference is built from the geometry of DESIGN.md section 1 only: the chain torso (particle
on a line at angle alpha) - neck (rigid body, COM at L/2) - head (rigid body, COM at h), with
sympy.physics.mechanics ReferenceFrames, Points, RigidBody and Particle objects; LagrangesMethod
derives ``M(q) q'' = forcing(q, q', t)``. The closed forms of DESIGN.md section 2 (mass matrix,
velocity products, gravity, Jacobian loads) must agree with it to rounding at random states.
The published variant is checked against the paper's printed eqs. 36-41 with the corrections of
DESIGN.md section 3 written out below.
"""

from headneck_ros import loads, model, solvers
from headneck_ros.params import InitialState, ModelParams, RunParams
from headneck_ros.transforms import P_GRAVITY, P_HEAD_COM, P_HEAD_INERTIA, P_HEAD_MASS
import numpy as np
import pytest
import sympy as sm
from sympy.physics import mechanics as me

SYMBOLS = sm.symbols('m_H m_N m_B L h H_zz N_zz g alpha m_L d_L', real=True)


def _derive():
    """
    Derive the head-neck chain with sympy.physics.mechanics (DESIGN.md section 1).

    Returns a dict of lambdified functions of (q, u, parameters, load) where the load is
    (fx_world, fz_world, fx_head, fz_head, moment, d, r).
    """
    m_h, m_n, m_b, length, h, h_zz, n_zz, g, alpha, m_l, d_l = SYMBOLS
    q = me.dynamicsymbols('xi psi chi')
    u = [qi.diff() for qi in q]
    xi, psi, chi = q
    world = me.ReferenceFrame('N')
    # Rotation about +y tips +z toward +x: neck.z = (sin xi, cos xi) in (x, z).
    neck = world.orientnew('A', 'Axis', [xi, world.y])
    head = neck.orientnew('H', 'Axis', [psi, neck.y])
    origin = me.Point('O')
    origin.set_vel(world, 0)
    base = origin.locatenew('B', chi * (sm.cos(alpha) * world.x + sm.sin(alpha) * world.z))
    neck_com = base.locatenew('Ncom', length / 2 * neck.z)
    joint = base.locatenew('J', length * neck.z)
    head_com = joint.locatenew('Hcom', h * head.z)
    carried = joint.locatenew('Lpt', d_l * head.z)
    fxw, fzw, fxh, fzh, moment, d, r = sm.symbols('fxw fzw fxh fzh my d r', real=True)
    load_point = joint.locatenew('P', d * head.z + r * head.x)
    for point in (base, neck_com, joint, head_com, carried, load_point):
        point.set_vel(world, point.pos_from(origin).dt(world))
    torso = me.Particle('torso', base, m_b)
    neck_body = me.RigidBody('neck', neck_com, neck, m_n,
                             (me.inertia(neck, 0, n_zz, 0), neck_com))
    head_body = me.RigidBody('head', head_com, head, m_h,
                             (me.inertia(head, 0, h_zz, 0), head_com))
    load_mass = me.Particle('load', carried, m_l)
    bodies = [torso, neck_body, head_body, load_mass]
    for body in bodies:
        # Gravity g along -z (DESIGN.md section 1).
        height = body.masscenter.pos_from(origin).dot(world.z)
        body.potential_energy = body.mass * g * height
    lagrangian = me.Lagrangian(world, *bodies)
    force = (fxw * world.x + fzw * world.z) + (fxh * head.x + fzh * head.z)
    forces = [(load_point, force), (head, moment * world.y)]
    method = me.LagrangesMethod(lagrangian, q, forcelist=forces, frame=world)
    method.form_lagranges_equations()
    qs, us = sm.symbols('q0:3', real=True), sm.symbols('u0:3', real=True)
    acc = sm.symbols('a0:3', real=True)
    subs = {**{ud.diff(): a for ud, a in zip(u, acc)}, **dict(zip(u, us)),
            **dict(zip(q, qs))}
    mass = method.mass_matrix.subs(subs)
    forcing = method.forcing.subs(subs)
    loads_args = (fxw, fzw, fxh, fzh, moment, d, r)
    zero_loads = dict.fromkeys(loads_args, 0)
    zero_u = dict.fromkeys(us, 0)
    unloaded = forcing.subs(zero_loads)
    gravity = -unloaded.subs(zero_u)
    velocity = -(unloaded - unloaded.subs(zero_u))
    generalized = forcing - unloaded
    head_acc = head_com.pos_from(origin).dt(world).dt(world)
    head_acc = sm.Matrix([head_acc.dot(world.x), head_acc.dot(world.z)]).subs(subs)
    args = (qs, us, acc, SYMBOLS, loads_args)
    return {name: sm.lambdify(args, expr, 'numpy') for name, expr in (
        ('mass', mass), ('velocity', velocity), ('gravity', gravity),
        ('generalized', generalized), ('head_acc', head_acc))}


@pytest.fixture(scope='module')
def reference():
    """Lambdified Lagrangian reference, derived once per module."""
    return _derive()


def _random_model(rng, alpha, load=0.0):
    return ModelParams(head_mass=rng.uniform(3, 5), neck_mass=rng.uniform(0.8, 1.6),
                       body_mass=rng.uniform(50, 120), neck_length=rng.uniform(0.08, 0.15),
                       head_com_offset=rng.uniform(0.04, 0.09),
                       head_inertia=rng.uniform(0.015, 0.035),
                       neck_inertia=rng.uniform(0.001, 0.005), gravity=rng.uniform(9.0, 10.5),
                       torso_axis_angle=alpha, head_load_mass=load,
                       head_load_offset=rng.uniform(0.1, 0.2))


def _symbol_values(m):
    return (m.head_mass, m.neck_mass, m.body_mass, m.neck_length, m.head_com_offset,
            m.head_inertia, m.neck_inertia, m.gravity, m.torso_axis_angle, m.head_load_mass,
            m.head_load_offset)


ALPHAS = (0.0, 0.4, -1.1, np.pi / 2)


@pytest.mark.parametrize('alpha', ALPHAS)
@pytest.mark.parametrize('load_mass', (0.0, 1.5))
def test_full_model_matches_lagrangian(reference, alpha, load_mass):
    """M, c and G of DESIGN.md section 2 (with a carried head load) equal the Lagrangian's."""
    rng = np.random.default_rng(abs(int(100 * alpha)) + int(10 * load_mass) + 7)
    for _ in range(5):
        m = _random_model(rng, alpha, load_mass)
        p = model.kernel_parameters(m)
        q = rng.uniform(-1.5, 1.5, 3)
        u = rng.uniform(-8.0, 8.0, 3)
        args = (q, u, np.zeros(3), _symbol_values(m), (0.0,) * 7)
        m_ref = np.array(reference['mass'](*args), dtype=float)
        c_ref = np.array(reference['velocity'](*args), dtype=float).ravel()
        g_ref = np.array(reference['gravity'](*args), dtype=float).ravel()
        np.testing.assert_allclose(model.mass_matrix(q, p), m_ref, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(model.velocity_terms(q, u, p), c_ref, rtol=1e-12,
                                   atol=1e-12)
        np.testing.assert_allclose(model.gravity_terms(q, p), g_ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize('frame', loads.FRAMES)
@pytest.mark.parametrize('alpha', (0.0, 0.7))
def test_point_force_generalized_load_matches_lagrangian(reference, frame, alpha):
    """J_p(q)^T f plus a head moment (paper eq. 20, DESIGN.md section 2), world and head frames."""
    rng = np.random.default_rng(11 if frame == 'world' else 12)
    for _ in range(5):
        m = _random_model(rng, alpha)
        p = model.kernel_parameters(m)
        q = rng.uniform(-1.5, 1.5, 3)
        fx, fz, my = rng.uniform(-500, 500, 3)
        point = tuple(rng.uniform(-0.1, 0.15, 2))
        value = (fx, fz, my)
        wrench = loads.SampledWrench(times=(0.0, 1.0), values=(value, value), point=point,
                                     frame=frame)
        compiled = loads.compile_loads([wrench], p[P_HEAD_COM])
        tau, activation = model.generalized_loads(q, 0.4, p, compiled)
        world = (fx, fz) if frame == 'world' else (0.0, 0.0)
        head = (fx, fz) if frame == 'head' else (0.0, 0.0)
        load_args = (*world, *head, my, *point)
        ref = np.array(reference['generalized'](q, np.zeros(3), np.zeros(3),
                                                _symbol_values(m), load_args),
                       dtype=float).ravel()
        np.testing.assert_allclose(tau, ref, rtol=1e-12, atol=1e-10)
        assert activation == 0.0


def test_impact_at_com_is_head_com_point(reference):
    """An Impact without a point acts at the head COM h' (with a carried load)."""
    rng = np.random.default_rng(3)
    m = _random_model(rng, 0.3, load=2.0)
    p = model.kernel_parameters(m)
    q = np.array([0.3, -0.4, 0.1])
    impact = loads.Impact(force=(300.0, -120.0), moment=15.0, start=0.0, duration=0.02,
                          shape='rectangle')
    tau, _ = model.generalized_loads(q, 0.01, p, loads.compile_loads([impact], p[P_HEAD_COM]))
    com = m.head_with_load()[1]
    ref = np.array(reference['generalized'](q, np.zeros(3), np.zeros(3), _symbol_values(m),
                                            (300.0, -120.0, 0.0, 0.0, 15.0, com, 0.0)),
                   dtype=float).ravel()
    np.testing.assert_allclose(tau, ref, rtol=1e-12, atol=1e-10)


@pytest.mark.parametrize('alpha', (0.0, 0.9))
def test_head_kinematics_matches_differentiated_position(reference, alpha):
    """Head COM acceleration (DESIGN.md section 1 geometry) equals d^2 p_H / dt^2 of sympy."""
    rng = np.random.default_rng(5)
    m = _random_model(rng, alpha)
    p = model.kernel_parameters(m)
    q = rng.uniform(-1, 1, (4, 3))
    u = rng.uniform(-5, 5, (4, 3))
    du = rng.uniform(-50, 50, (4, 3))
    kin = model.head_kinematics(q, u, du, p)
    for i in range(4):
        ref = np.array(reference['head_acc'](q[i], u[i], du[i], _symbol_values(m),
                                             (0.0,) * 7), dtype=float).ravel()
        np.testing.assert_allclose([kin['head_ax'][i], kin['head_az'][i]], ref, rtol=1e-12,
                                   atol=1e-10)
        np.testing.assert_allclose(kin['head_omega'][i], u[i, 0] + u[i, 1])
        np.testing.assert_allclose(kin['head_alpha'][i], du[i, 0] + du[i, 1])


def _stops(q, m):
    """Return the range-of-motion stop torques of DESIGN.md section 6, written out, (3,)."""
    a, b = np.array(m.rom_moment), np.array(m.rom_rate)
    lo, hi = np.array(m.rom_min), np.array(m.rom_max)
    return np.array([*(-a * (np.exp(b * (q[:2] - hi)) - np.exp(b * (lo - q[:2])))), 0.0])


def test_rhs_solves_the_equations_of_motion():
    """The rhs gives u' with M u' = tau_ext + tau_joint - c - G (DESIGN.md section 2)."""
    rng = np.random.default_rng(9)
    m = ModelParams(torso_axis_angle=0.3, stiffness=(20.0, 5.0, 300.0), damping=(1, 0.5, 40))
    p = model.kernel_parameters(m)
    forcing = loads.ConstantForcing(values=(1.0, -2.0, 30.0))
    compiled = loads.compile_loads([forcing, loads.Activation(0.5)], p[P_HEAD_COM])
    x = rng.uniform(-1, 1, 6)
    q, u = x[:3], x[3:]
    dx = model.rhs(0.1, x, p, compiled)
    np.testing.assert_array_equal(dx[:3], u)
    joint = -(np.array(m.stiffness) + 0.5 * np.array([*m.active_stiffness, 0.0])) * q \
        - (np.array(m.damping) + 0.5 * np.array([*m.active_damping, 0.0])) * u + _stops(q, m)
    lhs = model.mass_matrix(q, p) @ dx[3:] + model.velocity_terms(q, u, p) \
        + model.gravity_terms(q, p)
    np.testing.assert_allclose(lhs, np.array([1.0, -2.0, 30.0]) + joint, rtol=1e-12)


def _printed_published(q, u, m):
    """
    Paper eqs. 36-41 as printed, with the corrections of DESIGN.md section 3 marked.

    Returns (M11, M22, M33, C11, C22, C33) with the paper's sign convention (eq. 35:
    M q'' + C = forcing).
    """
    m_h, m_n, m_b = m.head_mass, m.neck_mass, m.body_mass
    length, h, h_zz, n_zz = m.neck_length, m.head_com_offset, m.head_inertia, m.neck_inertia
    xi, psi = q[0], q[1]
    dxi, dpsi = u[0], u[1]
    # eq. 36 printed: H_zz + N_zz + m_H (L^2 + h^2 + 2 h L cos psi + 1/4 m_N L^2).
    # CORRECTION: the 1/4 m_N L^2 term is outside the m_H bracket.
    m11 = h_zz + n_zz + m_h * (length ** 2 + h ** 2 + 2 * h * length * np.cos(psi)) \
        + 0.25 * m_n * length ** 2
    # eq. 37 as printed.
    m22 = h ** 2 * m_h + h_zz
    # eq. 38 as printed.
    m33 = m_h + m_b + m_n
    # eq. 39 as printed: m_H h L sin psi [xi'^2 - (psi' + xi')^2].
    c11 = m_h * h * length * np.sin(psi) * (dxi ** 2 - (dpsi + dxi) ** 2)
    # eq. 40 as printed.
    c22 = m_h * h * length * np.sin(psi) * dxi ** 2
    # eq. 41 printed: m_H h sin(psi + xi) (psi' - xi')^2 + 1/2 (m_N + 2 m_H) xi'^2 sin xi.
    # CORRECTION: the head's absolute rate is (psi' + xi'), and the second term takes L.
    c33 = m_h * h * np.sin(psi + xi) * (dpsi + dxi) ** 2 \
        + 0.5 * (m_n + 2 * m_h) * length * dxi ** 2 * np.sin(xi)
    return m11, m22, m33, c11, c22, c33


def test_published_variant_matches_printed_equations():
    """The published variant's M and C are paper eqs. 36-41 with DESIGN.md section 3 fixes."""
    rng = np.random.default_rng(21)
    for _ in range(10):
        m = _random_model(rng, 0.0)
        # alpha, gravity and joints are ignored by the published variant (eq. 35).
        m = ModelParams(**{**m.__dict__, 'variant': 'published', 'torso_axis_angle': 0.5,
                           'stiffness': (30.0, 10.0, 100.0), 'damping': (1.0, 1.0, 5.0)})
        p = model.kernel_parameters(m)
        q = rng.uniform(-1.5, 1.5, 3)
        u = rng.uniform(-8, 8, 3)
        m11, m22, m33, c11, c22, c33 = _printed_published(q, u, m)
        np.testing.assert_allclose(model.mass_matrix(q, p), np.diag([m11, m22, m33]),
                                   rtol=1e-14)
        # eq. 42 CORRECTION: rows 2 and 3 take C22 and C33 (printed: C11 in all rows).
        # The paper's chi runs opposite to ours (+x), so C33 enters with the opposite sign.
        np.testing.assert_allclose(model.velocity_terms(q, u, p), [c11, c22, -c33],
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(model.gravity_terms(q, p), np.zeros(3))
        # No joint terms (eq. 35): no springs, dampers, range-of-motion stops, and nothing for
        # muscle activation to scale.
        np.testing.assert_array_equal(model.joint_torques(q, u, p, 1.0), 0.0)
        # eq. 35: M q'' + C = F, nothing else.
        forcing = loads.ConstantForcing(values=(2.0, -1.0, 50.0))
        compiled = loads.compile_loads([forcing], p[P_HEAD_COM])
        dx = model.rhs(0.0, np.concatenate([q, u]), p, compiled)
        expect = (np.array([2.0, -1.0, 50.0]) - [c11, c22, -c33]) / [m11, m22, m33]
        np.testing.assert_allclose(dx[3:], expect, rtol=1e-12, atol=1e-12)


def test_energy_is_kinetic_plus_potential():
    """Energy is 1/2 u^T M u + P (DESIGN.md section 2) + 1/2 K (q - q0)^2."""
    m = ModelParams(torso_axis_angle=0.2, stiffness=(20.0, 5.0, 100.0),
                    rest_position=(0.1, 0.0, 0.02))
    p = model.kernel_parameters(m)
    x = np.array([0.2, -0.3, 0.05, 1.0, -2.0, 0.3])
    # Finite-difference check that energy is conserved by rhs without damping and loads:
    # dE/dt = grad E . f(x) = -u^T D u = 0 with D = 0.
    undamped = model.kernel_parameters(ModelParams(**{**m.__dict__, 'damping': (0, 0, 0)}))
    compiled = loads.compile_loads([], p[P_HEAD_COM])
    grad = np.array([(model.energy(x + e, undamped)[0] - model.energy(x - e, undamped)[0])
                     / 2e-6 for e in np.eye(6) * 1e-6])
    assert abs(grad @ model.rhs(0.0, x, undamped, compiled)) < 1e-6
    # With damping the power is -u^T D u.
    grad = np.array([(model.energy(x + e, p)[0] - model.energy(x - e, p)[0]) / 2e-6
                     for e in np.eye(6) * 1e-6])
    power = grad @ model.rhs(0.0, x, p, compiled)
    np.testing.assert_allclose(power, -np.sum(np.array(m.damping) * x[3:] ** 2), rtol=1e-6)


def test_outputs_are_joint_torques_and_head_kinematics():
    """The compiled outputs of solve() equal the reference functions, activation included."""
    rng = np.random.default_rng(7)
    m = ModelParams(torso_axis_angle=0.3, stiffness=(20.0, 5.0, 100.0), damping=(0.6, 0.3, 8.0),
                    rest_position=(0.05, -0.02, 0.01))
    p = model.kernel_parameters(m)
    load_list = [loads.Impact(), loads.Activation(0.5, 0.1, 0.3), loads.ActivationStep(0.2, 0.2),
                 loads.Impact((90.0, -40.0), 2.0, 0.04, 0.1, 'haversine', (0.1, 0.02), 'head')]
    compiled = loads.compile_loads(load_list, p[P_HEAD_COM])
    t = np.sort(rng.uniform(0.0, 0.5, 200))
    x, du = rng.normal(size=(200, 6)), rng.normal(size=(200, 3))
    effort, kin, neck = model.outputs(x, du, t, p, compiled)
    np.testing.assert_allclose(neck, _neck_loads_reference(x, du, t, p, compiled), rtol=1e-13,
                               atol=1e-12)
    np.testing.assert_array_equal(neck[:, 2], -effort[:, 1])
    activation = sum(loads.piece_values(row[1:], t) for row in compiled.pieces
                     if row[0] == loads.ACTIVATION)
    assert activation.max() == pytest.approx(0.7) and activation.min() == 0.0
    np.testing.assert_allclose(effort, model.joint_torques(x[:, :3], x[:, 3:], p, activation),
                               rtol=1e-14, atol=1e-14)
    for i, (name, values) in enumerate(model.head_kinematics(x[:, :3].copy(), x[:, 3:].copy(),
                                                             du, p).items()):
        assert name == model.KINEMATICS[i]
        np.testing.assert_array_equal(kin[:, i], values)
    # One state: the torques of eq. 18 written out.
    q, u, a = x[0, :3], x[0, 3:], 0.5
    k = np.array(m.stiffness) + a * np.array([*m.active_stiffness, 0.0])
    d = np.array(m.damping) + a * np.array([*m.active_damping, 0.0])
    np.testing.assert_allclose(model.joint_torques(q, u, p, a),
                               -k * (q - np.array(m.rest_position)) - d * u + _stops(q, m),
                               rtol=1e-13)


# -- upper-neck loads (DESIGN.md section 6) ---------------------------------------------------


def _neck_loads_reference(x, du, t, p, compiled):
    """
    Return the neck loads of DESIGN.md section 6 in numpy, (n, 3) columns model.NECK_LOADS.

    f_ext from the pieces evaluated directly (loads.piece_values), head-frame forces turned by
    x_head, z_head; R = m_H a_COM - m_H g_vec - f_ext; the neck carries -R and -tau_psi.
    """
    values = np.zeros((t.size, compiled.n_channels))
    for row in compiled.pieces:
        values[:, int(row[0])] += loads.piece_values(row[1:], t)
    x_head, z_head = _head_axes(x)
    force = np.zeros((t.size, 2))
    for j, (_, _, frame) in enumerate(compiled.points):
        fx, fz = values[:, loads.FIRST_POINT + 3 * j], values[:, loads.FIRST_POINT + 3 * j + 1]
        force += np.column_stack([fx, fz]) if frame == 0 else \
            fx[:, None] * x_head + fz[:, None] * z_head
    kin = model.head_kinematics(x[:, :3].copy(), x[:, 3:].copy(), du, p)
    a_com = np.column_stack([kin['head_ax'], kin['head_az']])
    r = p[P_HEAD_MASS] * (a_com - [0.0, -p[P_GRAVITY]]) - force
    tau = model.joint_torques(x[:, :3], x[:, 3:], p, values[:, loads.ACTIVATION])
    return np.column_stack([-np.sum(r * x_head, axis=1), -np.sum(r * z_head, axis=1),
                            -tau[:, 1]])


def _cross(a, b):
    """Return (a x b)_y of (x, z) vectors: a_z b_x - a_x b_z (+y tips +z toward +x)."""
    return a[..., 1] * b[..., 0] - a[..., 0] * b[..., 1]


def _head_axes(x):
    th = x[:, 0] + x[:, 1]
    return np.column_stack([np.cos(th), -np.sin(th)]), np.column_stack([np.sin(th), np.cos(th)])


def _neck_force_on_head(result):
    """R of the result's neck loads: the neck carries -R = shear x_head + axial z_head."""
    x_head, z_head = _head_axes(result.x)
    return -(result.neck_load[:, :1] * x_head + result.neck_load[:, 1:2] * z_head)


def _newton_euler(result, p, force, moment, point):
    """
    Residual and terms of the head's angular balance about its COM (DESIGN.md section 6).

    H_zz' th'' = tau_psi + (r_J - r_C) x R + (r_P - r_C) x f_ext + M_ext, with the head points
    written from section 1 here: r_C = r_J + h' z_head, r_P = r_J + d z_head + r x_head.
    ``force`` (n, 2) world and ``moment`` (n,) the external load at ``point`` (d, r).
    """
    x_head, z_head = _head_axes(result.x)
    h = p[P_HEAD_COM]
    d, r = point
    terms = np.array([p[P_HEAD_INERTIA] * result.kinematics['head_alpha'],
                      -result.neck_load[:, 2],
                      _cross(-h * z_head, _neck_force_on_head(result)),
                      _cross((d - h) * z_head + r * x_head, force), moment])
    return terms[0] - terms[1:].sum(axis=0), terms


def _half_sine(impact, t):
    s = (t - impact.start) / impact.duration
    return np.where((s >= 0) & (s < 1), np.sin(np.pi * s), 0.0)


def test_cross_product_sign_by_a_gravity_free_free_swing():
    """
    With no gravity, joint terms or loads, only R acts on the head: H th'' = (r_J - r_C) x R.

    The same balance with the opposite cross product fails, so the sign is the model's.
    """
    assert _cross(np.array([0.0, 1.0]), np.array([1.0, 0.0])) == 1.0  # top pushed forward
    m = ModelParams(gravity=0.0, stiffness=(0.0, 0.0, 0.0), damping=(0.0, 0.0, 0.0),
                    rom_moment=(0.0, 0.0))
    run = RunParams(model=m, initial=InitialState(position=(0.3, -0.2, 0.0),
                                                  velocity=(6.0, -9.0, 1.0)))
    result = solvers.solve(run, (), 0.5, 1000.0)
    p = model.kernel_parameters(m)
    assert np.max(np.abs(result.neck_load[:, 2])) == 0.0
    residual, terms = _newton_euler(result, p, np.zeros((result.t.size, 2)),
                                    np.zeros(result.t.size), (p[P_HEAD_COM], 0.0))
    scale = np.abs(terms).max()
    assert scale > 0.1 and np.abs(residual).max() <= 1e-9 * scale
    assert np.abs(terms[0] + terms[2]).max() > 0.1 * scale


NEWTON_EULER_IMPACTS = [
    loads.Impact(force=(300.0, -150.0), moment=4.0, start=0.02, duration=0.012,
                 point=(0.1, 0.03)),
    loads.Impact(force=(250.0, 100.0), moment=-3.0, start=0.02, duration=0.008,
                 point=(0.09, -0.02), frame='head'),
    loads.Impact(force=(3000.0, 0.0), start=0.02, duration=0.01, point=(0.12, 0.04)),
]


@pytest.mark.parametrize('impact', NEWTON_EULER_IMPACTS)
def test_neck_loads_satisfy_newton_euler_on_the_head(impact):
    """
    The neck loads of solve() balance the head, an independent path from the Lagrangian.

    Force: R of the neck loads equals m_H a_COM - m_H g_vec - f_ext with f_ext written from
    the pulse here. Moment: the angular balance about the head COM (:func:`_newton_euler`).
    Off-COM points, a moment, world and head frames; the 3000 N pulse reaches the stops.
    """
    m = ModelParams(head_load_mass=1.0)
    result = solvers.solve(RunParams(model=m), [impact], 0.3, 2000.0)
    assert result.success
    p = model.kernel_parameters(m)
    x_head, z_head = _head_axes(result.x)
    pulse = _half_sine(impact, result.t)[:, None]
    fx, fz = impact.force
    force = pulse * ([fx, fz] if impact.frame == 'world' else fx * x_head + fz * z_head)
    a_com = np.column_stack([result.kinematics['head_ax'], result.kinematics['head_az']])
    r_def = p[P_HEAD_MASS] * (a_com - [0.0, -p[P_GRAVITY]]) - force
    r_out = _neck_force_on_head(result)
    assert np.abs(r_out - r_def).max() <= 1e-9 * np.abs(r_def).max()
    residual, terms = _newton_euler(result, p, force, impact.moment * pulse[:, 0],
                                    impact.point)
    assert np.abs(residual).max() <= 1e-9 * np.abs(terms).max(), np.abs(residual).max()
    assert np.abs(terms[3]).max() > 1.0 and np.abs(terms[1]).max() > 0.1


def _equilibrium(q_star, m):
    """Rest position q0 that holds q_star at rest: -K (q* - q0) = G(q*) (DESIGN.md section 2)."""
    p = model.kernel_parameters(m)
    stiffness = np.array(m.stiffness)
    g = model.gravity_terms(np.array([*q_star, 0.0]), p)
    return tuple(np.array([*q_star, 0.0]) + np.divide(g, stiffness, out=np.zeros(3),
                                                      where=stiffness != 0.0))


@pytest.mark.parametrize('load_mass', (0.0, 2.0))
def test_static_upright_neck_load_is_the_head_weight(load_mass):
    """At rest upright the neck carries the head's weight in compression, no shear or moment."""
    m = ModelParams(head_load_mass=load_mass, rom_moment=(0.0, 0.0))
    result = solvers.solve(RunParams(model=m), (), 0.2, 100.0)
    weight = (m.head_mass + load_mass) * m.gravity
    np.testing.assert_allclose(result.neck_load[:, 1], -weight, rtol=1e-12)
    assert np.abs(result.neck_load[:, [0, 2]]).max() <= 1e-12 * weight
    published = solvers.solve(RunParams(model=ModelParams(variant='published')), (), 0.2, 100.0)
    assert not published.neck_load.any()


def test_static_head_held_by_a_spring():
    """
    A head held off-vertical by the joint springs: moment m_H g h sin th, the head's weight.

    The head (COM h' from the joint) weighs m_H g; about the joint its weight turns it by
    m_H g h' sin th (flexion), which the spring holds, so the head loads the neck with it. The
    force on the neck is the weight, (0, -m_H g): shear m_H g sin th, axial -m_H g cos th.
    """
    q_star = (0.2, 0.3)
    base = ModelParams(head_load_mass=1.0, rom_moment=(0.0, 0.0))
    m = ModelParams(**{**base.__dict__, 'rest_position': _equilibrium(q_star, base)})
    run = RunParams(model=m, initial=InitialState(position=(*q_star, 0.0)))
    result = solvers.solve(run, (), 0.2, 100.0)
    assert np.abs(result.x[:, :2] - q_star).max() <= 1e-12
    mass, h, _ = m.head_with_load()
    th, weight = sum(q_star), mass * m.gravity
    spring = -m.stiffness[1] * (q_star[1] - m.rest_position[1])
    np.testing.assert_allclose(result.neck_load[:, 2], -spring, rtol=1e-9)
    np.testing.assert_allclose(result.neck_load[:, 2], weight * h * np.sin(th), rtol=1e-9)
    np.testing.assert_allclose(result.neck_load[:, 0], weight * np.sin(th), rtol=1e-9)
    np.testing.assert_allclose(result.neck_load[:, 1], -weight * np.cos(th), rtol=1e-9)
