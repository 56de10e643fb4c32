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
The output grid on which a run's dense DTM solution makes its metrics exact (run_metrics).

Every metric of :mod:`headneck_ros.metrics` is exact for the piecewise-linear interpolation of
its samples, so the samples decide the accuracy. The DTM's step polynomials are the solution,
so the value at any instant is exact: :func:`initial_grid` takes a base grid (``BASE_RATE``,
finer over a short load), every load breakpoint and the instant just before each jump of a load
(``JUMP_OFFSET`` before it: the left limit, the breakpoint itself being the right one);
:func:`refine` then bisects every interval whose midpoint differs from the linear interpolation
of its ends by more than ``DENSE_RTOL`` of that signal's largest magnitude, for each signal a
metric reads (:func:`signals`), until none does.
"""

import math

from headneck_ros import loads as loads_mod
from headneck_ros import solvers
import numpy as np

BASE_RATE = 4000.0
"""Hz: the coarsest grid of :func:`dense_metrics`, before bisection."""

SPAN_POINTS = 32
"""Base grid points over each load span shorter than SPAN_POINTS / BASE_RATE."""

DENSE_RTOL = 1e-5
"""Largest midpoint deviation from the linear interpolation kept, relative to the signal's peak."""

JUMP_OFFSET = 1e-9
"""s: the left limit of a jump is taken this long before its breakpoint."""

MIN_INTERVAL = 1e-8
"""s: intervals this short are not bisected further."""

MAX_FAST_POINTS = 1_000_000
"""Base points over one fast load at most."""

MAX_ROUNDS = 40
"""Bisection rounds at most (each halves the flagged intervals)."""


def _breaks_and_jumps(compiled, t_end):
    """
    Return the load breakpoints in (0, t_end), those where a load jumps, and the load spans.

    A jump: at a breakpoint the pieces that start there and those that end there differ in
    value on some channel (pieces running through it are continuous). Spans are the maximal
    unions of overlapping or touching pieces, (start, end) with end possibly inf.
    """
    pieces = compiled.pieces
    if not pieces.size:
        return np.zeros(0), np.zeros(0), []
    breaks = compiled.breaks[(compiled.breaks > 0.0) & (compiled.breaks < t_end)]
    channel = pieces[:, 0].astype(int)
    start, end = pieces[:, 1], pieces[:, 2]
    row = [tuple(p) for p in pieces[:, 1:]]
    at_start = np.array([loads_mod.piece_values(r, r[0])[()] for r in row])
    with np.errstate(invalid='ignore'):
        at_end = np.array([loads_mod.piece_values(r, r[1], include_end=True)[()]
                           if math.isfinite(r[1]) else 0.0 for r in row])
    jump = np.zeros((breaks.size, compiled.n_channels))
    i = np.searchsorted(breaks, start)
    ok = (i < breaks.size) & (breaks[np.minimum(i, breaks.size - 1)] == start) if breaks.size \
        else np.zeros(start.size, bool)
    np.add.at(jump, (i[ok], channel[ok]), at_start[ok])
    j = np.searchsorted(breaks, end)
    ok = (j < breaks.size) & (breaks[np.minimum(j, breaks.size - 1)] == end) if breaks.size \
        else np.zeros(end.size, bool)
    np.add.at(jump, (j[ok], channel[ok]), -at_end[ok])
    scale = np.ones(compiled.n_channels)
    np.maximum.at(scale, channel, np.abs(pieces[:, 4]))
    jumps = breaks[np.any(np.abs(jump) > 1e-12 * scale, axis=1)]

    order = np.argsort(start)
    spans = []
    for s, e in zip(start[order], end[order]):
        if spans and s <= spans[-1][1]:
            spans[-1][1] = max(spans[-1][1], e)
        else:
            spans.append([s, e])
    return breaks, jumps, [tuple(s) for s in spans]


def _fast_pieces(compiled, spans):
    """Return (start, end, scale) of the load spans and sine pieces shorter than the base grid."""
    out = [(s, e, e - s) for s, e in spans if math.isfinite(e) and e > s]
    for row in compiled.pieces[compiled.pieces[:, 3] == loads_mod.SINE]:
        if row[5] != 0.0:
            out.append((row[1], row[2], math.pi / abs(row[5])))   # half a period
    return [item for item in out if item[2] * BASE_RATE < SPAN_POINTS]


