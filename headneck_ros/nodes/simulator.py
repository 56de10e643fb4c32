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
The ``simulator`` node: the head-neck model integrated on demand and streamed as joint states.

Clock and output
----------------
Simulation time t starts at 0 and restarts at 0 after ``~/reset``. Every stamp is on the
*simulation clock* s = epoch + t; epoch moves forward at each reset to the last stamp published,
so ``/clock`` and all stamps are monotonic across resets. Output instants are
t_k = k / publish_rate exactly, and their values are the DTM dense output at t_k (not
wall-clock samples). A wall-clock timer ticks at publish_rate and integrates to the instants that
are due: with ``real_time_factor`` r > 0 the instant due at wall time w is
k = floor(r (w - w0) publish_rate); with r = 0 a tick computes batches of 100 instants for
5 ms of wall time (as fast as possible, while the executor still serves inputs and services
between ticks); headneck_ros.pacing. The instants are integrated up to 100 ms ahead of the
ones due and encoded a batch at a time as CDR (rclpy's Python-to-C message conversion costs
more than the model); an input rewinds the look-ahead, so it acts exactly where it would without it
(headneck_ros.output_buffer). A stream, and the markers, are published while a subscription
matches them. With ``HEADNECK_PROFILE=FILE`` the node runs under cProfile and writes FILE.

Input timing (``~/wrench`` and ``~/effort``)
--------------------------------------------
A sample with a non-zero stamp is a point of a piecewise-linear signal on the simulation clock,
one stream per input and frame; the integrator never passes the newest sample of a signal that
has not ended (it holds there, at most ``input_timeout``), a stamp more than
``stamp_tolerance`` in the past or not after the previous one of its stream is rejected, and
stamp zero means "now" (held until the next such sample). The rules in full:
headneck_ros.input_scheduler.

``~/wrench`` is an external force (force.x, force.z, N) and moment (torque.y, N m) on the head.
``header.frame_id`` is ``world`` (or empty) or ``head`` for the axes the force is expressed in,
optionally followed by ``@d,r`` for the application point (m: d along the head axis from the
head-neck joint, r perpendicular to it, forward positive); without it the wrench acts at the
head COM. Out-of-plane components (force.y, torque.x, torque.z) are ignored.
``~/effort`` (sensor_msgs/JointState) gives the generalized forcing F (N m, N m, N) by joint name;
joints not named are zero in that sample.

Bad input (NaN or inf, |force| > max_force, |moment| > max_moment, |effort| > max_effort,
unknown joint names, unequal array lengths, unknown or malformed frames -- ``head@`` without a
point, anything after it, a point beyond 10 m --, stamps too old or with nanosec >= 1e9) is
rejected with one warning naming the field and the reason, counted in ``diagnostics`` by kind,
and changes nothing: no stream, hold, reset or pause.

Parameters
----------
The run parameters ``model.*``, ``initial.*``, ``solver.*`` of headneck_ros.params (they take
effect at the next ``~/reset``), and:

==================  =========  ==============================================================
name                default    meaning
==================  =========  ==============================================================
publish_rate        1000.0     output instants per simulated second, Hz (read only)
real_time_factor    1.0        simulated s per wall s; 0: as fast as possible
publish_clock       false      publish /clock (rosgraph_msgs/Clock)
activation          0.0        neck muscle activation 0..1, applied from the current time
input_timeout       4.0        s: an open input stream closes after this long without samples
                               (longer than a DDS reliable repair, about 3 s)
stamp_tolerance     1e-4       s: how far in the past a sample stamp may be
max_force           1e5        N, largest accepted |force| component of ~/wrench
max_moment          1e4        N m, largest accepted |torque.y| of ~/wrench
max_effort          1e4        N m or N, largest accepted |effort| of ~/effort
executor            events     events (rclpy EventsExecutor) | single_threaded (read only)
==================  =========  ==============================================================

Services: ``~/reset`` (std_srvs/Trigger) returns to the initial state at t = 0 with the current
parameters, dropping every load; ``~/pause`` (std_srvs/SetBool) stops (true) or resumes (false)
the simulation clock.

