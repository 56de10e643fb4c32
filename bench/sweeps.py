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
Sweep throughput (issue 10 item 5): N trajectories from a distribution, ours against heyoka's.

The distribution is the issue's example (head mass U[3.5, 5] kg, body mass N(90, 8) kg, peak
impact force U[200, 1500] N, the default 10 ms half-sine at 2 cm in front of the head axis at
the COM height); every trajectory runs 0.3 s with its impact.

- **ours**: headneck_ros.sweep_engine.run, the whole sweep as a user runs it (draw, the batch
  arrays, the compiled batch kernel on one thread per core, the 15 metrics of every row, the
  DataFrame), at the sweep tolerance (default 1e-6).
- **heyoka**: heyoka.py's ``ensemble_propagate_grid`` of the same trajectories (the same drawn
  rows, the model of DESIGN.md sections 2 and 6 with the range-of-motion stops, every varied
  quantity a runtime parameter so that one compiled integrator serves all rows), states on a
  1 kHz grid, the pulse switched on and off by two terminal time events, at the same
  tolerance, on its default thread pool (one thread per core): integration only, no metrics.

The kernel's CPU time per trajectory (one thread) is printed too: on a shared machine it says
what idle cores would give. Each figure is the median of ``--repeats`` timed runs (after a
warm-up of each), with the spread (min-max); both run in the same process one after the other,
alternating, each after a pause of ``--pause`` s and a short untimed run of the same
(``--warm-rows``; the first run after the other's long one reads low: ``--pause 0 --warm-rows 0``
shows it). The agreement
of heyoka's states with the DTM's (solvers.solve at the same tolerance) is printed for a few
rows, and the metric error of the sweep tolerance: the largest relative difference of every
metric from run_metrics.dense_metrics at tol 1e-12 over ``--check`` rows. Last line:
``traj_per_s=<ours> ratio_to_heyoka_ensemble=<ours / heyoka, trajectories per second>``.
Targets: >= 20 000 trajectories/s on the 2-core machine, ratio >= 1.
"""

import argparse
import os
import time

from headneck_ros import params, run_metrics, solvers, sweep_batch, sweep_engine, sweep_spec
from headneck_ros.transforms import P_SIZE
import numpy as np

try:
    import heyoka as hy
    import heyoka_model
except ImportError:  # optional bench dependency (requirements-bench.txt)
    hy = None

DIST = {'parameters': {
    'model.head_mass': {'uniform': [3.5, 5.0]},
    'model.body_mass': {'normal': [90.0, 8.0]},
    'impact.force_x': {'uniform': [200.0, 1500.0]},
    'impact.point_r': 0.02,
}}
T_END = 0.3
GRID_RATE = 1000.0
# heyoka's runtime parameters after the kernel's p vector.
PAR_FX, PAR_FZ, PAR_MY, PAR_START, PAR_DURATION, PAR_D, PAR_R, PAR_ON = range(P_SIZE,
                                                                              P_SIZE + 8)


def heyoka_integrator(tol):
    """
    Return a heyoka taylor_adaptive of the full model with every quantity a runtime parameter.

    par[0:P_SIZE] is the kernel's p vector (headneck_ros.transforms), then the impact: fx, fz,
    moment (peaks), start, duration, the point (d, r) and the on/off switch the two terminal
    time events set. M(q) u' = J_p^T f - K (q - q0) - D u - stops - c(q, u) - G(q), solved by
    the cofactor inverse as in transforms.taylor (DESIGN.md sections 2 and 6).
    """
    par = hy.par
    pulse = par[PAR_ON] * hy.sin(np.pi * (hy.time - par[PAR_START]) / par[PAR_DURATION])
    system = heyoka_model.equations(par, par[PAR_FX] * pulse, par[PAR_FZ] * pulse,
                                    par[PAR_MY] * pulse, (par[PAR_D], par[PAR_R]))

    def switch_on(ta, d_sgn):
        ta.pars[PAR_ON] = 1.0
        return True

    def switch_off(ta, d_sgn):
        ta.pars[PAR_ON] = 0.0
        return True

    events = [hy.t_event(hy.time - par[PAR_START], callback=switch_on),
              hy.t_event(hy.time - (par[PAR_START] + par[PAR_DURATION]), callback=switch_off)]
    return hy.taylor_adaptive(system, np.zeros(6), pars=np.zeros(P_SIZE + 8), tol=tol,
                              t_events=events)


def heyoka_pars(batch):
    """Return the heyoka parameters (n, P_SIZE + 8) of a sweep Batch's rows (one point)."""
    n = len(batch)
    pars = np.zeros((n, P_SIZE + 8))
    pars[:, :P_SIZE] = batch.p
    # The impact: one point, its first piece (a half-sine: c0 = peak) of each component.
    comp = batch.pieces[:, :, 0].astype(int) - 4
    for c, col in ((0, PAR_FX), (1, PAR_FZ), (2, PAR_MY)):
        rows, idx = np.nonzero(comp == c)
        pars[rows, col] = batch.pieces[rows, idx, 4]
    pars[:, PAR_START] = batch.pieces[:, 0, 1]
    pars[:, PAR_DURATION] = batch.pieces[:, 0, 2] - batch.pieces[:, 0, 1]
    pars[:, PAR_D], pars[:, PAR_R] = batch.points[:, 0, 0], batch.points[:, 0, 1]
    return pars


