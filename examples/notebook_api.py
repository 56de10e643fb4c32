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
A worked example of the Python API, as a notebook would use it (README "Python API").

Run it with ``.venv/bin/python examples/notebook_api.py``: it simulates an impact, prints its
metrics, then runs a tiny study of the head-neck joint's damping by hand.
"""

import headneck_ros


def main():
    # One run: an 800 N, 15 ms haversine 2 cm in front of the head axis, 0.5 s.
    frame = headneck_ros.simulate({'impact.force_x': 800.0, 'impact.duration': 0.015,
                                   'impact.shape': 'haversine', 'impact.point_r': 0.02},
                                  t_end=0.5)
    print(f'{len(frame)} samples, columns {", ".join(frame.columns[:6])}, ...; '
          f'outcome {frame.attrs["outcome"]}')
    metrics, units = frame.attrs['metrics'], frame.attrs['units']
    for key in ('peak_head_alpha', 'peak_head_omega', 'hic15', 'bric', 'peak_neck_moment'):
        print(f'{key:>18} {metrics[key]:10.4g} {units[key]}')
    t_peak = frame['head_alpha'].abs().idxmax()
    print(f'head angular acceleration peaks at t = {t_peak:.4f} s')

    # A tiny study by hand: the head-neck joint's damping (the head's angular acceleration).
    print('model.damping[1]  peak_head_alpha  peak_psi')
    for damping in (0.1, 0.3, 0.9):
        run = headneck_ros.simulate({'model.damping[1]': damping}, t_end=0.3)
        m = run.attrs['metrics']
        print(f'{damping:16g} {m["peak_head_alpha"]:16.4g} {m["peak_psi"]:9.4g}')


if __name__ == '__main__':
    main()
