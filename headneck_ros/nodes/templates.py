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
decode the bytes with rclpy to check them.
"""

import struct

from headneck_ros.solvers import JOINT_NAMES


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
    Return (buffer, stamp offset, offset of the 6 doubles) of a TwistStamped or AccelStamped.

    Parameters
    ----------
    frame_id : str
        header.frame_id.

    Returns
    -------
    tuple
        bytearray and the offsets of the stamp and of linear.x (then y, z, angular x, y, z).

    """
    cdr = _Cdr()
    stamp = cdr.header(frame_id)
    return cdr.buf, stamp, cdr.f64(6)


def clock_template():
    """Return (buffer, stamp offset) of a rosgraph_msgs/Clock."""
    cdr = _Cdr()
    return cdr.buf, cdr.stamp()
