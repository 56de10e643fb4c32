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
    ('hic15', 'HIC15', '{:.5g}'),
    ('hic36', 'HIC36', '{:.5g}'),
    ('bric', 'BrIC', '{:.5g}'),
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
    return '\n'.join(lines)


def _pulse_line(i, k, p):
    start = '' if p['start_s'] is None else f' ({p["start_s"]:+.6f} s from the bag start)'
    return (f'run {i + 1} pulse {k + 1} ({p["frame_id"] or "world"}): start stamp '
            f'{p["start_stamp_s"]:.6f} s{start}, duration {p["duration_s"]:.6g} s, peak '
            f'force {p["peak_force_n"]:.5g} N at {p["peak_force_stamp_s"]:.6f} s, impulse '
            f'{p["impulse_n_s"]:.6g} N s, peak |moment| {p["peak_abs_moment_nm"]:.5g} N m')
