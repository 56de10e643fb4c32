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
Names, constants and helpers shared by the bag modules: typestore, file names, run parameters.

Run parameters are stored in a bag twice: as the YAML text of the flat dict
(``{'model.head_mass': 4.0}``) in the rosbag2 ``custom_data`` under :data:`PARAMS_KEY`
(``metadata.yaml`` and the metadata embedded in each storage file), and by the recorder as
``params.yaml`` in the ROS parameter-file layout (``simulator: ros__parameters: model: ...``).
"""

from dataclasses import dataclass
import functools
import os
from pathlib import Path
import re

from headneck_ros.errors import BagError
from headneck_ros.params import flatten
import numpy as np
from rosbags.rosbag2 import StoragePlugin
from rosbags.typesys import get_typestore, Stores
import yaml

JOINT_NAMES = ('neck_flexion', 'head_flexion', 'torso_translation')
"""Joint names of ``joint_states``, in the order (xi, psi, chi)."""

JOINT_STATE = 'sensor_msgs/msg/JointState'
TWIST_STAMPED = 'geometry_msgs/msg/TwistStamped'
ACCEL_STAMPED = 'geometry_msgs/msg/AccelStamped'

PARAMS_KEY = 'headneck.params'
"""``custom_data`` key of the run parameters (YAML text of the flat parameter dict)."""

PARAMS_FILE = 'params.yaml'
METADATA_FILE = 'metadata.yaml'

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
"""rosbags storage plugin of each storage identifier."""

SUFFIXES = {'mcap': '.mcap', 'sqlite3': '.db3'}
"""File suffix of each storage identifier."""

STORAGE_OF_SUFFIX = {suffix: storage for storage, suffix in SUFFIXES.items()}

MCAP_MAGIC = b'\x89MCAP0\r\n'
SQLITE_MAGIC = b'SQLite format 3\x00'


@functools.lru_cache(maxsize=1)
def typestore():
    """
    Return the ROS 2 Jazzy typestore of rosbags (built once, shared).

    :func:`headneck_ros.bag.messages.message_definition` registers further types in it.

    Returns
    -------
    rosbags.typesys.store.Typestore
        The typestore holding the Jazzy standard messages.

    """
    return get_typestore(Stores.ROS2_JAZZY)


@dataclass(frozen=True)
class RawMessage:
    """One serialised message: topic, type, bag log time (ns) and CDR bytes."""

    topic: str
    msgtype: str
    log_time: int
    data: bytes


def one_line(error):
    """Return an exception's text on one line (its type name if it has no text)."""
    text = ' '.join(str(error).split())
    return text or type(error).__name__


def natural_key(path):
    """Sort key of a path by name with digit runs compared as numbers (``x_2`` < ``x_10``)."""
    return [int(s) if s.isdigit() else s for s in re.split(r'(\d+)', path.name)]


def replace_text(path, text):
    """Write a file atomically: a temporary file next to it, then ``os.replace``."""
    path = Path(path)
    tmp = path.with_name(path.name + '.tmp')
    tmp.write_text(text)
    os.replace(tmp, path)


# --------------------------------------------------------------------------------------------
# Run parameters


def params_yaml(params):
    """
    Serialise a flat parameter dict to the YAML text stored under :data:`PARAMS_KEY`.

    Parameters
    ----------
    params : dict
        Flat ROS-style parameter names to values, e.g. ``{'model.head_mass': 4.0}``.

    Returns
    -------
    str
        YAML text (keys sorted, tuples and numpy values as plain lists and numbers).

    """
    return yaml.safe_dump(_plain(dict(params)), sort_keys=True, default_flow_style=None)


def params_from_yaml(text):
    """
    Parse the YAML text of :func:`params_yaml` back into a flat dict.

    Parameters
    ----------
    text : str
        YAML text of a mapping.

    Returns
    -------
    dict
        The flat parameter dict.

    Raises
    ------
    BagError
        The text is not YAML of a mapping.

    """
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise BagError(f'run parameters are not valid YAML: {one_line(error)}') from None
    if not isinstance(value, dict):
        raise BagError('run parameters are not a YAML mapping')
    return value


def _plain(value):
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def nest_params(flat, node='simulator'):
    """
    Turn a flat parameter dict into the ROS parameter-file layout.

    Parameters
    ----------
    flat : dict
        ``{'model.head_mass': 4.0, ...}``.
    node : str
        Node name of the top level.

    Returns
    -------
    dict
        ``{node: {'ros__parameters': {'model': {'head_mass': 4.0}}}}``.

    """
    tree = {}
    for name, value in sorted(flat.items()):
        *parents, leaf = name.split('.')
        level = tree
        for part in parents:
            level = level.setdefault(part, {})
        level[leaf] = value
    return {node: {'ros__parameters': tree}}


def write_params_file(folder, flat):
    """
    Write ``params.yaml`` (ROS parameter-file layout) into a bag folder atomically.

    Parameters
    ----------
    folder : str or pathlib.Path
        Bag folder.
    flat : dict
        Flat parameter dict.

    """
    replace_text(Path(folder) / PARAMS_FILE, yaml.safe_dump(_plain(nest_params(flat)),
                                                            sort_keys=True))


def read_params_file(path):
    """
    Read a ``params.yaml`` in the ROS layout (first node's ``ros__parameters``) as a flat dict.

    Parameters
    ----------
    path : pathlib.Path
        The file.

    Returns
    -------
    dict
        The flat parameter dict.

    Raises
    ------
    OSError, yaml.YAMLError, AttributeError, KeyError, TypeError, StopIteration
        The file is unreadable or not in that layout.

    """
    tree = yaml.safe_load(path.read_text())
    return flatten(next(iter(tree.values()))['ros__parameters'])


def custom_params_text(info):
    """
    Return the run-parameter YAML text in a bag's metadata, or None.

    Parameters
    ----------
    info : dict
        The ``rosbag2_bagfile_information`` mapping.

    Returns
    -------
    str or None
        ``custom_data[PARAMS_KEY]`` if present.

    """
    custom = info.get('custom_data') or {}
    if isinstance(custom, dict) and PARAMS_KEY in custom:
        return custom[PARAMS_KEY]
    return None


def load_params(path):
    """
    Return the run parameters stored in a bag folder, as a flat dict.

    ``metadata.yaml`` custom data first, else ``params.yaml``.

    Parameters
    ----------
    path : str or pathlib.Path
        Bag folder.

    Returns
    -------
    dict or None
        The flat parameter dict, or None if the bag stores none.

    """
    path = Path(path)
    try:
        meta = yaml.safe_load((path / METADATA_FILE).read_text())
        text = custom_params_text(meta['rosbag2_bagfile_information'])
        flat = yaml.safe_load(text) if text is not None else None
        if isinstance(flat, dict):
            return flat
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        pass
    try:
        return read_params_file(path / PARAMS_FILE)
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError, StopIteration):
        return None
