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
The load_input node: pulse sampling (plain tests) and its commands over DDS (real processes).

The simulator and load_input run once per module on a private domain.
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from headneck_ros.input_streams import Rejected
from headneck_ros.load_commands import impact_samples, parse_overrides, REJECT_KINDS
from headneck_ros.loads import Impact, SampledEffort
from headneck_ros.nodes import qos
from headneck_ros.params import RunParams
from headneck_ros.solvers import solve
import numpy as np
import pytest
from ros_helpers import Follower, NodeProcess, stamp_ns
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

pytestmark = pytest.mark.ros
MS = 1_000_000
DEFAULTS = {'frame': 'world', 'point': None, 'shape': 'half_sine', 'duration': 0.01}


def test_half_sine_samples_meet_the_interpolation_bound():
    impact = Impact(force=(400.0, 0.0), start=0.0, duration=0.01)
    stamps, values = impact_samples(impact, 0, 10_000)
    assert stamps.size == 1001 and values[0, 0] == 0.0 and not values[-1].any()
    fine = np.linspace(0.0, 0.01, 100_001)
    exact = 400.0 * np.sin(math.pi * fine / 0.01)
    linear = np.interp(fine, stamps * 1e-9, values[:, 0])
    bound = 400.0 * math.pi ** 2 * 1e-10 / (8 * 1e-4)  # P pi^2 dt^2 / (8 T^2)
    assert np.max(np.abs(exact - linear)) <= bound * 1.001


def test_rectangle_and_triangle_are_exact():
    stamps, values = impact_samples(
        Impact(force=(100.0, 0.0), start=0.0, duration=0.004, shape='rectangle'), 0, 1_000_000)
    assert values[0, 0] == 100.0 and values[-2, 0] == 100.0 and values[-1, 0] == 0.0
    assert stamps[-1] - stamps[-2] == 1
    stamps, values = impact_samples(
        Impact(force=(0.0, 50.0), start=0.0, duration=0.003, shape='triangle'), 0, 1_000_000)
    assert 1_500_000 in stamps.tolist()
    assert values[stamps.tolist().index(1_500_000), 1] == pytest.approx(50.0)


def test_frame_id_overrides():
    assert parse_overrides('', DEFAULTS) == DEFAULTS
    assert parse_overrides('head', DEFAULTS)['frame'] == 'head'
    out = parse_overrides('frame=head; point=0.1,0.02 shape=triangle duration=0.005', DEFAULTS)
    assert out == {'frame': 'head', 'point': (0.1, 0.02), 'shape': 'triangle',
                   'duration': 0.005}
    for bad in ('base_link', 'colour=red', 'point=a,b', 'duration=soon'):
        with pytest.raises(Rejected):
            parse_overrides(bad, DEFAULTS)


@pytest.fixture(scope='module')
def graph(tmp_path_factory, module_domain):
    """Start simulator and load_input; yield (follower, simulator, load_input)."""
    logs = tmp_path_factory.mktemp('nodes')
    domain = module_domain
    sim = NodeProcess('headneck_ros.nodes.simulator', [], domain, logs / 'simulator.log')
    load = NodeProcess('headneck_ros.nodes.load_input', [], domain, logs / 'load_input.log')
    follower = Follower(domain)
    follower.subscribe(JointState, 'joint_states', qos.STREAM)
    follower.subscribe(WrenchStamped, 'simulator/wrench', qos.INPUT_SAMPLES)
    follower.subscribe(JointState, 'simulator/effort', qos.INPUT_SAMPLES)
    follower.subscribe(DiagnosticArray, 'load_input/status', qos.STATUS)
    follower.pubs = {
        'impact': follower.node.create_publisher(WrenchStamped, 'load_input/impact',
                                                 qos.COMMAND),
        'forcing': follower.node.create_publisher(Float64MultiArray, 'load_input/forcing',
                                                  qos.COMMAND),
        'activation': follower.node.create_publisher(Float64, 'load_input/activation',
                                                     qos.COMMAND),
        'head_load': follower.node.create_publisher(Float64MultiArray, 'load_input/head_load',
                                                    qos.COMMAND),
    }
    assert follower.wait_for(lambda: len(follower.peek('joint_states')) > 10, 60), sim.log()
    for pub in follower.pubs.values():
        assert follower.wait_for(lambda pub=pub: pub.get_subscription_count() > 0, 30)
    time.sleep(0.5)  # load_input has seen joint_states
    yield follower, sim, load
    follower.close()
    codes = (sim.stop(), load.stop())
    assert codes == (0, 0), sim.log() + load.log()


