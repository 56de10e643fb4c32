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
load_input's commands turned into samples, without ROS.

:func:`parse_overrides` reads the per-command settings of an ``~/impact`` header.frame_id;
:func:`impact_samples` samples an exact pulse (headneck_ros.loads.Impact) for the simulator's
piecewise-linear ``~/wrench`` input. Rules and error bound: the load_input node's docstring.
"""

import math
import re

from headneck_ros.input_streams import Rejected
from headneck_ros.loads import piece_values
import numpy as np

NS = 1_000_000_000


def to_stamp(ns):
    """Return (sec, nanosec) of a stamp in ns."""
    return divmod(int(ns), NS)


def finite(field, *values):
    """Raise Rejected unless every value is finite."""
    for value in values:
        if not math.isfinite(value):
            raise Rejected('non_finite', field, f'{value} is not finite')


def parse_overrides(frame_id, defaults):
    """
    Return the impact settings of ``defaults`` updated by a header.frame_id override.

    Parameters
    ----------
    frame_id : str
        ``''``, ``'world'``, ``'head'`` or ``key=value`` tokens (frame, point, shape, duration).
    defaults : dict
        {'frame', 'point', 'shape', 'duration'} from the parameters.

    Returns
    -------
    dict
        The settings for this command.

    """
    out = dict(defaults)
    text = frame_id.strip()
    if not text:
        return out
    if text in ('world', 'head'):
        out['frame'] = text
        return out
    for token in re.split(r'[;\s]+', text):
        key, sep, value = token.partition('=')
        if not sep or key not in ('frame', 'point', 'shape', 'duration'):
            raise Rejected('frame', 'header.frame_id',
                           f'{token!r}: expected world, head or frame=/point=/shape=/duration=')
        if key == 'point':
            try:
                out['point'] = tuple(float(v) for v in value.split(','))
            except ValueError:
                raise Rejected('frame', 'header.frame_id', f'point={value!r}: d,r in m') from None
        elif key == 'duration':
            try:
                out['duration'] = float(value)
            except ValueError:
                raise Rejected('frame', 'header.frame_id', f'duration={value!r}: s') from None
        else:
            out[key] = value
    return out


def impact_samples(impact, start_ns, period_ns):
    """
    Return (stamps ns (n,), values (n, 3)) sampling ``impact`` from its start to its end.

    Parameters
    ----------
    impact : headneck_ros.loads.Impact
        The pulse, with ``start = 0`` (times are relative to ``start_ns``).
    start_ns : int
        Stamp of the pulse start on the simulation clock.
    period_ns : int
        Sample spacing.

    Returns
    -------
    tuple
        Integer stamps and the fx, fz, my values; the last value is the left limit at the end
        and the profile ends at zero (a 1 ns ramp after a non-zero end).

    """
    dur_ns = int(round(impact.duration * NS))
    offsets = set(range(0, dur_ns, period_ns)) | {dur_ns}
    for _, piece in impact.pieces():
        offsets |= {int(round(piece[0] * NS)), int(round(piece[1] * NS))}
    offsets = np.array(sorted(o for o in offsets if 0 <= o <= dur_ns), dtype=np.int64)
    s = offsets * 1e-9
    end = impact.duration
    values = np.zeros((s.size, 3))
    for comp, piece in impact.pieces():
        # Inclusive at the pulse end (the left limit there), half-open elsewhere (loads.py).
        values[:, comp] += piece_values(piece, s, include_end=piece[1] == end)
    peak = max(abs(v) for v in (*impact.force, impact.moment))
    values[np.abs(values) < 1e-12 * peak] = 0.0
    stamps = start_ns + offsets
    if np.any(values[-1] != 0.0):
        stamps = np.append(stamps, stamps[-1] + 1)
        values = np.vstack([values, np.zeros(3)])
    return stamps, values
