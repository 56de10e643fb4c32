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
The physical reasons of the report of ``headneck study --paper``, with their own numbers.

No ROS. :func:`reason` returns the paragraph of one claim; every number in it is computed here,
from the claim's study or from the closed forms below, so that the report stays true to the
model it was generated with.

Two closed forms carry most of the explanations:

- :func:`impact_alpha`, the head's angular acceleration at the peak of a force F at the head
  COM, upright, with free joints. The force has no moment about the head COM, so only the
  reaction R of the neck at the head-neck joint turns the head: H_zz alpha = -h R (x forward,
  the joint h below the COM). The neck, pivoting at its base, meets R with its apparent mass
  at the joint, m_app = N_zz / L^2 + m_N / 4 (its inertia about the base over L^2), so
  a_joint = -R / m_app; the head COM moves by m_H a_H = F + R, and the joint by
  a_joint = a_H - h alpha. Hence
  alpha = h F / (m_H H_zz (1 / m_app + 1 / m_H + h^2 / H_zz)).
  It equals the full model with K, D, gravity and the stops off at the pulse's peak (the test
  checks it); the joint dampers add to it, resisting the joint's motion as m_app does.
- :func:`upright_margin`, the smallest eigenvalue of K - d2P/dq2 at upright (DESIGN.md
  section 2, the formula of bench/stability.py): the net stiffness of the upright head, gravity
  included. Below zero the upright head falls.
