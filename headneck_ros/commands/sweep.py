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

"""``headneck sweep``: runs drawn from a distribution file, their metrics as Parquet."""

import sys
import time

from headneck_ros import sweep_batch, sweep_engine as sweep, sweep_spec
from headneck_ros.errors import HeadneckError


def add_arguments(parser):
    parser.add_argument('--dist', metavar='FILE', required=True,
                        help='distribution file (YAML "parameters:", README "Sweeps")')
    parser.add_argument('--samples', type=int, required=True, help='rows to draw')
    parser.add_argument('--sampling', choices=sweep_spec.SAMPLINGS, default='random',
                        help='random (default), lhs (Latin hypercube) or sobol (scrambled)')
    add_engine_arguments(parser)
    parser.add_argument('-o', '--output', metavar='OUT.parquet', required=True,
                        help='Parquet file to write')


def add_engine_arguments(parser):
    """Add the options of the runs and of where they run (shared with ``sensitivity``)."""
    parser.add_argument('--seed', type=int, default=0, help='seed of the draw (default 0)')
    parser.add_argument('--params', metavar='FILE',
                        help='ROS 2 parameter file of the base run (layout of '
                             'config/headneck.yaml)')
    parser.add_argument('--t-end', type=float, default=sweep.T_END,
                        help=f'end of every run, s (default {sweep.T_END:g})')
    parser.add_argument('--tol', type=float,
                        help=f'DTM tolerance (default {sweep.TOLERANCE:g}; a solver.tolerance '
                             'key of the file wins)')
    parser.add_argument('--scheduler', metavar='ADDRESS',
                        help='Dask scheduler address (tcp://HOST:PORT) or "local" for a '
                             'LocalCluster; default: threads of this process')
    parser.add_argument('--workers', type=int,
                        help='local threads or LocalCluster processes (default: every core)')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')


def engine_inputs(args):
    """
    Check the options of :func:`add_engine_arguments`; return (run_params, spec, progress).

    The base run of ``--params``, the SweepSpec of ``--dist`` checked on it, and whether to
    show a progress bar.
    """
    if args.samples < 1:
        raise HeadneckError(f'--samples must be >= 1, got {args.samples}')
    if args.seed < 0:
        raise HeadneckError(f'--seed must be >= 0, got {args.seed}')
    if args.workers is not None and args.workers < 1:
        raise HeadneckError(f'--workers must be >= 1, got {args.workers}')
    if args.tol is not None and not 1e-16 <= args.tol <= 1e-2:
        raise HeadneckError(f'--tol must be in [1e-16, 1e-2], got {args.tol:g}')
    run_params = sweep.load_params(args.params)
    spec = sweep_spec.load(args.dist, run_params, sweep_spec.default_impact())
    return run_params, spec, not args.no_progress and sys.stderr.isatty()


def main(args):
    run_params, spec, progress = engine_inputs(args)
    start = time.perf_counter()
    frame = sweep.run(spec, args.samples, args.seed, args.sampling, run_params, args.t_end,
                      args.tol, args.scheduler, args.workers, progress=progress)
    elapsed = time.perf_counter() - start
    sweep.write_parquet(frame, args.output)
    counts = frame['outcome'].value_counts()
    summary = ', '.join(f'{counts[name]} {name}' for name in counts.index)
    print(f'{len(frame)} runs in {elapsed:.2f} s ({len(frame) / elapsed:.0f} runs/s): '
          f'{summary}; wrote {args.output}')
    invalid = frame.index[frame['outcome'] == 'invalid']
    if len(invalid):
        values = {key: frame[key].to_numpy() for key in spec.keys}
        case = sweep_batch.reference_case(spec.fixed, run_params, sweep_spec.default_impact())
        reason = sweep_batch.invalid_reason(values, int(invalid[0]), case)
        print(f'headneck sweep: warning: {len(invalid)} invalid rows, the first (sample '
              f'{int(invalid[0])}): {reason}', file=sys.stderr)
    return 0
