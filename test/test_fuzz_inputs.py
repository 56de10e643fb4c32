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
Property-based fuzzing of every input of the simulator and load_input over DDS (issue 7).

Hypothesis generates more than 10 000 invalid messages -- each with exactly one defect, so the
counter it must add to is known -- for ``simulator/wrench``, ``simulator/effort`` and
``load_input/{impact,forcing,activation,head_load}``, and invalid parameter sets for the
simulator; they go to real node processes (simulator at real_time_factor 1). Properties: both
nodes stay alive and stream joint_states without a stamp gap, everything published is finite,
the trajectory is the free response of the core solver (no load, no reset), the simulator's
rejection counters and load_input's ``~/status`` account for every message by kind, and
load_input sent nothing.

Flow control, so that no DDS queue overflows (qos.py): load_input's commands (its readers keep
the last 10) go at most 8 per topic at a time, the next ones once ``~/status`` has counted all
sent so far; the simulator's inputs (its readers keep the last 5000; Fast DDS's shared-memory
port queue holds 512) in chunks of 100 with a short pause, and after every SAMPLE_SYNC of them
until the simulator's diagnostics have counted them. The outputs are collected by a node of
this process on an EventsExecutor with a deep history, so that the collector never drops one.
"""

from collections import Counter
import math
import struct
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from headneck_ros.input_streams import INPUT_LIMITS, MAX_POINT
from headneck_ros.load_commands import MAX_STAMP_NS, REJECT_KINDS
from headneck_ros.loads import shape_name, SHAPES
from headneck_ros.nodes import qos
from headneck_ros.nodes.simulator import NODE_PARAMETERS, Simulator
from headneck_ros.nodes.templates import joint_state_template
from headneck_ros.params import InitialState, RunParams, SPEC
from headneck_ros.solvers import JOINT_NAMES, solve
from hypothesis import given, HealthCheck, Phase, settings, strategies as st
import numpy as np
import pytest
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile
from ros_helpers import Follower, NodeProcess
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

pytestmark = pytest.mark.ros

NS = 1_000_000_000
MS = 1_000_000
BATCH = 100             # messages per hypothesis example
EXAMPLES = 101          # examples: 10 100 messages
COMMAND_GROUP = 8       # load_input commands per topic in flight at most (reader keeps 10)
SAMPLE_CHUNK = 100      # simulator inputs sent back to back (SHM port queue 512)
CHUNK_PAUSE = 0.005     # s between chunks: pacing only, never a pass condition
SAMPLE_SYNC = 2500      # simulator inputs in flight at most (reader keeps 5000)
WAIT = 30.0             # s: a hang guard only, never a speed requirement

MAX_FORCE, MAX_MOMENT, MAX_EFFORT = (INPUT_LIMITS[k] for k in
                                     ('max_force', 'max_moment', 'max_effort'))
NYQUIST = math.pi / 1e-3   # rad/s: load_input's default forcing_sample_period
SIM_TOPICS = ('simulator/wrench', 'simulator/effort')
LOAD_TOPICS = ('load_input/impact', 'load_input/forcing', 'load_input/activation',
               'load_input/head_load')

# -- strategies: one defect per message ----------------------------------------------------------

finite = st.floats(allow_nan=False, allow_infinity=False)
# ROS strings end at a NUL byte ('head\x00x' arrives as 'head'): text without it.
text = st.characters(exclude_characters='\x00', exclude_categories=('Cs',))
non_finite = st.sampled_from([math.nan, -math.nan, math.inf, -math.inf])


def signed(magnitudes):
    """Return a strategy of the magnitudes with either sign."""
    return st.tuples(magnitudes, st.booleans()).map(lambda t: -t[0] if t[1] else t[0])


def over(limit):
    """Return finite floats with |v| > limit."""
    return signed(st.floats(min_value=limit, max_value=1.7e308, exclude_min=True))


def within(limit):
    """Return floats with |v| <= limit."""
    return st.floats(min_value=-limit, max_value=limit)


coordinate_ok = st.sampled_from([0.0, 1.0, 2.0])
small = st.floats(min_value=-1e3, max_value=1e3)
valid_frame = st.one_of(
    st.sampled_from(['', 'world', 'head']),
    st.builds(lambda f, d, r: f'{f}@{d!r},{r!r}', st.sampled_from(['world', 'head']),
              within(MAX_POINT), within(MAX_POINT)))
# Text after a number that cannot continue it.
junk = st.text(text, min_size=1, max_size=6).filter(lambda j: set(j) - set('0123456789eE.+-'))
unknown_word = st.text(text, min_size=1, max_size=10).filter(
    lambda s: '@' not in s and s not in ('world', 'head'))
LETTERS = 'abcdefghijklmnopqrstuvwxyz'
frame_name = st.sampled_from(['world', 'head'])
num = within(MAX_POINT).map(repr)
bad_frame = st.one_of(
    unknown_word,
    st.sampled_from(['head@', 'world@', '@', 'world@1', 'head@,', '@0.1,0.2', 'Head',
                     'head@0.1,0.2,', 'head@ 0.1,0.2', 'head@1_0,0', 'head@0x1,0']),
    st.builds(lambda f, d: f'{f}@{d}', frame_name, num),
    st.builds(lambda f, d, r, x: f'{f}@{d},{r},{x}', frame_name, num, num, num),
    st.builds(lambda f, d, r, j: f'{f}@{d},{r}{j}', frame_name, num, num, junk),
    st.builds(lambda f, d, r: f'{f}@ {d},{r}', frame_name, num, num),
    st.builds(lambda w, d, r: f'{w}@{d},{r}', unknown_word, num, num))
non_finite_frame = st.builds(lambda f, bad, r, first: f'{f}@{bad},{r}' if first else
                             f'{f}@{r},{bad}', frame_name,
                             st.sampled_from(['nan', 'inf', '-inf', 'NaN', 'Infinity', '1e999']),
                             num, st.booleans())
far_frame = st.builds(lambda f, d, r, first: f'{f}@{d!r},{r}' if first else f'{f}@{r},{d!r}',
                      frame_name, over(MAX_POINT), num, st.booleans())
past_stamp = st.one_of(st.tuples(st.just(0), st.integers(1, NS - 1)),
                       st.tuples(st.integers(-2 ** 31, -1), st.integers(0, NS - 1)))
bad_nanosec = st.tuples(st.integers(0, 2 ** 31 - 1), st.integers(NS, 2 ** 32 - 1))
# Zero or in the future.
ok_stamp = st.one_of(st.just((0, 0)), st.tuples(st.integers(1000, 2 ** 31 - 2),
                                                st.integers(0, NS - 1)))


def wrench_msg(force, torque, frame_id='', stamp=(0, 0)):
    """Return a WrenchStamped."""
    msg = WrenchStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z) = force
    (msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z) = torque
    return msg


@st.composite
def wrench_input(draw):
    """Return ('simulator/wrench', WrenchStamped, kind): one defect."""
    force = [draw(within(MAX_FORCE)), draw(finite), draw(within(MAX_FORCE))]
    torque = [draw(finite), draw(within(MAX_MOMENT)), draw(finite)]
    frame_id, stamp = draw(valid_frame), draw(ok_stamp)
    kind = draw(st.sampled_from(['non_finite', 'limit', 'frame', 'frame_value', 'stamp']))
    if kind == 'non_finite':
        vector = draw(st.sampled_from([force, torque]))
        vector[draw(st.integers(0, 2))] = draw(non_finite)
    elif kind == 'limit':
        which = draw(st.sampled_from([(force, 0, MAX_FORCE), (force, 2, MAX_FORCE),
                                      (torque, 1, MAX_MOMENT)]))
        which[0][which[1]] = draw(over(which[2]))
    elif kind == 'frame':
        frame_id = draw(bad_frame)
    elif kind == 'frame_value':
        kind, frame_id = draw(st.one_of(st.tuples(st.just('non_finite'), non_finite_frame),
                                        st.tuples(st.just('limit'), far_frame)))
    else:
        stamp = draw(st.one_of(past_stamp, bad_nanosec))
    return 'simulator/wrench', wrench_msg(force, torque, frame_id, stamp), kind


@st.composite
def effort_input(draw):
    """Return ('simulator/effort', JointState, kind): one defect."""
    names = draw(st.permutations(JOINT_NAMES))[:draw(st.integers(0, 3))]
    effort = [draw(within(MAX_EFFORT)) for _ in names]
    position = draw(st.sampled_from([[], [draw(finite) for _ in names]]))
    velocity = draw(st.sampled_from([[], [draw(finite) for _ in names]]))
    stamp = draw(ok_stamp)
    kind = draw(st.sampled_from(['length', 'joint_name', 'non_finite', 'limit', 'stamp']))
    if kind == 'length':
        field = draw(st.sampled_from(['effort', 'position', 'velocity']))
        size = draw(st.integers(0 if field == 'effort' else 1, 5).filter(
            lambda n: n != len(names)))
        values = [draw(within(MAX_EFFORT)) for _ in range(size)]
        effort, position, velocity = (values if field == name else old for name, old in
                                      (('effort', effort), ('position', position),
                                       ('velocity', velocity)))
    elif kind == 'joint_name':
        if names and draw(st.booleans()):
            names = names + [draw(st.sampled_from(names))]
        else:
            names = names + [draw(st.text(text, max_size=20).filter(
                lambda n: n not in JOINT_NAMES))]
        effort = effort + [0.0]
        position = position + [0.0] if position else []
        velocity = velocity + [0.0] if velocity else []
    elif kind == 'non_finite' or kind == 'limit':
        if not names:
            names, effort = [JOINT_NAMES[0]], [0.0]
            position = velocity = []
        field = draw(st.sampled_from(['effort', 'position', 'velocity'] if kind == 'non_finite'
                                     else ['effort']))
        values = {'effort': effort, 'position': position or [0.0] * len(names),
                  'velocity': velocity}[field]
        if field == 'position':
            position = values
        elif field == 'velocity':
            velocity = values = velocity or [0.0] * len(names)
        values[draw(st.integers(0, len(names) - 1))] = draw(
            non_finite if kind == 'non_finite' else over(MAX_EFFORT))
    else:
        stamp = draw(st.one_of(past_stamp, bad_nanosec))
    msg = JointState(name=names, effort=effort, position=position, velocity=velocity)
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    return 'simulator/effort', msg, kind


bad_shape = st.text(alphabet='abcdefghijklmnopqrstuvwxyz_-', min_size=1, max_size=12).filter(
    lambda s: shape_name(s) not in SHAPES)
ok_override = st.one_of(
    st.sampled_from(['', 'world', 'head', ' head ']),
    st.builds(lambda f, d, r, s, t: f'frame={f} point={d},{r};shape={s} duration={t!r}',
              frame_name, num, num, st.sampled_from(SHAPES),
              st.floats(min_value=1e-6, max_value=0.1)))


@st.composite
def impact_input(draw):
    """Return ('load_input/impact', WrenchStamped, kind): one defect."""
    fx = draw(signed(st.floats(min_value=1.0, max_value=MAX_FORCE)))
    force = [fx, draw(finite), draw(within(MAX_FORCE))]
    torque = [draw(finite), draw(within(MAX_MOMENT)), draw(finite)]
    frame_id, stamp = draw(ok_override), (0, 0)
    kind = draw(st.sampled_from(['non_finite', 'limit', 'value', 'frame', 'override_value',
                                 'stamp']))
    if kind == 'non_finite':
        vector = draw(st.sampled_from([force, torque]))
        vector[draw(st.integers(0, 2))] = draw(non_finite)
    elif kind == 'limit':
        which = draw(st.sampled_from([(force, 0, MAX_FORCE), (force, 2, MAX_FORCE),
                                      (torque, 1, MAX_MOMENT)]))
        which[0][which[1]] = draw(over(which[2]))
    elif kind == 'value':
        force[0] = force[2] = torque[1] = draw(st.sampled_from([0.0, -0.0]))
    elif kind == 'frame':
        # Rejected whatever follows: a first token without '=' (the text is stripped and split
        # at spaces and ';'), an unknown key, an unknown frame, a key twice, a bad point or
        # duration; point junk has no separator (which would leave a valid point behind).
        point_junk = st.text('xyz@#!&()[]_', min_size=1, max_size=4)
        frame_id = draw(st.one_of(
            unknown_word.filter(lambda w: '=' not in w
                                and w.strip() not in ('', 'world', 'head')),
            st.builds(lambda k, v: f'{k}={v}', st.text(LETTERS, min_size=1, max_size=8).filter(
                lambda k: k not in ('frame', 'point', 'shape', 'duration')), num),
            st.builds(lambda f: f'frame={f}', st.text(LETTERS, max_size=8).filter(
                lambda f: f not in ('world', 'head'))),
            st.builds(lambda k, a, b: f'{k}={a} {k}={b}', st.sampled_from(['frame', 'point']),
                      frame_name, frame_name),
            st.builds(lambda d: f'point={d}', num),
            st.builds(lambda d, r, x: f'point={d},{r},{x}', num, num, num),
            st.builds(lambda d, r, j: f'point={d},{r}{j}', num, num, point_junk),
            st.sampled_from(['point=', 'point=,', 'point=1_0,0', 'point=0x1,0', 'duration=',
                             'duration=soon', 'duration=1_0', 'duration=0x10', 'duration=1,5',
                             'duration=.', 'duration=--1', 'shape', '=', ';', 'frame=Head'])))
    elif kind == 'override_value':
        kind, frame_id = draw(st.one_of(
            st.tuples(st.just('value'), st.builds(lambda s: f'shape={s}', bad_shape)),
            st.tuples(st.just('value'), st.builds(
                lambda t: f'duration={t!r}',
                st.one_of(st.floats(max_value=1e-6, exclude_max=True, allow_nan=False,
                                    allow_infinity=False),
                          st.floats(min_value=10.0, exclude_min=True, allow_infinity=False)))),
            st.tuples(st.just('non_finite'), st.sampled_from(['duration=nan', 'duration=inf',
                                                             'duration=-inf'])),
            st.tuples(st.just('non_finite'), non_finite_frame.map(
                lambda f: 'point=' + f.partition('@')[2])),
            st.tuples(st.just('limit'), far_frame.map(lambda f: 'point=' + f.partition('@')[2]))))
    else:
        stamp = draw(st.one_of(past_stamp, bad_nanosec,
                               # ends after the largest stamp (every duration >= 1 us)
                               st.tuples(st.just(2 ** 31 - 1),
                                         st.integers(MAX_STAMP_NS % NS - 999, NS - 1))))
    return 'load_input/impact', wrench_msg(force, torque, frame_id, stamp), kind


@st.composite
def forcing_input(draw):
    """Return ('load_input/forcing', Float64MultiArray, kind): one defect."""
    n = draw(st.integers(0, 3))
    data = [draw(coordinate_ok), draw(st.floats(min_value=1e-3, max_value=1e3)),
            draw(st.floats(min_value=-10.0, max_value=10.0))] + [
        draw(small) for _ in range(1 + 2 * n)]
    kind = draw(st.sampled_from(['length', 'non_finite', 'value', 'omega', 'limit', 'stamp']))
    if kind == 'length':
        data = [draw(finite) for _ in range(draw(st.sampled_from([1, 2, 3, 5, 7, 9])))]
    elif kind == 'non_finite':
        data[draw(st.integers(0, len(data) - 1))] = draw(non_finite)
    elif kind == 'value':
        data[0] = draw(finite.filter(lambda c: c not in (0.0, 1.0, 2.0)))
    elif kind == 'omega':   # not above zero, or a harmonic above the samples' Nyquist
        kind = 'value'
        if n == 0:
            data += [draw(small), draw(small)]
        harmonics = (len(data) - 4) // 2
        data[1] = draw(st.one_of(
            st.floats(max_value=0.0, allow_nan=False, allow_infinity=False),
            st.floats(min_value=NYQUIST / harmonics, exclude_min=True, allow_infinity=False)))
    elif kind == 'limit':
        data[3] = draw(signed(st.floats(min_value=2 * MAX_EFFORT, max_value=1e300,
                                        exclude_min=True)))
    else:
        data[2] = draw(st.floats(min_value=MAX_STAMP_NS * 1e-9, max_value=1e300,
                                 exclude_min=True))
    return 'load_input/forcing', Float64MultiArray(data=data), kind


@st.composite
def activation_input(draw):
    """Return ('load_input/activation', Float64, kind): one defect."""
    kind, level = draw(st.one_of(
        st.tuples(st.just('non_finite'), non_finite),
        st.tuples(st.just('value'), st.floats(max_value=0.0, exclude_max=True,
                                              allow_nan=False, allow_infinity=False)),
        st.tuples(st.just('value'), st.floats(min_value=1.0, exclude_min=True,
                                              allow_nan=False, allow_infinity=False))))
    return 'load_input/activation', Float64(data=level), kind


MASS = SPEC['model.head_load_mass'][1][:2]
OFFSET = SPEC['model.head_load_offset'][1][:2]


def outside(low, high):
    """Return finite floats outside [low, high]."""
    return st.one_of(st.floats(max_value=low, exclude_max=True, allow_nan=False,
                               allow_infinity=False),
                     st.floats(min_value=high, exclude_min=True, allow_infinity=False))


@st.composite
def head_load_input(draw):
    """Return ('load_input/head_load', Float64MultiArray, kind): one defect."""
    data = [draw(st.floats(*MASS)), draw(st.floats(*OFFSET))]
    kind = draw(st.sampled_from(['length', 'non_finite', 'mass', 'offset']))
    if kind == 'length':   # issue 7: [1.0] was applied and reset the simulator
        data = [draw(st.floats(*MASS)) for _ in range(draw(st.sampled_from([0, 1, 3, 4, 6])))]
    elif kind == 'non_finite':
        data[draw(st.integers(0, 1))] = draw(non_finite)
    else:
        data[kind == 'offset'] = draw(outside(*(MASS if kind == 'mass' else OFFSET)))
        kind = 'value'
    return 'load_input/head_load', Float64MultiArray(data=data), kind


# The simulator's inputs need no round trip per few messages: two thirds of the messages.
invalid_input = st.sampled_from([wrench_input(), wrench_input(), effort_input(),
                                 effort_input(), impact_input(), forcing_input(),
                                 activation_input(), head_load_input(), wrench_input(),
                                 effort_input(), impact_input()]).flatmap(lambda s: s)


@st.composite
def invalid_parameter(draw):
    """Return (name, value) that the simulator must refuse."""
    names = [n for n in SPEC if SPEC[n][1][0] != 'choice'] + ['solver.method', 'model.variant']
    name = draw(st.sampled_from(names + ['real_time_factor', 'activation', 'input_timeout',
                                         'max_force', 'publish_rate', 'executor',
                                         'model.unknown']))
    if name in SPEC:
        rule = SPEC[name][1]
        if rule[0] == 'list':
            size = rule[1]
            return name, draw(st.one_of(
                st.lists(small, min_size=1, max_size=6).filter(lambda v: len(v) != size),
                st.lists(small, min_size=size, max_size=size).flatmap(
                    lambda v: st.integers(0, size - 1).map(
                        lambda i: v[:i] + [math.nan] + v[i + 1:]))))
        if rule[0] == 'choice':
            return name, draw(st.text(text, max_size=8).filter(lambda v: v not in rule[1]))
        if rule[0] == 'int':
            return name, draw(st.integers(max_value=rule[1] - 1))
        low, high, low_open = rule
        return name, draw(st.one_of(non_finite, st.floats(min_value=high, exclude_min=True,
                                                          allow_infinity=False),
                                    st.floats(max_value=low, exclude_max=not low_open,
                                              allow_nan=False, allow_infinity=False)))
    if name in ('publish_rate', 'executor'):   # read only
        return name, NODE_PARAMETERS[name][0]
    if name == 'model.unknown':
        return name, 1.0
    low, high = NODE_PARAMETERS[name][2:4]
    return name, draw(st.one_of(non_finite, outside(low, high), st.text(text, max_size=4)))


# -- the test ----------------------------------------------------------------------------------


class Watch:
    """The newest ~/status of load_input and diagnostics of the simulator, with a condition."""

    def __init__(self, node):
        self.cond = threading.Condition()
        self.load = {}
        self.sim = []
        node.create_subscription(DiagnosticArray, 'load_input/status', self._on_load,
                                 qos.STATUS)
        node.create_subscription(DiagnosticArray, 'diagnostics', self._on_sim,
                                 qos.DIAGNOSTICS)

    def _on_load(self, msg):
        with self.cond:
            self.load = {kv.key: kv.value for kv in msg.status[0].values}
            self.cond.notify_all()

    def _on_sim(self, msg):
        with self.cond:
            self.sim.append({kv.key: kv.value for kv in msg.status[0].values})
            self.cond.notify_all()

    def wait(self, predicate, timeout=WAIT):
        """Wait until ``predicate(self)`` holds; return whether it did."""
        with self.cond:
            return self.cond.wait_for(lambda: predicate(self), timeout)


@pytest.fixture(scope='module')
def graph(tmp_path_factory, module_domain):
    """Start simulator and load_input; yield (follower, watch, raw joint_states, procs)."""
    logs = tmp_path_factory.mktemp('fuzz')
    domain = module_domain
    sim = NodeProcess('headneck_ros.nodes.simulator', [], domain, logs / 'simulator.log')
    load = NodeProcess('headneck_ros.nodes.load_input', [], domain, logs / 'load_input.log')
    follower = Follower(domain, 'fuzzer')
    # The collector: the CDR bytes of the 1 kHz stream (decoded at the end), kept by DDS until
    # taken (a Python executor beside hypothesis may lag), and the two status topics.
    collector = rclpy.create_node('fuzz_collector', context=follower.context)
    executor = EventsExecutor(context=follower.context)
    executor.add_node(collector)
    joint_states = []
    collector.create_subscription(JointState, 'joint_states', joint_states.append,
                                  QoSProfile(depth=200_000, reliability=qos.STREAM.reliability,
                                             history=qos.STREAM.history), raw=True)
    watch = Watch(collector)

    def spin():
        while follower.context.ok() and not stop.is_set():
            executor.spin_once(timeout_sec=0.1)

    stop = threading.Event()
    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    types = {'simulator/wrench': (WrenchStamped, qos.INPUT_SAMPLES),
             'simulator/effort': (JointState, qos.INPUT_SAMPLES),
             'load_input/impact': (WrenchStamped, qos.COMMAND),
             'load_input/forcing': (Float64MultiArray, qos.COMMAND),
             'load_input/activation': (Float64, qos.COMMAND),
             'load_input/head_load': (Float64MultiArray, qos.COMMAND)}
    follower.pubs = {topic: follower.node.create_publisher(msg_type, topic, profile)
                     for topic, (msg_type, profile) in types.items()}
    try:
        assert watch.wait(lambda w: w.load.get('following') == 'true'
                          and len(w.sim) >= 2, 60), sim.log() + load.log()
        # Stamps up to 1 s are in the past for both nodes from here on.
        assert follower.wait_for(lambda: joint_states and
                                 _decode(joint_states[-1:])[0][0] > 1.5 * NS, 60)
        for pub in follower.pubs.values():
            assert follower.wait_for(lambda pub=pub: pub.get_subscription_count() > 0, 30)
        yield follower, watch, joint_states, (sim, load)
    finally:
        stop.set()
        thread.join(5)
        executor.shutdown(timeout_sec=1.0)
        collector.destroy_node()
        follower.close()
        codes = (sim.stop(), load.stop())
        assert codes == (0, 0), sim.log()[-3000:] + load.log()[-3000:]


def _decode(raw):
    """Return (stamps ns, x (n, 6), effort (n, 3)) of raw simulator joint_states."""
    _, stamp_at, (pos, vel, eff) = joint_state_template()
    stamps = np.array([struct.unpack_from('<iI', m, stamp_at) for m in raw], dtype=np.int64)
    values = np.array([struct.unpack_from('<3d', m, at) for at in (pos, vel, eff) for m in raw])
    values = values.reshape(3, len(raw), 3)
    return stamps[:, 0] * NS + stamps[:, 1], np.hstack(values[:2]), values[2]


def _counts(values, prefix='rejected_'):
    return Counter({k[len(prefix):]: int(v) for k, v in values.items()
                    if k.startswith(prefix)})


def test_invalid_inputs_change_nothing_and_are_all_counted(graph):
    follower, watch, joint_states, (sim, load) = graph
    pubs = follower.pubs
    diag_before = watch.sim[-1]
    sim_before = _counts(diag_before)
    load_before = _counts(watch.load)
    assert sum(load_before.values()) == 0 and watch.load['samples_sent'] == '0'
    params = sorted(set(SPEC) | set(NODE_PARAMETERS))
    values_before = follower.get_parameters('simulator', params)
    first = len(joint_states)
    sent = {'sim': Counter(), 'load': Counter()}
    state = {'chunk': 0, 'unsynced': 0, 'in_flight': Counter()}

    def load_counted(w):
        return sum(_counts(w.load).values()) - sum(load_before.values())

    def sim_counted(w):
        return sum(_counts(w.sim[-1]).values()) - sum(sim_before.values())

    def sync_samples():
        total = sum(sent['sim'].values())
        assert watch.wait(lambda w: sim_counted(w) >= total), (total, watch.sim[-1])
        state['unsynced'] = 0

    def sync_commands():
        total = sum(sent['load'].values())
        assert watch.wait(lambda w: load_counted(w) >= total), (total, watch.load)
        state['in_flight'].clear()

    @settings(max_examples=EXAMPLES, derandomize=True, database=None, deadline=None,
              phases=[Phase.generate], suppress_health_check=list(HealthCheck))
    @given(st.lists(invalid_input, min_size=BATCH, max_size=BATCH))
    def send(batch):
        for topic, msg, kind in batch:
            if topic in SIM_TOPICS:
                pubs[topic].publish(msg)
                sent['sim'][kind] += 1
                state['chunk'] += 1
                state['unsynced'] += 1
                if state['unsynced'] >= SAMPLE_SYNC:
                    sync_samples()
                if state['chunk'] >= SAMPLE_CHUNK:
                    time.sleep(CHUNK_PAUSE)
                    state['chunk'] = 0
            else:
                if state['in_flight'][topic] >= COMMAND_GROUP:
                    sync_commands()
                pubs[topic].publish(msg)
                sent['load'][kind] += 1
                state['in_flight'][topic] += 1

    started = time.monotonic()
    send()
    generated_s = time.monotonic() - started
    sync_commands()
    refused = []
    client = AsyncParameterClient(follower.node, 'simulator')
    assert client.wait_for_services(timeout_sec=WAIT)

    @settings(max_examples=40, derandomize=True, database=None, deadline=None,
              phases=[Phase.generate], suppress_health_check=list(HealthCheck))
    @given(invalid_parameter())
    def set_parameter(item):
        future = client.set_parameters([Parameter(item[0], value=item[1])])
        assert follower.wait_for(future.done, WAIT)
        results = future.result().results
        assert len(results) == 1 and not results[0].successful, item
        refused.append(item)

    set_parameter()
    fuzz_s = time.monotonic() - started
    n_sim, n_load = sum(sent['sim'].values()), sum(sent['load'].values())
    print(f'sent {n_sim} simulator inputs {dict(sent["sim"])}, {n_load} load_input commands '
          f'{dict(sent["load"])} in {generated_s:.1f} s, {len(refused)} parameter sets; '
          f'{fuzz_s:.1f} s in all')
    assert n_sim + n_load >= 10_000

    # Every invalid message is counted, by kind, by the node it went to.
    assert watch.wait(lambda w: _counts(w.sim[-1]) - sim_before == +sent['sim']), \
        (sent['sim'], _counts(watch.sim[-1]) - sim_before)
    assert watch.wait(lambda w: _counts(w.load) - load_before == +sent['load']), \
        (sent['load'], _counts(watch.load) - load_before)
    assert set(_counts(watch.load)) == set(REJECT_KINDS)
    assert set(_counts(watch.sim[-1])) == set(Simulator.REJECT_KINDS)
    # ... and logged once each, with its field and reason.
    assert sim.log().count('rejected input: ') == n_sim
    assert load.log().count('rejected command: ') == n_load
    # load_input sent nothing.
    status = watch.load
    assert (status['impacts'], status['samples_sent'], status['last_impact_start']) == \
        ('0', '0', '')
    # The simulation ran on untouched: no reset, pause, hold, stream or parameter change.
    last = watch.sim[-1]
    assert last['paused'] == 'false' and last['holds'] == diag_before['holds']
    assert last['input_timeouts'] == diag_before['input_timeouts'] == '0'
    for diag in watch.sim:
        assert float(diag['sim_time']) == pytest.approx(float(diag['stamp']), abs=1e-6)
    assert 'reset to t = 0' not in sim.log() and 'run parameters changed' not in sim.log()
    assert follower.get_parameters('simulator', params) == values_before
    assert sim.proc.poll() is None and load.proc.poll() is None

    # Streaming went on: gap-free stamps through the whole fuzz, finite, the free response.
    end = float(last['stamp'])
    assert follower.wait_for(lambda: _decode(joint_states[-1:])[0][0] * 1e-9 > end + 0.1,
                             WAIT)
    stamps, x, effort = _decode(joint_states[first - 1:])   # from the last one before
    assert stamps[-1] > end * NS
    assert np.all(np.diff(stamps) == MS)
    assert np.isfinite(x).all() and np.isfinite(effort).all()
    # The free response from the first of them (near upright, which the range-of-motion stops'
    # 4e-4 N m there move by 2e-4 rad).
    initial = InitialState(tuple(x[0, :3]), tuple(x[0, 3:]))
    reference = solve(RunParams(initial=initial), times=stamps * 1e-9)
    assert np.max(np.abs(x - reference.x)) <= 1e-9