def initial_grid(compiled, t_start, t_end):
    """Return the base grid, breakpoints and jump left limits; and the jump intervals' ends."""
    breaks, jumps, spans = _breaks_and_jumps(compiled, t_end)
    n = max(int(math.ceil(t_end * BASE_RATE)), 1)
    parts = [np.linspace(0.0, t_end, n + 1), breaks, [t_start]]
    for s, e, scale in _fast_pieces(compiled, spans):
        # SPAN_POINTS per span, or per half period of a sine, over its time in the run.
        e = min(e, t_end)
        if e > s:
            n = int(math.ceil((e - s) / scale * SPAN_POINTS))
            parts.append(np.linspace(s, e, min(n, MAX_FAST_POINTS) + 1))
    t = np.unique(np.concatenate(parts))
    t = t[(t >= 0.0) & (t <= t_end)]
    if jumps.size:
        # No grid point between a jump's left limit and its breakpoint.
        k = np.searchsorted(jumps, t, side='right')
        near = (k < jumps.size) & (jumps[np.minimum(k, jumps.size - 1)] - t
                                   < 2.0 * JUMP_OFFSET)
        t = np.union1d(t[~near | np.isin(t, jumps)], jumps - JUMP_OFFSET)
    return t, jumps


def signals(result):
    """Return the (n, k) signals the metrics read, and the resultant acceleration among them."""
    kin = result.kinematics
    cols = [result.x[:, 0], result.x[:, 1], result.x[:, 2], kin['head_ax'], kin['head_az'],
            np.hypot(kin['head_ax'], kin['head_az']), kin['head_omega'], kin['head_alpha']]
    neck = getattr(result, 'neck_load', None)
    if neck is not None:
        cols += [neck[:, i] for i in range(neck.shape[1])]
    return np.column_stack(cols)


def solve_at(run, loads, times):
    """Solve with output at ``times`` (sorted, > 0): prepend t = 0, the solver's start."""
    res = solvers.solve(run, loads, times=np.concatenate(([0.0], times)))
    return res, signals(res)[1:]


def refine(run, loads, t, jumps, sig, rtol=DENSE_RTOL):
    """
    Bisect the grid ``t`` of ``run`` until the signals are linear between its points.

    Parameters
    ----------
    run : headneck_ros.params.RunParams
        The run; each round solves it again at the new midpoints (the solution does not
        depend on the output instants: steps end on the load breakpoints only).
    loads : sequence
        Its loads.
    t : numpy.ndarray
        The initial grid (:func:`initial_grid`), sorted.
    jumps : numpy.ndarray
        The load jumps: the interval from a jump's left limit to it is not bisected.
    sig : numpy.ndarray
        The signals at ``t`` (:func:`signals`).
    rtol : float
        Largest midpoint deviation kept, relative to each signal's peak.

    Returns
    -------
    tuple
        (the grid, the bisection rounds it took).

    """
    rounds = 0
    check = np.ones(t.size - 1, bool)     # the intervals to test this round
    while rounds < MAX_ROUNDS:
        h = np.diff(t)
        across = np.isin(t[1:], jumps) & (h <= 1.5 * JUMP_OFFSET)
        idx = np.flatnonzero(check & (h > MIN_INTERVAL) & ~across)
        if not idx.size:
            break
        rounds += 1
        mids = 0.5 * (t[idx] + t[idx + 1])
        _, sig_m = solve_at(run, loads, mids)
        if sig_m.shape[0] < mids.size:
            break  # the run failed ahead of these: the grid as it is
        with np.errstate(invalid='ignore'):
            scale = np.nanmax(np.abs(sig), axis=0)
            tol = np.where(scale > 0.0, rtol * scale, np.inf)
            dev = np.abs(sig_m - 0.5 * (sig[idx] + sig[idx + 1]))
            bad = np.any(dev > tol, axis=1) | ~np.all(np.isfinite(sig_m), axis=1)
        if not bad.any():
            break
        pos = idx[bad] + 1
        t = np.insert(t, pos, mids[bad])
        sig = np.insert(sig, pos, sig_m[bad], axis=0)
        # The two halves of each bisected interval are tested next round.
        new = np.zeros(t.size - 1, bool)
        shifted = pos + np.arange(pos.size)   # the index of each inserted midpoint
        new[shifted - 1] = True
        new[shifted] = True
        check = new
    return t, rounds
