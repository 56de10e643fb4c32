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
The claims of the paper's parametric studies (Figs 8-15 and its discussion), and their verdicts.

No ROS. Each :class:`Claim` holds the sentence of the paper (quoted as printed, typos
included), the study that tests it (a key of :mod:`headneck_ros.run_keys`, its values, a base
case) and the kind of statement it makes; :func:`judge` gives the verdict from the measured
metrics by the rules below, and :mod:`headneck_ros.paper_report` writes the report with the
physical reasons.

The paper prints no ranges for Figs 8-15 (their axes did not survive in the text either), so
every range here is chosen, around Table 1, and each claim says why. The rules read the
*magnitude* of each metric (a signed peak, run_metrics): over the values in order a metric goes
``up`` or ``down`` when every step moves it that way and its total change exceeds ``CHANGE``
of its first value, ``flat`` when its spread (max - min) is at most ``CHANGE`` of its first
value, ``mixed`` otherwise.
"""

from dataclasses import dataclass, field

import numpy as np

CHANGE = 0.10
"""A metric whose spread over a study stays within this fraction of its first value is flat."""

LARGE = 0.25
"""A spread above this fraction is a large effect: it contradicts 'no significant effect'."""

JUDGED = ('peak_xi', 'peak_psi', 'peak_chi', 'peak_head_alpha')
"""The default judged metrics: the displacements the paper plots, and the head angular
acceleration its discussion is about."""

SUPPORTED, PARTLY, CONTRADICTED = 'supported', 'partly', 'contradicted'


@dataclass(frozen=True)
class Claim:
    """
    One claim of the paper and the study that tests it.

    ``expect`` is the kind of statement: 'increase' (the judged metrics grow with the value),
    'none' (no significant effect), 'slight', 'significant', 'reduce' (the judged metrics fall),
    'reduce_20' (the first judged metric falls by about 20 %), 'off_centre' (larger away from
    the value ``centre``) or 'conserved' (a free vibration keeps its amplitude).
    """

    name: str
    figure: str
    subject: str
    quote: str
    where: str
    key: str
    values: tuple
    range_note: str
    expect: str
    judged: tuple = JUDGED
    base: dict = field(default_factory=dict)
    t_end: float = 1.0
    centre: float = None

    @property
    def study_id(self):
        """Return what identifies the study (claims with equal studies share one)."""
        return (self.key, tuple(self.values), tuple(sorted(self.base.items())), self.t_end)


_FORCE = ('The physical implication of this is that when the load on the head continues to '
          'increase during impact, it increases the tension and twisting effects on the '
          'head-neck region and eventual failure of the affected body systems.')

CLAIMS = (
    Claim('fig08_force', 'Fig. 8', 'forcing function (impact peak force)',
          'However, as the forcing function is increased, the displacement function also '
          'increases. ... ' + _FORCE, 'section 4.1', 'impact.force_x',
          (100.0, 200.0, 400.0, 800.0, 1600.0),
          'doublings around the default 400 N, up to forces that drive the neck into its '
          'flexion stop', 'increase',
          ('peak_xi', 'peak_psi', 'peak_chi', 'peak_neck_moment')),
    Claim('fig08_free', 'Fig. 8', 'free vibration (no load, initial neck angle)',
          'For free vibration, the amplitude of the system is observed to be conserved as '
          'minimal variation is noticed throughout the time history.', 'section 4.1',
          'initial.position[0]', (0.02, 0.05, 0.1),
          'small initial neck angles, inside the linear range; no impact; 5 s', 'conserved',
          ('peak_xi',), {'impact.force_x': 0.0}, 5.0),
    Claim('fig09_head_load', 'Fig. 9', 'head load carried on the head',
          'As the head loads increased, there were increases in both axial and angular '
          'displacement of the head motion and the neck region.', 'abstract and section 5',
          'model.head_load_mass', (0.0, 0.5, 1.0, 2.0, 4.0),
          "a point mass at d_L = 0.15 m (the top of the head), 0 to the head's own 4 kg",
          'increase', ('peak_xi', 'peak_psi', 'peak_chi')),
    Claim('fig09_head_mass', 'Fig. 9', 'head mass m_H',
          'The effects of the forcing function which is caused by neck muscle activation and '
          'head loads or head mass are shown in figures 8 and 9. ... However, as the forcing '
          'function is increased, the displacement function also increases.', 'section 4.1',
          'model.head_mass', (3.0, 3.5, 4.0, 4.5, 5.0),
          "Table 1's 4.0 kg ±25 %, the adult range", 'increase',
          ('peak_xi', 'peak_psi', 'peak_chi')),
    Claim('fig10_neck_length', 'Fig. 10', 'lower linkage length L',
          'In addition, there is a slight difference in varying lower linkage lengths, '
          'consequently, the lower linkage length has some significant effects on the '
          'response of the system model.', 'section 4.1', 'model.neck_length',
          (0.08, 0.10, 0.12, 0.14, 0.16), "Table 1's 0.12 m ±33 %", 'significant'),
    Claim('fig11_head_com_offset', 'Fig. 11', 'upper linkage length h',
          'There is minimal variation in the response which shows that the varying upper '
          'linkage length does not affect the response of the system.', 'section 4.1',
          'model.head_com_offset', (0.04, 0.05, 0.06, 0.07, 0.08),
          "Table 1's 0.06 m ±33 % (the paper writes L for it here; Table 1 calls the upper "
          'linkage H)', 'none'),
    Claim('fig12_neck_mass', 'Fig. 12', 'neck mass m_N',
          'At varying neck masses, some slight differences are noticed in the response of '
          'the system as shown in the graph.', 'section 4.1', 'model.neck_mass',
          (0.6, 0.9, 1.2, 1.5, 1.8), "Table 1's 1.2 kg ±50 %", 'slight'),
    Claim('fig13_head_inertia', 'Fig. 13', 'head moment of inertia H_zz',
          'While at the varying head moment of inertia H_{ZZ} made no significant '
          'differences in the response of the system as observed in Figure 13.',
          'section 4.1', 'model.head_inertia', (0.0125, 0.01875, 0.025, 0.0375, 0.05),
          "Table 1's 0.025 kg m^2 ×0.5 to ×2", 'none'),
    Claim('fig14_neck_inertia', 'Fig. 14', 'neck moment of inertia N_zz',
          'There is no significant difference in the response of the linear displacement of '
          'the head with varying neck moment of inertia as observed in Figure 14.',
          'section 4.1', 'model.neck_inertia', (0.0015, 0.00225, 0.003, 0.0045, 0.006),
          "Table 1's 0.003 kg m^2 ×0.5 to ×2", 'none', ('peak_chi',)),
    Claim('fig15_body_mass', 'Fig. 15', 'body mass m_B',
          'The effect of body mass on the linear displacement of the head is shown in Figure '
          '15. It is observed that as the body mass increases, the amplitude of the response '
          'increases as shown on the graphs.', 'section 4.1', 'model.body_mass',
          (50.0, 75.0, 100.0, 125.0, 150.0), "Table 1's 100 kg ±50 %", 'increase',
          ('peak_chi',)),
    Claim('activation_alpha', 'discussion', 'neck muscle activation (head angular '
          'acceleration)',
          'From the simulation of the models for the duration of head loads, it can be '
          'observed that when the soft tissue forces from neck muscle activation are '
          'increased, the angular acceleration is reduced by 20%.', 'section 4.1',
          'activation', (0.0, 0.25, 0.5, 0.75, 1.0),
          'the whole range, relaxed to full activation, over the whole run', 'reduce_20',
          ('peak_head_alpha',)),
    Claim('activation_risk', 'discussion', 'neck muscle activation (injury metrics)',
          'For instance, during impact in sporting activities, it can be observed from the '
          'results that the activation (stiffening) of the Neck muscles reduces the risk of '
          'head injuries.', 'section 4.1', 'activation', (0.0, 0.25, 0.5, 0.75, 1.0),
          'as above', 'reduce', ('hic15', 'bric', 'damage', 'peak_head_alpha')),
    Claim('noncentric_impact', 'discussion', 'impact point along the head axis',
          'Despite the complexity of the mathematical equation relating the head impact '
          'location, neck joint angles, and the input forces, the additional forces of the '
          'head from its center of mass resulted in higher angular acceleration of the head.',
          'section 4.1', 'impact.point_d', (0.0, 0.03, 0.06, 0.09, 0.12),
          'from the head-neck joint (0) through the head COM (h = 0.06 m) to twice as high',
          'off_centre', ('peak_head_alpha',), centre=0.06),
    Claim('head_positioning', 'discussion', 'head-neck posture before the impact',
          'These results show that minimal changes in the angles of the head neck arrangement '
          'lead to a large increase in the angular acceleration of the head. This emphasizes '
          'the significance of proper angular positioning of the head before contact or impact '
          'with loads.', 'section 4.1', 'posture[0]', (-0.3, -0.15, 0.0, 0.15, 0.3),
          'the neck held 17° extended to 17° flexed (run_keys posture: still, in static '
          'equilibrium), inside its range of motion', 'significant', ('peak_head_alpha',)),
)
"""Every claim, in the paper's order (the Fig. 9 pair, the activation pair share studies)."""


