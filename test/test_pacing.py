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

"""The simulator's output pacing (headneck_ros.pacing), with a fake clock."""

import math

from fakes import FakeClock
from headneck_ros.pacing import FAST_BATCH, FAST_TICK, MAX_LAG, PACED_BATCH, Pacer
import pytest


def pacer(rate=1000.0, factor=1.0):
    clock = FakeClock(50.0)
    return Pacer(rate, factor, clock), clock


def test_real_time_due_follows_the_wall_clock():
    p, clock = pacer()
    assert p.due(0) == 0 and p.plan(0, 0.0, math.inf) is None
    clock.now += 0.0105
    assert p.due(0) == 10
    assert p.plan(0, 0.0, math.inf) == (0.010, 10)
    clock.now += 0.0005
    assert p.plan(10, 0.010, math.inf) == (0.011, 11)
    assert p.holds == 0 and p.lag_resets == 0


@pytest.mark.parametrize('factor', [0.5, 2.0, 10.0])
def test_a_real_time_factor_scales_the_instants_due(factor):
    p, clock = pacer(factor=factor)
    clock.now += 0.0101
    assert p.due(0) == min(int(0.0101 * factor * 1000.0), PACED_BATCH)


def test_factor_zero_computes_a_fast_batch_per_tick_whatever_the_clock():
    p, clock = pacer(factor=0.0)
    assert p.due(7) == 7 + FAST_BATCH
    clock.now += 100.0
    assert p.plan(7, 0.007, math.inf) == pytest.approx(((7 + FAST_BATCH) / 1000.0,
                                                        7 + FAST_BATCH))
    assert p.lag_resets == 0


def test_at_factor_zero_a_tick_goes_on_for_fast_tick_of_wall_time():
    p, clock = pacer(factor=0.0)
    since = clock.now
    assert p.another_batch(since)
    clock.now += FAST_TICK * 0.9
    assert p.another_batch(since)
    clock.now += FAST_TICK * 0.2
    assert not p.another_batch(since)
    q, clock = pacer(factor=1.0)
    assert not q.another_batch(clock.now)     # paced: one batch per tick


def test_catching_up_publishes_at_most_a_paced_batch():
    p, clock = pacer()
    clock.now += 0.2                         # behind, but by less than MAX_LAG
    assert p.due(0) == PACED_BATCH
    assert p.due(PACED_BATCH) == 2 * PACED_BATCH
    assert p.lag_resets == 0


def test_lag_beyond_max_lag_restarts_pacing_from_now():
    p, clock = pacer()
    clock.now += MAX_LAG + 0.05              # a stall
    assert p.due(0) == PACED_BATCH and p.lag_resets == 1
    # From now on the schedule counts from the reset: nothing more is due yet.
    assert p.due(PACED_BATCH) == PACED_BATCH
    clock.now += 0.0035
    assert p.due(PACED_BATCH) == PACED_BATCH + 3 and p.lag_resets == 1


def test_rebase_and_set_factor_restart_from_the_given_instant():
    p, clock = pacer()
    clock.now += 1.0                         # e.g. paused for a second
    p.rebase(40)
    assert p.due(40) == 40
    clock.now += 0.0025
    assert p.due(40) == 42
    p.set_factor(0.5, 42)
    clock.now += 0.0045                      # 2.25 instants at half speed
    assert p.due(42) == 44 and p.real_time_factor == 0.5


def test_the_horizon_bounds_the_target_and_a_tick_that_cannot_move_holds():
    p, clock = pacer()
    clock.now += 0.0105
    assert p.plan(0, 0.0, 0.0042) == (0.0042, 4)
    # Held at the horizon between two instants: nothing new can be computed.
    clock.now += 0.001
    assert p.plan(4, 0.0042, 0.0042) is None and p.holds == 1
    assert p.plan(4, 0.0042, 0.003) is None and p.holds == 2
    # Nothing due is not a hold.
    q, _ = pacer()
    assert q.plan(0, 0.0, 0.0) is None and q.holds == 0


def test_instants_are_exact_multiples_at_other_rates():
    p, clock = pacer(rate=250.0)
    clock.now += 0.0401
    assert p.plan(0, 0.0, math.inf) == (0.04, 10)
