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
``headneck simulate``: solve the model under an impact; write the trajectory and the metrics.

``-o OUT.csv`` writes the trajectory at ``--rate``; ``--metrics-json FILE`` the injury metrics
of the run from the DTM's dense output (headneck_ros.run_metrics.dense_metrics), independent
of ``--rate``. The run and impact options (``--params``, ``--impact-*``, ``--set``) are those of
headneck_ros.commands.run_options, shared with the other verbs that solve runs; ``--method``
and ``--tol`` apply after them.
"""

import json
import math
import sys

from headneck_ros import params, run_metrics, solvers
from headneck_ros.commands import run_options
from headneck_ros.errors import HeadneckError
import numpy as np


def add_arguments(parser):
    run_options.add_run_arguments(parser)
    parser.add_argument('--method', choices=params.METHODS,
                        help='solver (default: dtm; applied after --set)')
    parser.add_argument('--tol', type=float, help='tolerance (default 1e-12; after --set)')
    parser.add_argument('--t-end', type=float, default=1.0, help='end time, s (default 1)')
    parser.add_argument('--rate', type=float, default=1000.0,
                        help='output samples per second of the CSV (default 1000)')
    run_options.add_impact_arguments(parser)
    parser.add_argument('-o', '--output', metavar='OUT.csv',
                        help='CSV file to write (- for stdout)')
    parser.add_argument('--metrics-json', metavar='FILE',
                        help='write the injury metrics of the dense solution to FILE (JSON: '
                             'the keys of headneck_ros.run_metrics.METRIC_KEYS, "units" and '
                             '"solution")')


def run_case(args):
    """Return (RunParams, loads) of the run and impact options, --method and --tol."""
    case = run_options.base_case(args)
    overrides = {}
    if args.method:
        overrides['solver.method'] = args.method
    if args.tol is not None:
        overrides['solver.tolerance'] = args.tol
    return params.from_flat(overrides, case.run), case.loads()


def write_csv(path, result):
    """Write a Result as CSV: t, the state, then the head kinematics and joint efforts."""
    cols = result.columns()
    for i, name in enumerate(solvers.JOINT_NAMES):
        cols[f'effort_{name}'] = result.effort[:, i]
    data = np.column_stack(list(cols.values()))
    if path == '-':
        np.savetxt(sys.stdout, data, delimiter=',', header=','.join(cols), comments='',
                   fmt='%.12g')
        return
    try:
        np.savetxt(path, data, delimiter=',', header=','.join(cols), comments='', fmt='%.12g')
    except OSError as error:
        raise HeadneckError(f'cannot write {path}: {error.strerror}') from None


def metrics_document(dense):
    """
    Return the JSON document of ``--metrics-json`` for a run_metrics.DenseMetrics.

    The metrics at the top level (non-finite values as null), then ``units`` ({key: unit})
    and ``solution`` (outcome, the time span, the dense grid's points and bisection rounds).
    """
    doc = {key: (value if math.isfinite(value) else None)
           for key, value in dense.values.items()}
    doc['units'] = dict(run_metrics.UNITS)
    doc['solution'] = {'outcome': dense.outcome.name.lower(), 't_start_s': dense.t_start,
                       't_end_s': dense.t_end, 't_stop_s': dense.t_stop,
                       'points': dense.points, 'rounds': dense.rounds}
    return doc


def write_metrics(path, dense):
    """Write the ``--metrics-json`` document of a DenseMetrics to ``path``."""
    try:
        with open(path, 'w') as stream:
            json.dump(metrics_document(dense), stream, indent=2, allow_nan=False)
            stream.write('\n')
    except OSError as error:
        raise HeadneckError(f'cannot write {path}: {error.strerror}') from None


def main(args):
    if not (args.t_end > 0 and args.rate > 0):
        raise HeadneckError(f'--t-end ({args.t_end}) and --rate ({args.rate}) must be > 0')
    if args.t_end * args.rate > 1e7:
        raise HeadneckError(f'--t-end x --rate = {args.t_end * args.rate:g} samples: at most 1e7')
    if args.output is None and args.metrics_json is None:
        raise HeadneckError('nothing to write: give -o OUT.csv and/or --metrics-json FILE')
    run, impact = run_case(args)
    log = sys.stderr if args.output == '-' else sys.stdout
    failed = None
    if args.output is not None:
        result = solvers.solve(run, impact, args.t_end, args.rate)
        write_csv(args.output, result)
        print(f'{result.method}: {result.t.size} samples to {args.output}, {result.steps} '
              f'steps, {result.fallbacks} RK4 fallbacks, outcome '
              f'{result.outcome.name.lower()}', file=log)
        if not result.success:
            failed = (result.t[-1] if result.t.size else 0.0, result.outcome)
    if args.metrics_json is not None:
        dense = run_metrics.dense_metrics(run, impact, args.t_end)
        write_metrics(args.metrics_json, dense)
        print(f'metrics of the dense solution ({dense.points} instants) to '
              f'{args.metrics_json}: HIC15 {dense.values["hic15"]:.5g}, BrIC '
              f'{dense.values["bric"]:.5g}, Nij {dense.values["nij"]:.5g}', file=log)
        if not dense.success and failed is None:
            failed = (dense.t_stop, dense.outcome)
    if failed is not None:
        print(f'headneck simulate: warning: integration stopped at t={failed[0]:.6g} s '
              f'({failed[1].name.lower()})', file=sys.stderr)
        return 1
    return 0
