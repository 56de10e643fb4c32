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
Work-precision benchmark of the solvers on the default impact (issue 2, "Speed").

The default run (params.RunParams(), loads.Impact(): a 400 N, 10 ms half-sine at the head
COM), 1 s simulated, output at 1 kHz, is solved in one process by

- DTM (headneck_ros.dtm, numba) over a range of tolerances,
- fixed-step RK4 (same kernel file) over a range of steps,
- scipy DOP853 on the numpy model (solvers method 'scipy') over a range of rtol = atol,
- heyoka.py, where installed: the same equations (DESIGN.md section 2) in heyoka's expression
  system, integrated in three phases (before, during and after the pulse; the pulse is
  par[0..1] sin(pi (t - t0) / T) with heyoka's ``time``), output by propagate_grid.

The reference is heyoka in 80-bit extended precision (long double) at its default tolerance,
or, without heyoka, DTM at tol 1e-16; the agreement of the other tight solutions with it is
printed. Error is the max absolute state error over all 1 kHz samples. Times are the best of
several repeats after warm-up (numba JIT, heyoka compilation).

Two DTM times are given: ``solve`` is the full solvers.solve() call (Result with head
kinematics and joint efforts), the same API the DOP853 time is measured through; ``kernel``
is the integration with 1 kHz states only (solvers.propagate), what heyoka's propagate_grid
computes; DOP853's ``kernel`` is solve_ivp alone on the numpy model. The last line:
``speedup_vs_dop853`` = DOP853 solve time / DTM solve time and ``ratio_to_heyoka`` = DTM
kernel time / heyoka time, each taking the fastest setting whose max error is <= 1e-10.
Targets: speedup >= 50, ratio <= 2.
"""

import argparse
from dataclasses import replace
import time

from headneck_ros import loads, model, params, solvers
import numpy as np
from scipy.integrate import solve_ivp

try:
    import heyoka as hy
except ImportError:  # optional bench dependency (requirements-bench.txt)
    hy = None

T_END = 1.0
RATE = 1000.0
TARGET_ERROR = 1e-10


def best_time(func, repeats):
    """Return (best wall time in s, last return value) of ``func()`` over ``repeats`` calls."""
    best, value = np.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        value = func()
        best = min(best, time.perf_counter() - start)
    return best, value


class HeyokaModel:
    """
    The full model of DESIGN.md section 2 under one Impact, as a heyoka Taylor integrator.

    M(q) u' = J_p^T f(t) - K (q - q0) - D u - c(q, u) - G(q), solved for u' with the cofactor
    inverse of the symmetric 3x3 M (as in headneck_ros.dtm). f(t) = par[0:2] sin(pi (t - t0)
    / T) during the pulse, par = 0 outside; a moment par[2] sin(...) adds to both neck rows.
    """

    def __init__(self, run, impact, tol=None, fp_type=float):
        if impact.shape != 'half_sine' or impact.frame != 'world':
            raise ValueError('the heyoka bench model takes a world-frame half-sine impact')
        p = model.kernel_parameters(run.model)
        m_h, m_n, length, h, h_zz, n_zz, g, alpha, m_tot = (float(v) for v in p[:9])
        k, d, q0 = p[9:12], p[12:15], p[15:18]
        xi, psi, chi, dxi, dpsi, dchi = hy.make_vars('xi', 'psi', 'chi', 'dxi', 'dpsi', 'dchi')
        a = m_n * length / 2 + m_h * length
        th = xi + psi
        m11 = h_zz + n_zz + m_n * length ** 2 / 4 + m_h * (length ** 2 + h ** 2) \
            + 2 * m_h * length * h * hy.cos(psi)
        m22 = h_zz + m_h * h ** 2
        m12 = m22 + m_h * length * h * hy.cos(psi)
        m23 = m_h * h * hy.cos(th + alpha)
        m13 = a * hy.cos(xi + alpha) + m23
        m33 = m_tot
        c1 = -m_h * length * h * hy.sin(psi) * (2 * dxi * dpsi + dpsi ** 2)
        c2 = m_h * length * h * hy.sin(psi) * dxi ** 2
        c3 = -a * hy.sin(xi + alpha) * dxi ** 2 - m_h * h * hy.sin(th + alpha) * (dxi + dpsi) ** 2
        g1 = -a * g * hy.sin(xi) - m_h * g * h * hy.sin(th)
        g2 = -m_h * g * h * hy.sin(th)
        g3 = m_tot * g * np.sin(alpha)
        pulse = hy.sin(np.pi / impact.duration * (hy.time - impact.start))
        fx, fz, my = hy.par[0] * pulse, hy.par[1] * pulse, hy.par[2] * pulse
        dd, rr = (h, 0.0) if impact.point is None else (float(v) for v in impact.point)
        # J_p of DESIGN.md section 2 for the point (d, r) on the head.
        jx_psi = dd * hy.cos(th) - rr * hy.sin(th)
        jz_psi = -dd * hy.sin(th) - rr * hy.cos(th)
        jx_xi = length * hy.cos(xi) + jx_psi
        jz_xi = -length * hy.sin(xi) + jz_psi
        r1 = jx_xi * fx + jz_xi * fz + my - k[0] * (xi - q0[0]) - d[0] * dxi - c1 - g1
        r2 = jx_psi * fx + jz_psi * fz + my - k[1] * (psi - q0[1]) - d[1] * dpsi - c2 - g2
        r3 = np.cos(alpha) * fx + np.sin(alpha) * fz - k[2] * (chi - q0[2]) - d[2] * dchi \
            - c3 - g3
        i11 = m22 * m33 - m23 * m23
        i12 = m13 * m23 - m12 * m33
        i13 = m12 * m23 - m13 * m22
        i22 = m11 * m33 - m13 * m13
        i23 = m12 * m13 - m11 * m23
        i33 = m11 * m22 - m12 * m12
        det = m11 * i11 + m12 * i12 + m13 * i13
        system = [(xi, dxi), (psi, dpsi), (chi, dchi),
                  (dxi, (i11 * r1 + i12 * r2 + i13 * r3) / det),
                  (dpsi, (i12 * r1 + i22 * r2 + i23 * r3) / det),
                  (dchi, (i13 * r1 + i23 * r2 + i33 * r3) / det)]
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


def main(argv=None):
    """Print the work-precision table; the last line holds the two figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--repeats', type=int, default=15, help='repeats per timing (best of)')
    args = parser.parse_args(argv)
    run = params.RunParams()
    impact = loads.Impact()
    grid = solvers.sample_times(T_END, RATE)
    p = model.kernel_parameters(run.model)
    compiled = loads.compile_loads([impact], p[3])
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

    rows = []

    def record(method, setting, seconds, x, steps, kernel=None):
        rows.append({'method': method, 'setting': setting, 'time': seconds, 'kernel': kernel,
                     'error': float(np.max(np.abs(x - ref))) if x.shape == ref.shape
                     else np.inf, 'steps': steps})

    for tol in (1e-6, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14, 1e-15):
        r = _dtm_run(run, tol)
        seconds, result = best_time(lambda: solvers.solve(r, [impact], T_END, RATE),
                                    args.repeats)
        kernel, _ = best_time(lambda: solvers.propagate(p, compiled, r.solver, x0, 0.0, T_END,
                                                        grid), args.repeats)
        record('dtm', f'tol={tol:.0e}', seconds, result.x, result.steps, kernel)
    for step in (1e-3, 5e-4, 2e-4, 1e-4, 5e-5):
        r = replace(run, solver=replace(run.solver, method='rk4', rk4_step=step))
        seconds, result = best_time(lambda: solvers.solve(r, [impact], T_END, RATE),
                                    args.repeats)
        record('rk4', f'h={step:.0e}', seconds, result.x, result.steps)
    for tol in (1e-6, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13):
        r = replace(run, solver=replace(run.solver, method='scipy', tolerance=tol))
        seconds, result = best_time(lambda: solvers.solve(r, [impact], T_END, RATE),
                                    max(1, args.repeats // 3))
        kernel, x = best_time(lambda: dop853_states(p, compiled, x0, grid, tol),
                              max(1, args.repeats // 3))
        assert np.max(np.abs(x - result.x)) < 1e-3 * tol
        record('dop853', f'rtol={tol:.0e}', seconds, result.x, result.steps, kernel)
    if hy is not None:
        for tol in (1e-6, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14, 1e-15):
            integrator = HeyokaModel(run, impact, tol=tol)
            integrator.solve(grid)  # compiled at construction; first run warms caches
            seconds, (x, steps) = best_time(lambda: integrator.solve(grid), args.repeats)
            record('heyoka', f'tol={tol:.0e}', seconds, x, steps)

    print(f'default impact, {T_END:g} s simulated, states at {RATE:g} Hz, best of '
          f'{args.repeats} (DOP853: {max(1, args.repeats // 3)})')
    print(f'{"method":8} {"setting":12} {"max error":>10} {"time [ms]":>10} '
          f'{"kernel [ms]":>11} {"steps":>7}')
    for row in rows:
        kernel = f'{row["kernel"] * 1e3:11.3f}' if row['kernel'] is not None else ' ' * 11
        print(f'{row["method"]:8} {row["setting"]:12} {row["error"]:10.2e} '
              f'{row["time"] * 1e3:10.3f} {kernel} {row["steps"]:7d}')

    def fastest(method, key):
        ok = [row[key] for row in rows if row['method'] == method
              and row['error'] <= TARGET_ERROR]
        return min(ok) if ok else np.nan

    dtm_solve, dtm_kernel = fastest('dtm', 'time'), fastest('dtm', 'kernel')
    dop, dop_kernel = fastest('dop853', 'time'), fastest('dop853', 'kernel')
    heyoka = fastest('heyoka', 'time') if hy is not None else np.nan
    print(f'at max error <= {TARGET_ERROR:g}: DTM solve {dtm_solve * 1e3:.3f} ms, kernel '
          f'{dtm_kernel * 1e3:.3f} ms; DOP853 solve {dop * 1e3:.3f} ms, kernel '
          f'{dop_kernel * 1e3:.3f} ms; heyoka {heyoka * 1e3:.3f} ms')
    print(f'kernel to kernel: DOP853 / DTM = {dop_kernel / dtm_kernel:.0f}')
    print(f'speedup_vs_dop853={dop / dtm_solve:.1f} ratio_to_heyoka={dtm_kernel / heyoka:.2f}')


if __name__ == '__main__':
    main()
