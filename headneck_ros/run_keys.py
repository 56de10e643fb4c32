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
The keys that name one input of a run, for studies and sweeps: key -> (RunParams, Impact, ...).

No ROS. A key is one of

- a run parameter of ``params.SPEC`` with a scalar value (``model.body_mass``,
  ``solver.tolerance``, ``model.variant``), or one element of an array parameter,
  ``name[i]`` (``model.stiffness[0]``, the neck joint's K);
- an impact key, a field of loads.Impact: ``impact.force_x``, ``impact.force_z`` (N, peak, in
  the impact's frame), ``impact.moment`` (N m), ``impact.duration``, ``impact.start`` (s),
  ``impact.point_d``, ``impact.point_r`` (m, the application point; setting one of them moves
  the impact off the head COM, the other one keeping its COM value: d = h' of the run, r = 0),
  ``impact.shape``, ``impact.frame``;
- ``activation``: the neck muscle activation level u in [0, 1] over the whole run
  (loads.Activation);
- ``posture[i]``: a held posture, joint i's initial position ``initial.position[i]`` (rad,
  rad, m), with the rest positions ``model.rest_position`` of the joints that have a stiffness
  set so that the joints hold the start in static equilibrium against gravity and the stops
  (:func:`held`): the head and neck start still in that posture instead of falling from it.
  Studies only (a sweep rejects it).

:func:`apply` turns ``{key: value}`` into a :class:`Case` (run, impact, activation) whose
:meth:`Case.loads` are what the solver takes. Every value is checked by the rule of what it
sets (params.SPEC, loads.Impact, loads.Activation): a bad key or value is a HeadneckError with
a one-line message naming it.
"""

from dataclasses import replace
import re
from typing import NamedTuple

from headneck_ros import loads, model, params
from headneck_ros.errors import HeadneckError
import numpy as np

IMPACT_KEYS = ('impact.force_x', 'impact.force_z', 'impact.moment', 'impact.duration',
               'impact.start', 'impact.point_d', 'impact.point_r', 'impact.shape',
               'impact.frame')
"""The impact keys, the fields of loads.Impact they set."""

ACTIVATION_KEY = 'activation'
"""The muscle activation level over the whole run, 0..1."""

POSTURE = 'posture'
"""``posture[i]``: joint i's initial position, held in equilibrium by the rest positions."""

_STRING_KEYS = ('impact.shape', 'impact.frame')
_ELEMENT = re.compile(r'^([a-z_.]+)\[(\d+)\]$')


class Key(NamedTuple):
    """
    A parsed key: its ``kind``, 'run', 'impact', 'activation' or 'posture'.

    ``name`` is the run parameter or the key.

    ``index`` is the element of an array run parameter, None for a scalar.
    """

    text: str
    kind: str
    name: str
    index: int = None


def parse_key(text):
    """
    Return the Key that ``text`` names, or raise HeadneckError saying which keys exist.

    Parameters
    ----------
    text : str
        ``model.body_mass``, ``model.stiffness[0]``, ``impact.force_x``, ``activation``, ...

    Returns
    -------
    Key
        The parsed key.

    """
    text = str(text).strip()
    if text == ACTIVATION_KEY:
        return Key(text, 'activation', text)
    if text in IMPACT_KEYS:
        return Key(text, 'impact', text)
    match = _ELEMENT.match(text)
    name, index = (match.group(1), int(match.group(2))) if match else (text, None)
    if name == POSTURE:
        if index is None or index >= 3:
            raise HeadneckError(f'{text}: name one joint, {POSTURE}[0] .. {POSTURE}[2]')
        return Key(text, POSTURE, name, index)
    if name not in params.SPEC:
        raise HeadneckError(f'unknown key {text!r}: expected a run parameter (see '
                            'config/headneck.yaml; name[i] for an element of an array), '
                            f'{", ".join(IMPACT_KEYS)}, {ACTIVATION_KEY} or {POSTURE}[i]')
    rule = params.SPEC[name][1]
    if rule[0] == 'list':
        if index is None:
            raise HeadneckError(f'{name} is an array of {rule[1]}: name one element, '
                                f'{name}[0] .. {name}[{rule[1] - 1}]')
        if index >= rule[1]:
            raise HeadneckError(f'{text}: {name} has {rule[1]} elements, '
                                f'{name}[0] .. {name}[{rule[1] - 1}]')
    elif index is not None:
        raise HeadneckError(f'{text}: {name} is not an array')
    return Key(text, 'run', name, index)


def is_numeric(key):
    """Return True when the values of ``key`` (a Key or its text) are numbers."""
    key = key if isinstance(key, Key) else parse_key(key)
    if key.kind == 'run':
        return params.SPEC[key.name][1][0] not in ('choice',)
    return key.text not in _STRING_KEYS


def parse_value(key, text):
    """
    Return the value of ``key`` that the command-line word ``text`` gives.

    Numbers for numeric keys (an integer for an integer parameter), the word itself for a
    choice (``model.variant``, ``impact.shape``, ...). A word that is not a number where one is
    needed is a HeadneckError.
    """
    key = key if isinstance(key, Key) else parse_key(key)
    if not is_numeric(key):
        return str(text)
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise HeadneckError(f'{key.text}={text!r} is not a number') from None
    if key.kind == 'run' and params.SPEC[key.name][1][0] == 'int':
        if not value.is_integer():
            raise HeadneckError(f'{key.text}={text!r} is not an integer')
        return int(value)
    return value


class Case(NamedTuple):
    """
    One run's inputs: its RunParams, its impact (None: none) and its activation level.

    :meth:`loads` gives the solver's loads.
    """

    run: params.RunParams
    impact: loads.Impact = None
    activation: float = 0.0

    def loads(self):
        """Return the loads: the impact unless all its peaks are 0, the activation if > 0."""
        out = []
        imp = self.impact
        if imp is not None and (any(imp.force) or imp.moment):
            out.append(imp)
        if self.activation > 0.0:
            out.append(loads.Activation(self.activation))
        return out


def _set_run(run, updates):
    flat = {}
    for key, value in updates:
        if key.index is None:
            flat[key.name] = value
        else:
            base = list(flat.get(key.name, getattr(getattr(run, key.name.split('.')[0]),
                                                   key.name.split('.')[1])))
            try:
                base[key.index] = float(value)
            except (TypeError, ValueError):
                raise HeadneckError(f'{key.text}={value!r} is not a number') from None
            flat[key.name] = base
    return params.from_flat(flat, run)


def _set_impact(impact, updates, run):
    fields = {}
    point = impact.point
    for key, value in updates:
        field = key.text.split('.', 1)[1]
        if field in ('point_d', 'point_r'):
            if point is None:
                point = (run.model.head_with_load()[1], 0.0)
            point = (value, point[1]) if field == 'point_d' else (point[0], value)
            fields['point'] = point
        elif field in ('force_x', 'force_z'):
            force = list(fields.get('force', impact.force))
            force[0 if field == 'force_x' else 1] = value
            fields['force'] = tuple(force)
        else:
            fields[field] = loads.shape_name(value) if field == 'shape' else value
    try:
        return replace(impact, **fields)
    except (TypeError, ValueError) as error:
        if isinstance(error, HeadneckError):
            raise
        raise HeadneckError(f'impact {fields}: {error}') from None


def apply(values, run=None, impact=None, activation=0.0):
    """
    Return the Case of ``values`` set on top of a base run, impact and activation.

    Parameters
    ----------
    values : dict
        ``{key: value}`` (keys as text or Key); the run keys are applied first, so that an
        impact point's COM default is the head of the new run.
    run : params.RunParams, optional
        Base run parameters (default: the defaults).
    impact : loads.Impact, optional
        Base impact (default: ``loads.Impact()``, the default impact of ``headneck
        simulate``). Impact keys act on it even where its peaks are zero.
    activation : float
        Base activation level, 0..1.

    Returns
    -------
    Case
        The run, the impact and the activation.

    """
    run = run if run is not None else params.RunParams()
    impact = impact if impact is not None else loads.Impact()
    keys = [(k if isinstance(k, Key) else parse_key(k), v) for k, v in values.items()]
    run_updates = [(k, v) for k, v in keys if k.kind == 'run']
    posture = [(Key(f'initial.position[{k.index}]', 'run', 'initial.position', k.index), v)
               for k, v in keys if k.kind == POSTURE]
    if run_updates or posture:
        run = _set_run(run, run_updates + posture)
    if posture:
        run = held(run)
    impact_updates = [(k, v) for k, v in keys if k.kind == 'impact']
    if impact_updates:
        impact = _set_impact(impact, impact_updates, run)
    for key, value in keys:
        if key.kind == 'activation':
            activation = value
    try:
        level = float(activation)
    except (TypeError, ValueError):
        raise HeadneckError(f'{ACTIVATION_KEY}={activation!r} is not a number') from None
    loads.Activation(level)  # its rule: finite, 0..1
    return Case(run, impact, level)


def held(run):
    """
    Return ``run`` with the rest positions that hold its initial position still.

    At rest the joint torques balance gravity, tau(q; q0) = G(q) (DESIGN.md section 2; the
    stops included): tau is linear in q0, tau(q; q0) = tau(q; 0) + K q0, so
    q0 = (G(q) - tau(q; 0)) / K for every joint with K > 0 (the others keep theirs).
    """
    q = np.array(run.initial.position, dtype=float)
    p = model.kernel_parameters(replace(run.model, rest_position=(0.0, 0.0, 0.0)))
    need = model.gravity_terms(q, p) - model.joint_torques(q, np.zeros(3), p)
    stiffness = np.array(run.model.stiffness, dtype=float)
    rest = [float(need[i] / k) if k > 0.0 else run.model.rest_position[i]
            for i, k in enumerate(stiffness)]
    return params.from_flat({'model.rest_position': rest}, run)


def value_of(case, key):
    """Return the value that ``key`` has in ``case`` (a point at the COM reads as h', 0)."""
    key = key if isinstance(key, Key) else parse_key(key)
    if key.kind == 'activation':
        return case.activation
    if key.kind == POSTURE:
        return case.run.initial.position[key.index]
    if key.kind == 'run':
        group, field = key.name.split('.', 1)
        value = getattr(getattr(case.run, group), field)
        return value if key.index is None else value[key.index]
    field = key.text.split('.', 1)[1]
    imp = case.impact
    if field in ('force_x', 'force_z'):
        return imp.force[0 if field == 'force_x' else 1]
    if field in ('point_d', 'point_r'):
        point = imp.point or (case.run.model.head_with_load()[1], 0.0)
        return point[0 if field == 'point_d' else 1]
    return getattr(imp, field)
