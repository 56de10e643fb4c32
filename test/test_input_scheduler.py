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

"""The simulator's input timing rules 1-4 (headneck_ros.input_scheduler), with a fake clock."""

import math

from fakes import FakeClock
from headneck_ros.input_scheduler import InputScheduler
from headneck_ros.input_streams import Rejected
from headneck_ros.loads import SampledEffort, SampledWrench
from headneck_ros.params import ModelParams, RunParams
from headneck_ros.simulation import Simulation
from headneck_ros.solvers import solve
import numpy as np
import pytest

FX = (100.0, 0.0, 0.0)
ZERO = (0.0, 0.0, 0.0)


class FakeSim:
    """The two members of Simulation the scheduler uses: the current time and add_load."""

    def __init__(self, t=0.0):
        self.t = t
        self.loads = []

    def add_load(self, load):
        self.loads.append(load)


def scheduler(t=0.0, timeout=4.0, tolerance=1e-4):
    closed = []
    inputs = InputScheduler(FakeSim(t), FakeClock(100.0), timeout, tolerance, closed.append)
    return inputs, inputs.sim, inputs.clock, closed


def wrench(t, v):
    return SampledWrench(t, v)


def test_samples_of_an_open_stream_hold_the_integrator_at_the_newest():
    inputs, sim, _, _ = scheduler(t=1.0)
    assert inputs.horizon() == math.inf
    inputs.add('w', 1.05, ZERO, wrench)
    assert inputs.horizon() == 1.05 and sim.loads == []   # one sample: no segment yet
    inputs.add('w', 1.06, FX, wrench)
    assert inputs.horizon() == 1.06
    assert sim.loads == [SampledWrench((1.05, 1.06), (ZERO, FX))]
    # The smaller horizon of two open streams holds.
    inputs.add('e', 1.055, FX, SampledEffort)
    assert inputs.horizon() == 1.055


def test_a_zero_after_a_nonzero_sample_closes_the_stream():
    inputs, sim, _, _ = scheduler(t=1.0)
    for t, v in ((1.01, ZERO), (1.02, FX), (1.03, ZERO)):
        inputs.add('w', t, v, wrench)
    assert inputs.horizon() == math.inf
    assert sim.loads == [SampledWrench((1.01, 1.02, 1.03), (ZERO, FX, ZERO))]
    # A new pulse on the same stream opens it again.
    inputs.add('w', 1.04, FX, wrench)
    assert inputs.horizon() == 1.04


def test_a_stream_of_zeros_only_stays_open_and_adds_no_load():
    inputs, sim, _, _ = scheduler()
    inputs.add('w', 0.01, ZERO, wrench)
    inputs.add('w', 0.02, ZERO, wrench)
    assert inputs.horizon() == 0.02 and sim.loads == []


@pytest.mark.parametrize('stamp, accepted', [(1.0 - 5e-5, True), (1.0 - 2e-4, False)])
def test_a_stamp_in_the_past_within_tolerance_starts_a_stream(stamp, accepted):
    inputs, sim, _, _ = scheduler(t=1.0)
    if not accepted:
        with pytest.raises(Rejected, match='in the past') as info:
            inputs.add('w', stamp, FX, wrench)
        assert info.value.kind == 'stamp' and inputs.streams == {}
        return
    inputs.add('w', stamp, FX, wrench)
    inputs.add('w', 1.01, ZERO, wrench)
    inputs.horizon()
    assert sim.loads == [SampledWrench((stamp, 1.01), (FX, ZERO))]


def test_a_stamp_within_tolerance_acts_only_after_the_current_time():
    """The part of the segment before the current time is behind the integrator."""
    # Linear joints: at rest is then an exact equilibrium (the range-of-motion stops leave
    # 4e-4 N m at upright), so the solve from 0.01 s below starts where the simulation is.
    run = RunParams(model=ModelParams(rom_moment=(0.0, 0.0)))
    sim = Simulation(run)
    sim.advance(0.01)
    inputs = InputScheduler(sim, FakeClock(100.0), 4.0, 1e-4)
    inputs.add('w', 0.01 - 1e-4, FX, wrench)
    inputs.add('w', 0.02, ZERO, wrench)
    inputs.horizon()
    t = np.arange(11, 41) / 1000.0
    x = sim.advance(0.04, t).x
    load = SampledWrench((0.01 - 1e-4, 0.02), (FX, ZERO))
    # The core solver from 0.01 s (at rest until then) sees only the part after it too.
    after = solve(run, [load], times=np.concatenate([[0.01], t])).x[1:]
    assert np.max(np.abs(x - after)) <= 1e-9
    whole = solve(run, [load], times=np.concatenate([[0.0], t])).x[1:]
    assert np.max(np.abs(x - whole)) > 1e-3 * np.max(np.abs(whole))