def _latest_ns(follower):
    assert follower.wait_for(lambda: follower.peek('joint_states'), 10)
    return stamp_ns(follower.peek('joint_states')[-1].header.stamp)


def _log_count(proc, text):
    return proc.log().count(text)


def test_impact_override_reaches_the_simulator(graph):
    follower, _, _ = graph
    follower.take('simulator/wrench')
    before = _latest_ns(follower)
    msg = WrenchStamped()
    msg.header.frame_id = 'frame=head point=0.1,0.02 shape=triangle duration=0.005'
    msg.wrench.force.z = -200.0
    follower.pubs['impact'].publish(msg)
    assert follower.wait_for(lambda: len(follower.peek('simulator/wrench')) >= 501, 10)
    time.sleep(0.2)
    samples = follower.take('simulator/wrench')
    assert len(samples) == 501
    assert {s.header.frame_id for s in samples} == {'head@0.1,0.02'}
    stamps = [stamp_ns(s.header.stamp) for s in samples]
    assert stamps[0] >= before + 100 * MS and stamps[-1] - stamps[0] == 5 * MS
    assert min(s.wrench.force.z for s in samples) == pytest.approx(-200.0)


def _status(follower):
    msgs = follower.peek('load_input/status')
    if not msgs:
        return {}
    assert [s.name for s in msgs[-1].status] == ['load_input']
    return {kv.key: kv.value for kv in msgs[-1].status[0].values}


STATUS_KEYS = ['following', 'latest_stamp', 'wrench_subscribers', 'impacts',
               'last_impact_start', 'last_impact_samples', 'last_impact_sent', 'samples_sent',
               'rejected'] + [f'rejected_{kind}' for kind in REJECT_KINDS]


def test_status_reports_each_impact_once_sent_and_each_rejection(graph):
    follower, _, _ = graph
    assert follower.wait_for(lambda: _status(follower).get('following') == 'true', 10)
    before = _status(follower)
    assert list(before) == STATUS_KEYS
    assert int(before['wrench_subscribers']) >= 2   # the simulator and this follower
    follower.take('simulator/wrench')
    msg = WrenchStamped()
    msg.header.frame_id = 'shape=triangle duration=0.002'
    msg.wrench.force.x = 50.0
    follower.pubs['impact'].publish(msg)
    assert follower.wait_for(
        lambda: int(_status(follower)['impacts']) == int(before['impacts']) + 1
        and _status(follower)['last_impact_sent'] == 'true', 10)
    after = _status(follower)
    assert follower.wait_for(lambda: len(follower.peek('simulator/wrench')) >= 201, 10)
    samples = follower.take('simulator/wrench')
    assert int(after['last_impact_samples']) == len(samples) == 201
    assert int(after['samples_sent']) - int(before['samples_sent']) == len(samples)
    first = samples[0].header.stamp
    assert after['last_impact_start'] == f'{first.sec}.{first.nanosec:09d}'
    assert float(after['latest_stamp']) < float(after['last_impact_start'])
    follower.pubs['activation'].publish(Float64(data=-0.5))
    assert follower.wait_for(
        lambda: int(_status(follower)['rejected_value']) == int(after['rejected_value']) + 1,
        10)
    now = _status(follower)
    assert int(now['rejected']) == int(after['rejected']) + 1
    assert now['impacts'] == after['impacts'] and now['samples_sent'] == after['samples_sent']


