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
``headneck study``: one parameter at several values, or the paper's studies with a report.

``headneck study PARAM --values V [V ...] -o DIR`` writes DIR/study.csv and DIR/study.png
(headneck_ros.study); ``headneck study --paper -o DIR`` runs the studies of the paper's claims
and writes their figures, CSVs and DIR/REPORT.md (headneck_ros.paper_report).
"""

import pathlib
import shlex
import sys

from headneck_ros import paper_claims, paper_report, run_keys, run_metrics, study
from headneck_ros.commands import run_options
from headneck_ros.errors import HeadneckError

SUMMARY = ('peak_head_alpha', 'peak_head_omega', 'peak_xi', 'peak_psi', 'peak_chi', 'hic15')
"""The metrics printed per value (the CSV has them all)."""


def add_arguments(parser):
    parser.add_argument('param', nargs='?', metavar='PARAM',
                        help='what to vary: a run parameter (model.body_mass; name[i] for an '
                             'element of an array, model.stiffness[0]), an impact key '
                             f'({", ".join(run_keys.IMPACT_KEYS)}), activation or '
                             'posture[i] (joint i held there before the impact)')
    parser.add_argument('--values', nargs='+', metavar='V', help='the values of PARAM')
    parser.add_argument('--paper', action='store_true',
                        help="run every study of the paper's Figs 8-15 and its discussion, "
                             'and write DIR/REPORT.md')
    parser.add_argument('--only', nargs='+', metavar='CLAIM',
                        help='with --paper: only these claims '
                             f'({", ".join(c.name for c in paper_claims.CLAIMS)})')
    parser.add_argument('--report', metavar='FILE',
                        help='with --paper: the report file (default DIR/REPORT.md); its '
                             'links are relative to it')
    run_options.add_run_arguments(parser)
    run_options.add_impact_arguments(parser)
    parser.add_argument('--t-end', type=run_options.positive_float, default=1.0,
                        help='end of each run, s (default 1)')
    parser.add_argument('-o', '--output', metavar='DIR', required=True,
                        help='directory to write (created)')


def _print_run(key, run):
    units = {m: '' if u == '1' else f' {u}' for m, u in run_metrics.UNITS.items()}
    text = ', '.join(f'{m} {run.metrics.values[m]:.4g}{units[m]}' for m in SUMMARY)
    print(f'{study.label(key, run.value)}: {text}; {run.outcome}')


def _paper(args):
    if args.param or args.values:
        raise HeadneckError('--paper takes no PARAM or --values')
    try:
        claims = paper_claims.by_name(args.only)
    except KeyError as error:
        raise HeadneckError(f'--only: unknown claim {error.args[0]}: expected '
                            f'{", ".join(c.name for c in paper_claims.CLAIMS)}') from None
    base = run_options.base_case(args)
    line = 'headneck ' + ' '.join(shlex.quote(a) for a in args.argv) \
        if getattr(args, 'argv', None) else f'headneck study --paper -o {args.output}'
    report, results = paper_report.write_report(
        args.output, args.report, claims, base, line, progress=lambda text: print(text))
    for claim, _, verdict, _ in results:
        print(f'{claim.name}: {verdict}')
    print(f'wrote {report}')
    failed = [c.name for c, s, _, _ in results if not s.success]
    if failed:
        print(f'headneck study: warning: a run stopped early in {", ".join(failed)}',
              file=sys.stderr)
        return 1
    return 0


def main(args):
    if args.paper:
        return _paper(args)
    if not args.param or not args.values:
        raise HeadneckError('give PARAM and --values V [V ...], or --paper')
    if args.only or args.report:
        raise HeadneckError('--only and --report go with --paper')
    key = run_keys.parse_key(args.param)
    values = [run_keys.parse_value(key, v) for v in args.values]
    base = run_options.base_case(args)
    outdir = pathlib.Path(args.output)
    try:
        outdir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise HeadneckError(f'cannot create {outdir}: {error.strerror}') from None
    result = study.run_study(key, values, base, args.t_end)
    for run in result.runs:
        _print_run(key, run)
    study.write_csv(outdir / 'study.csv', result)
    study.plot_study(outdir / 'study.png', result)
    print(f'wrote {outdir / "study.csv"} and {outdir / "study.png"}')
    failed = [study.label(key, r.value) for r in result.runs if not r.success]
    if failed:
        print(f'headneck study: warning: the run stopped early at {", ".join(failed)} (its '
              'metrics cover the part solved; see the outcome column)', file=sys.stderr)
        return 1
    return 0
