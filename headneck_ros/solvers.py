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
Solvers: multi-step DTM with RK4 fallback, fixed-step RK4, and scipy's solve_ivp as reference.

All three return a :class:`Result`. A failure (step limit, non-finite state) is an outcome of
the result, never an exception, a hang or a silent NaN: the samples end where the solution did.
"""

from dataclasses import dataclass, field
import enum
import functools
import math
from typing import NamedTuple

from headneck_ros import dtm, model, rk4
from headneck_ros.loads import compile_loads
from headneck_ros.params import JOINT_NAMES  # noqa: F401 - importable from here too
from headneck_ros.transforms import P_HEAD_COM
import numpy as np
from scipy.integrate import DOP853

STATE_NAMES = ('xi', 'psi', 'chi', 'dxi', 'dpsi', 'dchi')
KINEMATICS_NAMES = model.KINEMATICS
NECK_LOAD_NAMES = model.NECK_LOADS


class Outcome(enum.Enum):
    """How an integration ended."""

    SUCCESS = rk4.SUCCESS
    STEP_LIMIT = rk4.STEP_LIMIT
    NON_FINITE = rk4.NON_FINITE


@dataclass
class Result:
    """
    A solution sampled at ``t``.

    t (n,) s; x (n, 6) state (q, u); du (n, 3) du/dt; kinematics: head COM velocity and
    acceleration (m/s, m/s^2, world x and z), head angular velocity and acceleration about +y;
    effort (n, 3) the visco-elastic joint torques and force (N m, N m, N) incl. activation;
    neck_load (n, 3) the upper-neck loads NECK_LOAD_NAMES (shear N, axial N, moment N m, the
    head on the neck in head axes, DESIGN.md section 6).
    """

    t: np.ndarray
    x: np.ndarray
    du: np.ndarray
    kinematics: dict
    method: str
    effort: np.ndarray = None
    neck_load: np.ndarray = None
    outcome: Outcome = Outcome.SUCCESS
    steps: int = 0
    fallbacks: int = 0
    min_step: float = float('nan')
    max_step: float = float('nan')
    info: dict = field(default_factory=dict)

    @property
    def success(self):
        """Return True when the integration reached its end time."""
        return self.outcome is Outcome.SUCCESS

    def columns(self):
        """Return the state, the head kinematics, then the neck loads, as a dict of arrays."""
        cols = {'t': self.t}
        cols.update({name: self.x[:, i] for i, name in enumerate(STATE_NAMES)})
        cols.update({name: self.kinematics[name] for name in KINEMATICS_NAMES})
        if self.neck_load is not None:
            cols.update({name: self.neck_load[:, i] for i, name in enumerate(NECK_LOAD_NAMES)})
        return cols


def sample_times(t_end, rate, t0=0.0):
    """Return the output instants t0, t0 + 1/rate, ... <= t_end (exact multiples)."""
    n = int(math.floor((t_end - t0) * rate + 1e-9)) + 1
    t = np.arange(n, dtype=float) / rate
    if t0 != 0.0:
        t += t0
    return t


def result(t, x, du, p, compiled, method, outcome=Outcome.SUCCESS, steps=0, fallbacks=0,
           h_min=float('nan'), h_max=float('nan'), info=None):
    """
    Return the Result of a solution x (n, 6), du (n, 3) at ``t`` (n,).

    Adds the head kinematics, the joint efforts and the neck loads (headneck_ros.model.outputs:
    paper eq. 18 and DESIGN.md sections 1 and 6) at the same instants, and in ``info``
    ``rom_overshoot``: the most (rad, >= 0) that the neck and head went beyond their range of
    motion at those instants (model.rom_overshoot).
    """
    effort, kin, neck = model.outputs(x, du, t, p, compiled)
    info = dict(info or {})
    # How far the neck and head went beyond their range of motion, rad (DESIGN.md section 6).
    info['rom_overshoot'] = model.rom_overshoot(x[:, :3], p)
    return Result(t, x, du, dict(zip(model.KINEMATICS, kin.T)), method, effort, neck, outcome,
                  steps, fallbacks, h_min, h_max, info)


class Span(NamedTuple):
    """One kernel run: where it stopped, the samples, and its counters."""

    t_stop: float
    x_stop: np.ndarray
    x: np.ndarray
    du: np.ndarray
    outcome: Outcome
    steps: int
    fallbacks: int
    non_finite_fallbacks: int  # fallbacks for non-finite coefficients; the rest: h < min_step
    h_min: float
    h_max: float


def propagate(p, compiled, opts, x0, t0, t_end, t):
    """
    Run the compiled kernel of ``opts.method`` from (t0, x0) to t_end with output at ``t``.

    'dtm' is headneck_ros.dtm.propagate (DTM with RK4 fallback), 'rk4' the fixed-step
    headneck_ros.rk4.propagate.
    """
    out_x = np.empty((t.size, 6))
    out_a = np.empty((t.size, 3))
    x0 = np.asarray(x0, dtype=float)
    if opts.method == 'dtm':
        span = dtm.propagate(x0, float(t0), float(t_end), t, dtm.order_for(opts.tolerance), p,
                             compiled.pieces, compiled.points, compiled.breaks, opts.max_step,
                             opts.min_step, opts.rk4_step, opts.max_steps, out_x, out_a)
    else:
        span = rk4.propagate(x0, float(t0), float(t_end), t, p, compiled.pieces,
                             compiled.points, compiled.breaks, opts.max_step, opts.rk4_step,
                             opts.max_steps, out_x, out_a)
    t_stop, x_stop, outcome, steps, fallbacks, written, h_min, h_max, non_finite = span
    return Span(t_stop, x_stop, out_x[:written], out_a[:written], _OUTCOMES[outcome], steps,
                fallbacks, non_finite, h_min, h_max)


_OUTCOMES = {o.value: o for o in Outcome}


@functools.lru_cache(maxsize=32)
def _cached_loads(loads, head_com):
    return compile_loads(loads, head_com)


def _compiled_loads(loads, p):
    """Return CompiledLoads of ``loads``, the same object for equal loads (never modified)."""
    try:
        return _cached_loads(tuple(loads), p[P_HEAD_COM])
    except TypeError:  # a load holding an unhashable value (a numpy array of samples)
        return compile_loads(loads, p[P_HEAD_COM])


def _kernel(run, loads, t, method):
    p = model.kernel_parameters(run.model)
    compiled = _compiled_loads(loads, p)
    opts = run.solver
    x0 = np.array([*run.initial.position, *run.initial.velocity])
    span = propagate(p, compiled, opts, x0, t[0], t[-1], t)
    x, du = span.x, span.du
    if t.size and t[0] == t[-1]:
        x, du = x0[None, :], model.rhs(t[0], x0, p, compiled)[None, 3:]
    info = {'order': dtm.order_for(opts.tolerance) if method == 'dtm' else 4,
            't_stop': span.t_stop, 'non_finite_fallbacks': span.non_finite_fallbacks}
    return p, compiled, x, du, span.outcome, span.steps, span.fallbacks, span.h_min, \
        span.h_max, info


def _scipy(run, loads, t):
    p = model.kernel_parameters(run.model)
    compiled = _compiled_loads(loads, p)
    tol = run.solver.tolerance
    x = np.array([*run.initial.position, *run.initial.velocity])
    edges = np.unique(np.concatenate([[t[0], t[-1]], compiled.breaks[
        (compiled.breaks > t[0]) & (compiled.breaks < t[-1])]]))
    xs, steps, nfev = [], 0, 0
    outcome = Outcome.SUCCESS
    # Integrate between load breakpoints: the forcing is smooth only inside each piece. The
    # solver is stepped here (as solve_ivp does) so that steps and failures are counted.
    for i, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
        last = i == edges.size - 2
        t_piece = t[(t >= a) & ((t <= b) if last else (t < b))]
        solver = DOP853(lambda ti, xi: model.rhs(ti, xi, p, compiled), a, x, b, rtol=tol,
                        atol=tol)
        done = 0
        while solver.status == 'running':
            solver.step()
            if solver.status == 'failed' or not np.isfinite(solver.y).all():
                outcome = Outcome.NON_FINITE
                break
            steps += 1
            upto = np.searchsorted(t_piece, solver.t, side='right')
            if upto > done:
                xs.append(solver.dense_output()(t_piece[done:upto]).T.reshape(-1, 6))
                done = upto
        nfev += solver.nfev
        if outcome is not Outcome.SUCCESS:
            break
        x = solver.y
    x_out = np.concatenate(xs) if xs else np.empty((0, 6))
    du = np.array([model.rhs(ti, xi, p, compiled)[3:] for ti, xi in zip(t, x_out)])
    return p, compiled, x_out, du.reshape(-1, 3), outcome, steps, 0, np.nan, np.nan, \
        {'nfev': nfev}


def solve(run, loads=(), t_end=1.0, rate=1000.0, times=None):
    """
    Solve the model of ``run`` (params.RunParams) under ``loads`` from t = 0 to ``t_end``.

    Output at ``rate`` Hz (or at the given sorted ``times``), by the method of
    ``run.solver.method``: 'dtm', 'rk4' or 'scipy' (DOP853 with rtol = atol = tolerance).
    """
    t = sample_times(t_end, rate) if times is None else np.asarray(times, dtype=float)
    method = run.solver.method
    if method == 'scipy':
        solution = _scipy(run, loads, t)
    else:
        solution = _kernel(run, loads, t, method)
    p, compiled, x, du, outcome, steps, fallbacks, h_min, h_max, info = solution
    return result(t[:x.shape[0]], x, du, p, compiled, method, outcome, steps, fallbacks, h_min,
                  h_max, info)
