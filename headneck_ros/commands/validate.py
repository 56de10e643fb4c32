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

"""``headneck validate``: the paper's Tables 2-4 comparison, DTM against RK4, both variants."""

from headneck_ros import plots, validation
import numpy as np


def add_arguments(parser):
    parser.add_argument('--plot', metavar='OUT.png', default='validate.png',
                        help='plot of the DTM and RK4 histories (default validate.png)')


def main(args):
    print(validation.__doc__.strip().split('\n\n')[1].replace('\n', ' '))
    series = {}
    for variant in ('full', 'published'):
        tables, _, _ = validation.compare_tables(variant)
        print(f'\n== variant {variant}: DTM (multi-step, tol 1e-12) vs RK4 '
              f'(h = {validation.RK4_STEP:g} s) ==')
        for name, (dtm, rk4) in tables.items():
            print(validation.format_table(name, validation.TABLE_TIMES, dtm, rk4))
        dense = np.linspace(0.0, 10.0, 1001)
        _, dtm_res, rk4_res = validation.compare_tables(variant, dense)
        for label, res in (('DTM', dtm_res), ('RK4', rk4_res)):
            series[f'{variant} {label}'] = {name: (res.t, res.x[:, i]) for i, name in
                                            enumerate(('xi (rad)', 'psi (rad)', 'chi (m)'))}
    plots.plot_histories(args.plot, series, 'Tables 2-4 case: DTM and RK4')
    print(f'\nplot: {args.plot}')
    return 0
