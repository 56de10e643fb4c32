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
The injury metrics of a recorded run (``headneck analyze``): replayed, and sampled.

No ROS. Both give the keys of :data:`headneck_ros.run_metrics.METRIC_KEYS`.

- **replayed**: the run solved again from what the bag holds -- the run parameters the recorder
  stored (``custom_data`` ``headneck.params``) and the ``simulator/wrench`` samples turned into
  the loads the simulator applied -- and measured by
  :func:`headneck_ros.run_metrics.dense_metrics` over the recorded ``joint_states`` span: exact,
  as ``headneck simulate --metrics-json`` is. The replay is checked: at the recorded
  ``joint_states`` stamps it must give the recorded positions within ``REPLAY_TOL``; if it does
  not (a ``~/reset``, an input the simulator rejected or never received, a parameter changed
  during the run) or cannot be made (below), the metrics are the sampled ones, and ``replay``
  says why.
- **sampled**: :func:`headneck_ros.run_metrics.metrics_of_histories` of the recorded series
  (:func:`headneck_ros.analysis.series`), exact for their linear interpolation, so a 1 kHz
  record reads short peaks low. With ``cfc`` the head COM acceleration (x and z, before the
  resultant is taken), the head angular acceleration and the neck loads (shear, axial,
  moment) are filtered first by :func:`headneck_ros.filters.cfc_filter` (SAE J211-1 2-pole
  Butterworth, forward and backward, 10 ms of odd reflection at each end); the angular
  velocity and the joint angles are not.

