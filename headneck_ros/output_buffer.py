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
The simulator's output instants, integrated a batch ahead of publishing and rewound on input.

ROS-free. Integrating and encoding one instant per 1 ms tick costs far more than the arithmetic
(a Simulation.advance, the outputs and the encoding each start cold after the executor has
slept), so :class:`OutputBuffer` integrates ``lookahead`` instants past the ones due in one
advance, encodes them at once (templates.StreamEncoder) and hands them out as they fall due;
:meth:`OutputBuffer.prefetch`, called after a tick's messages are out, computes the next batch
once none is left, so that a tick seldom waits for one.

The input timing rules (headneck_ros.input_scheduler) see the *current time* ``t_now``: the time
the integrator would be at had it stopped where the last tick asked (the newest instant taken,
or the input horizon when held), exactly as without the look-ahead. Before anything changes the
loads at the current time -- an input sample, a stamp-zero hold, an activation change --
:meth:`OutputBuffer.rewind` drops the instants computed ahead and re-integrates from the last
checkpoint (a state at or before ``t_now``) to ``t_now``, so that the change acts where it would
have acted. Loads are only pruned at the start of an advance, which is never after the
checkpoint, so a rewind finds every load it needs.

A failure found ahead (a non-finite state or output) stops the run only once the instants
taken reach it; the instants before it are handed out as usual. solver.max_steps bounds one
advance, so a step limit hit only because of the look-ahead is not a failure: the advance is
dropped and only the instants due are integrated, as without it.
"""

import math

from headneck_ros.solvers import Outcome
from headneck_ros.transforms import P_ROM_MAX, P_ROM_MIN
import numpy as np

LOOKAHEAD = 0.1             # s of simulation time integrated past the instants due
MAX_LOOKAHEAD = 100         # instants
# After a rewind the look-ahead restarts at RAMP instants and grows RAMP-fold per advance: inputs
# arriving every tick then cost little more than without it, a batch every 50 ms little more
# than one look-ahead.
RAMP = 4


def lookahead_for(rate):
    """Return the instants integrated ahead at ``rate`` Hz: LOOKAHEAD s, at most MAX_LOOKAHEAD."""
    return max(0, min(MAX_LOOKAHEAD, int(LOOKAHEAD * rate)))


class OutputBuffer:
    """
    Output instants t_k = k / rate of a Simulation, computed ahead (module docstring).

    Parameters
    ----------
    sim : headneck_ros.simulation.Simulation
        The simulation, at t = 0.
    rate : float
        Output instants per simulated second, Hz.
    epoch_ns : int
        Stamp of t = 0 on the simulation clock: instant k is stamped epoch_ns + k / rate.
    encode : callable
        (stamps (n,), x (n, 6), effort (n, 3), twist (n, 3), accel (n, 3), neck (n, 3)) ->
        sequence of per-instant lists (templates.StreamEncoder.encode).
    lookahead : int
        Instants integrated past the last one due.

    """

    def __init__(self, sim, rate, epoch_ns, encode, lookahead):
        self.sim = sim
        self.rate = float(rate)
        self.epoch_ns = epoch_ns
        self.encode = encode
        self.lookahead = lookahead
        self._ahead = lookahead     # instants of the next look-ahead (RAMP)
        self.k = 0                  # newest instant taken
        self.t_now = sim.t
        self.failed = None          # why the run stopped, once the instants taken reach it
        self.last_q = sim.x[:3].copy()   # q of the newest instant taken
        # The most the neck and head went beyond their range of motion at the instants taken, rad
        # (model.rom_overshoot).
        self.rom_overshoot = np.zeros(2)
        p = sim.parameters
        self._rom = (p[P_ROM_MIN:P_ROM_MIN + 2], p[P_ROM_MAX:P_ROM_MAX + 2])
        self._checkpoint = (sim.t, sim.x.copy())
        self._drop()

    def _drop(self):
        """Forget the instants computed ahead (and a failure found among them)."""
        self._first = self.k + 1    # instant of self._frames[0]
        self._frames = ()
        self._q = np.empty((0, 3))
        self._beyond = None         # (n, 2) rad beyond the range of the instants computed, or None
        self._failure = None        # (newest good instant, reason) found ahead

    @property
    def k_end(self):
        """Return the newest instant computed."""
        return self._first - 1 + (len(self._frames[0]) if self._frames else 0)

    def stamp_ns(self, k):
        """Return the simulation-clock stamp (ns) of output instant k."""
        return self.epoch_ns + round(k * 1e9 / self.rate)

    def take(self, t_target, last, horizon=math.inf):
        """
        Move the current time to ``t_target``; return the messages of the instants up to ``last``.

        Parameters
        ----------
        t_target : float
            The time this tick integrates to (pacing.Pacer.plan), s.
        last : int
            Newest instant due (``last / rate <= t_target``).
        horizon : float
            The input horizon: the look-ahead never passes it, s.

        Returns
        -------
        list
            Per instant k + 1 .. the new ``k``, the encoded messages (``encode``'s lists
            zipped). Fewer than asked once the run fails (``failed`` is then set).

        """
        if self.failed:
            return []
        if last > self.k_end and self._failure is None:
            t_end = min(horizon, max(t_target, (last + self._ahead) / self.rate))
            if not self._advance(t_end, t_end > t_target):
                # solver.max_steps bounds one advance: integrate only what is due, as
                # without the look-ahead.
                self._advance(t_target, False)
        good = self.k_end if self._failure is None else self._failure[0]
        upto = min(last, good)
        a, b = self.k + 1 - self._first, upto + 1 - self._first
        frames = list(zip(*(stream[a:b] for stream in self._frames))) if b > a else []
        if b > a:
            self.last_q = self._q[b - 1]
            self.k = upto
            if self._beyond is not None:
                self.rom_overshoot = np.maximum(self.rom_overshoot,
                                                self._beyond[a:b].max(axis=0))
        self.t_now = t_target
        if upto < last and self._failure is not None:
            self.failed = self._failure[1]
        return frames

    def prefetch(self, horizon=math.inf):
        """
        Integrate the next look-ahead if none is left: call it after publishing a tick.

        Then the next ticks find their instants computed, and the batch work is off the path
        between the wall clock and the messages.
        """
        if (self.failed or self._failure is not None or self.k_end > self.k
                or self.sim.t > self.t_now):
            return
        t_end = min(horizon, (self.k + self._ahead) / self.rate)
        if t_end > self.sim.t:
            self._advance(t_end, True)

    def _advance(self, t_end, ahead):
        """
        Integrate from the end of the computed instants to ``t_end``; encode what it yields.

        Returns False, changing nothing, when solver.max_steps stopped an advance ``ahead``
        of the instants due (the limit bounds one advance: a shorter one may pass).
        """
        sim = self.sim
        before = self._frames, self._q, self._beyond, self._first, self._checkpoint
        self._checkpoint = (sim.t, sim.x.copy())
        self._ahead = min(self.lookahead, max(RAMP, RAMP * self._ahead))
        k0 = self.k_end
        ks = np.arange(k0 + 1, int(math.floor(t_end * self.rate + 1e-9)) + 1)
        result = sim.advance(t_end, ks / self.rate)
        n = result.t.size
        kin = result.kinematics
        rows = np.column_stack([result.x, result.effort, kin['head_vx'], kin['head_vz'],
                                kin['head_omega'], kin['head_ax'], kin['head_az'],
                                kin['head_alpha'], result.neck_load])
        reason, outcome = None, result.outcome
        if outcome is not Outcome.SUCCESS:
            # The state stays where the advance started; the instants before are good.
            reason = f'{outcome.name} at t = {max(sim.t, (k0 + n) / self.rate):.6f} s'
        good = np.isfinite(rows).all(axis=1)
        if not good.all():
            # Never publish a non-finite value: the run stops before the first one.
            n = int(np.argmin(good))
            reason = reason or f'non-finite output at t = {ks[n] / self.rate:.6f} s'
        if outcome is Outcome.STEP_LIMIT and ahead:
            self._frames, self._q, self._beyond, self._first, self._checkpoint = before
            self._ahead = 0
            return False
        if reason is not None:
            self._failure = (k0 + n, reason)
        stamps = self.epoch_ns + np.rint(ks[:n] * 1e9 / self.rate).astype(np.int64)
        new = self.encode(stamps, rows[:n, 0:6], rows[:n, 6:9], rows[:n, 9:12],
                          rows[:n, 12:15], rows[:n, 15:18])
        keep = self.k + 1 - self._first
        low, high = self._rom
        beyond = np.maximum(np.maximum(rows[:n, :2] - high, low - rows[:n, :2]), 0.0)
        if not beyond.any():
            beyond = None
        if self._frames:
            self._frames = tuple(old[keep:] + list(add) for old, add in zip(self._frames, new))
            self._q = np.concatenate([self._q[keep:], rows[:n, :3]])
            if beyond is not None or self._beyond is not None:
                old = np.zeros((len(self._q) - n, 2)) if self._beyond is None \
                    else self._beyond[keep:]
                beyond = np.concatenate([old, np.zeros((n, 2)) if beyond is None else beyond])
        else:
            self._frames = tuple(list(add) for add in new)
            self._q = rows[:n, :3].copy()
        self._beyond = beyond
        self._first = self.k + 1
        return True

    def rewind(self):
        """
        Bring the integrator to the current time ``t_now``, dropping the instants computed ahead.

        Call it before changing the loads at the current time (module docstring).
        """
        sim = self.sim
        if self.failed:
            return
        if sim.t > self.t_now:
            sim.t, sim.x = self._checkpoint[0], self._checkpoint[1].copy()
            self._ahead = min(self.lookahead, RAMP)
        self._drop()
        if sim.t < self.t_now:
            result = sim.advance(self.t_now)
            if result.outcome is not Outcome.SUCCESS:
                self.failed = f'{result.outcome.name} at t = {sim.t:.6f} s'
        self._checkpoint = (sim.t, sim.x.copy())
