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
Post-analysis of recorded runs: peaks, HIC15/HIC36 and BrIC from a bag's series.

The quantities and their sources (conventions of the package, README "Topics"):

- xi, psi, chi: ``joint_states`` position (rad, rad, m).
- head angular velocity (about +y, rad/s): ``head_twist`` twist.angular.y if the bag has it,
  else xi_dot + psi_dot from ``joint_states`` velocity (the head's absolute rate, DESIGN.md
  section 1), else finite differences of xi + psi.
- head angular acceleration (rad/s^2): ``head_accel`` accel.angular.y, else finite differences
  (``numpy.gradient``, second order) of the head angular velocity.
- head COM linear acceleration (m/s^2, world frame, without gravity): ``head_accel``
  accel.linear, else finite differences of the head COM velocity
  ``v_H = chi_dot e + L xi_dot u'(xi) + h (xi_dot + psi_dot) u'(xi + psi)`` with
  ``u'(a) = (cos a, -sin a)`` in (x, z) and ``e = (cos alpha, sin alpha)`` (DESIGN.md section 1,
  :func:`headneck_ros.model.head_kinematics`; L, h, alpha of the stored run parameters, the
  defaults of :class:`headneck_ros.params.RunParams` for any missing or invalid one; a carried
  head load moves h as in DESIGN.md section 2).
- HIC15, HIC36 (resultant head COM acceleration in g) and BrIC (sagittal, w_cy = 56.45 rad/s):
  :mod:`headneck_ros.metrics`.
- neck joint torques: ``joint_states`` effort of ``neck_flexion`` and ``head_flexion`` (N m).
- upper-neck loads (DESIGN.md section 6, the head on the neck in head axes): ``neck_load``
  wrench.force.x shear (N, forward +), force.z axial (N, tension +), torque.y moment (N m,
  flexion +), when the bag has it.
- the applied load: the samples sent to ``simulator/wrench`` (geometry_msgs/WrenchStamped,
  force.x, force.z in N, torque.y in N m) and the ``load_input/impact`` commands
  (headneck_ros.input_load_analysis).
- message counts of every topic: :attr:`headneck_ros.bag.Bag.counts`.
- the injury metrics of headneck_ros.run_metrics, replayed (the run solved again from the
  bag, dense output) and sampled (from the recorded series, optionally CFC-filtered):
  headneck_ros.recorded_metrics.
