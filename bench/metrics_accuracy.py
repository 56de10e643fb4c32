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
Accuracy of the dense metrics and bias of sampled ones (README, "Injury metrics").

``python bench/metrics_accuracy.py``: for the default impact (400 N half-sine at the head COM,
default parameters, 1 s) of 3 ms and 10 ms, run_metrics.dense_metrics against the same with a
100 times tighter bisection tolerance (the "very dense" grid), and the metrics of the 1 kHz
samples against the dense ones; the grid sizes and the time of one dense_metrics call.
``python bench/metrics_accuracy.py BAG``: a recorded run (``make demo`` writes one): its
``headneck analyze`` metrics, replayed and sampled, against dense_metrics of the impact its
``load_input/impact`` command named (load_input's default shape, a half-sine at the head COM,
of the recorded duration), at the recorded pulse start, over the recorded span.
"""

import sys
import time

from headneck_ros import analysis, dense_grid, loads, params, run_metrics, solvers
from headneck_ros.bag import read_bag


def _relative(a, b):
    if a is None or b is None:
        return float('nan')
    return (a - b) / abs(b) if b else a - b


def _worst(values, reference, keys=run_metrics.METRIC_KEYS):
    return max((abs(_relative(values[k], reference[k])), k) for k in keys)


def pulses():
    run = params.RunParams()
    for duration in (0.003, 0.010):
        impact = [loads.Impact(duration=duration)]
        start = time.perf_counter()
        dense = run_metrics.dense_metrics(run, impact, 1.0)
        elapsed = time.perf_counter() - start
        tight = run_metrics.dense_metrics(run, impact, 1.0, rtol=dense_grid.DENSE_RTOL / 100)
        sampled = run_metrics.result_metrics(solvers.solve(run, impact, 1.0, 1000.0))
        error, key = _worst(dense.values, tight.values)
        hic = abs(_relative(dense.values['hic15'], tight.values['hic15']))
        print(f'{duration * 1e3:g} ms half-sine: dense {dense.points} instants in '
              f'{elapsed:.2f} s, very dense {tight.points}; worst |dense / very dense - 1| = '
              f'{error:.1e} ({key}), HIC15 {hic:.1e}')
        bias = ', '.join(f'{k} {_relative(sampled[k], dense.values[k]):+.2%}'
                         for k in ('hic15', 'a3ms', 'damage', 'peak_head_alpha',
                                   'peak_head_accel_g'))
        print(f'  1 kHz samples against dense: {bias}')


def bag(path):
    b = read_bag(path)
    result = analysis.analyze(b)
    m = result['metrics']
    command = result['impact_commands'][0]
    impact = loads.Impact(force=(command['force_x_n'], command['force_z_n']),
                          moment=command['torque_y_nm'], start=result['input_start_stamp_s'],
                          duration=result['input_duration_s'])
    dense = run_metrics.dense_metrics(params.from_flat_known(b.params), [impact],
                                      result['t_end_s'], result['t_start_s'])
    print(f'{path}: metrics from {m["method"]}; impact {impact.force[0]:g} N, '
          f'{impact.duration * 1e3:g} ms at {impact.start:.6f} s')
    if m['replayed']:
        error, key = _worst(m['replayed'], dense.values)
        print(f'  replayed against dense: worst {error:.1e} ({key})')
    keys = [k for k in run_metrics.METRIC_KEYS if m['sampled'][k] is not None]
    print('  sampled against dense: ' + ', '.join(
        f'{k} {_relative(m["sampled"][k], dense.values[k]):+.2%}' for k in keys))


def main():
    if len(sys.argv) > 1:
        for path in sys.argv[1:]:
            bag(path)
    else:
        pulses()


if __name__ == '__main__':
    main()
