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
The simulator node without ROS: one run of the model, fed by input samples, paced for output.

:class:`SimulatorCore` puts together a headneck_ros.simulation.Simulation, the input timing
rules (input_scheduler.InputScheduler), the pacing (pacing.Pacer) and the output look-ahead
(output_buffer.OutputBuffer), with the wall clock injected. The simulator node only turns
messages, parameters and service calls into calls of it and publishes what :meth:`tick`
returns; the behaviour is documented in the node's docstring (headneck_ros.nodes.simulator).
"""

import logging
import time

from headneck_ros import loads
from headneck_ros.input_scheduler import InputScheduler
from headneck_ros.input_streams import (
    effort_values, parse_frame, Rejected, stamp_ns, wrench_values)
from headneck_ros.output_buffer import lookahead_for, OutputBuffer
from headneck_ros.pacing import Pacer
from headneck_ros.simulation import Simulation

# What a rejected input is counted as (the node's diagnostics rejected_<kind>).
REJECT_KINDS = ('non_finite', 'limit', 'joint_name', 'length', 'frame', 'stamp')
# The node parameters the core follows (headneck_ros.nodes.simulator.NODE_PARAMETERS).
SETTINGS = ('real_time_factor', 'activation', 'input_timeout', 'stamp_tolerance', 'max_force',
            'max_moment', 'max_effort')


class SimulatorCore:
    """
    The state and rules of the simulator node (module docstring).

    Parameters
    ----------
    run : headneck_ros.params.RunParams
        Model, initial state and solver of the first run.
    rate : float
        publish_rate, Hz.
    encode : callable
        The message encoder of OutputBuffer (nodes.templates.StreamEncoder.encode).
    settings : dict
        A value for each name of SETTINGS.
    clock : callable
        Wall clock, s.
    logger : object
        Has ``info``, ``warning`` and ``error`` (an rclpy or a logging logger).

    """

    def __init__(self, run, rate, encode, settings, clock=time.monotonic, logger=None):
        self.rate = float(rate)
        self.encode = encode
        self.settings = {name: settings[name] for name in SETTINGS}
        self.clock = clock
        self.log = logger or logging.getLogger('headneck_ros.simulator')
        self.rejected = dict.fromkeys(REJECT_KINDS, 0)
        self.published = 0
        self.paused = False
        self.pacer = Pacer(self.rate, settings['real_time_factor'], clock)
        self.inputs = InputScheduler(None, clock, settings['input_timeout'],
                                     settings['stamp_tolerance'], self._on_timeout)
        self._mark = (clock(), 0, 0)
        self.start(run, 0)

    def start(self, run, epoch_ns):
        """Start ``run`` at t = 0, stamped ``epoch_ns``, without loads but the activation."""
        self.run = run
        self.sim = Simulation(run)
        self.out = OutputBuffer(self.sim, self.rate, epoch_ns, self.encode,
                                lookahead_for(self.rate))
        self.inputs.reset(self.sim)
        self._horizon = 0.0     # the input horizon of the newest tick
        self.level = 0.0
        self._fallback_logged = False
        self._set_activation(float(self.settings['activation']))
        self.pacer.rebase(0)

    def reset(self, run):
        """Start ``run`` from the newest stamp published (~/reset); return the reply text."""
        self.start(run, self.out.stamp_ns(self.out.k))
        return f'reset to t = 0 at stamp {self.out.epoch_ns * 1e-9:.6f} s'

    def pause(self, paused):
        """Stop (True) or resume (False) the simulation clock; return the reply text."""
        if not paused:
            self.pacer.rebase(self.out.k)
        self.paused = bool(paused)
        return f'{"paused" if self.paused else "running"} at t = {self.out.t_now:.6f} s'

    def apply_setting(self, name, value):
        """Apply a new value of the node parameter ``name`` (one of SETTINGS)."""
        self.settings[name] = value
        if name == 'real_time_factor':
            self.pacer.set_factor(value, self.out.k)
        elif name == 'activation':
            self._set_activation(float(value))
        elif name in ('input_timeout', 'stamp_tolerance'):
            setattr(self.inputs, name, value)

    def _set_activation(self, level):
        if level != self.level:
            self.out.rewind()
            self.sim.add_load(loads.ActivationStep(level - self.level, self.sim.t))
            self.level = level

    # -- inputs ------------------------------------------------------------------------------

    def add_wrench(self, force, torque, frame_id, sec, nanosec):
        """Add a ~/wrench sample (force, torque: x, y, z); raise Rejected, counted, if bad."""
        try:
            value = wrench_values(force, torque, self.settings['max_force'],
                                  self.settings['max_moment'])
            frame, point = parse_frame(frame_id)
            self._add(('wrench', frame, point), sec, nanosec, value,
                      lambda t, v: loads.SampledWrench(t, v, point, frame))
        except Rejected as error:
            self.rejected[error.kind] += 1
            raise

    def add_effort(self, names, effort, position, velocity, sec, nanosec):
        """Add a ~/effort sample (JointState fields); raise Rejected, counted, if bad."""
        try:
            value = effort_values(names, effort, position, velocity, self.settings['max_effort'])
            self._add(('effort',), sec, nanosec, value, loads.SampledEffort)
        except Rejected as error:
            self.rejected[error.kind] += 1
            raise

    def _add(self, key, sec, nanosec, value, make):
        ns = stamp_ns(sec, nanosec)
        self.out.rewind()   # the rules see the current time, not the look-ahead
        self.inputs.add(key, (ns - self.out.epoch_ns) * 1e-9 if ns else None, value, make)

    def _on_timeout(self, key):
        self.log.warning(f'input {"/".join(str(k) for k in key if k)} closed: no sample for '
                         f'{self.inputs.input_timeout:g} s while open')

    # -- output ------------------------------------------------------------------------------

    def tick(self):
        """Return the messages of the instants due now (OutputBuffer.take), often none."""
        out = self.out
        if self.paused or out.failed:
            return []
        horizon = self._horizon = self.inputs.horizon()
        plan = self.pacer.plan(out.k, out.t_now, horizon)
        if plan is None:
            return []
        frames = out.take(*plan, horizon)
        self.published += len(frames)
        sim = self.sim
        if sim.fallbacks and not self._fallback_logged:
            self._fallback_logged = True
            cause = ('non-finite Taylor coefficients' if sim.non_finite_fallbacks else
                     f'a step estimate below solver.min_step={self.run.solver.min_step:g} s')
            self.log.warning(f'DTM fell back to RK4 before t = {sim.t:.6f} s: {cause} (counted '
                             'in diagnostics; logged once)')
        if out.failed:
            self.log.error(f'integration stopped: {out.failed}; call ~/reset')
        return frames

    def prefetch(self):
        """Compute the next instants ahead, if none are left (after the tick's messages)."""
        if not (self.paused or self.out.failed):
            self.out.prefetch(self._horizon)

    def status(self):
        """
        Return the diagnostics: (level, message, values, stamp ns).

        level is 'OK', 'WARN' or 'ERROR'; values the key/value pairs of the node docstring,
        as text; the publish rate and the fallbacks are counted since the previous call.
        """
        wall = self.clock()
        mark_wall, mark_published, mark_fallbacks = self._mark
        rate = (self.published - mark_published) / max(wall - mark_wall, 1e-9)
        sim, out, rejected = self.sim, self.out, sum(self.rejected.values())
        self._mark = (wall, self.published, sim.fallbacks)
        if out.failed:
            level, message = 'ERROR', out.failed
        elif sim.fallbacks - mark_fallbacks or rejected:
            level, message = 'WARN', 'RK4 fallbacks or rejected inputs (see values)'
        else:
            level, message = 'OK', 'paused' if self.paused else 'ok'
        stamp = out.stamp_ns(out.k)
        values = {
            'sim_time': f'{out.t_now:.6f}', 'stamp': f'{stamp * 1e-9:.6f}',
            'paused': str(self.paused).lower(), 'publish_rate_hz': f'{rate:.1f}',
            'real_time_factor': f'{self.settings["real_time_factor"]:g}',
            'instants_published': str(self.published), 'dtm_steps': str(sim.steps),
            'rk4_fallbacks': str(sim.fallbacks),
            'rk4_fallbacks_non_finite': str(sim.non_finite_fallbacks),
            'holds': str(self.pacer.holds), 'input_timeouts': str(self.inputs.timeouts),
            'lag_resets': str(self.pacer.lag_resets), 'rejected': str(rejected),
            'rom_overshoot_neck': f'{out.rom_overshoot[0]:.6f}',
            'rom_overshoot_head': f'{out.rom_overshoot[1]:.6f}',
        }
        values.update({f'rejected_{kind}': str(n) for kind, n in self.rejected.items()})
        return level, message, values, stamp
