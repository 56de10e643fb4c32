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
The injury metrics of one run, from its time histories or from the DTM's dense output.

No ROS. The formulas and their sources are in :mod:`headneck_ros.metrics`; this module says
which signal goes into which metric and under which key (``METRIC_KEYS``, the keys of
``headneck simulate --metrics-json`` and of ``headneck analyze``):

===================  =======  ===================================================================
key                  unit     definition
===================  =======  ===================================================================
hic15, hic36         1        HIC of the resultant head COM acceleration in g, window <= 15 ms,
                              36 ms (:func:`headneck_ros.metrics.hic`)
bric                 1        max|head_omega| / 56.45 rad/s (:func:`~headneck_ros.metrics.bric`)
damage               1        DAMAGE of head_alpha (:func:`~headneck_ros.metrics.damage`)
nij                  1        max of NTE, NTF, NCE, NCF of fz = neck_axial, my = neck_moment
                              (:func:`~headneck_ros.metrics.nij`)
a3ms                 g        3 ms cumulative clip of the resultant acceleration
                              (:func:`~headneck_ros.metrics.a3ms`)
peak_head_accel_g    g        max of the resultant head COM acceleration (a magnitude, >= 0)
peak_head_alpha      rad/s^2  head angular acceleration about +y, signed
peak_head_omega      rad/s    head angular velocity about +y, signed
peak_neck_moment     N m      upper-neck moment, signed (flexion +)
peak_neck_axial      N        upper-neck axial force, signed (tension +)
peak_neck_shear      N        upper-neck shear force, signed (forward +)
peak_xi, peak_psi    rad      neck angle, head angle relative to the neck, signed
peak_chi             m        torso translation, signed
===================  =======  ===================================================================

A *signed peak* is the value of largest magnitude, with its sign: -300 N m of neck moment is a
300 N m extension peak, larger than any flexion in the run (the other direction's peak is not
reported here; :func:`headneck_ros.metrics.neck_peaks` gives both). The head COM acceleration is
kinematic, without gravity (DESIGN.md section 6); the neck loads are those the head applies to
the neck, in head axes (DESIGN.md section 6, ``headneck_ros.model.NECK_LOADS``). A metric whose
signals are missing is NaN.

