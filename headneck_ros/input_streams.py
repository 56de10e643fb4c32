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
Input streams of the simulator: samples of ~/wrench and ~/effort on their way to the solver.

ROS-free: the simulator node validates messages into samples and hands them to these streams,
which turn them into headneck_ros.loads SampledWrench / SampledEffort loads. The timing rules
are those of the simulator node's docstring ("Input timing").
"""

import math
import time

FRAMES = ('world', 'head')


class Rejected(Exception):
    """An input sample failed validation: ``kind`` is the diagnostics counter it adds to."""

    def __init__(self, kind, field, reason):
        super().__init__(f'{field}: {reason}')
        self.kind = kind


class InputStream:
    """Samples of one input signal not yet handed to the simulation, and its hold state."""

    def __init__(self, make):
        self.make = make        # (times, values) -> load
        self.times = []
        self.values = []
        self.arrival = 0.0      # wall time of the newest sample
        self.seen_nonzero = False

    def append(self, t, value):
        """Add a sample (already validated)."""
        if self.values and not self.is_open:
            self.seen_nonzero = False   # the previous pulse has ended: a new one begins
        self.times.append(t)
        self.values.append(value)
        self.arrival = time.monotonic()
        self.seen_nonzero = self.seen_nonzero or any(v != 0.0 for v in value)

    @property
    def is_open(self):
        """Return False once a zero sample follows a non-zero one: the signal has ended."""
        return any(v != 0.0 for v in self.values[-1]) or not self.seen_nonzero

    def flush(self, sim):
        """Give the samples since the last flush to ``sim`` as one load; keep the newest."""
        if len(self.times) >= 2:
            if any(v != 0.0 for row in self.values for v in row):
                sim.add_load(self.make(tuple(self.times), tuple(self.values)))
            self.times = self.times[-1:]
            self.values = self.values[-1:]


def parse_frame(frame_id):
    """Return (frame, point or None) of a ~/wrench header.frame_id, or raise Rejected."""
    frame, _, point = frame_id.partition('@')
    frame = frame or 'world'
    if frame not in FRAMES:
        raise Rejected('frame', 'header.frame_id',
                       f'{frame_id!r} is unknown: expected world or head, optionally @d,r')
    if not point:
        return frame, None
    try:
        d, r = (float(v) for v in point.split(','))
    except ValueError:
        raise Rejected('frame', 'header.frame_id',
                       f'{frame_id!r}: the point after @ must be d,r in m') from None
    if not (math.isfinite(d) and math.isfinite(r)):
        raise Rejected('non_finite', 'header.frame_id', f'{frame_id!r}: point is not finite')
    return frame, (d, r)
