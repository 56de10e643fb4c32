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

"""``headneck sensitivity``: Sobol' indices of metrics over a distribution file (SALib)."""

import pathlib
import sys
import time

from headneck_ros import sensitivity
from headneck_ros.commands import sweep as sweep_command
from headneck_ros.errors import HeadneckError
from headneck_ros.run_metrics import METRIC_KEYS


def add_arguments(parser):
    parser.add_argument('--dist', metavar='FILE', required=True,
                        help='distribution file (YAML "parameters:", README "Sweeps"); its '
                             'keys with a distribution are the inputs, the fixed ones are set')
    parser.add_argument('--samples', type=int, required=True, metavar='N',
                        help="SALib's base sample N of the Saltelli design: N*(2D+2) model "
                             'runs for D inputs (a power of 2 is best)')
    parser.add_argument('--metric', action='append', required=True, metavar='M',
                        help=f'a metric (repeatable): {", ".join(METRIC_KEYS)}')
    parser.add_argument('--drop-failed', action='store_true',
                        help='leave out the base samples holding a failed run (the indices '
                             'are then conditional on success); default: a failed run is an '
                             'error')
    sweep_command.add_engine_arguments(parser)
    parser.add_argument('-o', '--output', metavar='DIR', required=True,
                        help='directory to write sobol.csv and sobol.png to (created)')


def main(args):
    metrics = sensitivity.check_metrics(args.metric)
    run_params, spec, progress = sweep_command.engine_inputs(args)
    outdir = pathlib.Path(args.output)
    try:
        outdir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise HeadneckError(f'cannot create {outdir}: {error.strerror}') from None
    start = time.perf_counter()
    result = sensitivity.run(spec, args.samples, metrics, args.seed, run_params, args.t_end,
                             args.tol, args.scheduler, args.workers, progress,
                             args.drop_failed)
    elapsed = time.perf_counter() - start
    sensitivity.write_csv(result.table, outdir / 'sobol.csv')
    sensitivity.plot(result, outdir / 'sobol.png')
    print(sensitivity.format_table(result.table))
    dims = len(result.keys)
    print(f'N = {result.samples} base samples x (2*{dims}+2) = {result.n_runs} runs in '
          f'{elapsed:.2f} s; wrote {outdir / "sobol.csv"} and {outdir / "sobol.png"}')
    if result.failed:
        counts = ', '.join(f'{n} {name}' for name, n in result.failed.items())
        used = ', '.join(f'{m} {n}' for m, n in result.used.items())
        print(f'headneck sensitivity: warning: {sum(result.failed.values())} runs failed '
              f'({counts}); --drop-failed left out their base samples: used of '
              f'{result.samples}: {used}', file=sys.stderr)
    if result.constant:
        print(f'headneck sensitivity: warning: constant over the runs, no indices (NaN): '
              f'{", ".join(result.constant)}', file=sys.stderr)
    return 0
