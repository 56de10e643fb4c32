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

"""The simulator node's rules end to end (headneck_ros.simulator_core), fake clock, no DDS."""

from dataclasses import replace

from fakes import FakeClock
from headneck_ros.input_streams import Rejected
from headneck_ros.loads import ActivationStep, SampledEffort, SampledWrench
from headneck_ros.nodes.simulator import NODE_PARAMETERS
from headneck_ros.pacing import FAST_BATCH, PACED_BATCH
from headneck_ros.params import RunParams
from headneck_ros.simulator_core import REJECT_KINDS, SETTINGS, SimulatorCore
from headneck_ros.solvers import solve
import numpy as np
import pytest

MS = 1_000_000
NS = 1_000_000_000
RATE = 1000.0


class Log:
    """Collects what the core logs."""

    def __init__(self):
        self.lines = []

    def info(self, text):
        self.lines.append(('info', text))

    def warning(self, text):
        self.lines.append(('warning', text))

    def error(self, text):
        self.lines.append(('error', text))


def encode(stamps, x, effort, twist, accel, neck):
    """Return the stamp and the numbers of each instant (instead of CDR), neck loads left out."""
    return list(stamps), [tuple(r) for r in np.column_stack([x, effort, twist, accel])]


def core(run=None, **settings):
    values = {name: NODE_PARAMETERS[name][0] for name in SETTINGS}
    values.update(settings)
    clock, log = FakeClock(10.0), Log()
    return SimulatorCore(run or RunParams(), RATE, encode, values, clock, log), clock, log


def run_for(c, clock, seconds, step=0.001):
    """Tick every ``step`` wall s for ``seconds``; return stamps (n,) and rows (n, 15)."""
    stamps, rows = [], []
    for _ in range(int(round(seconds / step))):
        clock.now += step
        for stamp, row in c.tick():
            stamps.append(stamp)
            rows.append(row)
        c.prefetch()    # what the node does after publishing
    return np.array(stamps, dtype=np.int64), np.array(rows).reshape(-1, 15)


def reference(loads, stamps, run=None):
    t = np.concatenate([[0.0], stamps * 1e-9])
    return solve(run or RunParams(), loads, times=t).x[1:]


def test_real_time_instants_are_due_by_the_wall_clock_and_exact():
    c, clock, _ = core()
    stamps, rows = run_for(c, clock, 0.1)
    assert np.array_equal(stamps, np.arange(1, stamps.size + 1) * MS) and stamps.size >= 99
    assert c.published == stamps.size
    # At rest: the unloaded solution (the range-of-motion stops' torque at upright, 4e-4 N m,
    # moves it toward a rest 2e-4 rad away, slowly).
    assert np.max(np.abs(rows[:, :6] - reference([], stamps))) <= 1e-12
    assert np.max(np.abs(rows[:, :3])) < 1e-4
    level, message, values, stamp = c.status()
    assert (level, message, stamp) == ('OK', 'ok', stamps[-1])
    assert set(values) >= {'sim_time', 'holds', 'input_timeouts', 'lag_resets', 'dtm_steps'}
    assert (values['rom_overshoot_neck'], values['rom_overshoot_head']) == ('0.000000',) * 2
    assert {f'rejected_{kind}' for kind in REJECT_KINDS} <= set(values)


def test_factor_zero_publishes_a_fast_batch_per_tick():
    c, clock, _ = core(real_time_factor=0.0)
    assert len(c.tick()) == FAST_BATCH and len(c.tick()) == FAST_BATCH


def test_a_stall_resets_the_pacing_instead_of_racing():
    c, clock, _ = core()
    run_for(c, clock, 0.01)
    clock.now += 1.0
    assert len(c.tick()) == PACED_BATCH and c.pacer.lag_resets == 1


def test_slow_samples_hold_the_integrator_and_give_the_exact_pulse():
    """Samples 80 ms apart in wall time, 5 ms apart in stamps: as if sent at once."""
    c, clock, _ = core()
    run_for(c, clock, 0.02)
    start = c.out.stamp_ns(c.out.k) + 30 * MS
    samples = [(0, 0.0), (5 * MS, 300.0), (10 * MS, 0.0)]
    stamps, rows = [], []
    for offset, fx in samples:
        c.add_wrench((fx, 0.0, 0.0), (0.0, 0.0, 0.0), 'head@0.1,0.02', *divmod(start + offset, NS))
        s, r = run_for(c, clock, 0.08)
        stamps.append(s)
        rows.append(r)
    s, r = run_for(c, clock, 0.1)
    stamps, rows = np.concatenate(stamps + [s]), np.concatenate(rows + [r])
    assert c.pacer.holds > 0 and np.all(np.diff(stamps) == MS)
    load = SampledWrench([(start + o) * 1e-9 for o, _ in samples],
                         [(fx, 0.0, 0.0) for _, fx in samples], point=(0.1, 0.02), frame='head')
    assert np.max(np.abs(rows[:, :6] - reference([load], stamps))) <= 1e-9
    assert np.max(np.abs(rows[:, 0])) > 1e-4