"""

import os
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
from headneck_ros import model
from headneck_ros.errors import HeadneckError
from headneck_ros.input_streams import INPUT_LIMITS, Rejected
from headneck_ros.nodes import qos
from headneck_ros.nodes.markers import linkage_markers
from headneck_ros.nodes.ros_params import node_descriptor, plain, run_defaults, run_descriptor
from headneck_ros.nodes.runner import spin, stopping
from headneck_ros.nodes.templates import StreamEncoder
from headneck_ros.params import from_flat
from headneck_ros.simulator_core import REJECT_KINDS, SETTINGS, SimulatorCore
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

DIAGNOSTICS_PERIOD = 1.0    # wall s
MARKER_PERIOD = 1.0 / 30.0  # wall s

NODE_PARAMETERS = {
    # name: (default, description, low, high, read_only)
    'publish_rate': (1000.0, 'output instants per simulated second, Hz', 1.0, 1e5, True),
    'real_time_factor': (1.0, 'simulated s per wall s; 0 = as fast as possible', 0.0, 1e3,
                         False),
    'publish_clock': (False, 'publish /clock (rosgraph_msgs/Clock) on the simulation clock',
                      None, None, False),
    'activation': (0.0, 'neck muscle activation 0..1, applied from the current time', 0.0,
                   1.0, False),
    'input_timeout': (4.0, 's: an open input stream closes after this long without samples',
                      1e-3, 60.0, False),
    'stamp_tolerance': (1e-4, 's: how far in the past an input sample stamp may be', 0.0, 1.0,
                        False),
    'max_force': (INPUT_LIMITS['max_force'], 'N: largest accepted |force| component on '
                  '~/wrench', 0.0, 1e9, False),
    'max_moment': (INPUT_LIMITS['max_moment'], 'N m: largest accepted |torque.y| on ~/wrench',
                   0.0, 1e9, False),
    'max_effort': (INPUT_LIMITS['max_effort'], 'N m or N: largest accepted |effort| on '
                   '~/effort', 0.0, 1e9, False),
    'executor': ('events', 'events (rclpy EventsExecutor) or single_threaded', None, None,
                 True),
}

USAGE = __doc__.split('Parameters\n----------', 1)[1].strip()


class Simulator(Node):
    """Integrate the head-neck model and stream its state (see the module docstring)."""

    REJECT_KINDS = REJECT_KINDS

    def __init__(self):
        super().__init__('simulator')
        self._flat = {}
        for name, default in run_defaults().items():
            value = self.declare_parameter(name, default, run_descriptor(name)).value
            self._flat[name] = plain(value)
        self.cfg = {}
        for name, (default, text, low, high, read_only) in NODE_PARAMETERS.items():
            descriptor = node_descriptor(name, text, low, high, read_only)
            self.cfg[name] = self.declare_parameter(name, default, descriptor).value
        if self.cfg['executor'] not in ('events', 'single_threaded'):
            raise HeadneckError(f'executor={self.cfg["executor"]!r}: expected events or '
                                'single_threaded')
        self._pending = from_flat(self._flat)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self.core = SimulatorCore(self._pending, self.cfg['publish_rate'], StreamEncoder().encode,
                                  self.cfg, logger=self.get_logger())

        self._streams = (self.create_publisher(JointState, 'joint_states', qos.STREAM),
                         self.create_publisher(TwistStamped, 'head_twist', qos.STREAM),
                         self.create_publisher(AccelStamped, 'head_accel', qos.STREAM),
                         self.create_publisher(WrenchStamped, 'neck_load', qos.STREAM),
                         self.create_publisher(Clock, '/clock', qos.CLOCK))
        self._handles = [pub.handle for pub in self._streams]
        self._pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
        self._pub_markers = self.create_publisher(MarkerArray, 'head_neck_markers', qos.MARKERS)
        self.create_subscription(WrenchStamped, '~/wrench', self._on_wrench, qos.INPUT_SAMPLES)
        self.create_subscription(JointState, '~/effort', self._on_effort, qos.INPUT_SAMPLES)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(SetBool, '~/pause', self._on_pause)
        self.create_timer(1.0 / self.core.rate, self._tick)
        self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)
        self.create_timer(MARKER_PERIOD, self._publish_markers)
        self.get_logger().info(
            f'simulating at {self.core.rate:g} Hz, real_time_factor '
            f'{self.cfg["real_time_factor"]:g}, solver {self.core.run.solver.method}')

    # -- parameters and services -------------------------------------------------------------

    def _validate(self, parameters):
        changes = {}
        for param in parameters:
            if param.name in self._flat:
                changes[param.name] = plain(param.value)
            elif param.name == 'publish_clock' and not isinstance(param.value, bool):
                return SetParametersResult(successful=False, reason='publish_clock: a bool')
        if changes:
            try:
                from_flat({**self._flat, **changes})
            except HeadneckError as error:
                return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _apply(self, parameters):
        run_changed = False
        for param in parameters:
            if param.name in self._flat:
                self._flat[param.name] = plain(param.value)
                run_changed = True
            elif param.name in self.cfg:
                self.cfg[param.name] = param.value
                if param.name in SETTINGS:
                    self.core.apply_setting(param.name, param.value)
        if run_changed:
            self._pending = from_flat(self._flat)
            self.get_logger().info('run parameters changed: they take effect at ~/reset')

    def _on_reset(self, request, response):
        response.success, response.message = True, self.core.reset(self._pending)
        self.get_logger().info(response.message)
        return response

    def _on_pause(self, request, response):
        response.success, response.message = True, self.core.pause(request.data)
        return response

    # -- inputs ------------------------------------------------------------------------------

    def _on_wrench(self, msg):
        if stopping():
            return  # shutting down: leave the queue, exit promptly
        f, m, stamp = msg.wrench.force, msg.wrench.torque, msg.header.stamp
        try:
            self.core.add_wrench((f.x, f.y, f.z), (m.x, m.y, m.z), msg.header.frame_id,
                                 stamp.sec, stamp.nanosec)
        except Rejected as error:
            self.get_logger().warning(f'rejected input: {error}')

    def _on_effort(self, msg):
        if stopping():
            return
        stamp = msg.header.stamp
        try:
            self.core.add_effort(list(msg.name), list(msg.effort), list(msg.position),
                                 list(msg.velocity), stamp.sec, stamp.nanosec)
        except Rejected as error:
            self.get_logger().warning(f'rejected input: {error}')

    # -- output ------------------------------------------------------------------------------

    def _tick(self):
        since = self.core.clock()
        while not stopping():
            frames = self.core.tick()
            if not frames:
                return
            # What Publisher.publish(bytes) does, without its per-message checks, and only to
            # topics someone subscribes to (volatile: a message no reader matches goes nowhere).
            handles = self._handles
            with handles[0], handles[1], handles[2], handles[3], handles[4]:
                targets = [(h, i) for i, h in enumerate(handles)
                           if (i < 4 or self.cfg['publish_clock']) and h.get_subscription_count()]
                for frame in frames:
                    for handle, i in targets:
                        handle.publish_raw(frame[i])
            self.core.prefetch()
            if not self.core.pacer.another_batch(since):
                return

    def _publish_diagnostics(self):
        if stopping():
            return
        level, message, values, stamp = self.core.status()
        status = DiagnosticStatus(name='simulator: integration', hardware_id='headneck_ros',
                                  level=getattr(DiagnosticStatus, level), message=message)
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        self._pub_diag.publish(msg)

    def _publish_markers(self):
        """Publish the linkage for RViz at the newest instant published, if anyone listens."""
        if stopping() or not self._pub_markers.get_subscription_count():
            return
        out = self.core.out
        self._pub_markers.publish(linkage_markers(
            model.linkage_points(out.last_q, self.core.sim.parameters), out.stamp_ns(out.k)))


def _profiled(function):
    """Run ``function`` under cProfile when HEADNECK_PROFILE names an output file."""
    path = os.environ.get('HEADNECK_PROFILE')
    if not path:
        return function()
    import atexit
    import cProfile
    profile = cProfile.Profile()
    atexit.register(lambda: (profile.disable(), profile.dump_stats(path)))
    profile.enable()
    return function()


def main(args=None):
    """Run the simulator node until SIGINT or SIGTERM."""
    return _profiled(lambda: spin(Simulator, 'simulator', USAGE, args))


if __name__ == '__main__':
    sys.exit(main())
