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
The options that define one run's inputs, for the verbs that solve runs (``study``, ...).

``--params FILE``, the impact options (``--impact-force FX FZ``, ``--impact-moment``,
``--impact-duration``, ``--impact-start``, ``--impact-shape``, ``--impact-point D R``,
``--impact-frame``) and ``--set KEY=VALUE`` (repeatable, applied last, in order: any key of
:mod:`headneck_ros.run_keys`, or a whole array parameter as ``model.stiffness=[20,5,0]``).
:func:`base_case` turns them into a run_keys.Case.
"""

import argparse

from headneck_ros import loads, param_files, params, run_keys
from headneck_ros.errors import HeadneckError
import yaml


def add_run_arguments(parser):
    """Add ``--params FILE`` and ``--set KEY=VALUE``."""
    parser.add_argument('--params', metavar='FILE',
                        help='ROS 2 parameter file (layout of config/headneck.yaml)')
    parser.add_argument('--set', dest='set_values', action='append', default=[],
                        metavar='KEY=VALUE',
                        help='set a run parameter (model.body_mass=80, model.stiffness[0]=30, '
                             'model.damping=[1,0.5,0]), an impact key (impact.force_x=800) or '
                             'activation=0.5; repeatable, applied after the other options')


def add_impact_arguments(parser):
    """Add the impact options of ``headneck simulate``, defaults of loads.Impact()."""
    d = loads.Impact()
    parser.add_argument('--impact-force', type=float, nargs=2, metavar=('FX', 'FZ'),
                        default=d.force,
                        help=f'peak impact force, N (default {d.force[0]:g} {d.force[1]:g}); '
                             '0 0 and no moment for no impact')
    parser.add_argument('--impact-moment', type=float, default=d.moment,
                        help=f'peak impact moment about +y, N m (default {d.moment:g})')
    parser.add_argument('--impact-duration', type=float, default=d.duration,
                        help=f'impact duration, s (default {d.duration:g})')
    parser.add_argument('--impact-start', type=float, default=d.start,
                        help=f'impact start, s (default {d.start:g})')
    parser.add_argument('--impact-shape', type=loads.shape_name, choices=loads.SHAPES,
                        default=d.shape, help=f'impact pulse shape (default {d.shape})')
    parser.add_argument('--impact-point', type=float, nargs=2, metavar=('D', 'R'),
                        help='application point, m: D along the head axis from the head-neck '
                             'joint, R forward of it (default: the head COM)')
    parser.add_argument('--impact-frame', choices=loads.FRAMES, default=d.frame,
                        help=f'frame of the force: world or head (default {d.frame})')


def parse_set(text):
    """
    Return (key, value) of one ``--set KEY=VALUE``.

    ``key`` is a run_keys.Key, or the name of a whole array parameter (str) with its list.
    """
    name, sep, word = str(text).partition('=')
    name, word = name.strip(), word.strip()
    if not sep or not name:
        raise HeadneckError(f'--set {text!r}: expected KEY=VALUE')
    rule = params.SPEC.get(name, (None, ('',)))[1]
    if rule[0] == 'list':
        try:
            value = yaml.safe_load(word)
        except yaml.YAMLError:
            value = word
        if not isinstance(value, list):
            raise HeadneckError(f'--set {name}={word}: expected a list such as [1, 2, 3], '
                                f'or {name}[i]=VALUE for one element')
        return name, value
    key = run_keys.parse_key(name)
    return key, run_keys.parse_value(key, word)


def impact_of(args):
    """Return the loads.Impact of the impact options (``loads.LoadError`` when invalid)."""
    return loads.Impact(force=tuple(args.impact_force), moment=args.impact_moment,
                        start=args.impact_start, duration=args.impact_duration,
                        shape=args.impact_shape,
                        point=tuple(args.impact_point) if args.impact_point else None,
                        frame=args.impact_frame)


def base_case(args):
    """
    Return the run_keys.Case of ``--params``, the impact options and ``--set``.

    The parameter file first, then the impact options, then each ``--set`` in order.
    """
    run = param_files.load_file(args.params)[0] if getattr(args, 'params', None) \
        else params.RunParams()
    case = run_keys.Case(run, impact_of(args), 0.0)
    for text in getattr(args, 'set_values', []):
        key, value = parse_set(text)
        if isinstance(key, str):
            case = case._replace(run=params.from_flat({key: value}, case.run))
        else:
            case = run_keys.apply({key: value}, *case)
    return case


def positive_float(text):
    """Argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not value > 0 or value == float('inf'):
        raise argparse.ArgumentTypeError(f'{text!r} must be a finite number > 0')
    return value
