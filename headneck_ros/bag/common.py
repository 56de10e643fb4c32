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
Names, constants and helpers shared by the bag modules: typestore, file names, metadata, params.

rosbag2 metadata (the ``rosbag2_bagfile_information`` mapping) is parsed by
:func:`parse_metadata` only, from ``metadata.yaml`` (:func:`read_metadata`) or from the copy
embedded in a storage file.

Run parameters are stored in a bag twice: as the YAML text of the flat dict
(``{'model.head_mass': 4.0}``) in the rosbag2 ``custom_data`` under :data:`PARAMS_KEY`
(``metadata.yaml`` and the metadata embedded in each storage file), and by the recorder as
``params.yaml`` in the ROS parameter-file layout (``simulator: ros__parameters: model: ...``),
written and read by :mod:`headneck_ros.params`.
"""

from dataclasses import dataclass
import functools
import os
from pathlib import Path
import re

from headneck_ros import param_files
from headneck_ros.errors import BagError, HeadneckError
import numpy as np
from rosbags.rosbag2 import StoragePlugin
from rosbags.typesys import get_typestore, Stores
import yaml

INFO_KEY = 'rosbag2_bagfile_information'
"""Top-level key of ``metadata.yaml``."""

JOINT_STATE = 'sensor_msgs/msg/JointState'
TWIST_STAMPED = 'geometry_msgs/msg/TwistStamped'
ACCEL_STAMPED = 'geometry_msgs/msg/AccelStamped'
WRENCH_STAMPED = 'geometry_msgs/msg/WrenchStamped'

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
    replace_text(Path(folder) / PARAMS_FILE,
                 yaml.safe_dump(_plain(param_files.nest(flat)), sort_keys=True))


def parse_metadata(text):
    """
    Parse rosbag2 metadata YAML into its ``rosbag2_bagfile_information`` mapping.

    ``metadata.yaml`` holds the mapping under that key; the copy embedded in a storage file
    (MCAP metadata record ``rosbag2``, sqlite3 ``metadata`` table) is the bare mapping. Both
    are accepted.

    Parameters
    ----------
    text : str
        The YAML text.

    Returns
    -------
    dict
        The mapping.

    Raises
    ------
    BagError
        Not valid YAML (the message gives the problem and its line), or not a mapping.

    """
    try:
        loaded = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        problem = getattr(error, 'problem', None) or one_line(error)
        raise BagError(f'not valid YAML ({problem}{where})') from None
    if isinstance(loaded, dict) and INFO_KEY in loaded:
        loaded = loaded[INFO_KEY]
    if not isinstance(loaded, dict):
        raise BagError(f'not a rosbag2 metadata mapping ({INFO_KEY})')
    return loaded


def read_metadata(path):
    """
    Read a ``metadata.yaml`` file (:func:`parse_metadata`).

    Parameters
    ----------
    path : pathlib.Path
        The file.

    Returns
    -------
    dict
        The ``rosbag2_bagfile_information`` mapping.

    Raises
    ------
    BagError
        The file is unreadable or not rosbag2 metadata (the message does not name the file).

    """
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise BagError(f'unreadable ({one_line(error)})') from None
    return parse_metadata(text)


def custom_data(info):
    """
    Return the ``custom_data`` of a bag's metadata as a dict of str (empty if it has none).

    Parameters
    ----------
    info : dict
        The ``rosbag2_bagfile_information`` mapping.

    Returns
    -------
    dict
        Its custom data.

    """
    custom = info.get('custom_data') or {}
    return {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}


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
    return custom_data(info).get(PARAMS_KEY)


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
        text = custom_params_text(read_metadata(path / METADATA_FILE))
        if text is not None:
            return params_from_yaml(text)
    except BagError:
        pass
    try:
        return param_files.read_file(path / PARAMS_FILE, node=None)
    except HeadneckError:
        return None
