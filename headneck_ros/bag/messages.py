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
Jazzy messages as rosbags typestore objects: builders, CDR serialisation, definitions.

The builders make the messages of the project-wide topics (``joint_states``, ``head_twist``,
``head_accel``, ``neck_load``) for tests and tools; :func:`message_definition` gives what a
rosbag2 writer stores with a topic (definition text and RIHS01 hash), for any type.
"""

import math
import os
from pathlib import Path
import sys

from headneck_ros.bag.common import (ACCEL_STAMPED, JOINT_STATE, TWIST_STAMPED, typestore,
                                     WRENCH_STAMPED)
from headneck_ros.errors import BagError
from headneck_ros.params import JOINT_NAMES
import numpy as np
from rosbags.typesys import get_types_from_msg


def _stamp(t):
    sec = math.floor(t)
    nanosec = int(round((t - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return typestore().types['builtin_interfaces/msg/Time'](sec=int(sec), nanosec=nanosec)


def _header(t, frame_id):
    return typestore().types['std_msgs/msg/Header'](stamp=_stamp(t), frame_id=frame_id)


def _vector3(values):
    x, y, z = (float(v) for v in values)
    return typestore().types['geometry_msgs/msg/Vector3'](x=x, y=y, z=z)


def joint_state(t, position, velocity, effort, names=JOINT_NAMES, frame_id='torso'):
    """
    Build a Jazzy ``sensor_msgs/msg/JointState`` (rosbags typestore object).

    Parameters
    ----------
    t : float
        header.stamp, s.
    position, velocity, effort : array_like, shape (k,)
        Joint values in the order of ``names`` (rad or m, rad/s or m/s, N m or N).
    names : sequence of str
        Joint names.
    frame_id : str
        header.frame_id.

    Returns
    -------
    object
        The message.

    """
    return typestore().types[JOINT_STATE](
        header=_header(t, frame_id), name=list(names),
        position=np.asarray(position, dtype=np.float64),
        velocity=np.asarray(velocity, dtype=np.float64),
        effort=np.asarray(effort, dtype=np.float64))


def twist_stamped(t, linear, angular, frame_id='world'):
    """
    Build a Jazzy ``geometry_msgs/msg/TwistStamped``.

    Parameters
    ----------
    t : float
        header.stamp, s.
    linear, angular : array_like, shape (3,)
        Linear (m/s) and angular (rad/s) velocity.
    frame_id : str
        header.frame_id.

    Returns
    -------
    object
        The message.

    """
    types = typestore().types
    twist = types['geometry_msgs/msg/Twist'](linear=_vector3(linear), angular=_vector3(angular))
    return types[TWIST_STAMPED](header=_header(t, frame_id), twist=twist)


def accel_stamped(t, linear, angular, frame_id='world'):
    """
    Build a Jazzy ``geometry_msgs/msg/AccelStamped``.

    Parameters
    ----------
    t : float
        header.stamp, s.
    linear, angular : array_like, shape (3,)
        Linear (m/s^2) and angular (rad/s^2) acceleration.
    frame_id : str
        header.frame_id.

    Returns
    -------
    object
        The message.

    """
    types = typestore().types
    accel = types['geometry_msgs/msg/Accel'](linear=_vector3(linear), angular=_vector3(angular))
    return types[ACCEL_STAMPED](header=_header(t, frame_id), accel=accel)


def wrench_stamped(t, force, torque, frame_id='head'):
    """
    Build a Jazzy ``geometry_msgs/msg/WrenchStamped``.

    Parameters
    ----------
    t : float
        header.stamp, s.
    force, torque : array_like, shape (3,)
        Force (N) and torque (N m).
    frame_id : str
        header.frame_id.

    Returns
    -------
    object
        The message.

    """
    types = typestore().types
    wrench = types['geometry_msgs/msg/Wrench'](force=_vector3(force), torque=_vector3(torque))
    return types[WRENCH_STAMPED](header=_header(t, frame_id), wrench=wrench)


def serialize(msg):
    """
    Serialise a typestore message to CDR bytes (Jazzy typestore).

    Parameters
    ----------
    msg : object
        A rosbags typestore message.

    Returns
    -------
    bytes
        The CDR payload (little endian, with its 4-byte encapsulation header).

    """
    return bytes(typestore().serialize_cdr(msg, msg.__msgtype__))


def stamp_ns(msg):
    """Return a message's header.stamp in ns, or None if it has no header."""
    header = getattr(msg, 'header', None)
    if header is None:
        return None
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _msg_search_dirs():
    prefixes = [sys.prefix] + os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
    return [Path(p) / 'share' for p in prefixes if p]


def message_definition(msgtype, msgdef=None):
    """
    Return the rosbag2 message definition and RIHS01 hash of a message type.

    Types of the Jazzy typestore are answered from it; another type (e.g. the head-load type of
    ``load_input/head_load``, whatever the graph says it is) is looked up as
    ``share/<package>/msg/<Name>.msg`` under ``sys.prefix`` and ``AMENT_PREFIX_PATH``, or taken
    from ``msgdef`` (the full concatenated definition, as stored in an MCAP schema), and
    registered in the typestore.

    Parameters
    ----------
    msgtype : str
        Type name such as ``'sensor_msgs/msg/JointState'``.
    msgdef : str, optional
        A known full definition, used when the type is not in the typestore.

    Returns
    -------
    tuple of (str, str)
        The definition text (with its dependencies) and the ``RIHS01_...`` hash.

    Raises
    ------
    BagError
        The type is unknown and no definition can be found.

    """
    store = typestore()
    if msgtype not in store.fielddefs:
        text = msgdef
        if not text:
            pkg, _, name = msgtype.split('/') if msgtype.count('/') == 2 else ('', '', '')
            for share in _msg_search_dirs():
                candidate = share / pkg / 'msg' / f'{name}.msg'
                if pkg and candidate.is_file():
                    text = candidate.read_text()
                    break
        if not text:
            raise BagError(f'message type {msgtype!r} is unknown: no definition found')
        try:
            store.register(get_types_from_msg(text, msgtype))
        except Exception as error:  # the rosbags parser raises several types
            raise BagError(f'message type {msgtype!r}: bad definition: {error}') from None
    definition, _ = store.generate_msgdef(msgtype, ros_version=2)
    return definition, store.hash_rihs01(msgtype)
