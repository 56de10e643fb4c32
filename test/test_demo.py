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
``headneck demo``: the main job, end to end in real processes over DDS, several runs in a row.

Simulator, load_input and recorder run as separate processes on a private domain; the demo
waits for the recorder's confirmation, injects the default impact once over load_input's topic,
follows joint_states, analyses the bag and checks it. Races show up as "sometimes": the demo
runs RUNS times, and every run must exit 0 with a bag that holds the whole impact.
"""

import csv
import subprocess
import sys

from headneck_ros import loads, params, solvers
from headneck_ros.bag import read_bag
from mcap_ros2.reader import read_ros2_messages
import numpy as np
import pytest

pytestmark = pytest.mark.ros
RUNS = 3


def reference(live):
    """
    Return the core solver's answer for the default impact from the state at its start.

    ``live`` holds the followed joint states (t, q, u) from the impact's first sample: the head
    is not exactly at rest before it (the range-of-motion stops leave 4e-4 N m at upright).
    """
    initial = params.InitialState(tuple(live[0, 1:4]), tuple(live[0, 4:7]))
    return solvers.solve(params.RunParams(initial=initial), [loads.Impact(start=0.0)], 1.0, 1000)


@pytest.mark.parametrize('run', range(RUNS))
def test_demo_records_the_whole_impact(tmp_path, run):
    result = subprocess.run([sys.executable, '-m', 'headneck_ros.cli', 'demo', '--output',
                             str(tmp_path)], capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stderr.count('Traceback') == 0, result.stderr
    out = result.stdout
    assert 'processes ended: recorder 0, load_input 0, simulator 0' in out
    assert 'check: the bag covers the impact window' in out
    folder, = tmp_path.iterdir()
    bag = read_bag(folder / 'bag')
    with open(folder / 'joint_states.csv') as stream:
        live = np.array([[float(v) for v in row] for row in list(csv.reader(stream))[1:]])
    assert live.shape == (1001, 7)
    # The peaks the demo follows equal the core solver's for the same impact.
    expect = reference(live)
    angle = np.abs(expect.x[:, 0] + expect.x[:, 1]).max()
    assert f'peak head angle (xi + psi): {angle:.4f} rad' in out
    omega = np.abs(expect.kinematics['head_omega']).max()
    assert f'peak head angular velocity: {omega:.3f} rad/s' in out
    # The recorded numbers equal the live ones: every followed joint state is in the bag.
    index = {round(t * 1e6): i for i, t in enumerate(bag.joint_states.t)}
    rows = [index[round(t * 1e6)] for t in live[:, 0]]
    np.testing.assert_array_equal(bag.joint_states.position[rows], live[:, 1:4])
    np.testing.assert_array_equal(bag.joint_states.velocity[rows], live[:, 4:7])
    stamps = np.round(bag.joint_states.t * 1000).astype(int)
    np.testing.assert_array_equal(np.diff(stamps), 1)
    assert bag.params['model.head_mass'] == 4.0
    # An independent MCAP reader finds the whole pulse and one impact command.
    topics = {}
    for path in sorted((folder / 'bag').glob('*.mcap')):
        for msg in read_ros2_messages(str(path), topics=['/simulator/wrench',
                                                         '/load_input/impact']):
            topics.setdefault(msg.channel.topic, []).append(msg.ros_msg)
    assert len(topics['/load_input/impact']) == 1
    force = np.array([m.wrench.force.x for m in topics['/simulator/wrench']])
    assert force.size == 1001 and force.max() == pytest.approx(400.0)
    assert (folder / 'analysis.png').stat().st_size > 10_000