def by_name(names=None):
    """Return the claims whose name is in ``names`` (all when None), or raise KeyError."""
    if names is None:
        return list(CLAIMS)
    known = {c.name: c for c in CLAIMS}
    missing = [n for n in names if n not in known]
    if missing:
        raise KeyError(', '.join(missing))
    return [known[n] for n in names]


def trend(values):
    """
    Return ('up' | 'down' | 'flat' | 'mixed', spread, change) of magnitudes in study order.

    ``spread`` is (max - min) / first and ``change`` (last - first) / first, of the magnitudes
    (NaN when the first is 0).
    """
    v = np.abs(np.asarray(values, dtype=float))
    first = v[0]
    with np.errstate(divide='ignore', invalid='ignore'):
        spread = float((v.max() - v.min()) / first)
        change = float((v[-1] - first) / first)
    steps = np.diff(v)
    if spread <= CHANGE:
        return 'flat', spread, change
    if np.all(steps > 0):
        return 'up', spread, change
    if np.all(steps < 0):
        return 'down', spread, change
    return 'mixed', spread, change


def decay_ratio(result, window=1.0):
    """Return max|xi| over the last ``window`` s over max|xi| over the first, of a Result."""
    t, xi = result.t, np.abs(result.x[:, 0])
    first = xi[t <= t[0] + window].max()
    last = xi[t >= t[-1] - window].max()
    return float(last / first)


