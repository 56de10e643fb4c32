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
Decoding ``joint_states``, ``head_twist``, ``head_accel``, ``neck_load`` CDR into numpy series.

Rows sharing a fixed layout are decoded as columns by :mod:`headneck_ros.bag.cdr`; any other
payload goes through the rosbags deserializer (Jazzy typestore), and an undecodable one is
counted and reported in a warning.
"""

from dataclasses import dataclass

from headneck_ros.bag.cdr import (columns, decode_groups, group_by_length, joint_state_layout,
                                  stamps, vectors_layout)
from headneck_ros.bag.common import (ACCEL_STAMPED, JOINT_STATE, TWIST_STAMPED, typestore,
                                     WRENCH_STAMPED)
from headneck_ros.params import JOINT_NAMES
import numpy as np


@dataclass
class JointStates:
    """
    Decoded ``sensor_msgs/JointState`` series, sorted by stamp.

    ``t`` (n,) is header.stamp in s; ``position``, ``velocity``, ``effort`` are (n, k) with the
    columns in the order of ``names`` (NaN where a message lacks a value); ``log_time`` (n,)
    is the bag's receive time in ns.
    """

    t: np.ndarray
    names: tuple
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    log_time: np.ndarray

    def __len__(self):
        """Return the number of samples."""
        return int(self.t.size)


@dataclass
class StampedVectors:
    """
    Decoded ``TwistStamped``, ``AccelStamped`` or ``WrenchStamped`` series, sorted by stamp.

    ``t`` (n,) is header.stamp in s, ``linear`` and ``angular`` are (n, 3) (x, y, z; of a
    wrench: force and torque), ``log_time`` (n,) the bag's receive time in ns.
    """

    t: np.ndarray
    linear: np.ndarray
    angular: np.ndarray
    log_time: np.ndarray

    def __len__(self):
        """Return the number of samples."""
        return int(self.t.size)


def _js_layout(buf):
    blocks, names = joint_state_layout(buf)
    variable = [(4, 12)] + [(off, off + 8 * n) for off, n in blocks if n]
    return variable, blocks, names


def _js_fast(rows, layout):
    _, blocks, names = layout
    values = [columns(rows, off, n) for off, n in blocks]
    return {'t': stamps(rows), 'names': names, 'arrays': values}


def _js_slow(data):
    msg = typestore().deserialize_cdr(data, JOINT_STATE)
    stamp = msg.header.stamp
    arrays = [np.asarray(a, dtype=np.float64).reshape(1, -1)
              for a in (msg.position, msg.velocity, msg.effort)]
    return {'t': np.array([stamp.sec + stamp.nanosec * 1e-9]), 'names': tuple(msg.name),
            'arrays': arrays}


def _vec_layout(buf):
    off = vectors_layout(buf)
    return [(4, 12), (off, off + 48)], off


def _vec_fast(rows, layout):
    values = columns(rows, layout[1], 6)
    return {'t': stamps(rows), 'linear': values[:, :3], 'angular': values[:, 3:]}


# The message member holding the six numbers, and the names of its two vectors.
_VECTORS = {TWIST_STAMPED: ('twist', 'linear', 'angular'),
            ACCEL_STAMPED: ('accel', 'linear', 'angular'),
            WRENCH_STAMPED: ('wrench', 'force', 'torque')}


def _vec_slow_for(msgtype):
    member, first, second = _VECTORS[msgtype]

    def slow(data):
        msg = typestore().deserialize_cdr(data, msgtype)
        body = getattr(msg, member)
        stamp = msg.header.stamp
        lin, ang = getattr(body, first), getattr(body, second)
        return {'t': np.array([stamp.sec + stamp.nanosec * 1e-9]),
                'linear': np.array([[lin.x, lin.y, lin.z]]),
                'angular': np.array([[ang.x, ang.y, ang.z]])}
    return slow


def _row_batches(batches):
    for log_times, rows in batches:
        if isinstance(rows, np.ndarray):
            yield np.asarray(log_times, dtype=np.int64), rows
        else:
            yield from group_by_length(log_times, list(rows))


def _decode_all(batches, layout_of, decode_fast, decode_slow, warnings, label):
    """Decode every batch; return [(log times, decoded dict)] and warn of undecodable rows."""
    pieces = []
    bad = 0
    for log_times, rows in _row_batches(batches):
        groups, failed = decode_groups(rows, layout_of, decode_fast, decode_slow)
        bad += failed
        pieces += [(log_times[index], decoded) for index, decoded in groups if index.size]
    if bad:
        warnings.append(f'{bad} {label} message(s) could not be decoded (damaged), skipped')
    return pieces


def _order(t, log_time):
    """Return the sort order by (stamp, log time), skipping the sort when already sorted."""
    if t.size < 2 or (np.all(t[1:] > t[:-1])):
        return slice(None)
    return np.lexsort((log_time, t))


def decode_joint_states(batches, warnings=None):
    """
    Decode JointState CDR payloads into arrays (fast path described in the module docstring).

    Parameters
    ----------
    batches : iterable of (log_times, rows)
        ``log_times`` int64 (n,) ns and ``rows`` uint8 (n, L) equal-length CDR payloads, or
        ``rows`` a list of ``bytes`` of any lengths.
    warnings : list, optional
        Receives a line per group of undecodable (damaged) messages.

    Returns
    -------
    JointStates or None
        The series sorted by stamp; None if nothing decoded.

    """
    warnings = [] if warnings is None else warnings
    pieces = _decode_all(batches, _js_layout, _js_fast, _js_slow, warnings, 'joint_states')
    if not pieces:
        return None
    names = next((d['names'] for _, d in pieces if set(JOINT_NAMES) <= set(d['names'])),
                 pieces[0][1]['names'])
    columns = {name: i for i, name in enumerate(names)}
    t = np.concatenate([d['t'] for _, d in pieces])
    log_time = np.concatenate([lt for lt, _ in pieces])
    out = []
    for k in range(3):
        parts = []
        for _, decoded in pieces:
            values = decoded['arrays'][k]
            if decoded['names'] != names or values.shape[1] != len(names):
                mapped = np.full((values.shape[0], len(names)), np.nan)
                for j, name in enumerate(decoded['names']):
                    if name in columns and j < values.shape[1]:
                        mapped[:, columns[name]] = values[:, j]
                values = mapped
            parts.append(values)
        out.append(np.concatenate(parts))
    order = _order(t, log_time)
    return JointStates(t[order], names, out[0][order], out[1][order], out[2][order],
                       log_time[order])


def decode_stamped_vectors(batches, msgtype, warnings=None):
    """
    Decode TwistStamped, AccelStamped or WrenchStamped CDR payloads into arrays.

    Parameters
    ----------
    batches : iterable of (log_times, rows)
        As for :func:`decode_joint_states`.
    msgtype : str
        :data:`TWIST_STAMPED`, :data:`ACCEL_STAMPED` or :data:`WRENCH_STAMPED` (force in
        ``linear``, torque in ``angular``).
    warnings : list, optional
        Receives a line per group of undecodable (damaged) messages.

    Returns
    -------
    StampedVectors or None
        The series sorted by stamp; None if nothing decoded.

    """
    warnings = [] if warnings is None else warnings
    pieces = _decode_all(batches, _vec_layout, _vec_fast, _vec_slow_for(msgtype), warnings,
                         msgtype.rsplit('/', 1)[-1])
    if not pieces:
        return None
    t = np.concatenate([d['t'] for _, d in pieces])
    log_time = np.concatenate([lt for lt, _ in pieces])
    order = _order(t, log_time)
    linear = np.concatenate([d['linear'] for _, d in pieces])[order]
    angular = np.concatenate([d['angular'] for _, d in pieces])[order]
    return StampedVectors(t[order], linear, angular, log_time[order])
