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
Parameters of the model, the initial state and the solver.

Names are the ROS parameter names of the simulator node (``model.head_mass``, ...); a parameter
file in the ROS 2 layout (``simulator: ros__parameters: model: ...``) maps onto these dataclasses
with :func:`headneck_ros.param_files.load_file`, a flat ``{'model.head_mass': 4.0}`` dict with
:func:`from_flat`.

Units: kg, m, kg m^2, rad, s. Defaults of the geometry and masses are Table 1 of the paper
(Adeleye et al. 2020); the joint stiffness and damping defaults are discussed in the README.
"""

from dataclasses import asdict, dataclass, field, fields, replace
import math

from headneck_ros.errors import ParameterError

JOINT_NAMES = ('neck_flexion', 'head_flexion', 'torso_translation')
"""The joints of q = (xi, psi, chi), in this order: the order of every per-joint parameter (and
of the ``joint_states`` topic), defined here once."""

VARIANTS = ('full', 'published')

# Default range of motion, neck and head joints (README "Range of motion" cites the sources).
ROM_MIN = (-0.75, -0.56)
ROM_MAX = (0.70, 0.26)
ROM_MOMENT = (1.0, 1.0)
ROM_RATE = (30.0, 30.0)
METHODS = ('dtm', 'rk4', 'scipy')

# The run parameters, the one place their meaning and accepted range are written (the ROS
# ParameterDescriptors of headneck_ros.nodes.ros_params are built from it):
# name -> (description with units and source, rule). A rule is (low, high, low_open) for a
# number, ('list', size, minimum or None), ('choice', options) or ('int', minimum).
SPEC = {
    'model.head_mass': ('m_H, head mass, kg (paper Table 1)', (0.0, 1e6, True)),
    'model.neck_mass': ('m_N, neck mass, kg (Table 1)', (0.0, 1e6, True)),
    'model.body_mass': ('m_B, torso mass, kg (Table 1)', (0.0, 1e6, True)),
    'model.neck_length': ('L, neck length, m (Table 1)', (0.0, 1e6, True)),
    'model.head_com_offset': ('h, head-neck joint to head COM, m (Table 1)', (0.0, 10.0, True)),
    'model.head_inertia': ('H_zz, head inertia about its COM, kg m^2 (Table 1)',
                           (0.0, 1e6, True)),
    'model.neck_inertia': ('N_zz, neck inertia about its COM, kg m^2 (Table 1)',
                           (0.0, 1e6, True)),
    'model.gravity': ('g, m/s^2, along -z', (0.0, 100.0, False)),
    'model.torso_axis_angle': ('alpha, direction of the torso translation chi, rad',
                               (-math.pi, math.pi, False)),
    'model.stiffness': ('K of neck, head (N m/rad) and torso (N/m) joints, paper eq. 18',
                        ('list', 3, 0.0)),
    'model.damping': ('D of neck, head (N m s/rad) and torso (N s/m) joints, eq. 18',
                      ('list', 3, 0.0)),
    'model.rest_position': ('q_0, joint rest position: rad, rad, m', ('list', 3, None)),
    'model.active_stiffness': ('K added to neck, head joints at activation 1, N m/rad',
                               ('list', 2, 0.0)),
    'model.active_damping': ('D added to neck, head joints at activation 1, N m s/rad',
                             ('list', 2, 0.0)),
    'model.head_load_mass': ('m_L, mass carried on the head, kg (DESIGN.md section 2)',
                             (0.0, 1e3, False)),
    'model.head_load_offset': ('d_L, carried mass along the head axis from the head-neck '
                               'joint, m', (-10.0, 10.0, False)),
    'model.rom_min': ('lower end of the neck, head range of motion (extension), rad '
                      '(DESIGN.md section 6; README "Range of motion")', ('list', 2, None)),
    'model.rom_max': ('upper end of the neck, head range of motion (flexion), rad',
                      ('list', 2, None)),
    'model.rom_moment': ('a, scale of the neck, head range-of-motion stop torques, N m; 0 '
                         'switches a stop off', ('list', 2, 0.0)),
    'model.rom_rate': ('b, exponential rate of the neck, head stop torques, 1/rad',
                       ('list', 2, 0.0)),
    'model.variant': ('full | published (DESIGN.md section 3)', ('choice', VARIANTS)),
    'initial.position': ('initial xi, psi (rad), chi (m)', ('list', 3, None)),
    'initial.velocity': ('initial rates: rad/s, rad/s, m/s', ('list', 3, None)),
    'solver.method': ('dtm (with RK4 fallback) | rk4 | scipy (headneck simulate only)',
                      ('choice', METHODS)),
    'solver.tolerance': ('DTM tolerance: order ceil(-ln(tol)/2 + 1) and step (Jorba & Zou '
                         '2005); scipy rtol and atol', (1e-16, 1e-2, False)),
    'solver.rk4_step': ('RK4 step and RK4 fallback step, s', (0.0, 1.0, True)),
    'solver.min_step': ('a DTM step estimate below this falls back to RK4, s', (0.0, 1.0, True)),
    'solver.max_step': ('longest DTM step, s', (0.0, 10.0, True)),
    'solver.max_steps': ('step limit of one integration', ('int', 1)),
}


def _vector(name, value, size=3):
    try:
        vec = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ParameterError(name, value, f'a list of {size} finite numbers') from None
    if len(vec) != size or not all(math.isfinite(v) for v in vec):
        raise ParameterError(name, value, f'a list of {size} finite numbers')
    return vec


def _number(name, value, low=-math.inf, high=math.inf, low_open=False):
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if ok:
        value = float(value)
        ok = math.isfinite(value) and (value > low if low_open else value >= low) and value <= high
    if not ok:
        bracket = '(' if low_open else '['
        raise ParameterError(name, value, f'a finite number in {bracket}{low:g}, {high:g}]')
    return value


def check(name, value):
    """Return ``value`` converted and checked by the SPEC rule of ``name``, or raise."""
    rule = SPEC[name][1]
    if rule[0] == 'list':
        _, size, minimum = rule
        vec = _vector(name, value, size)
        if minimum is not None and min(vec) < minimum:
            raise ParameterError(name, list(vec), f'{size} finite numbers >= {minimum:g}')
        return vec
    if rule[0] == 'choice':
        if value not in rule[1]:
            raise ParameterError(name, value, ' or '.join(rule[1]))
        return value
    if rule[0] == 'int':
        if not isinstance(value, int) or isinstance(value, bool) or value < rule[1]:
            raise ParameterError(name, value, f'an integer >= {rule[1]}')
        return value
    return _number(name, value, *rule)


def _check_fields(obj, group):
    for item in fields(obj):
        object.__setattr__(obj, item.name, check(f'{group}.{item.name}',
                                                 getattr(obj, item.name)))


@dataclass(frozen=True)
class ModelParams:
    """
    Physical parameters of the 3-DOF head-neck chain (DESIGN.md sections 1-3).

    Stiffness, damping and rest position are per joint, in the order of JOINT_NAMES
    (neck_flexion, head_flexion, torso_translation).
    """

    head_mass: float = 4.0             # m_H, kg (Table 1)
    neck_mass: float = 1.2             # m_N, kg (Table 1)
    body_mass: float = 100.0           # m_B, kg (Table 1)
    neck_length: float = 0.12          # L, m (Table 1)
    head_com_offset: float = 0.06      # h, m (Table 1)
    head_inertia: float = 0.025        # H_zz, kg m^2 (Table 1)
    neck_inertia: float = 0.003        # N_zz, kg m^2 (Table 1)
    gravity: float = 9.81              # g, m/s^2
    torso_axis_angle: float = 0.0      # alpha, rad (DESIGN.md section 1)
    stiffness: tuple = (20.0, 5.0, 0.0)        # K, N m/rad, N m/rad, N/m (eq. 18)
    damping: tuple = (0.6, 0.3, 0.0)           # D, N m s/rad, N m s/rad, N s/m (eq. 18)
    rest_position: tuple = (0.0, 0.0, 0.0)     # q_0, rad, rad, m (eq. 18)
    active_stiffness: tuple = (20.0, 10.0)     # neck, head joints at activation 1, N m/rad
    active_damping: tuple = (1.0, 0.5)         # neck, head joints at activation 1, N m s/rad
    head_load_mass: float = 0.0        # m_L, kg, carried on the head (DESIGN.md section 2)
    head_load_offset: float = 0.15     # d_L, m along the head axis from the head-neck joint
    # Range-of-motion stops of the neck and head joints (DESIGN.md section 6, README "Range of
    # motion"): tau = -a [exp(b (q - q_max)) - exp(b (q_min - q))].
    rom_min: tuple = ROM_MIN          # rad, extension limits of neck, head
    rom_max: tuple = ROM_MAX          # rad, flexion limits of neck, head
    rom_moment: tuple = ROM_MOMENT    # a, N m
    rom_rate: tuple = ROM_RATE        # b, 1/rad
    variant: str = 'full'

    def __post_init__(self):
        _check_fields(self, 'model')
        for j, joint in enumerate(JOINT_NAMES[:2]):
            if not self.rom_min[j] < self.rom_max[j]:
                raise ParameterError('model.rom_min', list(self.rom_min),
                                     f'below model.rom_max ({list(self.rom_max)}) for {joint}')
            if self.rom_moment[j] > 0.0 and not self.rom_rate[j] > 0.0:
                raise ParameterError('model.rom_rate', list(self.rom_rate),
                                     f'> 0 where model.rom_moment > 0 ({joint})')

    @property
    def total_mass(self):
        """Mass moved by the torso translation, m_B + m_N + m_H' (DESIGN.md section 2, M33)."""
        return self.body_mass + self.neck_mass + self.head_mass + self.head_load_mass

    def head_with_load(self):
        """
        Return (m_H', h', H_zz') of the head with its carried load (DESIGN.md section 2).

        The load is a point mass m_L at d_L on the head axis:
        m_H' = m_H + m_L, h' = (m_H h + m_L d_L) / m_H',
        H_zz' = H_zz + m_H (h - h')^2 + m_L (d_L - h')^2.
        """
        m_h, h, m_l, d_l = (self.head_mass, self.head_com_offset, self.head_load_mass,
                            self.head_load_offset)
        mass = m_h + m_l
        com = (m_h * h + m_l * d_l) / mass
        inertia = self.head_inertia + m_h * (h - com) ** 2 + m_l * (d_l - com) ** 2
        return mass, com, inertia


