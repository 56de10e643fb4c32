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
The loads' exact differential transforms: what every DTM step and RK4 stage reads of them.

The loads (:mod:`headneck_ros.loads`) compile to pieces: a cubic polynomial or a sine on
[start, end) of one input channel. :func:`inputs` gives the Taylor coefficients
F_k = f^(k)(t) / k! of every channel about t (DESIGN.md section 4: a half-sine pulse, a Fourier
series and a piecewise-linear sampled force all have exact ones).
"""

import math

from numba import njit


@njit(cache=True, inline='always')
def inputs(pieces, t, left, order, out):
    """
    Fill out[c, k] with the transforms of every input channel about t (loads.py pieces).

    ``left`` takes the limit from the left at a piece boundary (the end stage of an RK4 step).
    """
    # Element by element: a slice would be a view, with its reference count (see taylor).
    for c in range(out.shape[0]):
        for k in range(order + 1):
            out[c, k] = 0.0
    for i in range(pieces.shape[0]):
        start, end = pieces[i, 1], pieces[i, 2]
        if left:
            active = start < t <= end
        else:
            active = start <= t < end
        if not active:
            continue
        ch = int(pieces[i, 0])
        s = t - start
        c0, c1, c2, c3 = pieces[i, 4], pieces[i, 5], pieces[i, 6], pieces[i, 7]
        if pieces[i, 3] == 0.0:
            # Taylor shift of c0 + c1 s + c2 s^2 + c3 s^3.
            out[ch, 0] += c0 + s * (c1 + s * (c2 + s * c3))
            if order >= 1:
                out[ch, 1] += c1 + s * (2.0 * c2 + 3.0 * s * c3)
            if order >= 2:
                out[ch, 2] += c2 + 3.0 * s * c3
            if order >= 3:
                out[ch, 3] += c3
        else:
            # d^k/dt^k sin(w s + phi) = w^k sin(w s + phi + k pi/2).
            arg = c1 * s + c2
            sn, cs = math.sin(arg), math.cos(arg)
            fac = c0
            for k in range(order + 1):
                m = k % 4
                val = sn if m == 0 else cs if m == 1 else -sn if m == 2 else -cs
                out[ch, k] += fac * val
                fac *= c1 / (k + 1)
