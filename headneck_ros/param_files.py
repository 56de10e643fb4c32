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
ROS 2 parameter files: the ``node: ros__parameters: ...`` layout of config/headneck.yaml.

Reads a file into the flat dotted names of :mod:`headneck_ros.params` (``model.head_mass``)
and writes RunParams back in the same layout, for the nodes (``--ros-args --params-file``), the
``headneck`` commands (``--params FILE``) and the parameters stored with a recorded run.
"""

from headneck_ros.errors import HeadneckError
from headneck_ros.params import from_flat, GROUPS
import yaml


def flatten(tree, prefix=''):
    """
    Turn a nested parameter dict into a flat one with dotted names.

    Parameters
    ----------
    tree : dict
        Nested dict such as ``{'model': {'head_mass': 4.0}}``.
    prefix : str
        Name prefix of the level.

    Returns
    -------
    dict
        ``{'model.head_mass': 4.0}``.

    """
    flat = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            flat.update(flatten(value, name + '.'))
        else:
            flat[name] = value
    return flat


def nest(flat, node='simulator'):
    """
    Turn a flat parameter dict into the ROS 2 parameter-file layout (the inverse of flatten).

    Parameters
    ----------
    flat : dict
        ``{'model.head_mass': 4.0, ...}``.
    node : str
        Node name of the top level.

    Returns
    -------
    dict
        ``{node: {'ros__parameters': {'model': {'head_mass': 4.0}}}}``, in the order of
        ``flat``.

    """
    tree = {}
    for name, value in flat.items():
        *parents, leaf = name.split('.')
        level = tree
        for part in parents:
            level = level.setdefault(part, {})
        level[leaf] = value
    return {node: {'ros__parameters': tree}}


def read_yaml(path, what):
    """
    Return the YAML tree of the file ``path``; a one-line HeadneckError naming ``what`` if not.

    ``what`` names the kind of file in the error ('parameter file', 'distribution file').
    """
    try:
        with open(path, encoding='utf-8') as stream:
            return yaml.safe_load(stream)
    except (OSError, UnicodeDecodeError) as error:
        reason = getattr(error, 'strerror', None) or str(error)
        raise HeadneckError(f'cannot read {what} {path}: {reason}') from None
    except yaml.YAMLError as error:
        raise HeadneckError(f'{what} {path} is not valid YAML: '
                            f'{str(error).splitlines()[0]}') from None


def read_file(path, node='simulator'):
    """
    Read the parameters of one node of a ROS 2 parameter file as a flat dict.

    Parameters
    ----------
    path : str or pathlib.Path
        A file in the layout ``node: ros__parameters: ...``.
    node : str or None
        The node; None takes the file's first node.

    Returns
    -------
    dict
        Flat dotted names to values (:func:`flatten`), unvalidated.

    Raises
    ------
    HeadneckError
        The file is unreadable, not YAML or has no such section (one line, naming the file).

    """
    tree = read_yaml(path, 'parameter file')
    try:
        if node is None:
            node = next(iter(tree))
        return flatten(tree[node]['ros__parameters'])
    except (KeyError, TypeError, StopIteration, AttributeError):
        raise HeadneckError(f'parameter file {path} has no "{node or "<node>"}: '
                            'ros__parameters:" section') from None


def load_file(path, node='simulator', base=None):
    """
    Read a ROS 2 parameter file (``node: ros__parameters: ...``) into RunParams.

    Only the ``model``, ``initial`` and ``solver`` groups are read here; the node's other
    parameters (publish_rate, ...) are returned in the second element as a flat dict.
    """
    flat = read_file(path, node)
    run = {k: v for k, v in flat.items() if k.partition('.')[0] in GROUPS}
    rest = {k: v for k, v in flat.items() if k not in run}
    return from_flat(run, base), rest


def to_yaml(run, node='simulator', extra=None):
    """Return the ROS 2 parameter-file text of ``run`` (the layout of config/headneck.yaml)."""
    return yaml.safe_dump(nest({**run.to_flat(), **(extra or {})}, node), sort_keys=False)
