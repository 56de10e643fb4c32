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
The text table of ``headneck analyze``: one column per run, then each run's sources and pulses.

Re-exported by headneck_ros.analysis.
"""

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
    ('peak_abs_neck_torque_nm', 'peak |neck torque| (N m)', '{:.5g}'),
    ('peak_abs_head_torque_nm', 'peak |head torque| (N m)', '{:.5g}'),
    ('peak_abs_neck_shear_n', 'peak |neck shear| (N)', '{:.5g}'),
    ('peak_abs_neck_axial_n', 'peak |neck axial force| (N)', '{:.5g}'),
    ('peak_abs_neck_moment_nm', 'peak |neck moment| (N m)', '{:.5g}'),
    ('input_pulse_count', 'input pulses', '{:d}'),
    ('peak_input_force_n', 'peak input force (N)', '{:.5g}'),
    ('input_impulse_n_s', 'input impulse (N s)', '{:.6g}'),
    ('input_start_stamp_s', 'input start stamp (s)', '{:.6f}'),
    ('input_start_s', 'input start from bag start (s)', '{:.6f}'),
    ('input_duration_s', 'input duration (s)', '{:.6g}'),
)
"""Rows of the recorded samples as they are (the injury metrics follow, METRIC_LABELS)."""

METRIC_LABELS = {
    'hic15': 'HIC15', 'hic36': 'HIC36', 'bric': 'BrIC', 'damage': 'DAMAGE', 'nij': 'Nij',
    'a3ms': 'a3ms (g)', 'peak_head_alpha': 'head ang. accel. peak (rad/s^2)',
    'peak_head_omega': 'head ang. velocity peak (rad/s)',
    'peak_head_accel_g': 'head COM accel. peak (g)',
    'peak_neck_moment': 'neck moment peak (N m)', 'peak_neck_axial': 'neck axial peak (N)',
    'peak_neck_shear': 'neck shear peak (N)', 'peak_xi': 'xi peak (rad)',
    'peak_psi': 'psi peak (rad)', 'peak_chi': 'chi peak (m)',
}
"""Table label of each key of headneck_ros.run_metrics.METRIC_KEYS (peaks are signed)."""


def _metric_rows(results):
    """Return the rows of the injury metrics: which method, then replayed, then sampled."""
    def value(result, method, key):
        table = (result.get('metrics') or {}).get(method) or {}
        v = table.get(key)
        return '-' if v is None else f'{v:.5g}'

    rows = [['injury metrics from'] + [(r.get('metrics') or {}).get('method', '-')
                                       for r in results]]
    for method in ('replayed', 'sampled'):
        rows += [[f'{label}, {method}'] + [value(r, method, key) for r in results]
                 for key, label in METRIC_LABELS.items()]
    return rows


def _metric_lines(i, metrics):
    """Return the lines saying how the metrics of run i + 1 were made."""
    if not metrics:
        return []
    replay = metrics['replay']
    if replay['made']:
        head = (f'replayed: the run solved again from its stored parameters and '
                f'{replay["input_samples"]} simulator/wrench samples ({replay["loads"]} '
                f'load(s)), dense DTM output at {replay["points"]} instants; it equals the '
                f'recorded joint states within {replay["max_position_error"]:.2g} rad')
    else:
        head = f'sampled; not replayed: {replay["reason"]}'
    lines = [f'run {i + 1} metrics: {head}']
    lines += [f'run {i + 1} replay note: {note}' for note in replay['notes']]
    filtered = (f'CFC {metrics["cfc"]} (SAE J211-1, forward and backward) on '
                f'{", ".join(metrics["filtered"]) or "no signal"}' if metrics.get('cfc')
                else 'unfiltered')
    lines.append(f'run {i + 1} sampled metrics: from the recorded samples, {filtered}; '
                 'peaks are signed (the value of largest magnitude)')
    return lines


def format_table(results):
    """
    Format results of several runs as a text table, one column per run.

    Parameters
    ----------
    results : list of dict
        Outputs of headneck_ros.analysis.analyze.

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
    rows += _metric_rows(results)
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
        counts = ', '.join(f'{k} {"?" if v is None else v}' for k, v in result['topics'].items())
        lines.append(f'run {i + 1} messages: {counts}')
        for k, pulse in enumerate(result.get('input_pulses') or []):
            lines.append(_pulse_line(i, k, pulse))
        lines += _metric_lines(i, result.get('metrics'))
    return '\n'.join(lines)


def _pulse_line(i, k, p):
    start = '' if p['start_s'] is None else f' ({p["start_s"]:+.6f} s from the bag start)'
    return (f'run {i + 1} pulse {k + 1} ({p["frame_id"] or "world"}): start stamp '
            f'{p["start_stamp_s"]:.6f} s{start}, duration {p["duration_s"]:.6g} s, peak '
            f'force {p["peak_force_n"]:.5g} N at {p["peak_force_stamp_s"]:.6f} s, impulse '
            f'{p["impulse_n_s"]:.6g} N s, peak |moment| {p["peak_abs_moment_nm"]:.5g} N m')