Every metric of :mod:`headneck_ros.metrics` is exact for the piecewise-linear interpolation of
its samples, so the samples decide the accuracy. :func:`dense_metrics` chooses them from the
DTM's dense output on the grid of :mod:`headneck_ros.dense_grid` (base grid, load breakpoints,
left limits of jumps, bisection until every signal is linear between its points). A 3 ms
half-sine's metrics come out within 0.1% of those of a grid a hundred times as tight
(``test/test_run_metrics.py``; README "Injury metrics" has the figures).
"""

from dataclasses import dataclass

from headneck_ros import dense_grid
from headneck_ros import loads as loads_mod
from headneck_ros import metrics, model, solvers
from headneck_ros.transforms import P_HEAD_COM
import numpy as np

METRIC_KEYS = ('hic15', 'hic36', 'bric', 'damage', 'nij', 'a3ms', 'peak_head_alpha',
               'peak_head_omega', 'peak_head_accel_g', 'peak_neck_moment', 'peak_neck_axial',
               'peak_neck_shear', 'peak_xi', 'peak_psi', 'peak_chi')
"""The metrics of a run, in the order they are reported."""

UNITS = {
    'hic15': '1', 'hic36': '1', 'bric': '1', 'damage': '1', 'nij': '1', 'a3ms': 'g',
    'peak_head_alpha': 'rad/s^2', 'peak_head_omega': 'rad/s', 'peak_head_accel_g': 'g',
    'peak_neck_moment': 'N m', 'peak_neck_axial': 'N', 'peak_neck_shear': 'N',
    'peak_xi': 'rad', 'peak_psi': 'rad', 'peak_chi': 'm',
}
"""Unit of each metric ('1': dimensionless)."""

HISTORIES = ('xi', 'psi', 'chi', 'head_ax', 'head_az', 'head_omega', 'head_alpha',
             'neck_shear', 'neck_axial', 'neck_moment')
"""The time histories the metrics read (SI units, rad; the columns of solvers.Result)."""


def signed_peak(values):
    """
    Return the value of largest magnitude, with its sign, ignoring NaN.

    Parameters
    ----------
    values : array_like
        Samples.

    Returns
    -------
    float
        ``values[argmax |values|]``; NaN when there is no non-NaN sample.

    """
    v = np.asarray(values, dtype=float).ravel()
    v = v[~np.isnan(v)]
    return float(v[np.argmax(np.abs(v))]) if v.size else float('nan')


def _nan():
    return float('nan')


def acceleration_metrics(t, head_ax, head_az):
    """
    Return hic15, hic36, a3ms and peak_head_accel_g of the head COM acceleration.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s, strictly increasing.
    head_ax, head_az : array_like, shape (n,)
        Head COM acceleration, world x and z, m/s^2 (kinematic, without gravity).

    Returns
    -------
    dict
        The four metrics (NaN without two samples).

    """
    t = np.asarray(t, dtype=float)
    a_g = np.hypot(np.asarray(head_ax, dtype=float), np.asarray(head_az, dtype=float)) \
        / metrics.G0
    if t.size < 2:
        return dict.fromkeys(('hic15', 'hic36', 'a3ms', 'peak_head_accel_g'), _nan())
    return {'hic15': metrics.hic(t, a_g, metrics.HIC15_WINDOW).value,
            'hic36': metrics.hic(t, a_g, metrics.HIC36_WINDOW).value,
            'a3ms': metrics.a3ms(t, a_g),
            'peak_head_accel_g': metrics.peak_abs(a_g)}


def rotation_metrics(t_omega, head_omega, t_alpha, head_alpha):
    """
    Return bric, peak_head_omega, damage and peak_head_alpha of the head rotation.

    Parameters
    ----------
    t_omega, head_omega : array_like, shape (n,)
        Times (s) and head angular velocity about +y (rad/s); ``None`` if missing.
    t_alpha, head_alpha : array_like, shape (m,)
        Times (s) and head angular acceleration about +y (rad/s^2); ``None`` if missing.

    Returns
    -------
    dict
        The four metrics.

    """
    out = dict.fromkeys(('bric', 'peak_head_omega', 'damage', 'peak_head_alpha'), _nan())
    if head_omega is not None and len(head_omega):
        out['bric'] = metrics.bric(head_omega)
        out['peak_head_omega'] = signed_peak(head_omega)
    if head_alpha is not None and len(head_alpha) >= 2:
        out['damage'] = metrics.damage(t_alpha, head_alpha).value
        out['peak_head_alpha'] = signed_peak(head_alpha)
    return out


def neck_metrics(t, neck_shear, neck_axial, neck_moment):
    """
    Return nij and the signed peaks of the upper-neck loads.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s, strictly increasing.
    neck_shear, neck_axial, neck_moment : array_like, shape (n,), or None
        Shear (N, forward +), axial force (N, tension +), moment (N m, flexion +); None if
        missing.

    Returns
    -------
    dict
        ``nij`` (Nij of fz = neck_axial, my = neck_moment, the maximum of its four
        combinations), ``peak_neck_shear``, ``peak_neck_axial``, ``peak_neck_moment``.

    """
    out = {'nij': _nan()}
    for name, values in (('shear', neck_shear), ('axial', neck_axial), ('moment', neck_moment)):
        out[f'peak_neck_{name}'] = _nan() if values is None else signed_peak(values)
    if neck_axial is not None and neck_moment is not None and len(t):
        out['nij'] = metrics.nij(t, neck_axial, neck_moment).value
    return out


def joint_peaks(xi, psi, chi):
    """Return peak_xi, peak_psi, peak_chi: the signed peaks of q (rad, rad, m; None: NaN)."""
    return {f'peak_{name}': _nan() if v is None else signed_peak(v)
            for name, v in (('xi', xi), ('psi', psi), ('chi', chi))}


def metrics_of_histories(histories):
    """
    Return the metrics (``METRIC_KEYS``) of time histories, each on its own sample times.

    Parameters
    ----------
    histories : dict
        Name of ``HISTORIES`` -> ``(t, values)``: times (s) strictly increasing and values in
        SI units; ``head_ax`` and ``head_az`` on the same times, as ``neck_axial`` and
        ``neck_moment`` are. A missing name makes its metrics NaN.

    Returns
    -------
    dict
        ``{key: float}`` in the order of METRIC_KEYS.

    """
    def get(name):
        return histories.get(name, (None, None))

    out = {}
    (ta, ax), (_, az) = get('head_ax'), get('head_az')
    if ax is not None and az is not None:
        out.update(acceleration_metrics(ta, ax, az))
    out.update(rotation_metrics(*get('head_omega'), *get('head_alpha')))
    tn = next((get(n)[0] for n in ('neck_axial', 'neck_moment', 'neck_shear')
               if get(n)[0] is not None), np.zeros(0))
    out.update(neck_metrics(tn, get('neck_shear')[1], get('neck_axial')[1],
                            get('neck_moment')[1]))
    out.update(joint_peaks(get('xi')[1], get('psi')[1], get('chi')[1]))
    return {key: float(out.get(key, _nan())) for key in METRIC_KEYS}


def compute(t, xi, psi, chi, head_ax, head_az, head_omega, head_alpha, neck_shear=None,
            neck_axial=None, neck_moment=None):
    """
    Return the metrics (``METRIC_KEYS``) of time histories on one set of sample times.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s, strictly increasing.
    xi, psi, chi, head_ax, head_az, head_omega, head_alpha : array_like, shape (n,)
        The histories of ``HISTORIES`` (rad, rad, m, m/s^2, m/s^2, rad/s, rad/s^2).
    neck_shear, neck_axial, neck_moment : array_like, shape (n,), optional
        Upper-neck loads (N, N, N m); their metrics are NaN without them.

    Returns
    -------
    dict
        ``{key: float}`` in the order of METRIC_KEYS.

    """
    values = (xi, psi, chi, head_ax, head_az, head_omega, head_alpha, neck_shear, neck_axial,
              neck_moment)
    return metrics_of_histories({name: (t, v) for name, v in zip(HISTORIES, values)
                                 if v is not None})


def result_histories(result, t_start=None):
    """
    Return the histories (``HISTORIES``) of a solvers.Result, from ``t_start`` on.

    Parameters
    ----------
    result : headneck_ros.solvers.Result
        A solution; without ``neck_load`` the neck histories are left out.
    t_start : float, optional
        Drop the samples before this time, s.

    Returns
    -------
    dict
        Name -> (t, values), for :func:`metrics_of_histories`.

    """
    keep = slice(None) if t_start is None else result.t >= t_start
    t = result.t[keep]
    cols = {'xi': result.x[:, 0], 'psi': result.x[:, 1], 'chi': result.x[:, 2]}
    cols.update({name: result.kinematics[name] for name in
                 ('head_ax', 'head_az', 'head_omega', 'head_alpha')})
    neck = getattr(result, 'neck_load', None)
    if neck is not None:
        cols.update({name: neck[:, i] for i, name in enumerate(model.NECK_LOADS)})
    return {name: (t, values[keep]) for name, values in cols.items()}


def result_metrics(result, t_start=None):
    """Return the metrics of a solvers.Result on its own samples (from ``t_start`` on)."""
    return metrics_of_histories(result_histories(result, t_start))


# --------------------------------------------------------------------------------------------
# Dense output


@dataclass(frozen=True)
class DenseMetrics:
    """
    The metrics of a run from the dense output (:func:`dense_metrics`).

    ``values`` maps METRIC_KEYS to floats; ``outcome`` is the solver's (a failed integration
    gives the metrics up to ``t_stop``, the last instant solved); ``points`` the grid size and
    ``rounds`` the bisection rounds it took.
    """

    values: dict
    outcome: solvers.Outcome
    t_start: float
    t_end: float
    t_stop: float
    points: int
    rounds: int

    @property
    def success(self):
        """Return True when the integration reached t_end."""
        return self.outcome is solvers.Outcome.SUCCESS


def dense_metrics(run, loads=(), t_end=1.0, t_start=0.0, rtol=dense_grid.DENSE_RTOL):
    """
    Return the metrics of a run from the DTM's dense output, on a grid that makes them exact.

    The grid (module docstring): base, breakpoints, left limits of jumps, then bisection of
    every interval whose midpoint is off the linear interpolation by more than ``rtol`` of the
    signal's peak, for every signal the metrics read, until none is (or ``MAX_ROUNDS``).
    Each round solves the run again (the solution does not depend on the output instants:
    steps end on the load breakpoints only), so it is pure: equal arguments, equal result.

    Parameters
    ----------
    run : headneck_ros.params.RunParams
        Model, initial state and solver (the DTM's output is exact; RK4's is its Hermite
        interpolant, scipy's its dense output).
    loads : sequence
        Loads of headneck_ros.loads.
    t_end : float
        End of the run, s (> 0).
    t_start : float
        The metrics cover [t_start, t_end] (the run starts at 0 in any case), s.
    rtol : float
        Relative midpoint tolerance.

    Returns
    -------
    DenseMetrics
        The metrics and how the grid was built.

    """
    if not (t_end > 0.0 and 0.0 <= t_start < t_end):
        raise ValueError(f'need 0 <= t_start < t_end, got {t_start!r}, {t_end!r}')
    loads = list(loads)
    p = model.kernel_parameters(run.model)
    compiled = loads_mod.compile_loads(loads, p[P_HEAD_COM])
    t, jumps = dense_grid.initial_grid(compiled, t_start, t_end)
    res = solvers.solve(run, loads, times=t)
    if not res.success:
        # The metrics of the part solved, on the initial grid.
        return DenseMetrics(result_metrics(res, t_start), res.outcome, float(t_start),
                            float(t_end), float(res.t[-1]) if res.t.size else 0.0,
                            int(res.t.size), 0)
    t, rounds = dense_grid.refine(run, loads, t, jumps, dense_grid.signals(res), rtol)
    final = solvers.solve(run, loads, times=t)
    values = result_metrics(final, t_start)
    t_stop = float(final.t[-1]) if final.t.size else 0.0
    return DenseMetrics(values, final.outcome, float(t_start), float(t_end), t_stop,
                        int(final.t.size), rounds)
