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
Metric error of the sweep kernel over a broad distribution (README, "Sweeps").

``python bench/sweep_accuracy.py [-n 300] [--tol 1e-6] [--per-step 4]``: N rows of impacts
from both sides and from below and above (force x in [-1500, 1500] N, z in [-400, 400] N),
pulses of 3 to 15 ms, the point r in [-3, 5] cm, head mass U[3.5, 5] kg, through the sweep
engine; each row's 15 metrics against run_metrics.dense_metrics at tol 1e-12. Prints the
largest relative error of every metric and the rows off by more than 1e-3 (with their values:
the large relative errors are on small values).
"""

import argparse

from headneck_ros import sweep_engine, sweep_kernel
from headneck_ros.run_metrics import METRIC_KEYS
import sweeps

BROAD = {'parameters': {
    'model.head_mass': {'uniform': [3.5, 5.0]},
    'impact.force_x': {'uniform': [-1500.0, 1500.0]},
    'impact.force_z': {'uniform': [-400.0, 400.0]},
    'impact.duration': {'uniform': [0.003, 0.015]},
    'impact.point_r': {'uniform': [-0.03, 0.05]},
}}


def main(argv=None):
    """Run the rows, print the errors."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('-n', '--rows', type=int, default=300)
    parser.add_argument('--tol', type=float, default=sweep_engine.TOLERANCE)
    parser.add_argument('--per-step', type=int, default=sweep_kernel.PER_STEP)
    parser.add_argument('--seed', type=int, default=5)
    args = parser.parse_args(argv)
    sweep_engine.run_chunk.__defaults__ = (args.per_step,)
    spec = sweeps.sweep_spec.parse(BROAD)
    frame = sweep_engine.run(spec, args.rows, args.seed, tolerance=args.tol,
                             t_end=sweeps.T_END)
    worst, off = sweeps.metric_errors(frame, spec, args.rows, report=1e-3)
    print(f'{args.rows} rows, tol {args.tol:g}, {args.per_step} samples a step: largest '
          'relative error ' + ', '.join(f'{k} {worst[k]:.0e}' for k in METRIC_KEYS))
    for row, key, value, ref in off:
        print(f'  row {row}: {key} {value:.6g} (dense {ref:.6g})')


if __name__ == '__main__':
    main()