@dataclass(frozen=True)
class InitialState:
    """Initial generalized position (rad, rad, m) and velocity (rad/s, rad/s, m/s)."""

    position: tuple = (0.0, 0.0, 0.0)
    velocity: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        _check_fields(self, 'initial')


@dataclass(frozen=True)
class SolverOptions:
    """
    Integration method and its accuracy settings.

    ``tolerance`` sets the DTM order and step (DESIGN.md section 4) and the rtol/atol of the
    scipy reference; ``rk4_step`` is the fixed RK4 step and the RK4 fallback sub-step;
    ``min_step`` is the smallest DTM step accepted before a step falls back to RK4.
    """

    method: str = 'dtm'
    tolerance: float = 1e-12
    rk4_step: float = 1e-4
    min_step: float = 1e-9
    max_step: float = 0.05
    max_steps: int = 10_000_000

    def __post_init__(self):
        _check_fields(self, 'solver')


@dataclass(frozen=True)
class RunParams:
    """Everything that defines a run: model, initial state and solver."""

    model: ModelParams = field(default_factory=ModelParams)
    initial: InitialState = field(default_factory=InitialState)
    solver: SolverOptions = field(default_factory=SolverOptions)

    def to_flat(self):
        """Return the flat ROS-style dict, e.g. ``{'model.head_mass': 4.0, ...}``."""
        flat = {}
        for group in ('model', 'initial', 'solver'):
            for key, value in asdict(getattr(self, group)).items():
                flat[f'{group}.{key}'] = list(value) if isinstance(value, tuple) else value
        return flat


