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
The kernel arrays of a sweep's rows: parameter vectors, initial states, solver settings, loads.

:func:`build_batch` turns the columns of a sweep (one value per row for each key of the
distribution file, run_keys keys) into the arrays the compiled batch kernel
(:func:`headneck_ros.sweep_kernel.run_batch`) reads, with numpy over all rows at once, no
per-row Python; rows whose values the rules reject (params.SPEC and the model's own checks,
loads.Impact, loads.Activation) are marked invalid there, and :func:`invalid_reason` says why.
:func:`reference_case` is the same row through the per-run path (the definition the kernel is
tested against).
"""

from dataclasses import dataclass, fields
import types

from headneck_ros import dtm, loads, model, params, run_keys, sweep_kernel
from headneck_ros.errors import HeadneckError
from headneck_ros.transforms import P_HEAD_COM, P_HEAD_INERTIA, P_HEAD_MASS, P_TOTAL_MASS
import numpy as np


# The parameter-vector entries that are functions of several parameters (the head with its
# carried load and the total mass, params.ModelParams), and the fields they read.
_DERIVED = (P_HEAD_MASS, P_HEAD_COM, P_HEAD_INERTIA, P_TOTAL_MASS)
_HEAD_FIELDS = ('head_mass', 'head_com_offset', 'head_inertia', 'head_load_mass',
                'head_load_offset', 'body_mass', 'neck_mass')
# The parameters of ModelParams' rules between fields: rows that set one are checked whole.
_CROSS_CHECKED = ('model.rom_min', 'model.rom_max', 'model.rom_moment', 'model.rom_rate')
_IMPACT_FIELDS = {'impact.force_x': 0, 'impact.force_z': 1, 'impact.moment': 2}


@dataclass
class Batch:
    """
    The kernel's arrays of n rows (sweep_kernel.run_batch has their shapes).

    ``outcome`` is SUCCESS for the rows to run and INVALID for the rejected ones.
    """

    x0: np.ndarray
    p: np.ndarray
    pieces: np.ndarray
    n_pieces: np.ndarray
    points: np.ndarray
    breaks: np.ndarray
    n_breaks: np.ndarray
    order: np.ndarray
    max_step: np.ndarray
    min_step: np.ndarray
    rk4_step: np.ndarray
    max_steps: np.ndarray
    outcome: np.ndarray

    def __len__(self):
        """Return the number of rows."""
        return self.x0.shape[0]

    def rows(self, lo, hi):
        """Return the Batch of rows lo..hi-1 (copies: a chunk travels alone)."""
        return Batch(*(np.ascontiguousarray(getattr(self, f.name)[lo:hi]) for f in fields(self)))


def reference_case(values, run=None, impact=None):
    """
    Return the run_keys.Case of one row's ``{key: value}`` (the per-run path of a row).

    Its ``run`` and ``loads()`` given to :func:`headneck_ros.run_metrics.dense_metrics` give
    the row's metrics by definition.
    """
    return run_keys.apply(values, run, impact)


def _row_values(columns, i):
    out = {}
    for key, col in columns.items():
        value = col[i]
        out[key] = value.item() if isinstance(value, np.generic) else value
    return out


def _rule_ok(key, values):
    """Return the rows whose values the SPEC rule of a run key accepts (vectorised check)."""
    rule = params.SPEC[key.name][1]
    v = np.asarray(values, dtype=float)
    ok = np.isfinite(v)
    if rule[0] == 'list':
        if rule[2] is not None:
            ok &= v >= rule[2]
        return ok
    low, high, low_open = rule
    return ok & ((v > low) if low_open else (v >= low)) & (v <= high)


def _identity_columns(case, key):
    """
    Return the entries of p that equal the value of a model key (found by moving it a little).

    Entries that depend on several parameters (_DERIVED) are left out: they are recomputed.
    """
    base = model.kernel_parameters(case.run.model)
    value = float(run_keys.value_of(case, key))
    delta = 1e-3 * max(1.0, abs(value))
    for step in (delta, -delta):
        try:
            moved = run_keys.apply({key.text: value + step}, case.run).run
        except HeadneckError:
            continue
        diff = model.kernel_parameters(moved.model) - base
        diff[list(_DERIVED)] = 0.0
        idx = np.flatnonzero(diff != 0.0)
        if not np.allclose(diff[idx], step, rtol=1e-6, atol=0.0):
            raise HeadneckError(f'{key.text}: its effect on the model is not one parameter '
                                'entry; sweeps cannot set it')
        return idx
    raise HeadneckError(f'{key.text}: no value near {value:g} is accepted')


def build_batch(columns, n, case):
    """
    Return the Batch of n rows: the Case ``case`` with the drawn columns set, all rows at once.

    ``columns`` maps key texts to (n,) arrays (the fixed keys are already in ``case``).
    Rows whose values the rules reject get the outcome INVALID; :func:`invalid_reason`
    says why.
    """
    run, impact = case.run, case.impact
    keys = {text: run_keys.parse_key(text) for text in columns}
    valid = np.ones(n, bool)
    p = np.tile(model.kernel_parameters(run.model), (n, 1))
    x0 = np.tile(np.array([*run.initial.position, *run.initial.velocity]), (n, 1))
    solver = {name: np.full(n, getattr(run.solver, name)) for name in
              ('tolerance', 'max_step', 'min_step', 'rk4_step', 'max_steps')}
    head = {name: np.full(n, float(getattr(run.model, name))) for name in _HEAD_FIELDS}
    derived = False
    imp = {'force': [np.full(n, f) for f in impact.force], 'moment': np.full(n, impact.moment),
           'start': np.full(n, impact.start), 'duration': np.full(n, impact.duration)}
    point = None if impact.point is None else [np.full(n, float(v)) for v in impact.point]
    components = {i for i, peak in enumerate((*impact.force, impact.moment)) if peak != 0.0}
    level = np.full(n, case.activation)
    cross = False
    for text, values in columns.items():
        key = keys[text]
        v = np.asarray(values, dtype=float)
        if key.kind == 'activation':
            valid &= np.isfinite(v) & (v >= 0.0) & (v <= 1.0)
            level = v
            continue
        if key.kind == 'impact':
            field = text.split('.', 1)[1]
            valid &= np.isfinite(v)
            if text in _IMPACT_FIELDS:
                comp = _IMPACT_FIELDS[text]
                components.add(comp)
                if comp < 2:
                    imp['force'][comp] = v
                else:
                    imp['moment'] = v
            elif field in ('start', 'duration'):
                valid &= (v > 0.0) if field == 'duration' else (v >= 0.0)
                imp[field] = v
            else:
                if point is None:
                    point = [None, np.zeros(n)]  # d from each row's head COM, below
                point[0 if field == 'point_d' else 1] = v
            continue
        valid &= _rule_ok(key, v)
        group, name = key.name.split('.', 1)
        cross |= key.name in _CROSS_CHECKED
        if group == 'initial':
            x0[:, (0 if name == 'position' else 3) + key.index] = v
        elif group == 'solver':
            solver[name] = v
        else:
            if name in _HEAD_FIELDS:
                head[name] = v
                derived = True
            p[:, _identity_columns(case, key)] = v[:, None]
    if derived:
        with np.errstate(all='ignore'):
            ns = types.SimpleNamespace(**head)
            mass, com, inertia = params.ModelParams.head_with_load(ns)
            p[:, P_HEAD_MASS], p[:, P_HEAD_COM], p[:, P_HEAD_INERTIA] = mass, com, inertia
            p[:, P_TOTAL_MASS] = params.ModelParams.total_mass.fget(ns)
    if cross:
        # The model's rules between fields (range of motion): the rows one by one.
        for i in np.flatnonzero(valid):
            try:
                reference_case(_row_values(columns, i), run, impact)
            except HeadneckError:
                valid[i] = False
    if point is not None and point[0] is None:
        point[0] = p[:, P_HEAD_COM].copy()
    pieces, n_pieces, points, breaks, n_breaks = _load_arrays(
        n, impact, imp, sorted(components), point, p[:, P_HEAD_COM], level)
    with np.errstate(all='ignore'):
        order = np.array([dtm.order_for(float(tol)) if ok else 2
                          for tol, ok in zip(solver['tolerance'], valid)], dtype=np.int64)
    outcome = np.where(valid, sweep_kernel.SUCCESS, sweep_kernel.INVALID).astype(np.int64)
    return Batch(x0, p, pieces, n_pieces, points, breaks, n_breaks, order,
                 solver['max_step'].astype(float), solver['min_step'].astype(float),
                 solver['rk4_step'].astype(float), solver['max_steps'].astype(np.int64), outcome)


def _load_arrays(n, impact, imp, components, point, head_com, level):
    """
    Return the load arrays of every row: the impact's pieces scaled from its unit pulse.

    loads.pulse_pieces of the shape at start 0, duration 1 and peak 1, each piece moved to
    [start + T s0, start + T s1) with its coefficients scaled to the peak and the duration
    (a polynomial's c_k by peak / T^k, a sine's amplitude by the peak and its rate by 1/T).
    """
    unit = np.array(loads.pulse_pieces(impact.shape, 0.0, 1.0, 1.0), dtype=float).reshape(-1, 7)
    start, duration = imp['start'][:, None], imp['duration'][:, None]
    peaks = [*imp['force'], imp['moment']]
    rows = []
    for comp in components:
        peak = np.asarray(peaks[comp], dtype=float)[:, None]
        block = np.empty((n, unit.shape[0], 8))
        block[:, :, 0] = loads.FIRST_POINT + comp
        block[:, :, 1] = start + duration * unit[:, 0]
        block[:, :, 2] = start + duration * unit[:, 1]
        block[:, :, 3] = unit[:, 2]
        poly = unit[:, 2] == loads.POLY
        with np.errstate(all='ignore'):
            block[:, :, 4] = unit[:, 3] * peak
            block[:, :, 5] = np.where(poly, unit[:, 4] * peak / duration, unit[:, 4] / duration)
            block[:, :, 6] = np.where(poly, unit[:, 5] * peak / duration ** 2, unit[:, 5])
            block[:, :, 7] = np.where(poly, unit[:, 6] * peak / duration ** 3, 0.0)
        rows.append(block)
    n_points = 1 if components else 0
    points = np.zeros((n, n_points, 3))
    if n_points:
        d, r = (head_com, np.zeros(n)) if point is None else point
        points[:, 0, 0], points[:, 0, 1] = d, r
        points[:, 0, 2] = loads.FRAMES.index(impact.frame)
    unit_breaks = np.unique(unit[:, :2]) if components else np.zeros(0)
    breaks = [start + duration * unit_breaks]
    if np.any(level > 0.0):
        act = np.zeros((n, 1, 8))
        act[:, 0, 0] = loads.ACTIVATION
        act[:, 0, 2] = np.inf
        act[:, 0, 3] = loads.POLY
        act[:, 0, 4] = level
        rows.append(act)
        breaks.insert(0, np.zeros((n, 1)))
    pieces = np.concatenate(rows, axis=1) if rows else np.zeros((n, 0, 8))
    breaks = np.concatenate(breaks, axis=1)
    return (np.ascontiguousarray(pieces), np.full(n, pieces.shape[1], dtype=np.int64),
            points, np.ascontiguousarray(breaks), np.full(n, breaks.shape[1], dtype=np.int64))


def invalid_reason(columns, i, case):
    """Return the one-line reason the rules reject row ``i`` (None when they accept it)."""
    try:
        reference_case(_row_values(columns, i), case.run, case.impact)
    except HeadneckError as error:
        return str(error)
    return None
