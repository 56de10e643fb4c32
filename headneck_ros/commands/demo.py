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
``headneck demo``: the main job.

By default it runs the ROS 2 demo (simulator, load_input and recorder nodes in their own
processes, the default impact injected over a topic, the recorded bag analysed). With
``--offline`` it solves the default impact with DTM and RK4 in this process, prints the
comparison and writes a plot: no ROS needed.
"""

import os
import time

from headneck_ros import loads, params, plots, solvers, validation
import numpy as np


def add_arguments(parser):
    parser.add_argument('--offline', action='store_true',
                        help='solve the default impact with DTM and RK4 without ROS')
    parser.add_argument('--t-end', type=float, default=1.0, help='simulated time, s (default 1)')
    parser.add_argument('--output', metavar='DIR', default='demo_output',
                        help='folder for the runs (default demo_output): each run writes '
                             'DIR/run_<date>_<time>/ with the bag, plots and logs')


def offline(t_end, plot):
    """Solve the default impact with DTM and RK4, print the comparison, write ``plot``."""
    impact = [loads.Impact()]
    results = {}
    for method in ('dtm', 'rk4'):
        run = validation.with_method(params.RunParams(), method)
        start = time.perf_counter()
        results[method] = solvers.solve(run, impact, t_end)
        elapsed = time.perf_counter() - start
        res = results[method]
        print(f'{method}: {res.steps} steps, {res.fallbacks} RK4 fallbacks, '
              f'{elapsed * 1e3:.1f} ms, peak |psi| {np.abs(res.x[:, 1]).max():.6f} rad, '
              f'peak |head omega| {np.abs(res.kinematics["head_omega"]).max():.4f} rad/s')
    diff = np.abs(results['dtm'].x - results['rk4'].x).max()
    print(f'max |DTM - RK4| over the state: {diff:.3e} '
          f'(RK4 h = {params.SolverOptions().rk4_step:g} s)')
    series = {name.upper(): {'xi (rad)': (res.t, res.x[:, 0]), 'psi (rad)': (res.t, res.x[:, 1]),
                             'chi (m)': (res.t, res.x[:, 2]),
                             'head alpha (rad/s^2)': (res.t, res.kinematics['head_alpha'])}
              for name, res in results.items()}
    plots.plot_histories(plot, series, 'Default impact: DTM and RK4')
    print(f'plot: {plot}')
    return 0


def main(args):
    os.makedirs(args.output, exist_ok=True)
    if args.offline:
        return offline(args.t_end, os.path.join(args.output, 'dtm_vs_rk4.png'))
    from headneck_ros.nodes.demo import run_demo
    return run_demo(t_end=args.t_end,
                    output=os.path.join(args.output, time.strftime('run_%Y%m%d_%H%M%S')))
