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

from headneck_ros.params import RunParams
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor

NEEDS_RESET = 'takes effect at the next ~/reset'

# name: (description with units, (low, high) or None)
RUN_PARAMETERS = {
    'model.head_mass': ('m_H, head mass, kg (paper Table 1)', (0.0, 1e6)),
    'model.neck_mass': ('m_N, neck mass, kg (Table 1)', (0.0, 1e6)),
    'model.body_mass': ('m_B, torso mass, kg (Table 1)', (0.0, 1e6)),
    'model.neck_length': ('L, neck length, m (Table 1)', (0.0, 1e6)),
    'model.head_com_offset': ('h, head-neck joint to head COM, m (Table 1)', (0.0, 10.0)),
    'model.head_inertia': ('H_zz, head inertia about its COM, kg m^2 (Table 1)', (0.0, 1e6)),
    'model.neck_inertia': ('N_zz, neck inertia about its COM, kg m^2 (Table 1)', (0.0, 1e6)),
    'model.gravity': ('g, m/s^2, along -z', (0.0, 100.0)),
    'model.torso_axis_angle': ('alpha, direction of the torso translation chi, rad',
                               (-3.141592653589793, 3.141592653589793)),
    'model.stiffness': ('K of neck, head (N m/rad) and torso (N/m) joints, paper eq. 18, >= 0',
                        None),
    'model.damping': ('D of neck, head (N m s/rad) and torso (N s/m) joints, eq. 18, >= 0',
                      None),
    'model.rest_position': ('q_0, joint rest position: rad, rad, m', None),
    'model.active_stiffness': ('K added to neck, head joints at activation 1, N m/rad', None),
    'model.active_damping': ('D added to neck, head joints at activation 1, N m s/rad', None),
    'model.head_load_mass': ('m_L, mass carried on the head, kg (DESIGN.md section 2)',
                             (0.0, 1e3)),
    'model.head_load_offset': ('d_L, carried mass along the head axis from the head-neck '
                               'joint, m', (-10.0, 10.0)),
    'model.variant': ('full | published (DESIGN.md section 3)', None),
    'initial.position': ('initial xi, psi (rad), chi (m)', None),
    'initial.velocity': ('initial rates: rad/s, rad/s, m/s', None),
    'solver.method': ('dtm (with RK4 fallback) | rk4', None),
    'solver.tolerance': ('DTM tolerance: order ceil(-ln(tol)/2 + 1) and step (Jorba & Zou '
                         '2005)', (1e-16, 1e-2)),
    'solver.rk4_step': ('RK4 step and RK4 fallback step, s', (0.0, 1.0)),
    'solver.min_step': ('a DTM step estimate below this falls back to RK4, s', (0.0, 1.0)),
    'solver.max_step': ('longest DTM step, s', (0.0, 10.0)),
    'solver.max_steps': ('step limit of one advance, >= 1', None),
}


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
