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
ParameterDescriptors of the run parameters (``model.``, ``initial.``, ``solver.``).

The names, defaults and validation are those of :mod:`headneck_ros.params`; this module only adds
the ROS side: a description with units and, where physics bounds a scalar, a
``floating_point_range`` (which also rejects NaN and inf before the on-set callback runs).
Numbers are dynamically typed so that a parameter file may write ``stiffness: [20, 5, 0]``;
:func:`headneck_ros.params.from_flat` checks every value.
"""

from headneck_ros.params import RunParams, SPEC
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor

NEEDS_RESET = 'takes effect at the next ~/reset'

# name: (description with units, (low, high) or None), from headneck_ros.params.SPEC.
RUN_PARAMETERS = {name: (text, None if isinstance(rule[0], str) else rule[:2])
                  for name, (text, rule) in SPEC.items()}


def run_descriptor(name):
    """
    Return the ParameterDescriptor of run parameter ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`RUN_PARAMETERS`, e.g. ``'model.head_mass'``.

    Returns
    -------
    ParameterDescriptor
        Dynamically typed, with the description, the range if any and the reset note.

    """
    text, bounds = RUN_PARAMETERS[name]
    descriptor = ParameterDescriptor(name=name, description=text, dynamic_typing=True,
                                     additional_constraints=NEEDS_RESET)
    if bounds is not None:
        descriptor.floating_point_range = [FloatingPointRange(from_value=bounds[0],
                                                              to_value=bounds[1])]
    return descriptor


def node_descriptor(name, text, low=None, high=None, read_only=False):
    """
    Return a statically typed descriptor of a node parameter, with a range if given.

    Parameters
    ----------
    name : str
        Parameter name.
    text : str
        Description with units.
    low, high : float, optional
        Inclusive floating-point range.
    read_only : bool
        True when the value is read once at start.

    Returns
    -------
    ParameterDescriptor
        The descriptor.

    """
    descriptor = ParameterDescriptor(name=name, description=text, read_only=read_only)
    if low is not None:
        descriptor.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                              to_value=float(high))]
    return descriptor


def run_defaults():
    """Return the flat defaults of the run parameters, every name of :data:`RUN_PARAMETERS`."""
    flat = RunParams().to_flat()
    assert set(flat) == set(RUN_PARAMETERS), 'RUN_PARAMETERS out of date with params.py'
    return flat


def plain(value):
    """
    Return a parameter value as plain Python (arrays as lists of floats).

    Parameters
    ----------
    value : object
        ``Parameter.value``: a scalar, a string, or an array.array / list.

    Returns
    -------
    object
        The value with any sequence turned into a list.

    """
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    return list(value)
