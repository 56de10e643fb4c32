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

"""colcon build of the package in a temporary workspace: where ``ros2 run`` looks for things."""

import os
import shutil
import subprocess
import sys
import sysconfig

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COLCON = os.path.join(os.path.dirname(sys.executable), 'colcon')
EXECUTABLES = ('headneck', 'simulator', 'load_input', 'recorder')
IGNORE = shutil.ignore_patterns('.venv', '.git', 'build', 'install', 'log', '__pycache__',
                                '*.egg-info', '.pytest_cache', 'tmp')


@pytest.mark.skipif(not os.path.exists(COLCON), reason='colcon is not installed')
def test_colcon_build_installs_executables_config_and_index(tmp_path):
    shutil.copytree(REPO, tmp_path / 'src' / 'headneck_ros', ignore=IGNORE)
    build = subprocess.run([COLCON, 'build', '--base-paths', 'src'], cwd=tmp_path,
                           capture_output=True, text=True, timeout=240)
    assert build.returncode == 0, build.stdout + build.stderr
    prefix = tmp_path / 'install' / 'headneck_ros'
    share = prefix / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'headneck_ros').exists()
    assert (share / 'headneck_ros' / 'package.xml').exists()
    assert (share / 'headneck_ros' / 'config' / 'headneck.yaml').exists()
    assert (share / 'headneck_ros' / 'launch' / 'headneck.launch.py').exists()
    version = sysconfig.get_python_version()
    env = dict(os.environ, PYTHONPATH=str(prefix / 'lib' / f'python{version}' /
                                          'site-packages'))
    # What `ros2 run headneck_ros NAME` does: the package prefix from the ament index, then
    # lib/<package>/NAME.
    lookup = subprocess.run(
        [sys.executable, '-c', 'from ament_index_python.packages import get_package_prefix; '
                               "print(get_package_prefix('headneck_ros'))"],
        env=dict(env, AMENT_PREFIX_PATH=str(prefix)), capture_output=True, text=True,
        timeout=30)
    assert lookup.returncode == 0 and lookup.stdout.strip() == str(prefix), lookup.stderr
    for name in EXECUTABLES:
        exe = prefix / 'lib' / 'headneck_ros' / name
        assert os.access(exe, os.X_OK), name
        run = subprocess.run([str(exe), '--help'], env=env, capture_output=True, text=True,
                             timeout=30)
        assert run.returncode == 0 and 'usage' in run.stdout.lower(), (name, run.stderr)