"""

from dataclasses import dataclass, field

from headneck_ros import metrics, model
# The applied load and the table live apart; importable from here too.
from headneck_ros.analysis_table import format_table, TABLE_ROWS  # noqa: F401
from headneck_ros.input_load_analysis import (  # noqa: F401
    force_history, impact_window, input_summary, input_wrench, InputWrench, pulses)
from headneck_ros.params import from_flat_known, JOINT_NAMES
from headneck_ros.plots import plot_histories
from headneck_ros.recorded_metrics import recorded_metrics
import numpy as np

FROM_TOPIC = 'topic'
FROM_VELOCITY = 'joint_states velocity'
FROM_DIFFERENCES = 'finite differences of joint_states'
NECK_PEAKS = (('neck_shear', 'peak_abs_neck_shear_n'), ('neck_axial', 'peak_abs_neck_axial_n'),
              ('neck_moment', 'peak_abs_neck_moment_nm'))
"""Series of the neck_load topic and the analyze keys of their peak |value| (N, N, N m)."""


@dataclass
class Series:
    """
    The time histories of one run, on the stamps of their source topic.

    Each entry of ``quantities`` is ``(t, values)`` (s, SI units); names: ``xi``, ``psi``,
    ``chi``, ``head_angular_velocity``, ``head_angular_acceleration``, ``head_accel_x``,
    ``head_accel_z``, ``head_accel_g`` (resultant, in g), ``neck_torque``, ``head_torque``, and
    with a ``neck_load`` topic ``neck_shear``, ``neck_axial``, ``neck_moment``.
    """

    quantities: dict = field(default_factory=dict)
    sources: dict = field(default_factory=dict)


def _gradient(values, t):
    if t.size < 2:
        return np.full_like(values, np.nan)
    if t.size == 2:
        return np.gradient(values, t, axis=0, edge_order=1)
    return np.gradient(values, t, axis=0, edge_order=2)


def _unique_stamps(data):
    """Keep the first sample of each stamp (a message recorded twice), sorted input."""
    if data is None or len(data) < 2 or np.all(np.diff(data.t) > 0.0):
        return data
    keep = np.concatenate(([True], np.diff(data.t) > 0.0))
    fields = {name: getattr(data, name) for name in data.__dataclass_fields__}
    for name, value in fields.items():
        if isinstance(value, np.ndarray) and value.shape[:1] == keep.shape:
            fields[name] = value[keep]
    return type(data)(**fields)


def _column(js, name, k):
    if name in js.names:
        return js.position[:, js.names.index(name)] if k == 0 else \
            (js.velocity if k == 1 else js.effort)[:, js.names.index(name)]
    return np.full(len(js), np.nan)


def series(bag):
    """
    Extract the time histories of a run from a read bag.

    Parameters
    ----------
    bag : headneck_ros.bag.Bag
        What :func:`headneck_ros.bag.read_bag` returned.

    Returns
    -------
    Series
        The quantities and, for the head kinematics, where each came from.

    """
    js = _unique_stamps(bag.joint_states)
    t = js.t
    xi, psi, chi = (_column(js, name, 0) for name in JOINT_NAMES)
    xi_dot, psi_dot, chi_dot = (_column(js, name, 1) for name in JOINT_NAMES)
    out = Series()
    q = out.quantities
    q['xi'], q['psi'], q['chi'] = (t, xi), (t, psi), (t, chi)
    q['neck_torque'] = (t, _column(js, 'neck_flexion', 2))
    q['head_torque'] = (t, _column(js, 'head_flexion', 2))
    neck = _unique_stamps(bag.neck_load)
    if neck is not None and len(neck):
        for name, values in zip(model.NECK_LOADS, (neck.linear[:, 0], neck.linear[:, 2],
                                                   neck.angular[:, 1])):
            q[name] = (neck.t, values)

    if np.all(np.isfinite(xi_dot)) and np.all(np.isfinite(psi_dot)) and t.size:
        omega_js, omega_js_source = xi_dot + psi_dot, FROM_VELOCITY
    else:
        xi_dot, psi_dot, chi_dot = (_gradient(v, t) for v in (xi, psi, chi))
        omega_js, omega_js_source = xi_dot + psi_dot, FROM_DIFFERENCES
    twist, accel = _unique_stamps(bag.head_twist), _unique_stamps(bag.head_accel)
    if twist is not None and len(twist):
        q['head_angular_velocity'] = (twist.t, twist.angular[:, 1])
        out.sources['head_angular_velocity'] = f'{FROM_TOPIC} head_twist'
    else:
        q['head_angular_velocity'] = (t, omega_js)
        out.sources['head_angular_velocity'] = omega_js_source

    if accel is not None and len(accel):
        ta, acc = accel.t, accel
        q['head_angular_acceleration'] = (ta, acc.angular[:, 1])
        q['head_accel_x'], q['head_accel_z'] = (ta, acc.linear[:, 0]), (ta, acc.linear[:, 2])
        q['head_accel_g'] = (ta, metrics.resultant(acc.linear) / metrics.G0)
        out.sources['head_angular_acceleration'] = f'{FROM_TOPIC} head_accel'
        out.sources['head_linear_acceleration'] = f'{FROM_TOPIC} head_accel'
    else:
        tw, omega = q['head_angular_velocity']
        q['head_angular_acceleration'] = (tw, _gradient(omega, tw))
        out.sources['head_angular_acceleration'] = FROM_DIFFERENCES
        # v_H = d/dt p_H of DESIGN.md section 1, with the run's geometry (the head with its
        # carried load, section 2).
        p = model.kernel_parameters(from_flat_known(bag.params).model)
        q_js, u_js = np.column_stack([xi, psi, chi]), np.column_stack([xi_dot, psi_dot, chi_dot])
        kin = model.head_kinematics(q_js, u_js, np.zeros_like(u_js), p)
        ax, az = _gradient(kin['head_vx'], t), _gradient(kin['head_vz'], t)
        q['head_accel_x'], q['head_accel_z'] = (t, ax), (t, az)
        q['head_accel_g'] = (t, np.hypot(ax, az) / metrics.G0)
        out.sources['head_linear_acceleration'] = FROM_DIFFERENCES
    return out


def _finite(x):
    return None if x is None or not np.isfinite(x) else float(x)


def _hic(t, a_g, window):
    ok = np.isfinite(a_g)
    t, a_g = t[ok], a_g[ok]
    if t.size >= 2:
        keep = np.concatenate(([True], np.diff(t) > 0.0))  # drop repeated stamps
        t, a_g = t[keep], a_g[keep]
    return metrics.hic(t, a_g, window)


def analyze(bag, wrench=None, cfc=None):
    """
    Compute the per-run results of ``headneck analyze``.

    Parameters
    ----------
    bag : headneck_ros.bag.Bag
        What :func:`headneck_ros.bag.read_bag` returned.
    wrench : InputWrench, optional
        The applied load (:func:`input_wrench`); read from the bag if not given.
    cfc : int, optional
        Channel frequency class of the sampled metrics
        (:func:`headneck_ros.recorded_metrics.recorded_metrics`); a record it cannot filter
        raises HeadneckError.

    Returns
    -------
    dict
        JSON-ready results: peaks, HIC15/HIC36 (value and window), BrIC, the sources of the
        head kinematics, message counts of every topic, the applied load (``input_*`` keys,
        ``input_pulses``, ``impact_commands``), the injury metrics replayed and sampled
        (``metrics``), parameters and warnings; the keys are listed in the README
        (``headneck analyze``).

    """
    if wrench is None:
        wrench = input_wrench(bag)
    with np.errstate(all='ignore'):  # damaged samples may be inf/NaN: reported as null
        return _clean(_analyze(bag, wrench, cfc))


def _clean(value):
    """Replace non-finite floats by None, recursively (JSON has no inf/NaN)."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def _analyze(bag, wrench, cfc=None):
    out = series(bag)
    q = out.quantities
    t = q['xi'][0]
    ta, a_g = q['head_accel_g']
    hic15 = _hic(ta, a_g, metrics.HIC15_WINDOW)
    hic36 = _hic(ta, a_g, metrics.HIC36_WINDOW)
    tw, omega = q['head_angular_velocity']
    peak_a_g = metrics.peak_abs(a_g)
    return {
        'bag': str(bag.path),
        'storage': bag.storage,
        'files': len(bag.files),
        'samples': int(t.size),
        't_start_s': _finite(t[0]) if t.size else None,
        't_end_s': _finite(t[-1]) if t.size else None,
        'topics': {name: bag.counts.get(name) for name in sorted(bag.topics)},
        'peak_abs_xi_rad': _finite(metrics.peak_abs(q['xi'][1])),
        'peak_abs_psi_rad': _finite(metrics.peak_abs(q['psi'][1])),
        'peak_abs_chi_m': _finite(metrics.peak_abs(q['chi'][1])),
        'peak_head_angular_velocity_rad_s': _finite(metrics.peak_abs(omega)),
        'peak_head_angular_acceleration_rad_s2': _finite(
            metrics.peak_abs(q['head_angular_acceleration'][1])),
        'peak_head_linear_acceleration_m_s2': _finite(peak_a_g * metrics.G0),
        'peak_head_linear_acceleration_g': _finite(peak_a_g),
        'hic15': hic15.value,
        'hic15_window_s': [_finite(hic15.t1), _finite(hic15.t2)],
        'hic36': hic36.value,
        'hic36_window_s': [_finite(hic36.t1), _finite(hic36.t2)],
        'bric': _finite(metrics.bric(omega)),
        'peak_abs_neck_torque_nm': _finite(metrics.peak_abs(q['neck_torque'][1])),
        'peak_abs_head_torque_nm': _finite(metrics.peak_abs(q['head_torque'][1])),
        **{key: _finite(metrics.peak_abs(q[name][1])) if name in q else None
           for name, key in NECK_PEAKS},
        **input_summary(wrench, _finite(t[0]) if t.size else None),
        'metrics': recorded_metrics(bag, wrench, q, cfc),
        'sources': dict(out.sources),
        'params': bag.params,
        'warnings': list(bag.warnings) + list(wrench.warnings),
    }


