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
The ``load_input`` node: impact and forcing commands turned into exact load profiles.

It follows the simulation clock from the stamps of ``joint_states`` and sends the simulator
explicitly stamped samples (the input timing rules of headneck_ros.nodes.simulator), so the
loads act at the simulation times they are meant for, whatever the DDS latency.

Topics
------
``~/impact`` (geometry_msgs/WrenchStamped)
    Peak force (force.x, force.z, N) and moment (torque.y, N m) of a pulse of shape ``shape``
    and length ``duration`` at ``point``/``frame`` (parameters). ``header.frame_id`` overrides
    them per command: empty keeps the parameters; ``world`` or ``head`` sets the frame; or
    ``key=value`` tokens separated by spaces or ``;``: ``frame=head point=0.1,0.02
    shape=haversine duration=0.005``. ``header.stamp`` zero starts the pulse ``lead`` s after the
    newest simulation stamp seen; a non-zero stamp starts it at that simulation-clock stamp.
    The pulse goes to ``simulator/wrench`` as samples every ``sample_period`` s (plus its
    breakpoints) from its start to its end, which the simulator interpolates linearly. The
    interpolation error of a half-sine of peak P and length T sampled every dt is at most
    P pi^2 dt^2 / (8 T^2) (the linear-interpolation remainder max|f''| dt^2 / 8): 1.2e-6 P for
    the defaults (dt = 10 us, T = 10 ms); triangle and rectangle pulses are exact (a rectangle
    ends in a 1 ns ramp).
``~/forcing`` (std_msgs/Float64MultiArray)
    The Fourier forcing of paper eq. 24 on one equation, ``data = [coordinate, omega, duration,
    a0, a_1..a_n, b_1..b_n]``: coordinate 0 (neck_flexion), 1 (head_flexion) or
    2 (torso_translation); omega in rad/s; duration in s (<= 0: until the next forcing command);
    F(t) = a0/2 + sum_j a_j cos(j omega s) + b_j sin(j omega s), s from the start (``lead``
    after the command). It is streamed to ``simulator/effort`` as samples every
    ``forcing_sample_period`` s, kept ``lead`` ahead of the simulation (error at most
    max|F''| dt^2 / 8). An empty ``data`` stops the forcing; a new command replaces it.
``~/activation`` (std_msgs/Float64)
    Neck muscle activation 0..1: sets the simulator's ``activation`` parameter.
``~/head_load`` (std_msgs/Float64MultiArray)
    ``data = [mass]`` or ``[mass, offset]`` (kg, m along the head axis from the head-neck
    joint): sets ``model.head_load_mass`` (and ``model.head_load_offset``) of the simulator and
    calls its ``~/reset``, since the carried mass changes the model.

