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
Head-injury metrics of a sampled head motion: peaks, HIC and BrIC.

Pure numpy, no ROS. Every function takes plain arrays (SI units unless stated) and returns
floats or small result objects, so the analysis of a bag and the tests share one implementation.

- HIC, the Head Injury Criterion (Versace 1971; NHTSA FMVSS No. 208, 49 CFR 571.208 S6.2):
  ``HIC = max over t1 < t2, t2 - t1 <= W of (t2 - t1) [1/(t2 - t1) int_t1^t2 a dt]^2.5``,
  a the resultant head COM acceleration in g (g0 = 9.80665 m/s^2), W = 15 ms (HIC15) or
  36 ms (HIC36).
- BrIC, the Brain Injury Criterion (Takhounts et al. 2013, Stapp Car Crash J. 57, eq. 3):
  ``BrIC = sqrt((w_x/w_cx)^2 + (w_y/w_cy)^2 + (w_z/w_cz)^2)`` of the peak angular velocity
  components. The model is planar (sagittal), so only w_y is non-zero and
  ``BrIC = max|w_y| / w_cy`` with w_cy = 56.45 rad/s (Takhounts 2013, Table 5).
"""

from dataclasses import dataclass

import numpy as np

G0 = 9.80665
"""Standard gravity, m/s^2 (the g of HIC's 'acceleration in g')."""

HIC15_WINDOW = 0.015
"""Maximum HIC window of HIC15, s (FMVSS 208 S6.2(a))."""

HIC36_WINDOW = 0.036
"""Maximum HIC window of HIC36, s (FMVSS 208 S6.2(b), former criterion)."""

BRIC_CRITICAL_WY = 56.45
"""Critical angular velocity about y for BrIC, rad/s (Takhounts et al. 2013, Table 5)."""

# The window bound is compared with a relative slack so that a window of exactly W on a
# uniform grid (t2 - t1 = 150 * 1e-4 s evaluates to 0.015000000000000001) is not dropped.
_WINDOW_SLACK = 1e-9


@dataclass(frozen=True)
class HicResult:
    """
    The value of HIC and the window that attains it.

    ``value`` is dimensionless (g^2.5 s, as conventionally reported); ``t1`` and ``t2`` are the
    window's sample times (s). A pulse of fewer than two samples or without acceleration gives
    ``value = 0`` and ``t1 = t2 = nan``.
    """

    value: float
    t1: float
    t2: float
    window: float


def peak_abs(values):
    """
    Return the largest absolute value of an array, ignoring NaN.

    Parameters
    ----------
    values : array_like
        Samples of any shape.

    Returns
    -------
    float
        ``max |values|`` (``inf`` if a sample is infinite), or ``nan`` when every sample is
        NaN.

    """
    arr = np.abs(np.asarray(values, dtype=float))
    arr = arr[~np.isnan(arr)]
    return float(arr.max()) if arr.size else float('nan')


def resultant(components):
    """
    Return the Euclidean norm of each row of an (n, k) array.

    Parameters
    ----------
    components : array_like, shape (n, k)
        Vector samples, one per row.

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``sqrt(sum_k components[:, k]^2)``.

    """
    return np.sqrt(np.sum(np.square(np.asarray(components, dtype=float)), axis=1))


def hic(t, accel_g, window=HIC15_WINDOW):
    """
    Head Injury Criterion by an exact search over the sampled pulse.

    HIC = max over sample pairs i < j with t_j - t_i <= W of
    ``(t_j - t_i) * ((I_j - I_i) / (t_j - t_i)) ** 2.5`` (Versace 1971; FMVSS 208 S6.2),
    I the trapezoidal cumulative integral of the resultant acceleration. Every pair of samples
    within the window is tried (O(n w) with w the samples per window, vectorised per lag), so
    the maximum is exact for the piecewise-linear interpolation of the samples up to the
    window end points lying on sample times.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s, strictly increasing (need not be uniform).
    accel_g : array_like, shape (n,)
        Resultant head acceleration, in g (>= 0).
    window : float
        Maximum window duration W, s (0.015 for HIC15, 0.036 for HIC36).

    Returns
    -------
    HicResult
        The value and the window (t1, t2) attaining it.

    """
    t = np.asarray(t, dtype=float)
    a = np.abs(np.asarray(accel_g, dtype=float))
    if t.shape != a.shape or t.ndim != 1:
        raise ValueError('t and accel_g must be 1-D arrays of the same length')
    if not window > 0.0:
        raise ValueError(f'window must be positive, got {window!r}')
    n = t.size
    best = HicResult(0.0, float('nan'), float('nan'), window)
    if n < 2:
        return best
    if np.any(np.diff(t) <= 0.0):
        raise ValueError('sample times must be strictly increasing')
    a = np.where(np.isfinite(a), a, 0.0)
    # Cumulative trapezoid: I_i = int_t0^ti a dt, so int_ti^tj a dt = I_j - I_i exactly for the
    # piecewise-linear a.
    integral = np.concatenate(([0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(t))))
    limit = window * (1.0 + _WINDOW_SLACK)
    value, i_best, j_best = 0.0, -1, -1
    for lag in range(1, n):
        duration = t[lag:] - t[:-lag]
        ok = duration <= limit
        if not ok.any():
            break  # durations grow with the lag: no longer window can fit.
        mean = (integral[lag:] - integral[:-lag]) / duration
        candidate = np.where(ok, duration * mean ** 2.5, -1.0)
        k = int(np.argmax(candidate))
        if candidate[k] > value:
            value, i_best, j_best = float(candidate[k]), k, k + lag
    if i_best < 0:
        return best
    return HicResult(value, float(t[i_best]), float(t[j_best]), window)


def bric(omega_y, critical=BRIC_CRITICAL_WY):
    """
    Brain Injury Criterion of a sagittal rotation.

    Takhounts et al. 2013 (eq. 3): ``BrIC = sqrt(sum_i (w_i / w_ci)^2)`` over the peak
    absolute angular velocity about each head axis. Only the y (sagittal) component exists in
    this planar model, so ``BrIC = max|w_y| / w_cy``, w_cy = 56.45 rad/s.

    Parameters
    ----------
    omega_y : array_like, shape (n,)
        Head absolute angular velocity about y, rad/s.
    critical : float
        Critical angular velocity w_cy, rad/s.

    Returns
    -------
    float
        BrIC (dimensionless); ``nan`` when every sample is NaN.

    """
    return peak_abs(omega_y) / critical
