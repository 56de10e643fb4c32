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

"""The simulator's output look-ahead (headneck_ros.output_buffer), without ROS."""

from dataclasses import replace

from headneck_ros.loads import ActivationStep, Impact, SampledWrench
from headneck_ros.output_buffer import lookahead_for, MAX_LOOKAHEAD, OutputBuffer, RAMP
from headneck_ros.params import RunParams
from headneck_ros.simulation import Simulation
from headneck_ros.solvers import solve
import numpy as np
import pytest

RATE = 1000.0
IMPACT = Impact(force=(400.0, 0.0), start=0.02, duration=0.01)


def rows(stamps, x, effort, twist, accel, neck):
    """Encode an instant as its stamp and numbers (what the tests compare)."""
    return (list(stamps), [tuple(r) for r in np.column_stack([x, effort, twist, accel, neck])])


def reference(run, loads, last):
    """Return the core solver's states at instants 1..last (solve starts at its first time)."""
    return solve(run, loads, times=np.arange(0, last + 1) / RATE).x[1:]


def buffer(run=None, loads=(), lookahead=MAX_LOOKAHEAD, epoch_ns=0):
    sim = Simulation(run or RunParams(), loads)
    return OutputBuffer(sim, RATE, epoch_ns, rows, lookahead)


def stream(out, last, rewind_every=None, on_rewind=None, prefetch=False):
    """Take instants 1..last one per tick; return stamps (n,) and rows (n, 18)."""
    stamps, values = [], []
    for k in range(out.k + 1, last + 1):
        for stamp, row in out.take(k / RATE, k):
            stamps.append(stamp)
            values.append(row)
        if prefetch:
            out.prefetch()
        if rewind_every and k % rewind_every == 0:
            out.rewind()
            if on_rewind:
                on_rewind(out)
    return np.array(stamps), np.array(values)


def test_lookahead_for_rates():
    assert lookahead_for(1000.0) == MAX_LOOKAHEAD
    assert lookahead_for(100.0) == 10
    assert lookahead_for(5.0) == 0


@pytest.mark.parametrize('lookahead, rewind_every, prefetch', [
    (0, None, False), (50, None, False), (50, 7, False), (3, 1, False), (100, None, True),
    (100, 13, True)])
def test_stream_equals_the_core_solver_with_exact_stamps(lookahead, rewind_every, prefetch):
    out = buffer(loads=[IMPACT], lookahead=lookahead, epoch_ns=5_000_000_000)
    stamps, values = stream(out, 200, rewind_every, prefetch=prefetch)
    assert np.array_equal(stamps, 5_000_000_000 + np.arange(1, 201) * 1_000_000)
    assert np.max(np.abs(values[:, :6] - reference(RunParams(), [IMPACT], 200))) <= 1e-9
    assert np.max(np.abs(values[:, :3])) > 1e-3
    neck = solve(RunParams(), [IMPACT], times=np.arange(0, 201) / RATE).neck_load[1:]
    assert np.max(np.abs(values[:, 15:18] - neck)) <= 1e-9 * np.max(np.abs(neck))
    assert out.k == 200 and out.t_now == 0.2 and not out.failed
    assert np.array_equal(out.last_q, values[-1, :3])


def test_lookahead_integrates_ahead_and_rewind_returns_to_now():
    out = buffer()
    assert len(out.take(0.001, 1)) == 1
    assert out.sim.t == pytest.approx((1 + MAX_LOOKAHEAD) / RATE)
    assert out.k_end == 1 + MAX_LOOKAHEAD
    assert len(out.take(0.002, 2)) == 1 and out.sim.t > out.t_now
    out.rewind()
    assert out.sim.t == out.t_now == 0.002 and out.k_end == out.k == 2
    out.rewind()    # nothing ahead: nothing to do
    assert out.sim.t == 0.002
    # After a rewind the look-ahead starts small and grows.
    ends = []
    for k in range(3, 40):
        out.take(k / RATE, k)
        ends.append(out.k_end)
    assert sorted(set(ends)) == [3 + RAMP, 8 + RAMP ** 2, 25 + RAMP ** 3]


def test_a_load_added_after_a_rewind_acts_as_without_lookahead():
    """An activation step from the current time, as the node adds one: the same run."""
    def add(out):
        if out.k == 30:
            out.sim.add_load(ActivationStep(0.5, out.sim.t))

    results = []
    for lookahead in (0, MAX_LOOKAHEAD):
        out = buffer(run=RunParams(initial=replace(RunParams().initial,
                                                   position=(0.1, 0.0, 0.0))),
                     lookahead=lookahead)
        results.append(stream(out, 150, rewind_every=1, on_rewind=add)[1])
    assert np.max(np.abs(results[0] - results[1])) <= 1e-12
    run = RunParams(initial=replace(RunParams().initial, position=(0.1, 0.0, 0.0)))
    expected = reference(run, [ActivationStep(0.5, 0.03)], 150)
    assert np.max(np.abs(results[1][:, :6] - expected)) <= 1e-9


