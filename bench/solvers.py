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
Work-precision benchmark of the solvers on the default impact (issue 2, "Speed"; issue 8).

The default run (params.RunParams(), loads.Impact(): a 400 N, 10 ms half-sine at the head
COM), 1 s simulated, output at 1 kHz, is solved in one process by

- DTM (headneck_ros.dtm, numba) over a range of tolerances,
- fixed-step RK4 (headneck_ros.rk4) over a range of steps,
- scipy DOP853 on the numpy model (solvers method 'scipy') over a range of rtol = atol,
- heyoka.py, where installed: the same equations (DESIGN.md section 2) in heyoka's expression
  system, integrated in three phases (before, during and after the pulse; the pulse is
  par[0..1] sin(pi (t - t0) / T) with heyoka's ``time``), output by propagate_grid.

The reference is heyoka in 80-bit extended precision (long double) at its default tolerance,
or, without heyoka, DTM at tol 1e-16; the agreement of the other tight solutions with it is
printed. Error is the max absolute state error over all 1 kHz samples.

Times are medians over many rounds after warm-up (numba JIT, heyoka compilation). In a round
every DTM and heyoka setting is timed once, one after another (the order reversed every other
round), so that a change in the machine's speed (other processes, clock) falls on all of them
alike; RK4 and DOP853, a hundred times slower, get rounds of their own. The clock is the CPU
time of this thread by default (``--clock cpu``: time spent waiting for a busy machine's cores is
not counted; every method runs in this one thread), or wall time (``--clock wall``).

Two DTM times are given: ``solve`` is the full solvers.solve() call (Result with head
kinematics and joint efforts), the same API the DOP853 time is measured through; ``kernel``
is the integration with 1 kHz states only (solvers.propagate), what heyoka's propagate_grid
computes; DOP853's ``kernel`` is solve_ivp alone on the numpy model. Each method's figure is
its fastest setting (by median) whose max error is <= 1e-10. The last line:
``speedup_vs_dop853`` = DOP853 solve time / DTM solve time and ``ratio_to_heyoka`` = DTM solve
time / heyoka time, each the median over the rounds of the ratio within a round (the DTM
settings run in the DOP853 rounds too), with the interquartile range ``ratio_iqr`` of the
latter and ``kernel_ratio`` (DTM kernel / heyoka). Targets: speedup >= 50, ratio <= 1.
"""

import argparse
from dataclasses import replace
import time

from headneck_ros import loads, model, params, solvers
from headneck_ros.transforms import P_HEAD_COM
import numpy as np
from scipy.integrate import solve_ivp

try:
    import heyoka as hy
    import heyoka_model
except ImportError:  # optional bench dependency (requirements-bench.txt)
    hy = None

T_END = 1.0
RATE = 1000.0
TARGET_ERROR = 1e-10


CLOCKS = {'cpu': time.thread_time, 'wall': time.perf_counter}


def interleaved(funcs, rounds, batch, clock):
    """
    Time ``funcs`` ({key: callable}) in rounds; return {key: (rounds,) seconds per call}.

    In each round every function runs ``batch`` times in a row, the functions one after
    another, in the given order on even rounds and reversed on odd ones.
    """
    times = {key: np.empty(rounds) for key in funcs}
    items = list(funcs.items())
    for r in range(rounds):
        for key, func in (items if r % 2 == 0 else items[::-1]):
            start = clock()
            for _ in range(batch):
                func()
            times[key][r] = (clock() - start) / batch
    return times


class HeyokaModel:
    """
    The full model of DESIGN.md sections 2 and 6 under one Impact, as a heyoka Taylor integrator.

    M(q) u' = J_p^T f(t) - K (q - q0) - D u + tau_stop(q) - c(q, u) - G(q), solved for u' with
    the cofactor inverse of the symmetric 3x3 M (as in headneck_ros.transforms). f(t) = par[0:2]
    sin(pi (t - t0) / T) during the pulse, par = 0 outside; a moment par[2] sin(...) adds to both
    neck rows.
    """

    def __init__(self, run, impact, tol=None, fp_type=float):
        if impact.shape != 'half_sine' or impact.frame != 'world':
            raise ValueError('the heyoka bench model takes a world-frame half-sine impact')
        p = model.kernel_parameters(run.model)
        h = float(p[P_HEAD_COM])
        pulse = hy.sin(np.pi / impact.duration * (hy.time - impact.start))
        point = (h, 0.0) if impact.point is None else tuple(float(v) for v in impact.point)
        system = heyoka_model.equations(p, hy.par[0] * pulse, hy.par[1] * pulse,
                                        hy.par[2] * pulse, point)
        kwargs = {} if tol is None else {'tol': tol}
        self.fp_type = fp_type
        self.x0 = np.array([*run.initial.position, *run.initial.velocity], dtype=fp_type)
        self.ta = hy.taylor_adaptive(system, self.x0, pars=np.zeros(3, dtype=fp_type),
                                     fp_type=fp_type, **kwargs)
        compiled = loads.compile_loads([impact], h)
        self.edges = [0.0, *compiled.breaks, np.inf]
        self.peaks = (np.zeros(3), np.array([*impact.force, impact.moment]), np.zeros(3))

    def solve(self, grid):
        """Integrate over the phases of the pulse; return (states at ``grid``, steps)."""
        ta = self.ta
        ta.time = self.fp_type(grid[0])
        ta.state[:] = self.x0
        out = np.empty((grid.size, 6))
        done = steps = 0
        for i, peak in enumerate(self.peaks):
            ta.pars[:] = peak
            start, end = max(self.edges[i], grid[0]), min(self.edges[i + 1], grid[-1])
            last = i == len(self.peaks) - 1
            g_phase = grid[(grid >= start) & ((grid <= end) if last else (grid < end))]
            # propagate_grid starts at the current time: prepend it when it is not a sample.
            skip = int(g_phase.size == 0 or g_phase[0] != start)
            if skip:
                g_phase = np.concatenate([[start], g_phase])
            res = ta.propagate_grid(np.asarray(g_phase, dtype=self.fp_type))
            states = res[-1][skip:]
            out[done:done + states.shape[0]] = states
            done += states.shape[0]
            steps += res[3]
            if not last:
                steps += ta.propagate_until(self.fp_type(end))[3]
        return out, steps


def dop853_states(p, compiled, x0, grid, tol):
    """
    Integrate with solve_ivp DOP853 only (no Result): states at ``grid``, between breakpoints.

    The integration-only counterpart of the DTM ``kernel`` time (solvers.solve with method
    'scipy' also evaluates du/dt at every sample through the numpy model).
    """
    edges = np.unique(np.concatenate([[grid[0], grid[-1]], compiled.breaks[
        (compiled.breaks > grid[0]) & (compiled.breaks < grid[-1])]]))
    x, out = x0, []
    for i, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
        last = i == edges.size - 2
        t_eval = grid[(grid >= a) & ((grid <= b) if last else (grid < b))]
        extra = t_eval.size == 0 or t_eval[-1] != b
        sol = solve_ivp(model.rhs, (a, b), x, method='DOP853', rtol=tol, atol=tol,
                        t_eval=np.append(t_eval, b) if extra else t_eval, args=(p, compiled))
        out.append(sol.y[:, :-1].T if extra else sol.y.T)
        x = sol.y[:, -1]
    return np.concatenate(out)


def _dtm_run(run, tol):
    return replace(run, solver=replace(run.solver, method='dtm', tolerance=tol))


DTM_TOLS = (1e-6, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14, 1e-15)
RK4_STEPS = (1e-3, 5e-4, 2e-4, 1e-4, 5e-5)
DOP_TOLS = (1e-6, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13)
HEYOKA_TOLS = (1e-6, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14, 1e-15)


def main(argv=None):
    """Print the work-precision table; the last line holds the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--rounds', type=int, default=300,
                        help='timing rounds of DTM and heyoka (RK4, DOP853: a thirtieth)')
    parser.add_argument('--batch', type=int, default=4, help='calls per setting and round')
    parser.add_argument('--clock', choices=sorted(CLOCKS), default='cpu',
                        help="cpu: this thread's CPU time (default); wall: elapsed time")
    args = parser.parse_args(argv)
    clock = CLOCKS[args.clock]
    run = params.RunParams()
    impact = loads.Impact()
    grid = solvers.sample_times(T_END, RATE)
    p = model.kernel_parameters(run.model)
    compiled = loads.compile_loads([impact], p[P_HEAD_COM])
    x0 = np.array([*run.initial.position, *run.initial.velocity])

    # Warm-up: numba loads (or compiles) the kernels on the first call.
    for method in ('dtm', 'rk4'):
        solvers.solve(replace(run, solver=replace(run.solver, method=method)), [impact],
                      T_END, RATE)

    ref_dtm = solvers.solve(_dtm_run(run, 1e-16), [impact], T_END, RATE).x
    ref_dop = solvers.solve(replace(run, solver=replace(run.solver, method='scipy',
                                                        tolerance=2.3e-14)),
                            [impact], T_END, RATE).x
    if hy is not None:
        ref, _ = HeyokaModel(run, impact, fp_type=np.longdouble).solve(grid)
        ref_hy, _ = HeyokaModel(run, impact).solve(grid)
        print('reference: heyoka, long double, default tolerance')
        print(f'  agreement: heyoka double (tol eps) {np.max(np.abs(ref_hy - ref)):.1e}, '
              f'DTM tol 1e-16 {np.max(np.abs(ref_dtm - ref)):.1e}, '
              f'DOP853 rtol 2.3e-14 {np.max(np.abs(ref_dop - ref)):.1e}')
    else:
        ref = ref_dtm
        print('reference: DTM tol 1e-16 (heyoka not installed)')
        print(f'  agreement: DOP853 rtol 2.3e-14 {np.max(np.abs(ref_dop - ref)):.1e}')

    def error(x):
        return float(np.max(np.abs(x - ref))) if x.shape == ref.shape else np.inf

    # The settings, each with its error and step count from one run, then timed.
    rows, fast, slow = [], {}, {}
    for tol in DTM_TOLS:
        r = _dtm_run(run, tol)
        result = solvers.solve(r, [impact], T_END, RATE)
        key = ('dtm', f'tol={tol:.0e}')
        rows.append({'key': key, 'error': error(result.x), 'steps': result.steps})
        fast[key] = lambda r=r: solvers.solve(r, [impact], T_END, RATE)
        fast[key + ('kernel',)] = lambda r=r: solvers.propagate(p, compiled, r.solver, x0, 0.0,
                                                                T_END, grid)
    for step in RK4_STEPS:
        r = replace(run, solver=replace(run.solver, method='rk4', rk4_step=step))
        result = solvers.solve(r, [impact], T_END, RATE)
        key = ('rk4', f'h={step:.0e}')
        rows.append({'key': key, 'error': error(result.x), 'steps': result.steps})
        slow[key] = lambda r=r: solvers.solve(r, [impact], T_END, RATE)
    for tol in DOP_TOLS:
        r = replace(run, solver=replace(run.solver, method='scipy', tolerance=tol))
        result = solvers.solve(r, [impact], T_END, RATE)
        assert np.max(np.abs(dop853_states(p, compiled, x0, grid, tol) - result.x)) < 1e-3 * tol
        key = ('dop853', f'rtol={tol:.0e}')
        rows.append({'key': key, 'error': error(result.x), 'steps': result.steps})
        slow[key] = lambda r=r: solvers.solve(r, [impact], T_END, RATE)
        slow[key + ('kernel',)] = lambda tol=tol: dop853_states(p, compiled, x0, grid, tol)
    if hy is not None:
        for tol in HEYOKA_TOLS:
            integrator = HeyokaModel(run, impact, tol=tol)
            x, steps = integrator.solve(grid)  # compiled at construction; warms caches
            key = ('heyoka', f'tol={tol:.0e}')
            rows.append({'key': key, 'error': error(x), 'steps': steps})
            fast[key] = lambda integrator=integrator: integrator.solve(grid)
    for key in [k for k in fast if k[0] == 'dtm' and len(k) == 2]:
        slow[key + ('paired',)] = fast[key]  # in the DOP853 rounds too, for their ratio
    for func in fast.values():
        func()
    slow_rounds = max(3, args.rounds // 30)
    times = interleaved(fast, args.rounds, args.batch, clock)
    times.update(interleaved(slow, slow_rounds, 1, clock))
    for row in rows:
        row['time'] = float(np.median(times[row['key']]))
        kernel = times.get(row['key'] + ('kernel',))
        row['kernel'] = None if kernel is None else float(np.median(kernel))

    print(f'default impact, {T_END:g} s simulated, states at {RATE:g} Hz; median {args.clock} '
          f'time of {args.rounds} interleaved rounds of {args.batch} calls (RK4, DOP853: '
          f'{slow_rounds} rounds of 1)')
    print(f'{"method":8} {"setting":12} {"max error":>10} {"time [ms]":>10} '
          f'{"kernel [ms]":>11} {"steps":>7}')
    for row in rows:
        kernel = f'{row["kernel"] * 1e3:11.3f}' if row['kernel'] is not None else ' ' * 11
        print(f'{row["key"][0]:8} {row["key"][1]:12} {row["error"]:10.2e} '
              f'{row["time"] * 1e3:10.3f} {kernel} {row["steps"]:7d}')

    def fastest(method):
        ok = [row for row in rows if row['key'][0] == method and row['error'] <= TARGET_ERROR]
        return min(ok, key=lambda row: row['time']) if ok else None

    dtm, dop = fastest('dtm'), fastest('dop853')
    print(f'at max error <= {TARGET_ERROR:g}: DTM solve {dtm["time"] * 1e3:.3f} ms, kernel '
          f'{dtm["kernel"] * 1e3:.3f} ms ({dtm["key"][1]}); DOP853 solve '
          f'{dop["time"] * 1e3:.3f} ms, kernel {dop["kernel"] * 1e3:.3f} ms ({dop["key"][1]})')
    print(f'kernel to kernel: DOP853 / DTM = {dop["kernel"] / dtm["kernel"]:.0f}')
    speedup = np.median(times[dop['key']] / times[dtm['key'] + ('paired',)])
    print(f'DOP853 solve / DTM solve over {slow_rounds} rounds: median {speedup:.1f}')
    figures = f'speedup_vs_dop853={speedup:.1f}'
    heyoka = fastest('heyoka')
    if heyoka is not None:
        # The ratio within each round: both timed within a few milliseconds of each other.
        ratio = times[dtm['key']] / times[heyoka['key']]
        kernel_ratio = times[dtm['key'] + ('kernel',)] / times[heyoka['key']]
        q1, median, q3 = np.percentile(ratio, [25, 50, 75])
        print(f'heyoka {heyoka["time"] * 1e3:.3f} ms ({heyoka["key"][1]}); DTM solve / heyoka '
              f'over {ratio.size} rounds: median {median:.3f}, interquartile {q1:.3f}..{q3:.3f}, '
              f'min {ratio.min():.3f}, max {ratio.max():.3f}; DTM kernel / heyoka: median '
              f'{np.median(kernel_ratio):.3f}')
        figures += (f' ratio_to_heyoka={median:.2f} ratio_iqr={q1:.2f}..{q3:.2f}'
                    f' kernel_ratio={np.median(kernel_ratio):.2f}')
    print(figures)


if __name__ == '__main__':
    main()
