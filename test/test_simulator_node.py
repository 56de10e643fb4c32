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
The simulator node over DDS: a real process on a private domain, followed from this process.

One simulator (and one load_input, for the impact) is started per module. The checks are on
stamps and values, never on wall-clock speed.
"""

from dataclasses import replace
import math
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
from headneck_ros.input_streams import parse_frame
from headneck_ros.loads import Impact, SampledWrench
from headneck_ros.nodes import qos
from headneck_ros.nodes.templates import (
    clock_template, joint_state_template, StreamEncoder, vector6_template)
from headneck_ros.params import InitialState, ModelParams, RunParams
from headneck_ros.solvers import JOINT_NAMES, solve
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from ros_helpers import Follower, NodeProcess, REPO, ros_env, stamp_ns
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

pytestmark = pytest.mark.ros
MS = 1_000_000
# The simulator of ``graph`` runs with linear joints (no range-of-motion stops): upright at rest
# is then an exact equilibrium, so a run from a pulse start is the core solver's run from t = 0.
LINEAR = RunParams(model=ModelParams(rom_moment=(0.0, 0.0)))


@pytest.fixture(scope='module')
def graph(tmp_path_factory, module_domain):
    """Start simulator and load_input; yield (follower, simulator process)."""
    logs = tmp_path_factory.mktemp('nodes')
    domain = module_domain
    sim = NodeProcess('headneck_ros.nodes.simulator',
                      ['--ros-args', '-p', 'publish_clock:=true', '-p',
                       'model.rom_moment:=[0.0, 0.0]'], domain, logs / 'simulator.log')
    load = NodeProcess('headneck_ros.nodes.load_input', [], domain, logs / 'load_input.log')
    follower = Follower(domain)
    # head_twist, head_accel and /clock only while a test needs them: a Python follower of four
    # 1 kHz streams falls behind, and the tests read the simulation time from joint_states.
    for msg_type, topic, profile in ((JointState, 'joint_states', qos.STREAM),
                                     (DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS),
                                     (WrenchStamped, 'simulator/wrench', qos.INPUT_SAMPLES)):
        follower.subscribe(msg_type, topic, profile)
    follower.pubs = {
        'wrench': follower.node.create_publisher(WrenchStamped, 'simulator/wrench',
                                                 qos.INPUT_SAMPLES),
        'effort': follower.node.create_publisher(JointState, 'simulator/effort',
                                                 qos.INPUT_SAMPLES),
        'impact': follower.node.create_publisher(WrenchStamped, 'load_input/impact',
                                                 qos.COMMAND),
    }
    ready = follower.wait_for(lambda: len(follower.peek('joint_states')) > 10, 60)
    assert ready, sim.log()
    for pub in follower.pubs.values():
        assert follower.wait_for(lambda pub=pub: pub.get_subscription_count() > 0, 30)
    yield follower, sim
    follower.close()
    codes = (sim.stop(), load.stop())
    assert codes == (0, 0), sim.log() + load.log()


def _latest_ns(follower):
    follower.wait_for(lambda: follower.peek('joint_states'), 10)
    return stamp_ns(follower.peek('joint_states')[-1].header.stamp)


def _reset(follower):
    response = follower.call(Trigger, 'simulator/reset', Trigger.Request())
    assert response is not None and response.success
    follower.take('joint_states')
    assert follower.wait_for(lambda: len(follower.peek('joint_states')) > 5, 10)


def _collect_until(follower, ns, timeout=20.0):
    """Wait until joint_states reach stamp ``ns``; return all taken since the last take."""
    got = []

    def reached():
        got.extend(follower.take('joint_states'))
        return got and stamp_ns(got[-1].header.stamp) >= ns

    assert follower.wait_for(reached, timeout), 'joint_states stopped'
    return got


def _diagnostics(follower, timeout=5.0):
    follower.take('diagnostics')
    assert follower.wait_for(lambda: follower.peek('diagnostics'), timeout)
    status = follower.peek('diagnostics')[-1].status[0]
    return {kv.key: kv.value for kv in status.values}


def test_cdr_templates_decode_as_rclpy_messages():
    buf, stamp, (pos, vel, eff) = joint_state_template()
    msg = deserialize_message(bytes(buf), JointState)
    assert list(msg.name) == list(JOINT_NAMES) and msg.header.frame_id == 'torso'
    assert len(msg.position) == len(msg.velocity) == len(msg.effort) == 3
    buf, stamp, data = vector6_template('world')
    buf[data:data + 48] = np.arange(1.0, 7.0).tobytes()
    twist = deserialize_message(bytes(buf), TwistStamped).twist
    assert (twist.linear.x, twist.linear.z, twist.angular.y) == (1.0, 3.0, 5.0)
    buf, stamp = clock_template()
    buf[stamp:stamp + 8] = np.array([7, 9], dtype='<u4').tobytes()
    clock = deserialize_message(bytes(buf), Clock).clock
    assert (clock.sec, clock.nanosec) == (7, 9)


def test_stream_encoder_batches_decode_as_rclpy_messages():
    n = 3
    stamps = np.array([5, 1_000_000_007, 2 * 10 ** 18 + 999_999_999], dtype=np.int64)
    x = np.arange(6 * n, dtype=float).reshape(n, 6) + 0.5
    effort, twist, accel, neck = (np.arange(3 * n, dtype=float).reshape(n, 3) * s
                                  for s in (1, 2, 3, -4))
    joints, twists, accels, necks, clocks = StreamEncoder().encode(stamps, x, effort, twist,
                                                                   accel, neck)
    for i in range(n):
        sec, nsec = divmod(int(stamps[i]), 10 ** 9)
        js = deserialize_message(joints[i], JointState)
        assert (js.header.stamp.sec, js.header.stamp.nanosec) == (sec, nsec)
        assert list(js.name) == list(JOINT_NAMES) and js.header.frame_id == 'torso'
        assert list(js.position) + list(js.velocity) == x[i].tolist()
        assert list(js.effort) == effort[i].tolist()
        for data, msg_type, values in ((twists[i], TwistStamped, twist[i]),
                                       (accels[i], AccelStamped, accel[i])):
            msg = deserialize_message(data, msg_type)
            vector = msg.twist if msg_type is TwistStamped else msg.accel
            assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (sec, nsec)
            assert msg.header.frame_id == 'world'
            assert [vector.linear.x, vector.linear.z, vector.angular.y] == values.tolist()
            assert vector.linear.y == vector.angular.x == vector.angular.z == 0.0
        msg = deserialize_message(necks[i], WrenchStamped)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (sec, nsec)
        assert msg.header.frame_id == 'head'
        wrench = msg.wrench
        assert [wrench.force.x, wrench.force.z, wrench.torque.y] == neck[i].tolist()
        assert wrench.force.y == wrench.torque.x == wrench.torque.z == 0.0
        clock = deserialize_message(clocks[i], Clock).clock
        assert (clock.sec, clock.nanosec) == (sec, nsec)


def test_joint_states_names_rate_and_stamps(graph):
    follower, _ = graph
    subs = [follower.subscribe(msg_type, topic, profile) for msg_type, topic, profile in (
        (TwistStamped, 'head_twist', qos.STREAM), (AccelStamped, 'head_accel', qos.STREAM),
        (Clock, '/clock', qos.STREAM))]  # deep: this Python follower may lag
    time.sleep(1.0)  # let the subscriptions match
    follower.take('joint_states')
    start = _latest_ns(follower)
    msgs = _collect_until(follower, start + 300 * MS)
    end = stamp_ns(msgs[-1].header.stamp)
    for topic, field in (('head_twist', 'header'), ('head_accel', 'header'), ('/clock', None)):
        assert follower.wait_for(lambda: any(
            stamp_ns(m.header.stamp if field else m.clock) >= end
            for m in follower.peek(topic)[-50:]), 10), topic
    for sub in subs:
        follower.node.destroy_subscription(sub)
    stamps = np.array([stamp_ns(m.header.stamp) for m in msgs])
    # Every 1/publish_rate of simulation time exactly, none missing, in order.
    assert np.all(np.diff(stamps) == MS)
    for m in msgs:
        assert list(m.name) == list(JOINT_NAMES) and m.header.frame_id == 'torso'
        assert len(m.position) == len(m.velocity) == len(m.effort) == 3
        assert all(math.isfinite(v) for v in (*m.position, *m.velocity, *m.effort))
    # The other streams share the stamps; /clock runs on the same clock.
    for topic in ('head_twist', 'head_accel'):
        other = {stamp_ns(m.header.stamp) for m in follower.peek(topic)}
        assert set(stamps.tolist()) <= other
    clock = [stamp_ns(m.clock) for m in follower.peek('/clock')]
    assert np.all(np.diff(clock) > 0) and set(stamps.tolist()) <= set(clock)


def test_impact_over_topic_equals_core_solver(graph):
    follower, _ = graph
    _reset(follower)
    follower.take('simulator/wrench')
    follower.pubs['impact'].publish(WrenchStamped())  # all zero: rejected by load_input
    impact = WrenchStamped()
    impact.wrench.force.x = 400.0
    follower.pubs['impact'].publish(impact)
    assert follower.wait_for(lambda: len(follower.peek('simulator/wrench')) > 1000, 20)
    samples = follower.peek('simulator/wrench')
    start = stamp_ns(samples[0].header.stamp)
    msgs = _collect_until(follower, start + 300 * MS)
    after = [m for m in msgs if stamp_ns(m.header.stamp) >= start]
    t = np.array([(stamp_ns(m.header.stamp) - start) * 1e-9 for m in after])
    x = np.array([list(m.position) + list(m.velocity) for m in after])
    # At rest before the pulse (an equilibrium), so the run from the pulse start is the core
    # solver's run from t = 0 with the same pulse.
    before = [m for m in msgs if stamp_ns(m.header.stamp) < start]
    assert all(not any(m.position) for m in before)
    reference = solve(LINEAR, [Impact(force=(400.0, 0.0), start=0.0, duration=0.01)],
                      times=t)
    err = np.abs(x[:, :2] - reference.x[:, :2]).max(axis=1)
    assert err.max() <= 1e-6, (len(samples), np.argmax(err > 1e-6), t[:3], t[-3:],
                               graph[1].log()[-2000:])
    assert np.max(np.abs(reference.x[:, 0])) > 0.05  # the pulse did act
    sampled = SampledWrench(
        [(stamp_ns(m.header.stamp) - start) * 1e-9 for m in samples],
        [(m.wrench.force.x, m.wrench.force.z, m.wrench.torque.y) for m in samples])
    exact = solve(LINEAR, [sampled], times=t)
    assert np.max(np.abs(x - exact.x)) <= 1e-9
    # The head passed its flexion limit (0.26 rad; the stops are off, the range is not): the
    # diagnostics report the excess, a running maximum over the instants published.
    excess = np.max(x[:, 1]) - LINEAR.model.rom_max[1]
    assert excess > 0.05
    assert follower.wait_for(
        lambda: float(_diagnostics(follower)['rom_overshoot_head']) >= excess - 1e-6, 10)


def test_neck_load_stream_equals_core_solver(graph):
    """
    neck_load: frame ``head``, the stamps of joint_states, the values of solvers.solve.

    An off-COM head-frame impact with a moment. The reference starts from the state that
    joint_states carries (exact doubles) at the newest instant before the pulse and applies
    the samples as the simulator does (loads.SampledWrench).
    """
    follower, sim = graph
    sub = follower.subscribe(WrenchStamped, 'neck_load', qos.STREAM)  # deep: a follower may lag
    time.sleep(1.0)  # let the subscription match
    _reset(follower)
    follower.take('simulator/wrench')
    impact = WrenchStamped()
    impact.header.frame_id = 'frame=head point=0.1,0.03'
    impact.wrench.force.x, impact.wrench.force.z, impact.wrench.torque.y = 500.0, -150.0, 3.0
    follower.pubs['impact'].publish(impact)
    assert follower.wait_for(lambda: len(follower.peek('simulator/wrench')) > 1000, 20)
    samples = follower.peek('simulator/wrench')
    start = stamp_ns(samples[0].header.stamp)
    msgs = _collect_until(follower, start + 200 * MS)
    end = stamp_ns(msgs[-1].header.stamp)
    assert follower.wait_for(lambda: any(stamp_ns(m.header.stamp) >= end
                                         for m in follower.peek('neck_load')[-50:]), 10)
    follower.node.destroy_subscription(sub)
    necks = {stamp_ns(m.header.stamp): m for m in follower.take('neck_load')}
    first = max(i for i, m in enumerate(msgs) if stamp_ns(m.header.stamp) <= start)
    origin = stamp_ns(msgs[first].header.stamp)
    stamps = [stamp_ns(m.header.stamp) for m in msgs[first:]]
    assert set(stamps) <= set(necks), 'neck_load lacks joint_states stamps'
    assert {necks[k].header.frame_id for k in stamps} == {'head'}
    got = np.array([[necks[k].wrench.force.x, necks[k].wrench.force.z, necks[k].wrench.torque.y]
                    for k in stamps])
    frame, point = parse_frame(samples[0].header.frame_id)
    assert (frame, point) == ('head', (0.1, 0.03))
    sampled = SampledWrench(
        [(stamp_ns(m.header.stamp) - origin) * 1e-9 for m in samples],
        [(m.wrench.force.x, m.wrench.force.z, m.wrench.torque.y) for m in samples], point, frame)
    initial = InitialState(tuple(msgs[first].position), tuple(msgs[first].velocity))
    reference = solve(replace(LINEAR, initial=initial), [sampled],
                      times=(np.array(stamps) - origin) * 1e-9)
    scale = np.abs(reference.neck_load).max()
    assert np.abs(got - reference.neck_load).max() <= 1e-9 * scale, sim.log()[-2000:]
    assert np.abs(reference.neck_load[:, 2]).max() > 1.0  # the pulse did load the neck


def test_slow_samples_hold_the_integrator(graph):
    follower, sim = graph
    _reset(follower)
    # Paused, the simulation stamp is known exactly (this follower may lag the stream).
    assert follower.call(SetBool, 'simulator/pause', SetBool.Request(data=True)).success
    time.sleep(0.1)
    paused = _diagnostics(follower)
    assert paused['paused'] == 'true'
    start = int(round(float(paused['stamp']) * 1e3)) * MS + 50 * MS
    samples = [(0, 0.0), (5 * MS, 300.0), (10 * MS, 0.0)]
    for i, (offset, fx) in enumerate(samples):
        msg = WrenchStamped()
        msg.header.frame_id = 'head@0.1,0.02'
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(start + offset, 10 ** 9)
        msg.wrench.force.x = fx
        follower.pubs['wrench'].publish(msg)
        if i == 0:
            time.sleep(0.1)
            assert follower.call(SetBool, 'simulator/pause', SetBool.Request(data=False))
        time.sleep(0.08)  # far longer than the 5 ms between the samples' stamps
    msgs = _collect_until(follower, start + 200 * MS)
    after = [m for m in msgs if stamp_ns(m.header.stamp) >= start]
    t = np.array([(stamp_ns(m.header.stamp) - start) * 1e-9 for m in after])
    x = np.array([list(m.position) for m in after])
    load = SampledWrench([s[0] * 1e-9 for s in samples], [(s[1], 0.0, 0.0) for s in samples],
                         point=(0.1, 0.02), frame='head')
    reference = solve(LINEAR, [load], times=t)
    assert np.max(np.abs(x - reference.x[:, :3])) <= 1e-9, sim.log()[-3000:]
    assert np.max(np.abs(x[:, 0])) > 1e-3
    assert int(_diagnostics(follower)['holds']) > 0


def test_pause_stops_the_clock_and_resume_continues(graph):
    follower, _ = graph
    response = follower.call(SetBool, 'simulator/pause', SetBool.Request(data=True))
    assert response.success
    time.sleep(0.2)
    follower.take('joint_states')
    time.sleep(0.3)
    assert follower.take('joint_states') == []
    paused = _diagnostics(follower)
    assert paused['paused'] == 'true'
    last = int(round(float(paused['stamp']) * 1e9 / MS)) * MS
    response = follower.call(SetBool, 'simulator/pause', SetBool.Request(data=False))
    assert response.success
    assert follower.wait_for(lambda: follower.peek('joint_states'), 10)
    assert stamp_ns(follower.peek('joint_states')[0].header.stamp) == last + MS


def test_reset_returns_to_initial_state_with_monotonic_clock(graph):
    follower, _ = graph
    _reset(follower)
    results = follower.set_parameters('simulator', {'initial.position': [0.1, 0.0, 0.0]})
    assert results and results[0].successful
    follower.take('joint_states')
    before = _latest_ns(follower)
    assert follower.call(Trigger, 'simulator/reset', Trigger.Request()).success
    msgs = _collect_until(follower, before + 300 * MS)
    stamps = np.array([stamp_ns(m.header.stamp) for m in msgs])
    assert np.all(np.diff(stamps) == MS)  # monotonic and gap-free across the reset
    # At rest at 0 before the reset; from xi = 0.1 rad at rest after it (first instant 1 ms).
    first = next(i for i, m in enumerate(msgs) if m.position[0] != 0.0)
    assert all(not any(m.position) for m in msgs[:first])
    t = (stamps[first:] - stamps[first]) * 1e-9 + 0.001
    reference = solve(replace(LINEAR, initial=InitialState(position=(0.1, 0.0, 0.0))),
                      times=np.concatenate([[0.0], t]))
    x = np.array([list(m.position) for m in msgs[first:]])
    assert np.max(np.abs(x - reference.x[1:, :3])) <= 1e-9
    results = follower.set_parameters('simulator', {'initial.position': [0.0, 0.0, 0.0]})
    assert results[0].successful
    _reset(follower)


@pytest.mark.parametrize('name, value, needle', [
    ('model.head_mass', -1.0, 'model.head_mass'),
    ('model.stiffness', [1.0, 2.0], 'model.stiffness'),
    ('solver.method', 'euler', 'solver.method'),
    ('real_time_factor', -1.0, ''),
    ('activation', 2.0, ''),
    ('publish_rate', 10.0, 'read-only'),
])
def test_bad_parameters_are_rejected_with_a_reason(graph, name, value, needle):
    follower, _ = graph
    before = follower.get_parameters('simulator', [name])
    results = follower.set_parameters('simulator', {name: value})
    assert results and not results[0].successful
    assert needle in results[0].reason and results[0].reason
    assert follower.get_parameters('simulator', [name]) == before


def _wrench(frame='', stamp_ns_=0, fx=0.0, **fields):
    msg = WrenchStamped()
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns_, 10 ** 9)
    msg.wrench.force.x = fx
    for key, value in fields.items():
        part, axis = key.split('_')
        setattr(getattr(msg.wrench, part), axis, value)
    return msg


def _effort(names, effort, position=()):
    return JointState(name=names, effort=effort, position=list(position))


BAD_INPUTS = [
    ('wrench', lambda: _wrench(fx=math.nan), 'non_finite', 'wrench.force.x'),
    ('wrench', lambda: _wrench(torque_y=math.inf), 'non_finite', 'wrench.torque.y'),
    ('wrench', lambda: _wrench(fx=1e7), 'limit', 'exceeds max_force'),
    ('wrench', lambda: _wrench(torque_y=-1e7), 'limit', 'exceeds max_moment'),
    ('wrench', lambda: _wrench(frame='base_link', fx=1.0), 'frame', "'base_link' is unknown"),
    ('wrench', lambda: _wrench(stamp_ns_=1, fx=1.0), 'stamp', 'in the past'),
    ('effort', lambda: _effort(['elbow'], [1.0]), 'joint_name', "'elbow' is not one of"),
    ('effort', lambda: _effort(['neck_flexion', 'head_flexion'], [1.0]), 'length',
     'effort: 1 values for 2 names'),
    ('effort', lambda: _effort(['neck_flexion'], [1.0], [0.0, 0.0]), 'length', 'position'),
    ('effort', lambda: _effort(['neck_flexion'], [math.nan]), 'non_finite', 'effort[neck'),
    ('effort', lambda: _effort(['neck_flexion'], [1e9]), 'limit', 'exceeds max_effort'),
]


def test_bad_inputs_are_rejected_counted_and_change_nothing(graph):
    follower, sim = graph
    _reset(follower)
    counts = _diagnostics(follower)
    expected = {}
    for topic, make, kind, _ in BAD_INPUTS:
        follower.pubs[topic].publish(make())
        expected[kind] = expected.get(kind, 0) + 1
    follower.take('joint_states')

    def counted():
        now = _diagnostics(follower)
        return all(int(now[f'rejected_{k}']) - int(counts[f'rejected_{k}']) == n
                   for k, n in expected.items()) and now

    now = follower.wait_for(counted, 15)
    assert now, (expected, counts)
    log = sim.log()
    for _, _, _, needle in BAD_INPUTS:
        assert 'rejected input: ' in log and needle in log, needle
    # State untouched: still exactly at rest, finite, streaming.
    msgs = follower.take('joint_states')
    assert msgs and all(not any(m.position) and not any(m.velocity) for m in msgs)
    assert sim.proc.poll() is None


def test_params_file_sets_the_model_and_node_parameters(tmp_path, domain):
    """``--ros-args --params-file config/headneck.yaml`` plus an override file, as ros2 run."""
    override = tmp_path / 'override.yaml'
    override.write_text('simulator:\n  ros__parameters:\n    publish_rate: 250.0\n'
                        '    model:\n      head_mass: 5.5\n      stiffness: [30, 8, 0]\n')
    sim = NodeProcess('headneck_ros.nodes.simulator',
                      ['--ros-args', '--params-file', f'{REPO}/config/headneck.yaml',
                       '--params-file', str(override)], domain, tmp_path / 'simulator.log')
    follower = Follower(domain, 'params_follower')
    try:
        follower.subscribe(JointState, 'joint_states', qos.STREAM)
        values = follower.get_parameters('simulator', ['model.head_mass', 'model.stiffness',
                                                       'model.neck_length', 'publish_rate'])
        assert values is not None, sim.log()
        assert values[0] == 5.5 and list(values[1]) == [30, 8, 0]
        assert values[2] == 0.12 and values[3] == 250.0
        assert follower.wait_for(lambda: len(follower.peek('joint_states')) > 20, 20)
        stamps = np.array([stamp_ns(m.header.stamp) for m in follower.peek('joint_states')])
        assert np.all(np.diff(stamps) == 4 * MS)
    finally:
        follower.close()
        assert sim.stop() == 0, sim.log()


def test_bad_params_file_is_one_line_error(tmp_path, domain):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('simulator:\n  ros__parameters:\n    model:\n      head_mass: -4.0\n')
    run = subprocess.run([sys.executable, '-m', 'headneck_ros.nodes.simulator', '--ros-args',
                          '--params-file', str(bad)], env=ros_env(domain),
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2
    assert 'Traceback' not in run.stderr
    errors = [line for line in run.stderr.splitlines() if 'error' in line]
    assert len(errors) == 1 and 'model.head_mass' in errors[0], run.stderr