def test_prefetch_computes_the_next_instants_after_a_tick_once_none_are_left():
    out = buffer()
    out.take(0.001, 1)
    steps = out.sim.steps
    out.prefetch()      # instants 2..101 are there already
    assert out.sim.steps == steps and out.k_end == 1 + MAX_LOOKAHEAD
    for k in range(2, 2 + MAX_LOOKAHEAD):
        out.take(k / RATE, k)
        out.prefetch()
    assert out.k_end > out.k == 1 + MAX_LOOKAHEAD
    steps = out.sim.steps
    for k in range(2 + MAX_LOOKAHEAD, 20 + MAX_LOOKAHEAD):
        assert len(out.take(k / RATE, k)) == 1
    assert out.sim.steps == steps    # taken from what the prefetch computed
    out.rewind()
    out.prefetch(horizon=out.t_now)  # nothing may pass the horizon
    assert out.k_end == out.k and out.sim.t == out.t_now


def test_lookahead_stops_at_the_horizon_and_resumes():
    out = buffer()
    out.take(0.001, 1, horizon=0.0105)
    assert out.sim.t == 0.0105 and out.k_end == 10
    frames = []
    for k in range(2, 11):
        frames += out.take(k / RATE, k, horizon=0.0105)
    assert len(frames) == 9 and out.sim.t == 0.0105
    # Held between two instants: the current time is the horizon, no instant is due.
    assert out.take(0.0105, 10, horizon=0.0105) == [] and out.t_now == 0.0105
    assert len(out.take(0.011, 11)) == 1 and out.sim.t > 0.011


@pytest.mark.parametrize('prefetch', [False, True])
def test_a_step_limit_found_ahead_does_not_stop_a_run_that_would_not_hit_it(prefetch):
    """solver.max_steps bounds one advance: the look-ahead may not make the run fail."""
    solver = replace(RunParams().solver, max_step=1e-3, max_steps=5)
    run = replace(RunParams(), solver=solver)
    out = buffer(run=run, loads=[IMPACT])
    stamps, values = stream(out, 100, prefetch=prefetch)
    assert not out.failed and stamps.size == 100
    assert np.max(np.abs(values[:, :6] - reference(RunParams(), [IMPACT], 100))) <= 1e-9
    # A run that hits the limit without the look-ahead still stops.
    run = replace(RunParams(), solver=replace(solver, max_step=1e-4, max_steps=5))
    out = buffer(run=run, loads=[IMPACT])
    stamps, _ = stream(out, 10, prefetch=prefetch)
    assert stamps.size == 0 and out.failed.startswith('STEP_LIMIT at t = 0.000000 s')


@pytest.mark.parametrize('prefetch', [False, True])
def test_a_failure_ahead_stops_the_run_after_the_good_instants(prefetch):
    """A wrench beyond any physics blows the state up: published values are all finite."""
    blow = SampledWrench((0.05, 0.051, 0.052),
                         ((0.0, 0.0, 0.0), (0.0, 0.0, 1e300), (0.0, 0.0, 0.0)))
    out = buffer(loads=[blow])
    stamps, values = stream(out, 200, prefetch=prefetch)
    assert out.failed and ('NON_FINITE' in out.failed or 'non-finite' in out.failed)
    assert 0 < stamps.size < 200 and np.isfinite(values).all()
    assert out.take(0.2, 200) == []
    out.rewind()    # a failed run stays failed until a reset
    assert out.failed


@pytest.mark.parametrize('rewind_every', (None, 7))
def test_rom_overshoot_is_the_most_beyond_the_range_at_the_instants_taken(rewind_every):
    """A 1600 N impact pushes the head past its flexion limit: the buffer reports by how much."""
    impact = Impact(force=(1600.0, 0.0), start=0.02, duration=0.01)
    out = buffer(loads=[impact])
    _, values = stream(out, 60, rewind_every)
    assert out.rom_overshoot.tolist() == [0.0, 0.0]   # not yet: the head is still moving up
    _, values = stream(out, 300, rewind_every)
    q = reference(RunParams(), [impact], 300)[:, :3]
    m = RunParams().model
    expect = [max(0.0, np.max(q[:, j] - m.rom_max[j]), np.max(m.rom_min[j] - q[:, j]))
              for j in range(2)]
    assert expect[1] > 0.05
    np.testing.assert_allclose(out.rom_overshoot, expect, rtol=0, atol=1e-9)
