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
  ``u'(a) = (cos a, -sin a)`` in (x, z) and ``e = (cos alpha, sin alpha)`` (DESIGN.md section 1;
  L, h, alpha from the stored run parameters, Table 1 defaults if the bag has none; a carried
  head load moves h as in DESIGN.md section 2).
- HIC15, HIC36 (resultant head COM acceleration in g) and BrIC (sagittal, w_cy = 56.45 rad/s):
  :mod:`headneck_ros.metrics`.
- neck joint torques: ``joint_states`` effort of ``neck_flexion`` and ``head_flexion`` (N m).
"""

from dataclasses import dataclass, field

from headneck_ros import metrics
from headneck_ros.plots import plot_histories
import numpy as np

# Table 1 of the paper (DESIGN.md section 1), used when a bag stores no parameters.
_DEFAULT_GEOMETRY = {'model.neck_length': 0.12, 'model.head_com_offset': 0.06,
                     'model.torso_axis_angle': 0.0, 'model.head_mass': 4.0,
                     'model.head_load_mass': 0.0, 'model.head_load_offset': 0.0}

FROM_TOPIC = 'topic'
FROM_VELOCITY = 'joint_states velocity'
FROM_DIFFERENCES = 'finite differences of joint_states'


@dataclass
class Series:
    """
    The time histories of one run, on the stamps of their source topic.

    Each entry of ``quantities`` is ``(t, values)`` (s, SI units); names: ``xi``, ``psi``,
    ``chi``, ``head_angular_velocity``, ``head_angular_acceleration``, ``head_accel_x``,
    ``head_accel_z``, ``head_accel_g`` (resultant, in g), ``neck_torque``, ``head_torque``.
    """

    quantities: dict = field(default_factory=dict)
    sources: dict = field(default_factory=dict)


def _geometry(params):
    values = dict(_DEFAULT_GEOMETRY)
    for key in values:
        if params and isinstance(params.get(key), (int, float)):
            values[key] = float(params[key])
    m_h, m_l = values['model.head_mass'], values['model.head_load_mass']
    h = values['model.head_com_offset']
    if m_l > 0.0:
        # Head load lumped into the head (DESIGN.md section 2): h' = (m_H h + m_L d_L) / m_H'.
        h = (m_h * h + m_l * values['model.head_load_offset']) / (m_h + m_l)
    return values['model.neck_length'], h, values['model.torso_axis_angle']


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
    joints = ('neck_flexion', 'head_flexion', 'torso_translation')
    xi, psi, chi = (_column(js, name, 0) for name in joints)
    xi_dot, psi_dot, chi_dot = (_column(js, name, 1) for name in joints)
    out = Series()
    q = out.quantities
    q['xi'], q['psi'], q['chi'] = (t, xi), (t, psi), (t, chi)
    q['neck_torque'] = (t, _column(js, 'neck_flexion', 2))
    q['head_torque'] = (t, _column(js, 'head_flexion', 2))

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
        length, h, alpha = _geometry(bag.params)
        head = xi + psi
        # v_H = d/dt p_H, p_H = chi e + L u(xi) + h u(xi + psi), u(a) = (sin a, cos a) in (x, z)
        # (DESIGN.md section 1), so u'(a) = (cos a, -sin a).
        vx = chi_dot * np.cos(alpha) + length * xi_dot * np.cos(xi) \
            + h * (xi_dot + psi_dot) * np.cos(head)
        vz = chi_dot * np.sin(alpha) - length * xi_dot * np.sin(xi) \
            - h * (xi_dot + psi_dot) * np.sin(head)
        ax, az = _gradient(vx, t), _gradient(vz, t)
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


def analyze(bag):
    """
    Compute the per-run results of ``headneck analyze``.

    Parameters
    ----------
    bag : headneck_ros.bag.Bag
        What :func:`headneck_ros.bag.read_bag` returned.

    Returns
    -------
    dict
        JSON-ready results: peaks, HIC15/HIC36 (value and window), BrIC, the sources of the
        head kinematics, sample counts, parameters and warnings.

    """
    with np.errstate(all='ignore'):  # damaged samples may be inf/NaN: reported as null
        return _clean(_analyze(bag))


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


def _analyze(bag):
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
        'topics': {name: bag.counts.get(name, 0) for name in sorted(bag.topics)},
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
        'sources': dict(out.sources),
        'params': bag.params,
        'warnings': list(bag.warnings),
    }


TABLE_ROWS = (
    ('samples', 'joint_states samples', '{:d}'),
    ('t_end_s', 'last stamp (s)', '{:.4f}'),
    ('peak_abs_xi_rad', 'peak |xi| (rad)', '{:.5g}'),
    ('peak_abs_psi_rad', 'peak |psi| (rad)', '{:.5g}'),
    ('peak_abs_chi_m', 'peak |chi| (m)', '{:.5g}'),
    ('peak_head_angular_velocity_rad_s', 'peak head ang. velocity (rad/s)', '{:.5g}'),
    ('peak_head_angular_acceleration_rad_s2', 'peak head ang. accel. (rad/s^2)', '{:.5g}'),
    ('peak_head_linear_acceleration_m_s2', 'peak head COM accel. (m/s^2)', '{:.5g}'),
    ('peak_head_linear_acceleration_g', 'peak head COM accel. (g)', '{:.5g}'),
    ('hic15', 'HIC15', '{:.5g}'),
    ('hic36', 'HIC36', '{:.5g}'),
    ('bric', 'BrIC', '{:.5g}'),
    ('peak_abs_neck_torque_nm', 'peak |neck torque| (N m)', '{:.5g}'),
    ('peak_abs_head_torque_nm', 'peak |head torque| (N m)', '{:.5g}'),
)


def format_table(results):
    """
    Format results of several runs as a text table, one column per run.

    Parameters
    ----------
    results : list of dict
        Outputs of :func:`analyze`.

    Returns
    -------
    str
        The table, followed by the source of each head-kinematics quantity.

    """
    def cell(result, key, fmt):
        value = result.get(key)
        return '-' if value is None else fmt.format(value)

    heads = [f'run {i + 1}' for i in range(len(results))]
    rows = [[label] + [cell(r, key, fmt) for r in results] for key, label, fmt in TABLE_ROWS]
    widths = [max(len(r[c]) for r in rows + [[''] + heads]) for c in range(len(heads) + 1)]
    lines = []
    for i, result in enumerate(results):
        params = result.get('params')
        stored = f'{len(params)} run parameters stored' if params else 'no run parameters'
        lines.append(f'run {i + 1}: {result["bag"]} ({result["storage"]}, '
                     f'{result["files"]} file(s), {stored})')
    lines.append('')
    lines.append('  '.join(h.rjust(w) for h, w in zip([''] + heads, widths)))
    for row in rows:
        lines.append('  '.join([row[0].ljust(widths[0])]
                               + [c.rjust(w) for c, w in zip(row[1:], widths[1:])]))
    lines.append('')
    for i, result in enumerate(results):
        sources = ', '.join(f'{k.replace("_", " ")}: {v}' for k, v in result['sources'].items())
        lines.append(f'run {i + 1} sources: {sources}')
    return '\n'.join(lines)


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
        for name in ('neck_flexion', 'head_flexion', 'torso_translation'):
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


def plot(bags, labels, out):
    """
    Plot the time histories of several runs, one subplot per quantity, runs overlaid.

    Parameters
    ----------
    bags : list of headneck_ros.bag.Bag
        The runs.
    labels : list of str
        Legend label of each run.
    out : str or pathlib.Path
        PNG file to write (matplotlib Agg backend).

    """
    runs = {}
    for bag, label in zip(bags, labels):
        with np.errstate(all='ignore'):
            q = series(bag).quantities
        runs[label] = {title: q[name] for name, title in PLOTS}
    plot_histories(out, runs, columns=2)