GROUPS = {'model': ModelParams, 'initial': InitialState, 'solver': SolverOptions}


def from_flat(flat, base=None):
    """
    Build RunParams from a flat dict of ROS-style names, on top of ``base`` (default: defaults).

    Unknown names raise ParameterError, so a typo in a parameter file is not silently ignored.
    """
    base = base or RunParams()
    updates = {group: {} for group in GROUPS}
    for name, value in flat.items():
        group, _, key = name.partition('.')
        cls = GROUPS.get(group)
        if cls is None or key not in {f.name for f in fields(cls)}:
            raise ParameterError(name, value, 'a known parameter name (see config/headneck.yaml)')
        updates[group][key] = tuple(value) if isinstance(value, list) else value
    try:
        return RunParams(**{group: replace(getattr(base, group), **updates[group])
                            for group in GROUPS})
    except TypeError as error:  # a wrong type that the dataclass rejects before validation
        raise ParameterError('parameters', flat, str(error)) from None


def from_flat_known(flat):
    """
    Build RunParams from the known, valid entries of a flat dict; defaults for the others.

    For the stored parameters of a recorded run, which may be partial, damaged or from another
    version of the package: an unknown name or a value its SPEC rule rejects is left out.

    Parameters
    ----------
    flat : dict or None
        Flat ROS-style names to values.

    Returns
    -------
    RunParams
        The run; ``RunParams()`` when nothing usable is given.

    """
    usable = {}
    for name, value in (flat or {}).items():
        if name not in SPEC:
            continue
        try:
            check(name, tuple(value) if isinstance(value, list) else value)
        except ParameterError:
            continue
        usable[name] = value
    try:
        return from_flat(usable)
    except ParameterError:  # valid one by one, not together
        return RunParams()