def test_a_sample_not_after_the_previous_one_is_rejected():
    inputs, _, _, _ = scheduler()
    inputs.add('w', 0.02, FX, wrench)
    for t in (0.02, 0.015):
        with pytest.raises(Rejected, match='not after the previous sample') as info:
            inputs.add('w', t, FX, wrench)
        assert info.value.kind == 'stamp'
    inputs.add('other', 0.015, FX, wrench)   # another stream has its own order


def test_a_sample_after_the_integrator_passed_the_stream_starts_a_new_signal():
    inputs, sim, _, _ = scheduler()
    inputs.add('w', 0.01, FX, wrench)
    inputs.add('w', 0.02, ZERO, wrench)          # closed: does not hold the integrator
    inputs.horizon()
    sim.t = 0.05
    inputs.add('w', 0.06, FX, wrench)
    inputs.add('w', 0.07, ZERO, wrench)
    inputs.horizon()
    # Two signals, not a ramp from 0.02 to 0.06.
    assert sim.loads == [SampledWrench((0.01, 0.02), (FX, ZERO)),
                         SampledWrench((0.06, 0.07), (FX, ZERO))]


def test_input_timeout_closes_an_open_stream_on_the_wall_clock():
    inputs, sim, clock, closed = scheduler(timeout=4.0)
    inputs.add(('wrench', 'world', None), 0.01, FX, wrench)
    clock.now += 3.9
    assert inputs.horizon() == 0.01 and inputs.timeouts == 0
    inputs.add(('wrench', 'world', None), 0.02, FX, wrench)   # a sample restarts the wait
    clock.now += 3.9
    assert inputs.horizon() == 0.02
    clock.now += 0.2
    assert inputs.horizon() == math.inf
    assert inputs.timeouts == 1 and closed == [('wrench', 'world', None)]
    assert inputs.streams == {}
    # The signal ends at its newest sample.
    assert sim.loads == [SampledWrench((0.01, 0.02), (FX, FX))]


def test_stamp_zero_holds_from_now_and_is_replaced_then_ended():
    inputs, sim, _, _ = scheduler(t=1.0, timeout=4.0)
    inputs.add('e', None, (2.0, 0.0, 0.0), SampledEffort)
    assert sim.loads == [SampledEffort((1.0, 5.0), ((2.0, 0.0, 0.0),) * 2)]
    assert inputs.horizon() == math.inf     # a hold never holds the integrator
    sim.t = 2.0
    inputs.add('e', None, (3.0, 0.0, 0.0), SampledEffort)
    # The old value is taken back from now to its end, the new one holds from now.
    assert sim.loads[1:] == [SampledEffort((2.0, 5.0), ((-2.0, -0.0, -0.0),) * 2),
                             SampledEffort((2.0, 6.0), ((3.0, 0.0, 0.0),) * 2)]
    sim.t = 3.0
    inputs.add('e', None, ZERO, SampledEffort)
    assert sim.loads[3:] == [SampledEffort((3.0, 6.0), ((-3.0, -0.0, -0.0),) * 2)]
    assert inputs.now_holds == {}


def test_a_stamp_zero_hold_that_has_ended_is_not_taken_back():
    inputs, sim, _, _ = scheduler(t=1.0, timeout=0.5)
    inputs.add('e', None, FX, SampledEffort)
    sim.t = 2.0                             # past its end, 1.5 s
    inputs.add('e', None, FX, SampledEffort)
    assert sim.loads == [SampledEffort((1.0, 1.5), (FX, FX)),
                         SampledEffort((2.0, 2.5), (FX, FX))]


def test_stamp_zero_values_net_to_the_newest_in_a_run():
    """Summed, the hold loads give the newest value from each change on."""
    sim = Simulation(RunParams())
    inputs = InputScheduler(sim, FakeClock(100.0), 4.0, 1e-4)
    inputs.add('e', None, (2.0, 0.0, 0.0), SampledEffort)
    sim.advance(0.01)
    inputs.add('e', None, (-1.0, 0.0, 0.0), SampledEffort)
    sim.advance(0.02)
    inputs.add('e', None, ZERO, SampledEffort)
    compiled = sim.compiled()
    from headneck_ros.loads import piece_values
    for t, expected in ((0.005, 2.0), (0.015, -1.0), (0.03, 0.0)):
        total = sum(piece_values(row[1:], [t])[0] for row in compiled.pieces if row[0] == 0)
        assert total == pytest.approx(expected, abs=1e-12)


def test_reset_drops_streams_and_holds_and_keeps_the_counters():
    inputs, sim, clock, _ = scheduler()
    inputs.add('w', 0.01, FX, wrench)
    clock.now += 10.0
    inputs.horizon()
    inputs.add('w', 0.02, FX, wrench)
    inputs.add('e', None, FX, SampledEffort)
    inputs.reset(FakeSim())
    assert inputs.streams == {} and inputs.now_holds == {} and inputs.timeouts == 1
    assert inputs.horizon() == math.inf