"""

import math

from headneck_ros import model, paper_claims, run_keys, run_metrics
import numpy as np


def impact_alpha(mp, force):
    """
    Return the head angular acceleration (rad/s^2) of a force ``force`` (N) at the head COM.

    ``mp`` is a ModelParams; the upright chain with free joints (module docstring), the head
    with its carried load.
    """
    m_h, h, h_zz = mp.head_with_load()
    m_app = mp.neck_inertia / mp.neck_length ** 2 + mp.neck_mass / 4.0
    return h * force / (m_h * h_zz * (1.0 / m_app + 1.0 / m_h + h * h / h_zz))


def upright_margin(mp):
    """Return the smallest eigenvalue of K - d2P/dq2 at xi = psi = 0 (N m/rad) of ModelParams."""
    m_h, h, _ = mp.head_with_load()
    a = mp.neck_mass * mp.neck_length / 2.0 + m_h * mp.neck_length
    hessian = mp.gravity * np.array([[a + m_h * h, m_h * h], [m_h * h, m_h * h]])
    return float(np.linalg.eigvalsh(np.diag(mp.stiffness[:2]) - hessian).min())


def _g(value):
    return f'{value:.4g}'


def _pct(fraction):
    return f'{100.0 * fraction:+.0f} %'


def _case(claim, base, value):
    values = dict(claim.base)
    values[claim.key] = value
    return run_keys.apply(values, base.run, base.impact, base.activation)


def _dense(case, t_end=1.0):
    return run_metrics.dense_metrics(case.run, case.loads(), t_end).values


def _alpha_ends(claim, study, base):
    """Return the estimate at the first and last value, and the measured peaks, as text."""
    force = base.impact.force[0]
    est = [impact_alpha(_case(claim, base, v).run.model, force) for v in
           (claim.values[0], claim.values[-1])]
    alpha = study.metric('peak_head_alpha')
    return (f'the free-joint estimate α = hF/(m_H H_zz (1/m_app + 1/m_H + h²/H_zz)) goes '
            f'{_g(est[0])} → {_g(est[1])} rad/s² ({_pct(est[1] / est[0] - 1)}), the model '
            f'{_g(alpha[0])} → {_g(alpha[-1])} ({_pct(alpha[-1] / alpha[0] - 1)}; its joint '
            f'dampers add the rest)')


def _force(claim, study, base):
    f = np.array(study.values)
    xi, omega, hic = (np.abs(study.metric(m)) for m in ('peak_xi', 'peak_head_omega', 'hic15'))
    axial = study.metric('peak_neck_axial')
    rom = base.run.model.rom_max[0]
    m_h = base.run.model.head_mass
    impulse = 2.0 * f * base.impact.duration / math.pi
    return (f'A {base.impact.duration * 1e3:g} ms pulse is short against the neck modes '
            f'(0.75 and 4.2 Hz, README "Parameters"), so it acts as an impulse J = 2FT/π '
            f'({_g(impulse[0])} to {_g(impulse[-1])} N s), and while the joints stay in their '
            f'linear range the response scales with it: per doubling of F the head angular '
            f'velocity grows ×{", ×".join(_g(r) for r in omega[1:] / omega[:-1])} and ξ '
            f'×{", ×".join(_g(r) for r in xi[1:] / xi[:-1])}. The last step is short of ×2 '
            f'because ξ reaches {_g(xi[-1])} rad, past the flexion limit rom_max = {_g(rom)} '
            f'rad, where the range-of-motion stop stiffens the neck. HIC15 grows as the 2.5th '
            f'power of the acceleration (×{_g(2 ** 2.5)} per doubling; measured '
            f'×{", ×".join(_g(r) for r in hic[1:] / hic[:-1])}). The "tension and twisting": '
            f'the neck moment grows with F, and the axial force turns from compression by the '
            f"head's weight ({_g(axial[0])} N) to tension ({_g(axial[-1])} N at "
            f'{_g(f[-1])} N) as the head swings about the joint (its centripetal pull m_H ω² h '
            f'alone is {_g(m_h * omega[-1] ** 2 * base.run.model.head_com_offset)} N at the '
            f'peak ω).')


def _free(claim, study, base):
    ratios = [paper_claims.decay_ratio(r.result) for r in study.runs]
    d = base.run.model.damping
    return (f"The joints are visco-elastic (the paper's own eq. 18): the dampers D = "
            f'{_g(d[0])}, {_g(d[1])} N m s/rad give the two neck modes damping ratios of 0.33 '
            f'and 0.74 (README "Parameters"), so a free vibration decays — its largest |ξ| in '
            f'the last second of {_g(claim.t_end)} s is {", ".join(_g(r) for r in ratios)} of '
            f'that in the first. An '
            f"amplitude is conserved only without damping, as in the paper's eq. 35, which "
            f'drops the joint terms altogether (and with them the restoring stiffness: the '
            f'published variant has no oscillation to conserve).')


def _head_load(claim, study, base):
    margins = [upright_margin(_case(claim, base, v).run.model) for v in claim.values]
    lo, hi = 0.0, max(claim.values)
    for _ in range(50):   # the carried mass where the upright head loses its stiffness
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if upright_margin(_case(claim, base, mid).run.model) > 0 else \
            (lo, mid)
    xi, psi, chi = (study.metric(m) for m in ('peak_xi', 'peak_psi', 'peak_chi'))
    alpha = study.metric('peak_head_alpha')
    rom = base.run.model.rom_max[0]
    return (f"The carried mass sits 0.15 m up the head axis, so it raises the head's gravity "
            f'moment more than its inertia: the net stiffness of the upright head (smallest '
            f'eigenvalue of K − ∂²P/∂q²) goes {", ".join(_g(m) for m in margins)} N m/rad and '
            f'crosses zero at {_g(lo)} kg. Beyond it the relaxed neck cannot hold the loaded '
            f'head upright: the impact tips it over and it falls into the flexion stop (ξ '
            f'{_g(xi[-1])} rad at {_g(claim.values[-1])} kg, past rom_max = {_g(rom)} rad). So '
            f'the angular displacements grow (ξ {_pct(xi[-1] / xi[0] - 1)}, ψ '
            f'{_pct(psi[-1] / psi[0] - 1)}), through gravity rather than the impact, whose '
            f'angular acceleration falls with the heavier head ({_g(alpha[0])} → '
            f'{_g(alpha[-1])} rad/s²). The linear displacement χ falls '
            f'({_pct(chi[-1] / chi[0] - 1)}): horizontal momentum is conserved, and the heavier '
            f'head rotating forward carries more of the impulse, leaving less to the torso. '
            f'Carrying a load takes muscle activation (stiffness); the relaxed neck is the '
            f'worst case.')


def _head_mass(claim, study, base):
    m = np.array(study.values)
    margins = [upright_margin(_case(claim, base, v).run.model) for v in (m[0], m[-1])]
    alpha = study.metric('peak_head_alpha')
    xi = study.metric('peak_xi')
    return (f'A heavier head takes the same impulse with less acceleration: the peak head '
            f'angular acceleration goes ×{_g(alpha[-1] / alpha[0])} for ×{_g(m[-1] / m[0])} '
            f'the mass ({_alpha_ends(claim, study, base)}). Its gravity moment grows with it, '
            f'lowering the net upright stiffness from {_g(margins[0])} to {_g(margins[1])} N '
            f'm/rad, so the neck swings further (ξ {_pct(xi[-1] / xi[0] - 1)}); ψ and χ hardly '
            f'move: the impulse, not the mass, sets the momentum the torso gets.')


def _apparent(claim, base):
    out = []
    for v in (claim.values[0], claim.values[-1]):
        mp = _case(claim, base, v).run.model
        out.append(mp.neck_inertia / mp.neck_length ** 2 + mp.neck_mass / 4.0)
    return out


def _neck_length(claim, study, base):
    m_app = _apparent(claim, base)
    xi = study.metric('peak_xi')
    h = base.run.model.head_com_offset
    lever = (claim.values[-1] + h) / (claim.values[0] + h)
    return (f'The effects are large, not slight. During the pulse the head turns only by the '
            f"neck's reaction at the head–neck joint (the force acts at the head COM); a "
            f'longer neck offers less of it, its apparent mass at the joint m_app = N_zz/L² + '
            f'm_N/4 falling {_g(m_app[0])} → {_g(m_app[1])} kg, so '
            f'{_alpha_ends(claim, study, base)}. The neck angle grows as the lever of the '
            f"impulse about the neck's base does: L + h ×{_g(lever)}, ξ "
            f'×{_g(xi[-1] / xi[0])}.')


def _head_com(claim, study, base):
    xi, psi = study.metric('peak_xi'), study.metric('peak_psi')
    mp = base.run.model
    weight = mp.head_mass * mp.gravity
    return (f"h is the moment arm of the joint reaction about the head COM and of the head's "
            f'weight about the joint (gravity stiffness m_H g h = '
            f'{_g(weight * claim.values[0])} to {_g(weight * claim.values[-1])} N m/rad '
            f'against the head '
            f"joint's K = {_g(mp.stiffness[1])}): {_alpha_ends(claim, study, base)}, and the "
            f'angles grow (ξ {_pct(xi[-1] / xi[0] - 1)}, ψ {_pct(psi[-1] / psi[0] - 1)}).')


def _neck_mass(claim, study, base):
    m_app = _apparent(claim, base)
    xi, chi = study.metric('peak_xi'), study.metric('peak_chi')
    return (f'The displacements move by a few per cent (ξ {_pct(xi[-1] / xi[0] - 1)}, χ '
            f'{_pct(chi[-1] / chi[0] - 1)}): the neck is a small part of the moving mass. The '
            f'head angular acceleration changes more, because a heavier neck resists the '
            f"joint's motion (apparent mass {_g(m_app[0])} → {_g(m_app[1])} kg): "
            f'{_alpha_ends(claim, study, base)}.')


def _head_inertia(claim, study, base):
    xi = study.metric('peak_xi')
    m11 = [model.mass_matrix(np.zeros(3), model.kernel_parameters(
        _case(claim, base, v).run.model))[0, 0] for v in (claim.values[0], claim.values[-1])]
    return (f'H_zz divides the moment that turns the head: {_alpha_ends(claim, study, base)}, '
            f"close to 1/H_zz. The head's inertia is also part of the whole chain's about "
            f"the neck's base, M11 = H_zz + N_zz + m_N L²/4 + m_H (L + h)² upright, "
            f'{_g(m11[0])} → {_g(m11[1])} kg m² ({_pct(m11[1] / m11[0] - 1)}), and the neck '
            f'swings less (ξ {_pct(xi[-1] / xi[0] - 1)}); only ψ and χ are nearly '
            f'unaffected.')


def _neck_inertia(claim, study, base):
    m_app = _apparent(claim, base)
    chi = study.metric('peak_chi')
    return (f"Supported for χ ({_pct(chi[-1] / chi[0] - 1)}): the torso's momentum is the "
            f"impulse shared by the total mass, whatever the neck's rotational inertia. The "
            f"head angular acceleration is not unaffected: N_zz raises the neck's apparent "
            f'mass at the joint ({_g(m_app[0])} → {_g(m_app[1])} kg), so '
            f'{_alpha_ends(claim, study, base)}.')


def _body_mass(claim, study, base):
    mp = base.run.model
    imp = base.impact
    impulse = 2.0 * imp.force[0] * imp.duration / math.pi
    t_c = imp.start + imp.duration / 2.0
    est = [impulse * (claim.t_end - t_c) / (v + mp.neck_mass + mp.head_mass)
           for v in (claim.values[0], claim.values[-1])]
    chi, alpha = study.metric('peak_chi'), study.metric('peak_head_alpha')
    return (f"The torso translates freely (K₃ = D₃ = 0, as in the paper's χ equation), so "
            f'after the pulse the whole body drifts with the impulse shared by its mass: χ(t) '
            f'≈ J (t − t_c)/(m_B + m_N + m_H), {_g(est[0])} and {_g(est[1])} m at t = '
            f'{_g(claim.t_end)} s for {_g(claim.values[0])} and {_g(claim.values[-1])} kg '
            f'(measured {_g(chi[0])} and {_g(chi[-1])}). A heavier body moves less, as momentum '
            f'requires. The head hardly notices the torso in 10 ms: α '
            f'{_g(alpha[0])} → {_g(alpha[-1])} rad/s².')


def _activation_alpha(claim, study, base):
    full = run_keys.apply({'activation': 1.0}, base.run, base.impact)
    only_d = run_keys.apply({'model.active_stiffness[0]': 0.0, 'model.active_stiffness[1]': 0.0},
                            full.run, full.impact, 1.0)
    only_k = run_keys.apply({'model.active_damping[0]': 0.0, 'model.active_damping[1]': 0.0},
                            full.run, full.impact, 1.0)
    a0 = abs(study.metric('peak_head_alpha')[0])
    a_d, a_k = (abs(_dense(c)['peak_head_alpha']) for c in (only_d, only_k))
    xi, psi, omega = (study.metric(m) for m in ('peak_xi', 'peak_psi', 'peak_head_omega'))
    mp = base.run.model
    return (f'Activation adds stiffness and damping to the joints (K_active = '
            f'{_g(mp.active_stiffness[0])}, {_g(mp.active_stiffness[1])} N m/rad, D_active = '
            f'{_g(mp.active_damping[0])}, {_g(mp.active_damping[1])} N m s/rad at full '
            f'activation). During a 10 ms pulse the springs have no time to act, the angles '
            f"being still small, but the dampers resist the joints' rates at once, and the "
            f'head turns only through the joint (the force acts at its COM): the more the '
            f'joint resists, the more the head must rotate with the neck. At full activation '
            f'with the active damping alone the peak is {_g(a_d)} rad/s² '
            f'({_pct(a_d / a0 - 1)}), with the active stiffness alone {_g(a_k)} '
            f'({_pct(a_k / a0 - 1)}). After the pulse the stiffened neck holds the head: ξ '
            f'{_pct(xi[-1] / xi[0] - 1)}, ψ {_pct(psi[-1] / psi[0] - 1)}, head angular '
            f"velocity {_pct(omega[-1] / omega[0] - 1)}: of the head's angular kinematics "
            f'only the velocity falls, and by less than 20 %. Activation here starts before the '
            f'impact (a braced neck); reflex '
            f'activation after it (50–100 ms latency) would not change the pulse at all.')


def _activation_risk(claim, study, base):
    parts = [f'{m} {_pct(study.metric(m)[-1] / study.metric(m)[0] - 1)}'
             for m in claim.judged]
    return (f'At full activation {", ".join(parts)}. The metrics of the whole motion fall: '
            f'HIC15 and BrIC read the head COM acceleration and angular velocity, which the '
            f'stiffer, damped neck holds down after the pulse; the peak angular acceleration '
            f'rises for the reason of the previous claim, and DAMAGE, which integrates the '
            f'angular acceleration through a brain model, follows the balance of the two. '
            f'Whether activation "reduces the risk" depends on which injury one reads.')


def _noncentric(claim, study, base):
    alpha = np.abs(study.metric('peak_head_alpha'))
    f = base.impact.force[0]
    h = base.run.model.head_with_load()[1]
    arms = [(d - h) * f for d in (claim.values[0], claim.values[-1])]
    return (f'A force off the head COM has a moment about it, (d − h) F = {_g(arms[0])} and '
            f'{_g(arms[-1])} N m at d = {_g(claim.values[0])} and {_g(claim.values[-1])} m, '
            f'which H_zz = {_g(base.run.model.head_inertia)} kg m² turns into angular '
            f'acceleration directly, on top of the joint reaction: |α| = '
            f'{", ".join(_g(a) for a in alpha)} rad/s² along the head, least at the COM. '
            f"Below the COM (d < h) the moment opposes the reaction's and the head pitches "
            f'back first; above it both add.')


def _positioning(claim, study, base):
    alpha = np.abs(study.metric('peak_head_alpha'))
    model = base.run.model
    arms = [(model.neck_length + model.head_with_load()[1]) * np.cos(x) for x in claim.values]
    # The same tilts started without holding them (rest positions upright): the head falls.
    joint = run_keys.parse_key(claim.key).index
    loose = [abs(_dense(run_keys.apply({f'initial.position[{joint}]': v}, base.run,
                                       base.impact, base.activation))['peak_head_alpha'])
             for v in (claim.values[0], claim.values[-1])]
    return (f'The forward blow at the head COM turns the neck through the height of the COM '
            f'above its joint, (L + h) cos ξ = {_g(arms[0])}, {_g(arms[2])} and '
            f'{_g(arms[-1])} m at ξ = {_g(claim.values[0])}, 0 and {_g(claim.values[-1])} rad: '
            f'a tilted neck, either way, takes the blow on a shorter arm, and |α| = '
            f'{", ".join(_g(a) for a in alpha)} rad/s² is largest upright, by a few per cent. '
            f'The posture is held (the rest positions balance gravity and the stops). Tilted '
            f'without that, the head falls the way it leans before the impact and |α| reads '
            f'{_g(loose[0])} and {_g(loose[1])} rad/s² at the two ends: an artefact of the '
            f'start, not of the posture.')


_REASONS = {
    'fig08_force': _force, 'fig08_free': _free, 'fig09_head_load': _head_load,
    'fig09_head_mass': _head_mass, 'fig10_neck_length': _neck_length,
    'fig11_head_com_offset': _head_com, 'fig12_neck_mass': _neck_mass,
    'fig13_head_inertia': _head_inertia, 'fig14_neck_inertia': _neck_inertia,
    'fig15_body_mass': _body_mass, 'activation_alpha': _activation_alpha,
    'activation_risk': _activation_risk, 'noncentric_impact': _noncentric,
    'head_positioning': _positioning,
}


def reason(claim, study, base):
    """Return the physical reason of a claim's measured effect, with its numbers."""
    return _REASONS[claim.name](claim, study, base)