A bad command (NaN or inf, unknown shape, frame or key, a start in the past, wrong array length)
is rejected with one warning naming the field and the reason and changes nothing.
"""

import math
import struct
import sys

from geometry_msgs.msg import WrenchStamped
from headneck_ros.errors import LoadError
from headneck_ros.input_streams import Rejected
from headneck_ros.load_commands import finite, impact_samples, NS, parse_overrides, to_stamp
from headneck_ros.loads import COORDINATES, FourierForcing, Impact, SHAPES
from headneck_ros.nodes import qos
from headneck_ros.nodes.ros_params import node_descriptor, plain
from headneck_ros.nodes.runner import spin
from headneck_ros.nodes.templates import vector6_template
import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger

FORCING_PERIOD = 0.05   # wall s between forcing sample batches
# A burst is sent in chunks: Fast DDS's shared-memory port queue holds 512 messages, and a
# message dropped there is only repaired at the next reliable heartbeat (about 3 s later).
CHUNK = 100
CHUNK_PERIOD = 0.002    # wall s between chunks

PARAMETERS = {
    # name: (default, description, low, high)
    'shape': ('half_sine', 'impact pulse shape: ' + ' | '.join(SHAPES), None, None),
    'duration': (0.01, 'impact pulse length, s', 1e-6, 10.0),
    'point': ([0.0], 'application point [d, r] in m (d along the head axis from the head-neck '
                     'joint, r forward); one element or empty: the head COM', None, None),
    'frame': ('world', 'axes of the impact force: world | head', None, None),
    'lead': (0.1, 's of simulation time between the newest stamp seen and a pulse start',
             0.0, 60.0),
    'sample_period': (1e-5, 'impact sample spacing, s (see the interpolation error)', 1e-8,
                      1e-2),
    'forcing_sample_period': (1e-3, 'forcing sample spacing, s', 1e-6, 1.0),
    'simulator': ('simulator', 'name of the simulator node (parameter and reset services)',
                  None, None),
}

USAGE = __doc__.split('Topics\n------', 1)[1].strip()


class LoadInput(Node):
    """Turn impact, forcing, activation and head-load commands into simulator inputs."""

    def __init__(self):
        super().__init__('load_input')
        self.cfg = {}
        for name, (default, text, low, high) in PARAMETERS.items():
            self.cfg[name] = plain(self.declare_parameter(
                name, default, node_descriptor(name, text, low, high)).value)
        self.add_post_set_parameters_callback(
            lambda params: self.cfg.update({p.name: plain(p.value) for p in params}))
        self.latest_ns = None
        self.rejected = 0
        self._wrench = self.create_publisher(WrenchStamped, 'simulator/wrench',
                                             qos.INPUT_SAMPLES)
        self._effort = self.create_publisher(JointState, 'simulator/effort', qos.INPUT_SAMPLES)
        # Raw: only the stamp is read, from the CDR bytes (offset 4, after the encapsulation).
        self.create_subscription(JointState, 'joint_states', self._on_joint_states, qos.LATEST,
                                 raw=True)
        self.create_subscription(WrenchStamped, '~/impact', self._guard(self._on_impact),
                                 qos.COMMAND)
        self.create_subscription(Float64MultiArray, '~/forcing', self._guard(self._on_forcing),
                                 qos.COMMAND)
        self.create_subscription(Float64, '~/activation', self._guard(self._on_activation),
                                 qos.COMMAND)
        self.create_subscription(Float64MultiArray, '~/head_load',
                                 self._guard(self._on_head_load), qos.COMMAND)
        sim = self.cfg['simulator']
        self._params = AsyncParameterClient(self, sim)
        self._reset = self.create_client(Trigger, f'{sim}/reset')
        self._forcing = None
        self._queue = []
        self._drain_timer = None
        self.create_timer(FORCING_PERIOD, self._stream_forcing)
        self.get_logger().info('ready: ~/impact, ~/forcing, ~/activation, ~/head_load')

    def _guard(self, callback):
        def run(msg):
            try:
                callback(msg)
            except Rejected as error:
                self.rejected += 1
                self.get_logger().warning(f'rejected command: {error}')
        return run

    def _on_joint_states(self, data):
        sec, nsec = struct.unpack_from('<iI', data, 4)
        self.latest_ns = sec * NS + nsec

    def _start_ns(self, ns, what):
        if self.latest_ns is None:
            raise Rejected('stamp', what, 'no joint_states seen yet: is the simulator running?')
        if ns == 0:
            return self.latest_ns + int(round(self.cfg['lead'] * NS))
        if ns <= self.latest_ns:
            raise Rejected('stamp', 'header.stamp',
                           f'{(self.latest_ns - ns) * 1e-9:.6f} s before the simulation time')
        return ns

    # -- impact ------------------------------------------------------------------------------

    def _on_impact(self, msg):
        f, m = msg.wrench.force, msg.wrench.torque
        finite('wrench', f.x, f.y, f.z, m.x, m.y, m.z)
        point = self.cfg['point']
        settings = parse_overrides(msg.header.frame_id, {
            'frame': self.cfg['frame'], 'shape': self.cfg['shape'],
            'duration': self.cfg['duration'],
            'point': tuple(point) if len(point) == 2 else None})
        try:
            impact = Impact(force=(f.x, f.z), moment=m.y, start=0.0, **settings)
        except (LoadError, TypeError) as error:
            raise Rejected('value', 'impact', str(error)) from None
        if f.x == 0.0 and f.z == 0.0 and m.y == 0.0:
            raise Rejected('value', 'wrench', 'force.x, force.z and torque.y are all zero')
        start = self._start_ns(msg.header.stamp.sec * NS + msg.header.stamp.nanosec, 'impact')
        period = max(1, int(round(self.cfg['sample_period'] * NS)))
        stamps, values = impact_samples(impact, start, period)
        frame = impact.frame if impact.point is None else \
            f'{impact.frame}@{impact.point[0]!r},{impact.point[1]!r}'
        buf, stamp_at, data_at = vector6_template(frame)
        for ns, (fx, fz, my) in zip(stamps.tolist(), values.tolist()):
            struct.pack_into('<iI', buf, stamp_at, *to_stamp(ns))
            struct.pack_into('<6d', buf, data_at, fx, 0.0, fz, 0.0, my, 0.0)
            self._queue.append(bytes(buf))
        self._drain()
        self.get_logger().info(
            f'impact {impact.shape} {impact.duration * 1e3:g} ms, F = ({f.x:g}, {f.z:g}) N, '
            f'M = {m.y:g} N m, frame {frame}, at stamp {start * 1e-9:.6f} s '
            f'({stamps.size} samples)')

    def _drain(self):
        """Publish the next chunk of queued wrench samples; keep a timer while any remain."""
        chunk, self._queue = self._queue[:CHUNK], self._queue[CHUNK:]
        for data in chunk:
            self._wrench.publish(data)
        if self._queue and self._drain_timer is None:
            self._drain_timer = self.create_timer(CHUNK_PERIOD, self._drain)
        elif not self._queue and self._drain_timer is not None:
            self.destroy_timer(self._drain_timer)
            self._drain_timer = None

    # -- forcing -----------------------------------------------------------------------------

    def _on_forcing(self, msg):
        data = list(msg.data)
        finite('data', *data)
        if not data:
            self._stop_forcing()
            self.get_logger().info('forcing stopped')
            return
        if len(data) < 4 or (len(data) - 4) % 2:
            raise Rejected('length', 'data', f'{len(data)} values: expected [coordinate, omega, '
                                             'duration, a0, a_1..a_n, b_1..b_n]')
        coordinate, omega, duration, a0 = data[:4]
        n = (len(data) - 4) // 2
        if coordinate not in (0.0, 1.0, 2.0):
            raise Rejected('value', 'data[0]', f'coordinate {coordinate:g}: expected 0, 1 or 2')
        start = self._start_ns(0, 'forcing')
        if self._forcing is not None:
            start = max(start, self._forcing['sent_ns'] + 2)
        end = start * 1e-9 + duration if duration > 0 else math.inf
        try:
            forcing = FourierForcing(int(coordinate), omega, a0, tuple(data[4:4 + n]),
                                     tuple(data[4 + n:]), start * 1e-9, end)
        except LoadError as error:
            raise Rejected('value', 'forcing', str(error)) from None
        self._stop_forcing()
        self._forcing = {'load': forcing, 'next_ns': start, 'sent_ns': start - 1,
                         'end_ns': None if math.isinf(end) else start + int(round(duration * NS)),
                         'joint': COORDINATES[int(coordinate)]}
        self.get_logger().info(f'forcing on {COORDINATES[int(coordinate)]}, omega {omega:g} '
                               f'rad/s, {n} harmonics, from stamp {start * 1e-9:.6f} s')
        self._stream_forcing()

    def _publish_effort(self, joint, stamps, values):
        msg = JointState(name=[joint])
        for ns, value in zip(stamps, values):
            msg.header.stamp.sec, msg.header.stamp.nanosec = to_stamp(ns)
            msg.effort = [float(value)]
            self._effort.publish(msg)

    def _forcing_values(self, load, stamps):
        t = np.asarray(stamps, dtype=float) * 1e-9
        s = t - load.start
        w = load.omega
        value = np.full(t.shape, load.a0 / 2)
        for j, (a_j, b_j) in enumerate(zip(load.a, load.b), start=1):
            # Paper eq. 24.
            value += a_j * np.cos(j * w * s) + b_j * np.sin(j * w * s)
        return value

    def _stream_forcing(self):
        state = self._forcing
        if state is None or self.latest_ns is None:
            return
        period = max(1, int(round(self.cfg['forcing_sample_period'] * NS)))
        until = self.latest_ns + int(round(self.cfg['lead'] * NS))
        if state['end_ns'] is not None:
            until = min(until, state['end_ns'])
        if until < state['next_ns']:
            return
        stamps = list(range(state['next_ns'], until + 1, period))
        if state['end_ns'] is not None and until == state['end_ns'] and stamps[-1] != until:
            stamps.append(until)
        values = self._forcing_values(state['load'], stamps)
        self._publish_effort(state['joint'], stamps, values)
        state['next_ns'] = stamps[-1] + period
        state['sent_ns'] = stamps[-1]
        if state['end_ns'] is not None and stamps[-1] >= state['end_ns']:
            self._stop_forcing()

    def _stop_forcing(self):
        state, self._forcing = self._forcing, None
        if state is not None:
            # End the signal: a zero 1 ns after the last sample sent.
            self._publish_effort(state['joint'], [state['sent_ns'] + 1], [0.0])

    # -- activation and head load --------------------------------------------------------------

    def _on_activation(self, msg):
        level = msg.data
        finite('data', level)
        if not 0.0 <= level <= 1.0:
            raise Rejected('value', 'data', f'activation {level:g} must be in [0, 1]')
        self._set_simulator([Parameter('activation', value=float(level))],
                            f'activation {level:g}')

    def _on_head_load(self, msg):
        data = list(msg.data)
        finite('data', *data)
        if len(data) not in (1, 2):
            raise Rejected('length', 'data', f'{len(data)} values: expected [mass] or '
                                             '[mass, offset]')
        if data[0] < 0.0:
            raise Rejected('value', 'data[0]', f'mass {data[0]:g} kg must be >= 0')
        params = [Parameter('model.head_load_mass', value=float(data[0]))]
        if len(data) == 2:
            params.append(Parameter('model.head_load_offset', value=float(data[1])))
        self._set_simulator(params, f'head load {data}', reset=True)

    def _set_simulator(self, params, what, reset=False):
        if not self._params.services_are_ready():
            raise Rejected('service', what, f'{self.cfg["simulator"]} parameter service is not '
                                            'available')
        logger = self.get_logger()

        def done(future):
            results = future.result().results if future.result() else []
            failed = [r.reason for r in results if not r.successful]
            if failed or not results:
                self.rejected += 1
                logger.warning(f'rejected command: {what}: {"; ".join(failed) or "no reply"}')
                return
            logger.info(f'{what}: set on {self.cfg["simulator"]}')
            if reset:
                self._reset.call_async(Trigger.Request()).add_done_callback(
                    lambda f: logger.info(f'{self.cfg["simulator"]} reset: '
                                          f'{f.result().message if f.result() else "no reply"}'))

        self._params.set_parameters(params, callback=done)


def main(args=None):
    """Run the load_input node until SIGINT or SIGTERM."""
    return spin(LoadInput, 'load_input', USAGE, args)


if __name__ == '__main__':
    sys.exit(main())