def judge(claim, study):
    """
    Return (verdict, {metric: (trend, spread, change)}) of a claim from its study's metrics.

    The rules, per ``claim.expect``: 'increase' supported when every judged metric goes up,
    contradicted when none does; 'reduce' the same with down; 'none' supported when every one
    is flat, contradicted when any spreads more than LARGE; 'slight' supported when none spreads
    more than LARGE, contradicted when one spreads more than 2 LARGE; 'significant' supported
    when any is not flat; 'reduce_20' supported for a change of -10 % to -30 %, contradicted for
    no fall; 'off_centre' supported when the metric's magnitude is larger at every value other
    than ``centre`` than at it; 'conserved' (free vibration) supported when every run's
    :func:`decay_ratio` is at least 0.9, contradicted when every one is below 0.5. Otherwise
    partly.
    """
    trends = {m: trend(study.metric(m)) for m in claim.judged}
    kinds = [t[0] for t in trends.values()]
    spreads = [t[1] for t in trends.values()]
    expect = claim.expect
    if expect in ('increase', 'reduce'):
        want = 'up' if expect == 'increase' else 'down'
        hits = sum(k == want for k in kinds)
        verdict = SUPPORTED if hits == len(kinds) else CONTRADICTED if hits == 0 else PARTLY
    elif expect == 'none':
        verdict = SUPPORTED if all(k == 'flat' for k in kinds) else \
            CONTRADICTED if max(spreads) > LARGE else PARTLY
    elif expect == 'slight':
        verdict = SUPPORTED if max(spreads) <= LARGE else \
            CONTRADICTED if max(spreads) > 2 * LARGE else PARTLY
    elif expect == 'significant':
        verdict = SUPPORTED if any(k != 'flat' for k in kinds) else CONTRADICTED
    elif expect == 'reduce_20':
        change = trends[claim.judged[0]][2]
        verdict = SUPPORTED if -0.30 <= change <= -0.10 else \
            CONTRADICTED if change >= 0.0 else PARTLY
    elif expect == 'off_centre':
        v = np.abs(study.metric(claim.judged[0]))
        at = [i for i, x in enumerate(study.values) if x == claim.centre]
        off = np.delete(v, at)
        higher = np.sum(off > v[at[0]])
        verdict = SUPPORTED if higher == off.size else CONTRADICTED if higher == 0 else PARTLY
    elif expect == 'conserved':
        ratios = [decay_ratio(r.result) for r in study.runs]
        verdict = SUPPORTED if min(ratios) >= 0.9 else \
            CONTRADICTED if max(ratios) < 0.5 else PARTLY
    else:
        raise ValueError(f'unknown expectation {expect!r}')
    return verdict, trends
