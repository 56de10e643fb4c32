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
The Fast DDS XML profile of the nodes (config/fastdds.xml), used unless the user set one.

ROS-free: it only sets an environment variable, which Fast DDS reads when the process creates
its first DDS participant (with the first node), so call :func:`use_default_profile` before
``rclpy.init()`` or at least before the first node. Fast DDS 2.14 (ROS 2 Jazzy) reads
``FASTRTPS_DEFAULT_PROFILES_FILE``; ``FASTDDS_DEFAULT_PROFILES_FILE`` is the Fast DDS 3 name.
A user who set either keeps it: the shipped profile is then not loaded.
"""

import os
from pathlib import Path

PACKAGE = 'headneck_ros'
PROFILE_NAME = 'fastdds.xml'
# What Fast DDS 2.14 reads, then the Fast DDS 3 name; a user-set value of either is kept.
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def profile_path():
    """
    Return the path of the shipped profile, or None when it cannot be found.

    Looked up in the source tree (also through a ``--symlink-install``), then in
    ``share/headneck_ros/config`` of the install prefix (colcon build, pip), then through the
    ament index.

    Returns
    -------
    str or None
        Absolute path of config/fastdds.xml.

    """
    here = Path(__file__)
    candidates = [here.resolve().parents[2] / 'config' / PROFILE_NAME]
    if len(here.parents) > 5:
        # <prefix>/lib/pythonX.Y/site-packages/headneck_ros/nodes/dds.py
        candidates.append(here.parents[5] / 'share' / PACKAGE / 'config' / PROFILE_NAME)
    for path in candidates:
        if path.is_file():
            return str(path.resolve())
    try:
        from ament_index_python.packages import get_package_share_directory
        path = Path(get_package_share_directory(PACKAGE)) / 'config' / PROFILE_NAME
    except (ImportError, LookupError, OSError, ValueError):
        # Not installed, no ament index (AMENT_PREFIX_PATH unset: OSError) or not in it.
        return None
    return str(path.resolve()) if path.is_file() else None


def use_default_profile(env=os.environ):
    """
    Point Fast DDS at the shipped profile unless the user chose a profiles file.

    Parameters
    ----------
    env : MutableMapping, optional
        The environment to update (default os.environ, which Fast DDS reads).

    Returns
    -------
    str or None
        The profile path set, or None when the user set one of PROFILE_VARIABLES (even
        empty) or the shipped file was not found; ``env`` is then unchanged.

    """
    if any(name in env for name in PROFILE_VARIABLES):
        return None
    path = profile_path()
    if path is not None:
        env[PROFILE_VARIABLES[0]] = path
    return path


_RESERVED = {}   # domain id -> the open lock file that holds it


def reserve_domain(first, last):
    """
    Return a ROS domain id in [first, last) that no other process of this package holds.

    For the private domains of ``headneck demo``, the benchmarks and the tests, which may run at
    the same time on one machine: two runs on one domain would see each other's nodes. The
    claim is an exclusive ``flock`` on ``headneck_ros_domain_<id>.lock`` in the temporary
    directory, held until the process exits (the kernel drops it then, even after a crash).
    The search starts at an offset from the process id, so concurrent processes rarely try the
    same file first.

    Raises
    ------
    RuntimeError
        Every domain of the range is held.

    """
    import fcntl
    import tempfile
    size = last - first
    for i in range(size):
        domain = first + (os.getpid() + i) % size
        if domain in _RESERVED:
            continue
        path = Path(tempfile.gettempdir()) / f'headneck_ros_domain_{domain}.lock'
        stream = open(path, 'a')
        try:
            fcntl.flock(stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            stream.close()
            continue
        _RESERVED[domain] = stream
        return domain
    raise RuntimeError(f'every ROS domain in [{first}, {last}) is held by another process')