CSV_COLUMNS = ('t', 'xi', 'psi', 'chi', 'xi_dot', 'psi_dot', 'chi_dot', 'neck_torque',
               'head_torque', 'torso_force', 'head_angular_velocity',
               'head_angular_acceleration', 'head_accel_x', 'head_accel_z', 'head_accel_g')


def csv_table(bag):
    """
    Return the decoded series of a run as (header, (n, k) array) on the joint_states stamps.

    Head kinematics from ``head_twist`` / ``head_accel`` are taken at equal stamps, or
    linearly interpolated onto the joint_states stamps when the topics are sampled apart.

    Parameters
    ----------
    bag : headneck_ros.bag.Bag
        What :func:`headneck_ros.bag.read_bag` returned.

    Returns
    -------
    tuple
        ``(CSV_COLUMNS, data)``.

    """
    js = _unique_stamps(bag.joint_states)
    with np.errstate(all='ignore'):
        q = series(bag).quantities
    t = js.t
    columns = [t]
    for k in (0, 1, 2):
        for name in JOINT_NAMES:
            columns.append(_column(js, name, k))
    for name in ('head_angular_velocity', 'head_angular_acceleration', 'head_accel_x',
                 'head_accel_z', 'head_accel_g'):
        ts, values = q[name]
        if ts.shape == t.shape and np.array_equal(ts, t):
            columns.append(values)
        elif ts.size >= 2:
            columns.append(np.interp(t, ts, values, left=np.nan, right=np.nan))
        else:
            columns.append(np.full(t.shape, np.nan))
    return CSV_COLUMNS, np.column_stack(columns)


