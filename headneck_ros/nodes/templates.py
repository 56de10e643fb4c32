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
CDR templates of the 1 kHz messages: encoded once, their numbers patched per instant.

rclpy's Python-to-C message conversion costs more than the model (about 14 us a JointState
against 2 us to publish bytes), so the simulator publishes raw CDR. Layout: OMG CDR
little-endian with the 4-byte encapsulation header, as ROS 2 (XCDR1) serialises; the tests
decode the bytes with rclpy to check them. :class:`StreamEncoder` patches a whole batch of
instants at once with numpy (one call per field instead of a ``struct.pack_into`` per number
and instant). ROS-free.
"""

import struct

from headneck_ros.solvers import JOINT_NAMES
import numpy as np

_STAMP = np.dtype([('sec', '<i4'), ('nanosec', '<u4')])


class _Cdr:
    """
    Little-endian CDR encoder of one fixed-layout message (OMG CDR, XCDR1 as ROS 2 uses it).

    Alignment is relative to the end of the 4-byte encapsulation header. :meth:`f64` and
    :meth:`stamp` return the byte offset of their value, for ``struct.pack_into`` later.
    """

    def __init__(self):
        self.buf = bytearray(b'\x00\x01\x00\x00')

    def _align(self, n):
        self.buf += bytes(-(len(self.buf) - 4) % n)

    def u32(self, value):
        self._align(4)
        self.buf += struct.pack('<I', value)

    def stamp(self):
        self._align(4)
        offset = len(self.buf)
        self.buf += bytes(8)
        return offset

    def string(self, text):
        data = text.encode() + b'\x00'
        self.u32(len(data))
        self.buf += data

    def f64(self, count=1):
        self._align(8)
        offset = len(self.buf)
        self.buf += bytes(8 * count)
        return offset

    def header(self, frame_id):
        offset = self.stamp()
        self.string(frame_id)
        return offset


def joint_state_template(names=JOINT_NAMES, frame_id='torso'):
    """
    Return (buffer, stamp offset, (position, velocity, effort) offsets) of a JointState.

    Parameters
    ----------
    names : sequence of str
        Joint names.
    frame_id : str
        header.frame_id.

    Returns
    -------
    tuple
        bytearray of the CDR message and the byte offsets of the fields to patch.

    """
    cdr = _Cdr()
    stamp = cdr.header(frame_id)
    cdr.u32(len(names))
    for name in names:
        cdr.string(name)
    arrays = []
    for _ in range(3):
        cdr.u32(len(names))
        arrays.append(cdr.f64(len(names)))
    return cdr.buf, stamp, tuple(arrays)


def vector6_template(frame_id='world'):
    """
    Return (buffer, stamp offset, offset of the 6 doubles) of a Twist-, Accel- or WrenchStamped.

    Parameters
    ----------
    frame_id : str
        header.frame_id.

    Returns
    -------
    tuple
        bytearray and the offsets of the stamp and of linear.x (then y, z, angular x, y, z;
        for a wrench force x, y, z, torque x, y, z).

    """
    cdr = _Cdr()
    stamp = cdr.header(frame_id)
    return cdr.buf, stamp, cdr.f64(6)


def clock_template():
    """Return (buffer, stamp offset) of a rosgraph_msgs/Clock."""
    cdr = _Cdr()
    return cdr.buf, cdr.stamp()


def _patched(template, n, fields):
    """Return n copies of ``template`` (bytes) with (offset, (n, m) uint8 array) patched in."""
    size = len(template)
    out = np.frombuffer(template * n, dtype=np.uint8).reshape(n, size).copy()
    for offset, data in fields:
        out[:, offset:offset + data.shape[1]] = data
    data = out.tobytes()
    return [data[i:i + size] for i in range(0, n * size, size)]


def _doubles(values):
    """Return (n, m) float values as (n, 8 m) little-endian bytes."""
    values = np.ascontiguousarray(values, dtype='<f8')
    return values.view(np.uint8).reshape(values.shape[0], -1)


class StreamEncoder:
    """
    The messages of the simulator's output instants, a batch at a time.

    One instant is a JointState (q, u and the joint efforts), a TwistStamped and an
    AccelStamped of the head (world x and z, angular y), a WrenchStamped of the upper-neck load
    (frame ``head``: force.x shear, force.z axial, torque.y moment) and a rosgraph_msgs/Clock,
    all with the instant's stamp.
    """

    def __init__(self):
        js, self._js_stamp, self._js_arrays = joint_state_template()
        tw, self._tw_stamp, self._tw_data = vector6_template()
        ac, self._ac_stamp, self._ac_data = vector6_template()
        nk, self._nk_stamp, self._nk_data = vector6_template('head')
        ck, self._ck_stamp = clock_template()
        self._templates = tuple(bytes(buf) for buf in (js, tw, ac, nk, ck))

    def encode(self, stamps_ns, x, effort, twist, accel, neck):
        """
        Return the CDR messages of n instants: lists of bytes (joint, twist, accel, neck, clock).

        Parameters
        ----------
        stamps_ns : numpy.ndarray
            (n,) int64 stamps, ns.
        x : numpy.ndarray
            (n, 6) state (q, u).
        effort : numpy.ndarray
            (n, 3) joint efforts.
        twist, accel : numpy.ndarray
            (n, 3) each: world x, world z and angular y of the head velocity, acceleration.
        neck : numpy.ndarray
            (n, 3) neck shear, axial force and moment (model.NECK_LOADS).

        """
        n = stamps_ns.shape[0]
        stamp = np.empty(n, _STAMP)
        stamp['sec'], stamp['nanosec'] = np.divmod(stamps_ns, 1_000_000_000)
        stamp = stamp.view(np.uint8).reshape(n, 8)
        pos, vel, eff = self._js_arrays
        js_t, tw_t, ac_t, nk_t, ck_t = self._templates
        vectors = []
        for values in (twist, accel, neck):
            six = np.zeros((n, 6))
            six[:, 0::2] = values   # linear.x, linear.z, angular.y (force.x, force.z, torque.y)
            vectors.append(_doubles(six))
        return (
            _patched(js_t, n, ((self._js_stamp, stamp), (pos, _doubles(x[:, :3])),
                               (vel, _doubles(x[:, 3:])), (eff, _doubles(effort)))),
            _patched(tw_t, n, ((self._tw_stamp, stamp), (self._tw_data, vectors[0]))),
            _patched(ac_t, n, ((self._ac_stamp, stamp), (self._ac_data, vectors[1]))),
            _patched(nk_t, n, ((self._nk_stamp, stamp), (self._nk_data, vectors[2]))),
            _patched(ck_t, n, ((self._ck_stamp, stamp),)),
        )
