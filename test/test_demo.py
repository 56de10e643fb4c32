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
``headneck demo``: the main job, end to end in real processes over DDS.

Simulator, load_input and recorder run as separate processes on a private domain; the demo
injects the default impact over load_input's topic, follows joint_states, and analyses the bag.
"""

import subprocess
import sys

from headneck_ros import loads, params, solvers
from headneck_ros.bag import read_bag
import numpy as np


def test_demo_records_and_analyses_the_impact(tmp_path):
    result = subprocess.run([sys.executable, '-m', 'headneck_ros.cli', 'demo', '--output',
                             str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'Traceback' not in result.stderr
    out = result.stdout
    assert 'processes ended: recorder 0, load_input 0, simulator 0' in out
    # The peaks the demo follows equal the core solver's for the same impact.
    ref = solvers.solve(params.RunParams(), [loads.Impact(start=0.0)], 1.0, 1000)
    angle = np.abs(ref.x[:, 0] + ref.x[:, 1]).max()
    assert f'peak head angle (xi + psi): {angle:.4f} rad' in out
    omega = np.abs(ref.kinematics['head_omega']).max()
    assert f'peak head angular velocity: {omega:.3f} rad/s' in out
    assert 'HIC15' in out and 'BrIC' in out
    # The recorded bag holds every joint state the simulator published: no gap in the stamps.
    run, = tmp_path.iterdir()
    bag = read_bag(run / 'bag')
    stamps = np.round(bag.joint_states.t * 1000).astype(int)
    np.testing.assert_array_equal(np.diff(stamps), 1)
    assert bag.params['model.head_mass'] == 4.0
    assert (run / 'analysis.png').stat().st_size > 10_000