def test_forcing_stream_equals_core_solver_on_its_samples(graph):
    follower, _, _ = graph
    follower.take('simulator/effort')
    # coordinate 0, omega 20 rad/s, 0.2 s, a0 = 0, a1 = 5 N m, b1 = 1 N m (paper eq. 24).
    follower.pubs['forcing'].publish(Float64MultiArray(data=[0.0, 20.0, 0.2, 0.0, 5.0, 1.0]))
    assert follower.wait_for(
        lambda: any(not m.effort[0] for m in follower.peek('simulator/effort')[1:]), 15)
    samples = follower.take('simulator/effort')
    assert {tuple(m.name) for m in samples} == {('neck_flexion',)}
    stamps = np.array([stamp_ns(m.header.stamp) for m in samples])
    values = np.array([m.effort[0] for m in samples])
    start = stamps[0]
    s = (stamps - start) * 1e-9
    inside = stamps <= start + 200 * MS
    assert np.allclose(values[inside], 5.0 * np.cos(20.0 * s[inside]) + np.sin(20 * s[inside]),
                       atol=1e-12)
    assert values[-1] == 0.0 and stamps[-1] == start + 200 * MS + 1
    end = start + 400 * MS
    assert follower.wait_for(lambda: stamp_ns(follower.peek('joint_states')[-1].header.stamp)
                             >= end, 20)
    msgs = [m for m in follower.take('joint_states')
            if start <= stamp_ns(m.header.stamp) <= end]
    t = np.array([(stamp_ns(m.header.stamp) - start) * 1e-9 for m in msgs])
    x = np.array([list(m.position) + list(m.velocity) for m in msgs])
    # The state at the forcing start is the initial state of the reference run.
    first = x[0]
    run = RunParams()
    run = run.__class__(model=run.model, initial=run.initial.__class__(
        tuple(first[:3]), tuple(first[3:])), solver=run.solver)
    effort = SampledEffort(tuple(s), tuple((v, 0.0, 0.0) for v in values))
    reference = solve(run, [effort], times=t)
    assert np.max(np.abs(x[:, :3] - reference.x[:, :3])) <= 1e-9
    assert np.max(np.abs(x[:, 0])) > 1e-3


def test_activation_and_head_load_set_the_simulator(graph):
    follower, sim, load = graph
    follower.pubs['activation'].publish(Float64(data=0.5))
    assert follower.wait_for(
        lambda: follower.get_parameters('simulator', ['activation']) == [0.5], 10)
    follower.pubs['head_load'].publish(Float64MultiArray(data=[2.0, 0.12]))
    names = ['model.head_load_mass', 'model.head_load_offset']
    assert follower.wait_for(
        lambda: follower.get_parameters('simulator', names) == [2.0, 0.12], 10)
    assert follower.wait_for(lambda: 'simulator reset: reset to t = 0' in load.log(), 10)
    follower.pubs['activation'].publish(Float64(data=0.0))
    follower.pubs['head_load'].publish(Float64MultiArray(data=[0.0, 0.12]))
    assert follower.wait_for(
        lambda: follower.get_parameters('simulator', names + ['activation'])
        == [0.0, 0.12, 0.0], 10)


@pytest.mark.parametrize('topic, make, needle', [
    ('impact', lambda: _impact(fx=math.nan), 'wrench.force.x: nan is not finite'),
    ('impact', lambda: _impact(fx=-1e12), 'exceeds max_force'),
    ('impact', lambda: _impact(frame='point=0.1'), 'the point must be d,r'),
    ('impact', lambda: _impact(frame='shape=square'), "impact shape 'square' is unknown"),
    ('impact', lambda: _impact(frame='map'), "'map': expected world, head"),
    ('impact', lambda: _impact(stamp=1), 'before the simulation time'),
    ('forcing', lambda: Float64MultiArray(data=[0.0, 1.0]), 'data: 2 values'),
    ('forcing', lambda: Float64MultiArray(data=[5.0, 1.0, 1.0, 0.0]), 'coordinate 5'),
    ('forcing', lambda: Float64MultiArray(data=[0.0, math.inf, 1.0, 0.0]), 'not finite'),
    ('activation', lambda: Float64(data=1.5), 'activation 1.5 must be in [0, 1]'),
    ('activation', lambda: Float64(data=math.nan), 'nan is not finite'),
    ('head_load', lambda: Float64MultiArray(data=[-1.0, 0.1]), 'model.head_load_mass=-1.0'),
    ('head_load', lambda: Float64MultiArray(data=[1.0]), 'data: 1 values'),
    ('head_load', lambda: Float64MultiArray(data=[1.0, 2.0, 3.0]), 'data: 3 values'),
])
def test_bad_commands_are_rejected_with_one_warning(graph, topic, make, needle):
    follower, _, load = graph
    before = _log_count(load, 'rejected command')
    follower.take('simulator/wrench')
    follower.pubs[topic].publish(make())
    assert follower.wait_for(lambda: _log_count(load, 'rejected command') == before + 1, 10)
    assert needle in load.log().rsplit('rejected command', 1)[1]
    time.sleep(0.1)
    assert follower.take('simulator/wrench') == []
    assert load.proc.poll() is None


def _impact(fx=100.0, frame='', stamp=0):
    msg = WrenchStamped()
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10 ** 9)
    msg.wrench.force.x = fx
    return msg