def heyoka_ensemble(ta, grid, x0, pars):
    """Propagate every row with ensemble_propagate_grid; return the (n, len(grid), 6) states."""
    def gen(local, i):
        local.time = 0.0
        local.state[:] = x0[i]
        local.pars[:] = pars[i]
        return local

    out = hy.ensemble_propagate_grid(ta, grid, len(pars), gen)
    return np.array([r[-1] for r in out])


def _batch(n, seed, tol):
    spec = sweep_spec.parse(DIST)
    run = params.from_flat({'solver.tolerance': tol})
    case = sweep_batch.reference_case(spec.fixed, run)
    columns = sweep_spec.draw(spec, n, seed)
    varied = {d.key.text: columns[d.key.text] for d in spec.varied}
    return spec, case, columns, sweep_batch.build_batch(varied, n, case)


def metric_errors(frame, spec, rows, report=1e-3):
    """
    Return the table's errors against tol 1e-12: {metric: largest relative error}, off.

    ``off`` lists (row, metric, value, reference) where the relative error exceeds ``report``.
    """
    tight = params.from_flat({'solver.tolerance': 1e-12})
    worst = dict.fromkeys(run_metrics.METRIC_KEYS, 0.0)
    off = []
    for i in range(rows):
        row = {key: frame[key][i].item() if hasattr(frame[key][i], 'item') else frame[key][i]
               for key in spec.keys}
        case = sweep_batch.reference_case(row, tight)
        ref = run_metrics.dense_metrics(case.run, case.loads(), T_END).values
        for key in worst:
            scale = max(abs(ref[key]), 1e-12)
            error = abs(frame[key][i] - ref[key]) / scale
            worst[key] = max(worst[key], error)
            if error > report:
                off.append((i, key, frame[key][i], ref[key]))
    return worst, off


