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
The package's shape: the colcon build, the dependencies package.xml declares, the import rooms.

The build shows where ``ros2 run`` looks for things; the declaration test reads every import of
the package (exec_depend) and of its tests (test_depend) and looks for its rosdep key; the room
test checks the import directions of the README's "Architecture".
"""

import ast
import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig
import xml.etree.ElementTree as ElementTree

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


# Imported module -> the package.xml key that provides it (rosdep keys from ros/rosdistro:
# rosdep/python.yaml; ROS packages by name).
KEYS = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'numba': 'python3-numba',
    'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib', 'rosbags': 'python3-rosbags-pip',
    'PIL': 'python3-pil', 'pandas': 'python3-pandas', 'tqdm': 'python3-tqdm',
    'dask': 'python3-dask-pip', 'distributed': 'python3-distributed-pip',
    'pyarrow': 'python3-pyarrow-pip', 'SALib': 'python3-salib-pip',
    'rclpy': 'rclpy', 'rcl_interfaces': 'rcl_interfaces', 'std_msgs': 'std_msgs',
    'std_srvs': 'std_srvs', 'sensor_msgs': 'sensor_msgs', 'geometry_msgs': 'geometry_msgs',
    'diagnostic_msgs': 'diagnostic_msgs', 'visualization_msgs': 'visualization_msgs',
    'rosgraph_msgs': 'rosgraph_msgs', 'ament_index_python': 'ament_index_python',
    'launch': 'launch', 'launch_ros': 'launch_ros',
    'pytest': 'python3-pytest', 'hypothesis': 'python3-hypothesis', 'sympy': 'python3-sympy',
    'mpmath': 'python3-mpmath',
    'mcap': 'mcap-ros2-support', 'mcap_ros2': 'mcap-ros2-support',
    'ament_copyright': 'ament_copyright', 'ament_flake8': 'ament_flake8',
    'ament_pep257': 'ament_pep257',
}
# Imports of the tests that are the tests' own modules.
LOCAL = {'headneck_ros', 'ros_helpers', 'fakes', 'test_recover', 'pub_joint_states'}


def _imports(paths):
    found = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found.update(alias.name.split('.')[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                found.add(node.module.split('.')[0])
    return {name for name in found if name not in sys.stdlib_module_names} - LOCAL


def test_package_xml_declares_every_import():
    root = pathlib.Path(REPO)
    declared = {}
    for element in ElementTree.parse(root / 'package.xml').getroot():
        declared.setdefault(element.tag, set()).add((element.text or '').strip())
    runtime = _imports([*(root / 'headneck_ros').rglob('*.py'), *(root / 'launch').glob('*.py')])
    tests = _imports((root / 'test').glob('*.py')) - runtime
    assert runtime | tests <= set(KEYS), 'add the new import to KEYS and package.xml'
    assert {KEYS[name] for name in runtime} <= declared['exec_depend']
    assert {KEYS[name] for name in tests} <= declared['exec_depend'] | declared['test_depend']


ROS = ('rclpy', 'rcl_interfaces', 'std_msgs', 'std_srvs', 'sensor_msgs', 'geometry_msgs',
       'diagnostic_msgs', 'visualization_msgs', 'rosgraph_msgs', 'launch', 'launch_ros')


def _package_imports(path):
    """Return the dotted names a module imports; ``from headneck_ros import x`` gives both."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            found.add(node.module)
            found.update(f'{node.module}.{alias.name}' for alias in node.names)
    return found


def test_imports_run_one_way():
    """The core and bag/ import no ROS, node or command; bag/ only params, files, errors."""
    package = pathlib.Path(REPO) / 'headneck_ros'
    outside = ('headneck_ros.nodes', 'headneck_ros.commands', 'headneck_ros.cli') + ROS
    for path in package.rglob('*.py'):
        room = path.relative_to(package).parts[0]
        if room in ('nodes', 'commands', 'cli.py'):
            continue
        imports = _package_imports(path)
        wrong = {name for name in imports if name.split('.')[0] in ROS
                 or any(name == o or name.startswith(o + '.') for o in outside)}
        assert not wrong, (path.name, wrong)
        if room == 'bag':
            modules = {'.'.join(name.split('.')[:2]) for name in imports
                       if name.startswith('headneck_ros.')}
            assert modules - {'headneck_ros.bag'} <= {'headneck_ros.params',
                                                      'headneck_ros.param_files',
                                                      'headneck_ros.errors'}, (path, modules)