def test_an_open_stream_closes_after_input_timeout_of_wall_time():
    c, clock, log = core(input_timeout=0.5)
    run_for(c, clock, 0.01)
    c.add_effort(['neck_flexion'], [1.0], [], [], 0, 20 * MS)
    stamps, _ = run_for(c, clock, 0.4)
    assert stamps[-1] == 20 * MS and c.inputs.timeouts == 0   # held at the sample
    stamps, _ = run_for(c, clock, 0.2)
    assert stamps[-1] > 20 * MS and c.inputs.timeouts == 1
    assert ('warning', 'input effort closed: no sample for 0.5 s while open') in log.lines
    assert c.status()[2]['input_timeouts'] == '1'


def test_stamp_zero_and_activation_act_from_the_current_time_not_the_lookahead():
    run = RunParams(initial=replace(RunParams().initial, position=(0.1, 0.0, 0.0)))
    c, clock, _ = core(run=run)
    s1, r1 = run_for(c, clock, 0.03)
    assert c.sim.t > c.out.t_now       # integrated ahead
    now = c.out.t_now
    c.add_effort(['head_flexion'], [2.0], [], [], 0, 0)
    c.apply_setting('activation', 0.5)
    s2, r2 = run_for(c, clock, 0.05)
    stamps, rows = np.concatenate([s1, s2]), np.concatenate([r1, r2])
    loads = [SampledEffort((now, now + 4.0), ((0.0, 2.0, 0.0),) * 2), ActivationStep(0.5, now)]
    assert np.max(np.abs(rows[:, :6] - reference(loads, stamps, run))) <= 1e-9


def test_bad_inputs_are_counted_by_kind_and_change_nothing():
    c, clock, _ = core()
    run_for(c, clock, 0.01)
    bad = [lambda: c.add_wrench((float('nan'), 0, 0), (0, 0, 0), '', 0, 0),
           lambda: c.add_wrench((1.0, 0, 0), (0, 0, 0), 'base_link', 0, 0),
           lambda: c.add_wrench((1.0, 0, 0), (0, 0, 0), '', 0, 1),
           lambda: c.add_wrench((1.0, 0, 0), (0, 0, 0), '', 0, NS),
           lambda: c.add_effort(['elbow'], [1.0], [], [], 0, 0),
           lambda: c.add_effort(['neck_flexion'], [2e4], [], [], 0, 0)]
    for call in bad:
        with pytest.raises(Rejected):
            call()
    assert c.rejected == {'non_finite': 1, 'limit': 1, 'joint_name': 1, 'length': 0,
                          'frame': 1, 'stamp': 2}
    assert c.inputs.streams == {} and c.inputs.now_holds == {}
    stamps, rows = run_for(c, clock, 0.05)
    assert np.max(np.abs(rows[:, :6] - reference([], stamps))) <= 1e-12
    assert c.status()[:2] == ('WARN', 'RK4 fallbacks or rejected inputs (see values)')


def test_pause_stops_the_clock_and_reset_restarts_from_the_newest_stamp():
    c, clock, _ = core()
    stamps, _ = run_for(c, clock, 0.02)
    assert c.pause(True) == f'paused at t = {stamps[-1] * 1e-9:.6f} s'
    assert run_for(c, clock, 0.5)[0].size == 0 and c.status()[1] == 'paused'
    c.pause(False)
    after, _ = run_for(c, clock, 0.005)
    assert after[0] == stamps[-1] + MS and after.size in (4, 5)
    assert c.reset(RunParams()) == f'reset to t = 0 at stamp {after[-1] * 1e-9:.6f} s'
    assert c.out.t_now == 0.0 and c.out.epoch_ns == after[-1]
    again, _ = run_for(c, clock, 0.003)
    assert again[0] == after[-1] + MS and np.all(np.diff(again) == MS)
