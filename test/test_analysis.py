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
Tests of ``headneck analyze``: a bag written with headneck_ros.bag.write_bag analysed end to end.

Two runs with known motion: one carrying head_twist / head_accel (a half-sine head acceleration
pulse, so HIC is known in closed form) and one with joint_states only, whose head kinematics the
analysis must rebuild by finite differences (compared with the analytic derivatives).

The applied load and the message counts are tested on recordings made as the nodes make them
(:func:`_record_run`): the samples load_input sends for impact commands
(headneck_ros.load_commands.impact_samples), the model solved under those samples as the
simulator interpolates them, the simulator's CDR templates, and a SegmentedBagWriter that
subscribes to load_input's topics late, as the recorder does when their publishers show up.
The counts are checked against the independent readers: the ``mcap`` package for MCAP, SQL on
the ``messages`` table for sqlite3.
"""

import collections
from dataclasses import replace
import io
import json
import os
import shutil
import sqlite3
import struct
import subprocess
import sys

from headneck_ros import (analysis, filters, loads, metrics, model, params, recorded_metrics,
                          run_metrics, solvers)
from headneck_ros.bag import (accel_stamped, joint_state, read_bag, recover_bag,
                              SegmentedBagWriter, twist_stamped, typestore, write_bag)
from headneck_ros.commands import analyze
from headneck_ros.input_streams import parse_frame
from headneck_ros.load_commands import impact_samples, NS, to_stamp
from headneck_ros.nodes.templates import (clock_template, joint_state_template, StreamEncoder,
                                          vector6_template)
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from scipy import optimize
import yaml

RATE = 1000.0
PULSE_PEAK_G, PULSE_DURATION, PULSE_START = 60.0, 0.012, 0.05


def _pulse_run(path, storage='mcap'):
    """Joint states plus head_twist/head_accel; head_accel carries a half-sine pulse."""
    t = np.arange(0, 201) / RATE
    w = 2 * np.pi * 5.0
    xi, psi, chi = 0.3 * np.sin(w * t), -0.1 * np.sin(w * t), 0.02 * t
    xi_d, psi_d, chi_d = 0.3 * w * np.cos(w * t), -0.1 * w * np.cos(w * t), 0.02 + 0 * t
    tau = np.stack([-20.0 * xi, -5.0 * psi, 0.0 * t], axis=1)
    phase = (t - PULSE_START) / PULSE_DURATION
    a_g = np.where((phase >= 0) & (phase <= 1), PULSE_PEAK_G * np.sin(np.pi * phase), 0.0)
    a_g = np.maximum(a_g, 0.0)
    ax, az = 0.6 * a_g * metrics.G0, -0.8 * a_g * metrics.G0
    omega = xi_d + psi_d
    alpha = np.gradient(omega, t)
    msgs = []
    for i in range(t.size):
        msgs.append(('/joint_states', joint_state(
            t[i], [xi[i], psi[i], chi[i]], [xi_d[i], psi_d[i], chi_d[i]], tau[i])))
        msgs.append(('/head_twist', twist_stamped(t[i], [0, 0, 0], [0, omega[i], 0])))
        msgs.append(('/head_accel', accel_stamped(t[i], [ax[i], 0, az[i]],
                                                        [0, alpha[i], 0])))
    write_bag(path, msgs, storage, params={'model.head_mass': 4.0})
    return {'t': t, 'xi': xi, 'psi': psi, 'chi': chi, 'a_g': a_g, 'omega': omega,
            'alpha': alpha, 'tau': tau}


def _joint_only_run(path, geometry, stored=None):
    """
    Joint states only: the analysis must differentiate; geometry = (L, h, alpha).

    ``stored`` replaces the run parameters stored in the bag (default: the geometry).
    """
    length, h, tilt = geometry
    t = np.arange(0, 501) / 2000.0
    w = 2 * np.pi * 3.0
    xi, xi_d, xi_dd = 0.4 * np.sin(w * t), 0.4 * w * np.cos(w * t), -0.4 * w * w * np.sin(w * t)
    psi, psi_d, psi_dd = 0.2 * np.sin(2 * w * t), 0.4 * w * np.cos(2 * w * t), \
        -0.8 * w * w * np.sin(2 * w * t)
    chi, chi_d, chi_dd = 0.5 * t ** 2, t, np.ones_like(t)
    write_bag(path, (
        ('joint_states', joint_state(t[i], [xi[i], psi[i], chi[i]],
                                           [xi_d[i], psi_d[i], chi_d[i]], [1.0, -2.0, 0.0]))
        for i in range(t.size)), params=stored or {'model.neck_length': length,
                                                   'model.head_com_offset': h,
                                                   'model.torso_axis_angle': tilt})
    # Analytic head COM acceleration: p_H = chi e + L u(xi) + h u(xi + psi),
    # u(a) = (sin a, cos a) (DESIGN.md section 1), differentiated twice by hand.
    th, th_d, th_dd = xi + psi, xi_d + psi_d, xi_dd + psi_dd
    ax = chi_dd * np.cos(tilt) + length * (xi_dd * np.cos(xi) - xi_d ** 2 * np.sin(xi)) \
        + h * (th_dd * np.cos(th) - th_d ** 2 * np.sin(th))
    az = chi_dd * np.sin(tilt) + length * (-xi_dd * np.sin(xi) - xi_d ** 2 * np.cos(xi)) \
        + h * (-th_dd * np.sin(th) - th_d ** 2 * np.cos(th))
    return {'t': t, 'omega': th_d, 'alpha': th_dd, 'ax': ax, 'az': az}


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_analysis_of_topic_run(tmp_path, storage):
    truth = _pulse_run(tmp_path / 'run', storage)
    result = analysis.analyze(read_bag(tmp_path / 'run'))
    assert result['samples'] == 201 and result['storage'] == storage
    assert result['peak_abs_xi_rad'] == pytest.approx(np.abs(truth['xi']).max(), rel=1e-12)
    assert result['peak_abs_psi_rad'] == pytest.approx(np.abs(truth['psi']).max(), rel=1e-12)
    assert result['peak_abs_chi_m'] == pytest.approx(0.004, rel=1e-12)
    assert result['peak_head_linear_acceleration_g'] == pytest.approx(truth['a_g'].max(),
                                                                      rel=1e-12)
    assert result['peak_head_linear_acceleration_m_s2'] == pytest.approx(
        truth['a_g'].max() * metrics.G0, rel=1e-12)
    # The same exact search on the written samples, and near the half-sine closed form
    # (tan x = 5x/3; at 1 kHz over a 12 ms pulse the sampled value is 1.4 % low, the
    # (dt / T)^2 scaling of test_metrics).
    expect = metrics.hic(truth['t'], truth['a_g'], metrics.HIC15_WINDOW)
    assert result['hic15'] == pytest.approx(expect.value, rel=1e-12)
    assert result['hic15_window_s'] == pytest.approx([expect.t1, expect.t2], abs=1e-9)
    x = optimize.brentq(lambda x: np.tan(x) - 5 * x / 3, 0.5, 1.5, xtol=1e-15)
    d = 2 * PULSE_DURATION * x / np.pi
    closed = d ** -1.5 * (2 * PULSE_PEAK_G * PULSE_DURATION / np.pi) ** 2.5 * np.sin(x) ** 2.5
    assert result['hic15'] == pytest.approx(closed, rel=2e-2) and result['hic15'] < closed
    # d* = 0.67 T = 8.0 ms < 15 ms: the window bound is not active.
    assert result['hic36'] == pytest.approx(result['hic15'], rel=1e-12)
    assert result['bric'] == pytest.approx(np.abs(truth['omega']).max() / 56.45, rel=1e-12)
    assert result['peak_head_angular_acceleration_rad_s2'] == pytest.approx(
        np.abs(truth['alpha']).max(), rel=1e-12)
    assert result['peak_abs_neck_torque_nm'] == pytest.approx(np.abs(truth['tau'][:, 0]).max())
    assert result['peak_abs_head_torque_nm'] == pytest.approx(np.abs(truth['tau'][:, 1]).max())
    assert result['sources']['head_linear_acceleration'] == 'topic head_accel'
    assert result['params'] == {'model.head_mass': 4.0}


def test_analysis_by_finite_differences(tmp_path):
    geometry = (0.12, 0.07, 0.2)
    truth = _joint_only_run(tmp_path / 'run', geometry)
    bag = read_bag(tmp_path / 'run')
    assert bag.head_twist is None and bag.head_accel is None
    result = analysis.analyze(bag)
    assert result['sources'] == {'head_angular_velocity': analysis.FROM_VELOCITY,
                                 'head_angular_acceleration': analysis.FROM_DIFFERENCES,
                                 'head_linear_acceleration': analysis.FROM_DIFFERENCES}
    q = analysis.series(bag).quantities
    # Second-order differences at 2 kHz of motions of 3-6 Hz: relative error ~ (w dt)^2 / 6.
    scale = np.abs(truth['ax']).max()
    np.testing.assert_allclose(q['head_accel_x'][1], truth['ax'], atol=2e-3 * scale)
    np.testing.assert_allclose(q['head_accel_z'][1], truth['az'], atol=2e-3 * scale)
    np.testing.assert_allclose(q['head_angular_acceleration'][1], truth['alpha'],
                               atol=2e-3 * np.abs(truth['alpha']).max())
    assert result['bric'] == pytest.approx(np.abs(truth['omega']).max() / 56.45, rel=1e-12)
    peak = np.hypot(truth['ax'], truth['az']).max()
    assert result['peak_head_linear_acceleration_m_s2'] == pytest.approx(peak, rel=5e-3)


def test_finite_differences_take_the_parameter_defaults(tmp_path):
    # A carried head load without its offset: d_L is the parameter default (0.15 m), so the
    # head COM is that of params.ModelParams; a bad stored value is left out for its default.
    stored = {'model.head_load_mass': 2.0, 'model.neck_length': -1.0, 'model.unknown': 3}
    m = params.ModelParams(head_load_mass=2.0)
    assert m.head_load_offset == 0.15
    geometry = (m.neck_length, m.head_with_load()[1], m.torso_axis_angle)
    truth = _joint_only_run(tmp_path / 'run', geometry, stored)
    q = analysis.series(read_bag(tmp_path / 'run')).quantities
    scale = np.abs(truth['ax']).max()
    np.testing.assert_allclose(q['head_accel_x'][1], truth['ax'], atol=2e-3 * scale)
    np.testing.assert_allclose(q['head_accel_z'][1], truth['az'], atol=2e-3 * scale)


def test_run_table_json_csv_plot(tmp_path):
    _pulse_run(tmp_path / 'a')
    _joint_only_run(tmp_path / 'b', (0.12, 0.06, 0.0))
    out, err = io.StringIO(), io.StringIO()
    code = analyze.run([str(tmp_path / 'a'), str(tmp_path / 'b'), str(tmp_path / 'missing')],
                       as_json=True, csv=str(tmp_path / 'series.csv'),
                       plot=str(tmp_path / 'runs.png'), stdout=out, stderr=err)
    assert code == 2
    doc = json.loads(out.getvalue())
    assert len(doc['runs']) == 2 and len(doc['errors']) == 1
    assert 'missing: no such file or directory' in doc['errors'][0]
    # No simulator/wrench in these bags: no applied load, and no error for it.
    assert doc['runs'][1]['input_wrench_topic'] is None
    assert doc['runs'][1]['input_pulse_count'] == 0 and doc['runs'][1]['input_pulses'] == []
    assert doc['runs'][1]['peak_input_force_n'] is None
    assert doc['runs'][0]['topics'] == {'/head_accel': 201, '/head_twist': 201,
                                        '/joint_states': 201}
    assert err.getvalue().count('\n') == 1
    assert (tmp_path / 'runs.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    data = np.loadtxt(tmp_path / 'series_1.csv', delimiter=',', skiprows=1)
    header = (tmp_path / 'series_1.csv').read_text().splitlines()[0].split(',')
    assert tuple(header) == analysis.CSV_COLUMNS and data.shape == (201, len(header))
    assert (tmp_path / 'series_2.csv').exists()
    a_g = data[:, header.index('head_accel_g')]
    assert a_g.max() == pytest.approx(doc['runs'][0]['peak_head_linear_acceleration_g'])
    out = io.StringIO()
    assert analyze.run([str(tmp_path / 'a')], stdout=out, stderr=io.StringIO()) == 0
    table = out.getvalue()
    for label in ('HIC15', 'HIC36', 'BrIC', 'peak |xi| (rad)', 'peak head COM accel. (g)'):
        assert label in table


def test_headneck_analyze_command(tmp_path):
    _pulse_run(tmp_path / 'a')
    proc = subprocess.run([sys.executable, '-m', 'headneck_ros.cli', 'analyze', '--json',
                           str(tmp_path / 'a'), '--csv', str(tmp_path / 'a.csv')],
                          capture_output=True, text=True, timeout=120, env=dict(os.environ))
    assert proc.returncode == 0, proc.stderr
    run = json.loads(proc.stdout)['runs'][0]
    assert run['hic15'] > 0 and (tmp_path / 'a.csv').exists()
    proc = subprocess.run([sys.executable, '-m', 'headneck_ros.cli', 'analyze',
                           str(tmp_path / 'nope')], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and 'Traceback' not in proc.stderr
    assert proc.stderr.strip() == f'headneck analyze: error: {tmp_path / "nope"}: no such file ' \
                                  'or directory'


def test_duplicate_stamps_and_non_finite_values(tmp_path):
    # A message recorded twice and a damaged (inf) sample: no warning noise, JSON stays valid.
    msgs = [('/joint_states', joint_state(i * 1e-3, [0.1 * i, 0, 0], [1, 1, 0], [0, 0, 0]))
            for i in range(20)]
    msgs.insert(5, msgs[5])
    msgs.append(('/joint_states', joint_state(0.05, [np.inf, 0, 0], [np.nan, 0, 0],
                                                    [0, 0, 0])))
    write_bag(tmp_path / 'dup', msgs)
    out, err = io.StringIO(), io.StringIO()
    with np.errstate(all='raise'):
        assert analyze.run([str(tmp_path / 'dup')], as_json=True, stdout=out, stderr=err) == 0
    run = json.loads(out.getvalue())['runs'][0]
    assert run['samples'] == 21 and run['peak_abs_xi_rad'] is None


# --------------------------------------------------------------------------------------------
# Recordings of the node pipeline: the applied load and the message counts

WRENCH = 'geometry_msgs/msg/WrenchStamped'
TYPES = {'/joint_states': 'sensor_msgs/msg/JointState',
         '/head_twist': 'geometry_msgs/msg/TwistStamped',
         '/head_accel': 'geometry_msgs/msg/AccelStamped', '/clock': 'rosgraph_msgs/msg/Clock',
         '/load_input/impact': WRENCH, '/simulator/wrench': WRENCH}
EPOCH_NS = 1_800_000_000 * NS    # wall clock of the recording (bag log times)
SAMPLE_PERIOD_NS = 10_000        # load_input's default sample_period, 10 us
IMPACT_START_NS = 103_000_000    # the demo's default impact starts at stamp 0.103 s


def _impact_command(impact, frame_id):
    """Return the CDR of a load_input ~/impact command (stamp zero: ``lead`` after now)."""
    store = typestore()
    types = store.types
    vector = types['geometry_msgs/msg/Vector3']
    msg = types[WRENCH](
        header=types['std_msgs/msg/Header'](
            stamp=types['builtin_interfaces/msg/Time'](sec=0, nanosec=0), frame_id=frame_id),
        wrench=types['geometry_msgs/msg/Wrench'](
            force=vector(x=impact.force[0], y=0.0, z=impact.force[1]),
            torque=vector(x=0.0, y=impact.moment, z=0.0)))
    return bytes(store.serialize_cdr(msg, WRENCH))


def _record_run(path, storage, impacts, t_end=0.3, segment_size=40_000, close=True,
                stored=None):
    """
    Record a run as the nodes do; return (writer, solution, [(stamps ns, values) sent]).

    ``impacts``: [(loads.Impact with start 0, start stamp ns, header.frame_id)]. Each impact is
    sampled as load_input samples it, the model is solved under the samples as the simulator
    applies them (loads.SampledWrench), the outputs are encoded in the simulator's CDR templates
    and everything is written in log-time order; load_input's two topics are added when its
    first message comes, after the first segment has opened. ``stored`` replaces the run
    parameters stored in the bag.
    """
    sent, inputs = [], []
    for impact, start_ns, frame_id in impacts:
        stamps, values = impact_samples(impact, start_ns, SAMPLE_PERIOD_NS)
        sent.append((stamps, values))
        frame, point = parse_frame(frame_id)
        inputs.append(loads.SampledWrench(tuple(stamps / NS), tuple(map(tuple, values)),
                                          point, frame))
    ref = solvers.solve(params.RunParams(), inputs, t_end, 1000.0)
    kin = ref.kinematics
    js, js_stamp, (pos, vel, eff) = joint_state_template()
    tw, tw_stamp, tw_data = vector6_template()
    ac, ac_stamp, ac_data = vector6_template()
    ck, ck_stamp = clock_template()
    events = []
    for k in range(ref.t.size):
        ns = int(round(ref.t[k] * NS))
        stamp = to_stamp(ns)
        for buf, at in ((js, js_stamp), (tw, tw_stamp), (ac, ac_stamp), (ck, ck_stamp)):
            struct.pack_into('<iI', buf, at, *stamp)
        struct.pack_into('<3d', js, pos, *ref.x[k, :3])
        struct.pack_into('<3d', js, vel, *ref.x[k, 3:])
        struct.pack_into('<3d', js, eff, *ref.effort[k])
        struct.pack_into('<6d', tw, tw_data, kin['head_vx'][k], 0.0, kin['head_vz'][k], 0.0,
                         kin['head_omega'][k], 0.0)
        struct.pack_into('<6d', ac, ac_data, kin['head_ax'][k], 0.0, kin['head_az'][k], 0.0,
                         kin['head_alpha'][k], 0.0)
        log = EPOCH_NS + ns + 200_000
        events += [(log, '/joint_states', bytes(js)), (log, '/head_twist', bytes(tw)),
                   (log, '/head_accel', bytes(ac)), (log, '/clock', bytes(ck))]
    for (impact, _, frame_id), (stamps, values) in zip(impacts, sent):
        log = EPOCH_NS + int(stamps[0]) - 50_000_000   # sent lead = 50 ms ahead
        events.append((log, '/load_input/impact', _impact_command(impact, frame_id)))
        buf, stamp_at, data_at = vector6_template(frame_id)
        for i, (ns, (fx, fz, my)) in enumerate(zip(stamps.tolist(), values.tolist())):
            struct.pack_into('<iI', buf, stamp_at, *to_stamp(ns))
            struct.pack_into('<6d', buf, data_at, fx, 0.0, fz, 0.0, my, 0.0)
            events.append((log + 1000 * (i + 1), '/simulator/wrench', bytes(buf)))
    events.sort(key=lambda e: e[0])
    writer = SegmentedBagWriter(path, storage, segment_duration=1000.0,
                                segment_size=segment_size)
    tids = {t: writer.add_topic(t, TYPES[t])
            for t in ('/joint_states', '/head_twist', '/head_accel', '/clock')}
    writer.set_params(stored or {'model.head_mass': 4.0})
    for log, topic, data in events:
        if topic not in tids:
            for late in ('/load_input/impact', '/simulator/wrench'):
                tids[late] = writer.add_topic(late, TYPES[late])
        writer.write(tids[topic], log, data)
    if close:
        writer.close(timeout=60)
    return writer, ref, sent


def _files(bag):
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return [bag / name for name in meta['relative_file_paths']]


def _independent_counts(files):
    """Count messages per topic with the ``mcap`` package (MCAP) or SQL (sqlite3)."""
    counts = collections.Counter()
    for path in files:
        if path.suffix == '.mcap':
            with path.open('rb') as stream:
                reader = make_reader(stream)
                for channel in reader.get_summary().channels.values():
                    counts[channel.topic] += 0   # a topic without messages in this file: 0
                for _, channel, _ in reader.iter_messages():
                    counts[channel.topic] += 1
        else:
            con = sqlite3.connect(path)
            try:
                counts.update(dict(con.execute(
                    'SELECT topics.name, COUNT(messages.id) FROM topics LEFT JOIN messages '
                    'ON messages.topic_id = topics.id GROUP BY topics.name')))
            finally:
                con.close()
    return dict(counts)


def _analyze_json(path):
    out = io.StringIO()
    assert analyze.run([str(path)], as_json=True, stdout=out, stderr=io.StringIO()) == 0
    return json.loads(out.getvalue())['runs'][0]


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_topic_counts_equal_an_independent_reader(tmp_path, storage):
    bag = tmp_path / 'run'
    writer, _, _ = _record_run(bag, storage, [(loads.Impact(start=0.0), IMPACT_START_NS, '')])
    assert len(writer.segments) >= 3
    truth = _independent_counts(_files(bag))
    assert truth['/simulator/wrench'] == 1001 and truth['/load_input/impact'] == 1
    assert truth['/joint_states'] == 301
    run = _analyze_json(bag)
    assert run['topics'] == truth
    assert run['input_wrench_samples'] == 1001 and len(run['impact_commands']) == 1
    # The metadata.yaml the segmented writer keeps says the same.
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert {t['topic_metadata']['name']: t['message_count']
            for t in meta['topics_with_message_count']} == truth
    # One storage file read on its own: its own counts.
    for path in _files(bag):
        assert read_bag(path, require_joint_states=False).counts == \
            _independent_counts([path])


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_topic_counts_of_a_recovered_bag(tmp_path, storage):
    bag, killed = tmp_path / 'run', tmp_path / 'killed'
    writer, _, _ = _record_run(bag, storage, [(loads.Impact(start=0.0), IMPACT_START_NS, '')],
                               close=False)
    assert writer.flush(60)
    shutil.copytree(bag, killed)   # the folder as a SIGKILL leaves it: one segment open
    writer.close(60)
    assert list(killed.glob('*.open'))
    recover_bag(killed)
    truth = _independent_counts(_files(killed))
    assert truth['/simulator/wrench'] == 1001
    assert _analyze_json(killed)['topics'] == truth


def _decoded_wrench(bag):
    """Return stamps (ns) and fx, fz, my of simulator/wrench by mcap-ros2-support."""
    rows = []
    for path in _files(bag):
        with path.open('rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, _, msg in reader.iter_decoded_messages(topics=['/simulator/wrench']):
                stamp = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
                rows.append((stamp, msg.wrench.force.x, msg.wrench.force.z, msg.wrench.torque.y))
    rows.sort()
    return np.array([r[0] for r in rows]), np.array([r[1:] for r in rows])


def test_input_pulse_of_a_recorded_impact(tmp_path):
    bag = tmp_path / 'run'
    peak, duration = 400.0, 0.01
    _record_run(bag, 'mcap', [(loads.Impact(force=(peak, 0.0), duration=duration, start=0.0),
                               IMPACT_START_NS, '')])
    run = _analyze_json(bag)
    assert run['input_wrench_topic'] == '/simulator/wrench' and run['input_pulse_count'] == 1
    pulse, = run['input_pulses']
    # Impulse of a half-sine: integral of P sin(pi t / T) over [0, T] = 2 P T / pi; the
    # trapezoid sum of its samples every h is h P cot(pi h / (2 T)) (sum of sin(k pi / N),
    # k = 0..N, is cot(pi / (2 N))), 8.2e-7 relative below: (pi h / T)^2 / 12, the trapezoid
    # rule's error term for sin.
    h = SAMPLE_PERIOD_NS / NS
    assert pulse['impulse_n_s'] == pytest.approx(2 * peak * duration / np.pi, rel=1e-6)
    assert pulse['impulse_n_s'] == pytest.approx(h * peak / np.tan(np.pi * h / (2 * duration)),
                                                 rel=1e-12)
    assert pulse['impulse_x_n_s'] == pulse['impulse_n_s'] and pulse['impulse_z_n_s'] == 0.0
    assert run['input_impulse_n_s'] == pulse['impulse_n_s']
    assert pulse['peak_force_n'] == run['peak_input_force_n'] == peak
    assert pulse['peak_force_stamp_s'] == pytest.approx(IMPACT_START_NS / NS + duration / 2,
                                                        abs=1e-12)
    # The start, by the independent decoder: the force leaves zero right after the zero sample
    # before the first non-zero one (the simulator interpolates linearly between samples).
    stamps, values = _decoded_wrench(bag)
    first = np.flatnonzero(np.any(values != 0.0, axis=1))[0]
    assert first == 1 and stamps[first] - stamps[first - 1] == SAMPLE_PERIOD_NS
    assert pulse['start_stamp_ns'] == stamps[first - 1] == IMPACT_START_NS
    assert pulse['start_stamp_s'] == run['input_start_stamp_s'] == IMPACT_START_NS / NS
    last = np.flatnonzero(np.any(values != 0.0, axis=1))[-1]
    assert pulse['end_stamp_ns'] == stamps[last + 1] == IMPACT_START_NS + duration * NS
    assert pulse['duration_s'] == run['input_duration_s'] == duration
    assert run['t_start_s'] == 0.0
    assert pulse['start_s'] == run['input_start_s'] == IMPACT_START_NS / NS - run['t_start_s']
    assert run['impact_commands'][0]['force_x_n'] == peak
    out = io.StringIO()
    analyze.run([str(bag)], stdout=out, stderr=io.StringIO())
    table = out.getvalue()
    assert 'input impulse (N s)' in table and 'peak input force (N)' in table
    assert '/simulator/wrench 1001' in table and '/load_input/impact 1' in table
    assert 'run 1 pulse 1 (world): start stamp 0.103000 s' in table


def test_several_pulses_and_streams(tmp_path):
    bag = tmp_path / 'run'
    half_sine = loads.Impact(force=(400.0, 0.0), start=0.0)
    rectangle = loads.Impact(force=(0.0, -150.0), moment=2.0, duration=0.005, shape='rectangle',
                             start=0.0)
    triangle = loads.Impact(force=(30.0, 40.0), duration=0.004, shape='triangle', start=0.0)
    _, _, sent = _record_run(bag, 'mcap', [(half_sine, IMPACT_START_NS, ''),
                                           (rectangle, 150_000_000, 'head@0.1,0.02'),
                                           (triangle, 200_000_000, '')])
    run = _analyze_json(bag)
    assert run['input_pulse_count'] == 3
    first, second, third = run['input_pulses']
    assert [p['start_stamp_ns'] for p in run['input_pulses']] == \
        [IMPACT_START_NS, 150_000_000, 200_000_000]
    assert [p['frame_id'] for p in run['input_pulses']] == ['', 'head@0.1,0.02', '']
    # A rectangle starts with a jump and ends in a 1 ns ramp (load_input): P T + P 1e-9 / 2.
    assert second['start_stamp_ns'] == sent[1][0][0] and second['end_stamp_ns'] == \
        150_000_000 + 5_000_000 + 1
    assert second['impulse_z_n_s'] == pytest.approx(-150.0 * (0.005 + 0.5e-9), rel=1e-12)
    assert second['angular_impulse_nm_s'] == pytest.approx(2.0 * (0.005 + 0.5e-9), rel=1e-12)
    assert second['peak_force_n'] == 150.0 and second['peak_abs_moment_nm'] == 2.0
    # A triangle: P T / 2, here |(30, 40)| = 50 N.
    assert third['impulse_n_s'] == pytest.approx(50.0 * 0.004 / 2, rel=1e-12)
    assert third['peak_force_n'] == pytest.approx(50.0, rel=1e-15)
    assert run['peak_input_force_n'] == 400.0
    assert run['input_impulse_n_s'] == pytest.approx(sum(p['impulse_n_s'] for p in
                                                         run['input_pulses']), rel=1e-15)
    assert run['input_duration_s'] == pytest.approx(0.204 - 0.103, abs=1e-15)
    assert len(run['impact_commands']) == 3


def test_pulse_splitting_follows_the_simulator_streams():
    # A zero sample after a non-zero one ends a pulse; the next non-zero sample starts a new one
    # with a jump (input_streams.InputStream); two zero samples: the ramp starts at the second.
    stamps = np.arange(9, dtype=np.int64) * 1000
    values = np.zeros((9, 3))
    values[[1, 3, 6], 0] = [2.0, 4.0, 6.0]
    found = analysis.pulses(stamps, values)
    assert [(p['start_stamp_ns'], p['end_stamp_ns']) for p in found] == \
        [(0, 2000), (3000, 4000), (5000, 7000)]
    assert [p['impulse_n_s'] for p in found] == pytest.approx([2e-6, 2e-6, 6e-6], rel=1e-12)
    assert analysis.pulses(stamps, np.zeros((9, 3))) == []


def test_plot_shows_the_input_force_and_the_impact_zoom(tmp_path):
    bag = tmp_path / 'run'
    _record_run(bag, 'mcap', [(loads.Impact(start=0.0), IMPACT_START_NS, '')])
    read = read_bag(bag)
    result = analysis.analyze(read)
    figure = analysis.plot([read], ['run 1'], tmp_path / 'run.png')
    assert (tmp_path / 'run.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    axes = {ax.get_ylabel(): ax for ax in figure.axes}
    zooms = [title for _, title in analysis.ZOOM_PLOTS]
    assert list(axes) == [title for _, title in analysis.PLOTS] + [analysis.FORCE_PLOT] + zooms
    # The input force over the run: 400 N at the peak, zero at both ends of the run.
    line, = axes[analysis.FORCE_PLOT].get_lines()
    t, force = line.get_data()
    assert force.max() == 400.0 and t[0] == 0.0 and t[-1] == pytest.approx(0.3)
    assert force[0] == force[-1] == 0.0
    assert t[np.argmax(force)] == pytest.approx(0.108, abs=1e-12)
    # The zoom: pulse start - 10 ms to + 60 ms (it holds the HIC15 window +- 10 ms here),
    # the HIC15 window shaded in each zoomed view.
    t1, t2 = result['hic15_window_s']
    assert IMPACT_START_NS / NS <= t1 < t2 <= IMPACT_START_NS / NS + 0.05
    start = result['input_start_stamp_s']
    for title in zooms:
        ax = axes[title]
        assert ax.get_xlim() == pytest.approx((start - 0.01, start + 0.06), abs=1e-12)
        span, = ax.patches   # axvspan: a Rectangle in data x, axes y
        assert span.get_x() == pytest.approx(t1, abs=1e-12)
        assert span.get_x() + span.get_width() == pytest.approx(t2, abs=1e-12)
        zoom_t, _ = ax.get_lines()[0].get_data()
        assert zoom_t[0] <= start - 0.01 and zoom_t[-1] >= start + 0.06
        if title != zooms[0]:   # the kinematics at 1 kHz: the ~71 samples of the zoom + 2
            assert 71 <= zoom_t.size <= 73
    legend = [text.get_text() for text in axes[zooms[-1]].get_legend().get_texts()]
    assert any(text.startswith('HIC15 window') for text in legend)
    # The kinematics keep one shared time axis over the run.
    assert axes['xi (rad)'].get_xlim() == axes['head COM acceleration |a| (g)'].get_xlim()


def test_neck_load_series_and_peaks(tmp_path):
    """neck_load (the simulator's CDR) gives the neck_* series and their peaks in the table."""
    impact = loads.Impact(force=(500.0, -200.0), point=(0.1, 0.02))
    ref = solvers.solve(params.RunParams(), [impact], 0.3, RATE)
    kin = ref.kinematics
    twist, accel = (np.column_stack([kin[a], kin[b], kin[c]]) for a, b, c in (
        ('head_vx', 'head_vz', 'head_omega'), ('head_ax', 'head_az', 'head_alpha')))
    stamps = np.rint(ref.t * NS).astype(np.int64)
    joints, _, _, necks, _ = StreamEncoder().encode(stamps, ref.x, ref.effort, twist, accel,
                                                    ref.neck_load)
    msgs = [(f'/{topic}', data) for i in range(ref.t.size)
            for topic, data in (('joint_states', joints[i]), ('neck_load', necks[i]))]
    path = tmp_path / 'run'
    writer = SegmentedBagWriter(path, 'mcap')
    tids = {topic: writer.add_topic(topic, msgtype) for topic, msgtype in (
        ('/joint_states', TYPES['/joint_states']), ('/neck_load', WRENCH))}
    for i, (topic, data) in enumerate(msgs):
        writer.write(tids[topic], EPOCH_NS + int(stamps[i // 2]), data)
    writer.close(timeout=60)
    bag = read_bag(path)
    q = analysis.series(bag).quantities
    for i, name in enumerate(model.NECK_LOADS):
        t, values = q[name]
        np.testing.assert_allclose(t, ref.t, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(values, ref.neck_load[:, i])
    result = analysis.analyze(bag)
    for i, (name, key) in enumerate(analysis.NECK_PEAKS):
        assert name == model.NECK_LOADS[i]
        assert result[key] == np.abs(ref.neck_load[:, i]).max()
    assert result['peak_abs_neck_moment_nm'] > 1.0
    rows = dict(line.rsplit(None, 1) for line in analysis.format_table([result]).splitlines()
                if line.startswith('peak |neck'))
    assert rows['peak |neck moment| (N m)'] == f'{result["peak_abs_neck_moment_nm"]:.5g}'
    assert rows['peak |neck shear| (N)'] == f'{result["peak_abs_neck_shear_n"]:.5g}'
    # Without the topic: no series, the peaks are null.
    _pulse_run(tmp_path / 'old')
    old = analysis.analyze(read_bag(tmp_path / 'old'))
    assert all(old[key] is None for _, key in analysis.NECK_PEAKS)


# --------------------------------------------------------------------------------------------
# Injury metrics: replayed and sampled (headneck_ros.recorded_metrics)


def _relative(a, b):
    return abs(a - b) / abs(b) if b else abs(a)


def _table_rows(result):
    """Return {label: cell} of the one-run table's rows."""
    rows = {}
    for line in analysis.format_table([result]).splitlines():
        label, _, cell = line.rpartition('  ')
        if label.strip():
            rows[label.strip()] = cell.strip()
    return rows


def test_metrics_replayed_from_a_recording_equal_the_dense_solution(tmp_path):
    path = tmp_path / 'run'
    impact = loads.Impact(start=0.0)
    _record_run(path, 'mcap', [(impact, IMPACT_START_NS, '')])
    bag = read_bag(path)
    result = analysis.analyze(bag)
    m = result['metrics']
    assert m['method'] == 'replayed' and m['replay']['made'] and m['replay']['reason'] == ''
    assert m['replay']['input_samples'] == 1001 and m['replay']['loads'] == 1
    assert m['replay']['max_position_error'] < 1e-12
    # The pulse the samples came from, solved directly, on the recorded span.
    dense = run_metrics.dense_metrics(params.RunParams(),
                                      [replace(impact, start=IMPACT_START_NS / NS)],
                                      result['t_end_s'], result['t_start_s'])
    for key in run_metrics.METRIC_KEYS:
        if key.startswith('peak_neck') or key == 'nij':
            assert m['sampled'][key] is None   # this recording has no neck_load topic
        assert _relative(m['replayed'][key], dense.values[key]) <= 1e-4, key
    # The sampled metrics: those of the recorded series; at 1 kHz the HIC reads low.
    q = analysis.series(bag).quantities
    direct = run_metrics.metrics_of_histories(recorded_metrics.sampled_histories(q))
    assert m['sampled']['hic15'] == direct['hic15'] and m['sampled']['damage'] == \
        direct['damage']
    assert m['sampled']['hic15'] < 0.99 * m['replayed']['hic15']
    rows = _table_rows(result)
    assert rows['injury metrics from'] == 'replayed'
    assert rows['HIC15, replayed'] == f'{m["replayed"]["hic15"]:.5g}'
    assert rows['HIC15, sampled'] == f'{m["sampled"]["hic15"]:.5g}'
    assert rows['Nij, sampled'] == '-'
    text = analysis.format_table([result])
    assert 'run 1 metrics: replayed: the run solved again' in text
    assert 'run 1 sampled metrics: from the recorded samples, unfiltered' in text


def test_metrics_fall_back_to_sampled_when_the_replay_differs(tmp_path):
    path = tmp_path / 'run'
    # The stored head mass is not the one the run was solved with: the check finds it.
    _record_run(path, 'mcap', [(loads.Impact(start=0.0), IMPACT_START_NS, '')],
                stored={'model.head_mass': 5.0})
    result = analysis.analyze(read_bag(path))
    m = result['metrics']
    assert m['method'] == 'sampled' and m['replayed'] is None and not m['replay']['made']
    assert 'does not reproduce the recorded joint states' in m['replay']['reason']
    assert m['replay']['max_position_error'] > recorded_metrics.REPLAY_TOL
    assert m['sampled']['hic15'] > 0.0
    rows = _table_rows(result)
    assert rows['injury metrics from'] == 'sampled' and rows['HIC15, replayed'] == '-'
    assert 'run 1 metrics: sampled; not replayed: the replay does not reproduce' in \
        analysis.format_table([result])


def test_metrics_not_replayed_without_parameters_or_with_other_inputs(tmp_path):
    t = np.arange(0, 50) / RATE
    write_bag(tmp_path / 'bare', (('/joint_states', joint_state(ti, [0.1 * ti, 0, 0], [0.1, 0, 0],
                                                                [0, 0, 0])) for ti in t))
    m = analysis.analyze(read_bag(tmp_path / 'bare'))['metrics']
    assert m['method'] == 'sampled' and m['replay']['reason'] == \
        'the bag stores no run parameters'
    assert m['sampled']['peak_xi'] == pytest.approx(0.1 * t[-1])
    _record_run(tmp_path / 'run', 'mcap', [(loads.Impact(start=0.0), IMPACT_START_NS, '')])
    bag = read_bag(tmp_path / 'run')
    forced = replace(bag, counts={**bag.counts, '/simulator/effort': 3})
    result = analysis.analyze(forced)
    assert result['metrics']['method'] == 'sampled'
    assert 'generalized forcing samples (simulator/effort)' in result['metrics']['replay'][
        'reason']


def test_cfc_filters_the_sampled_metrics(tmp_path):
    path = tmp_path / 'run'
    _record_run(path, 'mcap', [(loads.Impact(start=0.0), IMPACT_START_NS, '')])
    bag = read_bag(path)
    plain = analysis.analyze(bag)['metrics']
    m = analysis.analyze(bag, cfc=60)['metrics']
    assert m['cfc'] == 60 and m['filtered'] == ['head_ax', 'head_az', 'head_alpha']
    assert m['replayed'] == plain['replayed']       # the dense solution is not filtered
    q = analysis.series(bag).quantities
    t, ax = q['head_accel_x']
    az, alpha = q['head_accel_z'][1], q['head_angular_acceleration'][1]
    a_g = np.hypot(filters.cfc_filter(t, ax, 60), filters.cfc_filter(t, az, 60)) / metrics.G0
    assert m['sampled']['hic15'] == metrics.hic(t, a_g, metrics.HIC15_WINDOW).value
    assert m['sampled']['damage'] == metrics.damage(t, filters.cfc_filter(t, alpha, 60)).value
    assert m['sampled']['hic15'] < plain['sampled']['hic15']   # CFC 60 cuts a 10 ms pulse
    assert m['sampled']['peak_xi'] == plain['sampled']['peak_xi']
    out = io.StringIO()
    assert analyze.run([str(path)], cfc=60, stdout=out, stderr=io.StringIO()) == 0
    assert 'CFC 60 (SAE J211-1, forward and backward) on head_ax, head_az, head_alpha' in \
        out.getvalue()
    # The recording is at 1 kHz: CFC 1000 needs more than 4155 Hz.
    err = io.StringIO()
    assert analyze.run([str(path)], cfc=1000, stdout=io.StringIO(), stderr=err) == 2
    line, = err.getvalue().splitlines()
    assert line.startswith('headneck analyze: error: ') and '--cfc 1000' in line
    assert 'needs a sample rate above 4155 Hz' in line and 'got 1000 Hz' in line


@pytest.fixture(scope='module')
def demo_run(tmp_path_factory):
    """Run ``headneck demo`` once; return (its stdout, its bag folder)."""
    out = tmp_path_factory.mktemp('demo')
    proc = subprocess.run([sys.executable, '-m', 'headneck_ros.cli', 'demo', '--output',
                           str(out)], capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    folder, = out.iterdir()
    return proc.stdout, folder / 'bag'


@pytest.mark.ros
def test_demo_bag_metrics_replayed_within_half_a_percent_of_the_dense_value(demo_run):
    stdout, path = demo_run
    bag = read_bag(path)
    result = analysis.analyze(bag)
    m = result['metrics']
    assert m['method'] == 'replayed', m['replay']
    assert m['replay']['input_samples'] == 1001
    assert m['replay']['max_position_error'] < 1e-9
    # The dense value: the demo's impact (loads.Impact at the recorded start), solved directly.
    impact = loads.Impact(start=result['input_start_stamp_s'])
    dense = run_metrics.dense_metrics(params.from_flat_known(bag.params), [impact],
                                      result['t_end_s'], result['t_start_s'])
    for key in run_metrics.METRIC_KEYS:
        assert _relative(m['replayed'][key], dense.values[key]) <= 5e-3, key
        assert _relative(m['replayed'][key], dense.values[key]) <= 1e-4, key   # measured 6e-6
    # The sampled ones are there, labelled, and read the 10 ms pulse's HIC15 low.
    assert m['sampled']['hic15'] < 0.99 * dense.values['hic15']
    lines = [line.split() for line in stdout.splitlines()]
    assert ['injury', 'metrics', 'from', 'replayed'] in lines
    assert ['HIC15,', 'sampled', f'{m["sampled"]["hic15"]:.5g}'] in lines
    assert 'run 1 metrics: replayed' in stdout