PLOTS = (
    ('xi', 'xi (rad)'),
    ('psi', 'psi (rad)'),
    ('chi', 'chi (m)'),
    ('head_angular_velocity', 'head angular velocity (rad/s)'),
    ('head_angular_acceleration', 'head angular acceleration (rad/s^2)'),
    ('head_accel_g', 'head COM acceleration |a| (g)'),
)
FORCE_PLOT = 'input force |F| (N)'
ZOOM_PLOTS = (
    ('input_force', 'zoom: input force |F| (N)'),
    ('head_angular_acceleration', 'zoom: head ang. accel. (rad/s^2)'),
    ('head_accel_g', 'zoom: head COM |a| (g)'),
)


def _inside(history, window):
    """Return the samples of (t, values) in the window, with one more on either side."""
    t, values = history
    lo = max(int(np.searchsorted(t, window[0])) - 1, 0)
    hi = int(np.searchsorted(t, window[1], side='right')) + 1
    return t[lo:hi], values[lo:hi]


def plot(bags, labels, out, results=None, wrenches=None):
    """
    Plot the time histories of several runs, one subplot per quantity, runs overlaid.

    The kinematics of :data:`PLOTS`, the input force over the run (:func:`force_history`),
    and a zoom on the impact (:func:`impact_window`, all runs' windows together) of the
    input force, the head angular acceleration and the head COM acceleration, each run's
    HIC15 window shaded in its colour.

    Parameters
    ----------
    bags : list of headneck_ros.bag.Bag
        The runs.
    labels : list of str
        Legend label of each run.
    out : str or pathlib.Path
        PNG file to write (matplotlib Agg backend).
    results : list of dict, optional
        :func:`analyze` of each bag (computed if not given).
    wrenches : list of InputWrench, optional
        :func:`input_wrench` of each bag (read if not given).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (see :func:`headneck_ros.plots.plot_histories`).

    """
    if wrenches is None:
        wrenches = [input_wrench(bag) for bag in bags]
    if results is None:
        results = [analyze(bag, w) for bag, w in zip(bags, wrenches)]
    windows = [w for w in map(impact_window, results) if w is not None]
    zoom = (min(w[0] for w in windows), max(w[1] for w in windows)) if windows else None
    runs, spans = {}, {}
    for bag, label, wrench, result in zip(bags, labels, wrenches, results):
        with np.errstate(all='ignore'):
            q = series(bag).quantities
        t = q['xi'][0]
        q['input_force'] = force_history(wrench, (t[0], t[-1]) if t.size else None)
        runs[label] = {title: q[name] for name, title in PLOTS}
        runs[label][FORCE_PLOT] = q['input_force']
        if zoom is None:
            continue
        for name, title in ZOOM_PLOTS:
            runs[label][title] = _inside(q[name], zoom)
        t1, t2 = result.get('hic15_window_s') or (None, None)
        if t1 is not None and t2 is not None:
            text = f'HIC15 window, {label}: {t1:.4f}..{t2:.4f} s'
            spans[label] = {title: [(t1, t2, text)] for _, title in ZOOM_PLOTS}
    xlims = {title: zoom for _, title in ZOOM_PLOTS} if zoom else None
    return plot_histories(out, runs, columns=2, xlims=xlims, spans=spans)