def main(argv=None):
    """Time both, print the figures; the last line holds them."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('-n', '--trajectories', type=int, default=20000)
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--tol', type=float, default=sweep_engine.TOLERANCE)
    parser.add_argument('--check', type=int, default=20,
                        help='rows whose metrics are compared with tol 1e-12')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--pause', type=float, default=2.0,
                        help='s of sleep before each timed run (not timed)')
    parser.add_argument('--warm-rows', type=int, default=2000,
                        help='rows of the untimed run before each timed one (0: none)')
    args = parser.parse_args(argv)
    n = args.trajectories
    cores = os.cpu_count()
    spec, case, columns, batch = _batch(n, args.seed, args.tol)
    run = params.from_flat({'solver.tolerance': args.tol})

    def ours(rows=n):
        return sweep_engine.run(spec, rows, args.seed, run_params=run, t_end=T_END,
                                tolerance=args.tol)

    frame = ours()   # warm-up: numba loads the kernel
    timers = {'ours': ours}
    # A short untimed run of the same before each timed one.
    warm = {'ours': lambda: ours(min(n, args.warm_rows)) if args.warm_rows else None}
    grid = solvers.sample_times(T_END, GRID_RATE)
    if hy is not None:
        ta = heyoka_integrator(args.tol)
        pars = heyoka_pars(batch)
        states = heyoka_ensemble(ta, grid, batch.x0, pars[:64])  # warm-up
        timers['heyoka'] = lambda: heyoka_ensemble(ta, grid, batch.x0, pars)
        warm['heyoka'] = lambda: heyoka_ensemble(ta, grid, batch.x0,
                                                 pars[:args.warm_rows // 10]) \
            if args.warm_rows else None
        worst_state = 0.0
        for i in range(5):
            row = {key: columns[key][i].item() if hasattr(columns[key][i], 'item')
                   else columns[key][i] for key in spec.keys}
            ref_case = sweep_batch.reference_case(row, run)
            ref = solvers.solve(ref_case.run, ref_case.loads(), times=grid).x
            worst_state = max(worst_state, float(np.max(np.abs(states[i] - ref))))
        print(f'heyoka ensemble vs DTM (solvers.solve, tol {args.tol:g}), 5 rows at '
              f'{GRID_RATE:g} Hz: max state difference {worst_state:.1e}')
    times = {key: [] for key in timers}
    for r in range(args.repeats):
        for key in (list(timers) if r % 2 == 0 else list(timers)[::-1]):
            # The first run after the other's long one reads low (ours by up to 40 %, right
            # after heyoka's 35 s): a pause, then a short untimed run of the same.
            time.sleep(args.pause)
            warm[key]()
            start = time.perf_counter()
            timers[key]()
            times[key].append(time.perf_counter() - start)
    # CPU time of the kernel in this thread (what a quiet core would give, whatever the load).
    part = batch.rows(0, min(n, 2000))
    start = time.thread_time()
    sweep_engine.run_chunk(part, T_END)
    per_traj = (time.thread_time() - start) / len(part)
    outcomes = frame['outcome'].value_counts().to_dict()
    print(f'{n} trajectories, {T_END:g} s each with an impact, {cores} cores, tol {args.tol:g}; '
          f'outcomes {outcomes}; median [min-max] of {args.repeats} runs:')
    rate = {}
    for key, values in times.items():
        values = np.array(values)
        rate[key] = n / np.median(values)
        print(f'  {key:7s} {np.median(values):.3f} s [{values.min():.3f}-{values.max():.3f}] '
              f'-> {rate[key]:.0f} traj/s [{n / values.max():.0f}-{n / values.min():.0f}]'
              + ('  (with the 15 metrics)' if key == 'ours' else '  (states only)')
              + '; runs: ' + ' '.join(f'{n / v:.0f}' for v in values))
    print(f'  kernel CPU time {per_traj * 1e6:.0f} us per trajectory (one thread, '
          f'{len(part)} rows, metrics included): {cores / per_traj:.0f} traj/s on {cores} idle '
          'cores')
    if args.check:
        worst, _ = metric_errors(frame, spec, min(args.check, n))
        key = max(worst, key=worst.get)
        print(f'metric error of tol {args.tol:g} vs tol 1e-12 (dense_metrics), {args.check} rows: '
              f'largest {worst[key]:.1e} ({key}); ' + ', '.join(
                  f'{k} {v:.0e}' for k, v in worst.items()))
    ratio = rate['ours'] / rate['heyoka'] if 'heyoka' in rate else float('nan')
    print(f'traj_per_s={rate["ours"]:.0f} ratio_to_heyoka_ensemble={ratio:.2f}')


if __name__ == '__main__':
    main()