How the samples become loads, as the simulator makes them (headneck_ros.input_scheduler,
headneck_ros.input_streams, headneck_ros.simulator_core): a stamp s (ns) acts at simulation
time ``s * 1e-9`` (the epoch of a simulator's first run is 0; a ``~/reset`` moves it, which the
check finds); one stream per ``header.frame_id`` as :func:`input_streams.parse_frame` reads it
(``''`` and ``world`` are one stream); a stream is the piecewise-linear signal of its samples,
a zero sample after a non-zero one ends a signal and the next sample begins a new one (zero in
between): each signal is one :class:`headneck_ros.loads.SampledWrench`, exactly the pulses of
:func:`headneck_ros.input_load_analysis.pulses`. A non-zero ``activation`` node parameter stored
with the run acts from t = 0 (loads.ActivationStep, as SimulatorCore.start). Not replayed: no
stored parameters or no joint states; ``simulator/effort`` samples (generalized forcing) or
``load_input`` forcing, activation or head-load commands in the bag (a head load resets the
simulator; an activation change is a parameter change not recorded in time).
"""

from dataclasses import dataclass, field

from headneck_ros import filters, loads, run_metrics, solvers
from headneck_ros.errors import HeadneckError
from headneck_ros.input_load_analysis import _pulse_spans
from headneck_ros.input_streams import parse_frame, Rejected
from headneck_ros.params import check, from_flat_known, ParameterError, SPEC
import numpy as np

REPLAYED, SAMPLED = 'replayed', 'sampled'

REPLAY_TOL = 1e-6
"""rad (or m for chi): largest |replayed - recorded| joint position accepted as the same run."""

CFC_SIGNALS = ('head_ax', 'head_az', 'head_alpha', 'neck_shear', 'neck_axial', 'neck_moment')
"""The histories ``--cfc`` filters before the sampled metrics."""

# analysis.series quantity -> run_metrics history.
_SERIES_NAMES = {
    'xi': 'xi', 'psi': 'psi', 'chi': 'chi', 'head_angular_velocity': 'head_omega',
    'head_angular_acceleration': 'head_alpha', 'head_accel_x': 'head_ax',
    'head_accel_z': 'head_az', 'neck_shear': 'neck_shear', 'neck_axial': 'neck_axial',
    'neck_moment': 'neck_moment',
}
# Inputs the replay cannot reproduce: topic (suffix) -> what it is.
_NOT_REPLAYED = {
    'simulator/effort': 'generalized forcing samples (simulator/effort)',
    'load_input/forcing': 'forcing commands (load_input/forcing)',
    'load_input/activation': 'activation commands (load_input/activation)',
    'load_input/head_load': 'head-load commands (load_input/head_load, a reset)',
}


@dataclass
class Replay:
    """
    A recorded run made ready to solve again, or why it cannot be.

    ``run`` and ``loads`` are what :func:`headneck_ros.run_metrics.dense_metrics` takes,
    ``t_start``, ``t_end`` the recorded joint_states span (s); ``reason`` is empty when the
    replay can be made, else one line; ``notes`` lists what was assumed (parameters not stored,
    ...); ``input_samples`` the wrench samples turned into the loads.
    """

    run: object = None
    loads: list = field(default_factory=list)
    t_start: float = float('nan')
    t_end: float = float('nan')
    reason: str = ''
    notes: list = field(default_factory=list)
    input_samples: int = 0


def _topic_count(bag, suffix):
    return sum(n or 0 for name, n in bag.counts.items()
               if name.strip('/') == suffix or name.endswith('/' + suffix))


def wrench_loads(wrench):
    """
    Return the loads the simulator made of a run's ``simulator/wrench`` samples.

    Parameters
    ----------
    wrench : headneck_ros.input_load_analysis.InputWrench
        The recorded samples.

    Returns
    -------
    tuple
        (list of loads.SampledWrench, samples used); raises HeadneckError for a frame_id the
        simulator would have rejected.

    """
    streams = {}
    for frame_id, (stamps, values) in wrench.streams.items():
        try:
            key = parse_frame(frame_id)
        except Rejected as error:
            raise HeadneckError(f'simulator/wrench frame_id {frame_id!r}: {error}') from None
        streams.setdefault(key, []).append((stamps, values))
    out, used = [], 0
    for (frame, point), parts in sorted(streams.items(), key=lambda kv: repr(kv[0])):
        stamps = np.concatenate([s for s, _ in parts])
        values = np.concatenate([v for _, v in parts])
        order = np.argsort(stamps, kind='stable')
        stamps, values = stamps[order], values[order]
        keep = np.concatenate(([True], np.diff(stamps) > 0))
        stamps, values = stamps[keep], values[keep]
        for lo, hi in _pulse_spans(values):
            if hi > lo:
                out.append(loads.SampledWrench(tuple((stamps[lo:hi + 1] * 1e-9).tolist()),
                                               tuple(map(tuple, values[lo:hi + 1].tolist())),
                                               point, frame))
                used += hi + 1 - lo
    return out, used


def prepare_replay(bag, wrench, quantities):
    """
    Return the Replay of a recorded run (module docstring: what it takes and assumes).

    Parameters
    ----------
    bag : headneck_ros.bag.Bag
        The run.
    wrench : headneck_ros.input_load_analysis.InputWrench
        Its ``simulator/wrench`` samples.
    quantities : dict
        :attr:`headneck_ros.analysis.Series.quantities` of the bag.

    Returns
    -------
    Replay
        With ``reason`` set when the run cannot be replayed.

    """
    out = Replay()
    t = quantities['xi'][0]
    if t.size < 2:
        out.reason = 'fewer than two joint_states samples'
        return out
    out.t_start, out.t_end = float(t[0]), float(t[-1])
    stored = bag.params or {}
    if not any(name in SPEC for name in stored):
        out.reason = 'the bag stores no run parameters'
        return out
    found = [what for suffix, what in _NOT_REPLAYED.items() if _topic_count(bag, suffix)]
    if found:
        out.reason = f'the run had {", ".join(found)}, which the replay does not reproduce'
        return out
    missing = sorted(name for name in SPEC if name not in stored)
    run = from_flat_known(stored)
    invalid = sorted(name for name in SPEC if name in stored and name not in
                     _stored_valid(stored))
    if missing or invalid:
        names = missing + invalid
        listed = ', '.join(names[:4]) + (f' and {len(names) - 4} more' if len(names) > 4 else '')
        out.notes.append(f'defaults for {len(names)} run parameter(s) not stored or not '
                         f'valid: {listed}')
    try:
        out.loads, out.input_samples = wrench_loads(wrench)
        level = float(stored.get('activation', 0.0) or 0.0)
        if level != 0.0:
            out.loads.append(loads.ActivationStep(level, 0.0))
            out.notes.append(f'activation {level:g} from t = 0 (the stored node parameter)')
    except (HeadneckError, TypeError, ValueError) as error:
        out.reason = f'the inputs cannot be replayed: {error}'
        return out
    out.run = run
    return out


def _stored_valid(stored):
    """Return the stored names that from_flat_known keeps (known and valid by their rule)."""
    ok = set()
    for name, value in stored.items():
        if name in SPEC:
            try:
                check(name, tuple(value) if isinstance(value, list) else value)
            except (ParameterError, TypeError, ValueError):
                continue
            ok.add(name)
    return ok


def check_replay(replay, quantities):
    """
    Return max |replayed - recorded| of the joint positions at the recorded stamps.

    Parameters
    ----------
    replay : Replay
        A replay that can be made.
    quantities : dict
        The recorded series (``xi``, ``psi``, ``chi`` on the joint_states stamps).

    Returns
    -------
    tuple
        (max abs difference, its time s; the outcome of the solve). ``inf`` when the solver
        stopped before the last stamp.

    """
    t = quantities['xi'][0]
    recorded = np.column_stack([quantities[name][1] for name in ('xi', 'psi', 'chi')])
    times = t if t[0] > 0.0 else t[1:]
    res = solvers.solve(replay.run, replay.loads, times=np.concatenate(([0.0], times)))
    if res.t.size < times.size + 1:
        return float('inf'), float(res.t[-1]) if res.t.size else 0.0, res.outcome
    x = res.x[1:, :3] if t[0] > 0.0 else res.x[:, :3]
    with np.errstate(invalid='ignore'):
        diff = np.abs(x - recorded).max(axis=1)
    if not np.isfinite(diff).any():
        return float('inf'), float(t[0]), res.outcome
    k = int(np.nanargmax(diff))
    return float(diff[k]), float(t[k]), res.outcome


def sampled_histories(quantities, cfc=None):
    """
    Return the run_metrics histories of the recorded series, CFC-filtered when asked.

    Parameters
    ----------
    quantities : dict
        :attr:`headneck_ros.analysis.Series.quantities`.
    cfc : int, optional
        Channel frequency class of :data:`headneck_ros.filters.CFC_CLASSES` applied to
        CFC_SIGNALS; a record it cannot filter (not uniform, not finite, sampled too slowly
        for the class) raises HeadneckError naming the signal.

    Returns
    -------
    dict
        Name -> (t, values), for :func:`headneck_ros.run_metrics.metrics_of_histories`.

    """
    out = {}
    for series_name, name in _SERIES_NAMES.items():
        if series_name in quantities:
            t, values = quantities[series_name]
            out[name] = (np.asarray(t, dtype=float), np.asarray(values, dtype=float))
    if cfc is None:
        return out
    for name in CFC_SIGNALS:
        if name not in out:
            continue
        t, values = out[name]
        try:
            out[name] = (t, filters.cfc_filter(t, values, cfc))
        except ValueError as error:
            raise HeadneckError(f'--cfc {cfc}: cannot filter {name}: {error}') from None
    return out


def recorded_metrics(bag, wrench, quantities, cfc=None):
    """
    Return the ``metrics`` entry of ``headneck analyze`` for one run.

    Parameters
    ----------
    bag : headneck_ros.bag.Bag
        The run.
    wrench : headneck_ros.input_load_analysis.InputWrench
        Its ``simulator/wrench`` samples.
    quantities : dict
        :attr:`headneck_ros.analysis.Series.quantities` of the bag.
    cfc : int, optional
        Channel frequency class for the sampled metrics (:func:`sampled_histories`).

    Returns
    -------
    dict
        ``method`` ('replayed' or 'sampled': which of the two to use), ``replayed`` (the
        METRIC_KEYS of the replay, or None), ``sampled`` (those of the samples), ``cfc``,
        ``filtered`` (the histories filtered) and ``replay``: ``made`` (bool), ``reason`` (why
        not, empty if made), ``notes``, ``input_samples``, ``loads``,
        ``max_position_error`` (rad or m) and its time ``max_position_error_t_s``,
        ``points`` and ``outcome`` of the dense solution.

    """
    histories = sampled_histories(quantities, cfc)
    sampled = run_metrics.metrics_of_histories(histories)
    replay = prepare_replay(bag, wrench, quantities)
    info = {'made': False, 'reason': replay.reason, 'notes': list(replay.notes),
            'input_samples': replay.input_samples, 'loads': len(replay.loads),
            'max_position_error': None, 'max_position_error_t_s': None, 'points': None,
            'outcome': None}
    replayed = None
    if not replay.reason:
        error, at, outcome = check_replay(replay, quantities)
        info['max_position_error'], info['max_position_error_t_s'] = error, at
        if not error <= REPLAY_TOL:
            info['reason'] = (f'the replay does not reproduce the recorded joint states: '
                              f'|difference| {error:.3g} at t = {at:.6f} s (tolerance '
                              f'{REPLAY_TOL:g}; solver {outcome.name.lower()}): a reset, a '
                              'rejected or lost input, or a parameter changed during the run')
        else:
            dense = run_metrics.dense_metrics(replay.run, replay.loads, replay.t_end,
                                              replay.t_start)
            info['points'], info['outcome'] = dense.points, dense.outcome.name.lower()
            if dense.success:
                replayed, info['made'] = dense.values, True
            else:
                info['reason'] = (f'the replay stopped at t = {dense.t_stop:.6f} s '
                                  f'({info["outcome"]})')
    return {
        'method': REPLAYED if replayed is not None else SAMPLED,
        'replayed': replayed,
        'sampled': sampled,
        'cfc': cfc,
        'filtered': [n for n in CFC_SIGNALS if n in histories] if cfc else [],
        'replay': info,
    }
