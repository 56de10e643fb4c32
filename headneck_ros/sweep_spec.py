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
The distribution file of a sweep, and drawing its samples.

No ROS. The file is YAML with one mapping, ``parameters``, from a key of
:mod:`headneck_ros.run_keys` (a scalar run parameter, ``name[i]`` for one element of an
array parameter, an ``impact.*`` key or ``activation``) to its distribution,
``{uniform: [lo, hi]}``, ``{normal: [mean, sd]}`` or a fixed value (README "Sweeps")::

    parameters: {model.head_mass: {uniform: [3.5, 5.0]}, impact.point_r: 0.02}

A fixed value may be any value its key takes (``impact.shape: haversine``); a distribution
only a number. :func:`parse` checks everything that can be checked before drawing: the keys,
the distributions, the fixed values and the ends of a uniform range, by the rule of what they
set (params.SPEC, loads.Impact, loads.Activation, through run_keys.apply). Errors are one-line
HeadneckErrors naming the key. A normal distribution has unbounded tails: a draw that the
rules reject (a negative mass) becomes a row with the outcome ``invalid``, not an error.

:func:`draw` draws n samples of the distributed keys up front, so the table is the same
whatever runs it: ``random`` (numpy's default generator), ``lhs`` (Latin hypercube) or
``sobol`` (scrambled Sobol' points), both from scipy.stats.qmc; each key's column is its
distribution's inverse CDF of the unit samples (normal: scipy.special.ndtri).
"""

from dataclasses import dataclass
import math

from headneck_ros import loads, param_files, params, run_keys
from headneck_ros.errors import HeadneckError
import numpy as np

SAMPLINGS = ('random', 'lhs', 'sobol')
"""The sampling methods of :func:`draw`."""

KINDS = ('uniform', 'normal')
"""The distributions a key may have (or a fixed value)."""


@dataclass(frozen=True)
class Distribution:
    """
    The distribution of one key.

    ``kind`` is 'uniform' (a, b = lo, hi), 'normal' (a, b = mean, standard deviation) or
    'fixed' (``value``).
    """

    key: run_keys.Key
    kind: str
    a: float = math.nan
    b: float = math.nan
    value: object = None

    def quantile(self, u):
        """Return the values at the unit samples ``u`` (the inverse CDF)."""
        u = np.asarray(u, dtype=float)
        if self.kind == 'uniform':
            return self.a + (self.b - self.a) * u
        from scipy.special import ndtri
        return self.a + self.b * ndtri(u)


@dataclass(frozen=True)
class SweepSpec:
    """A parsed distribution file: every key's Distribution, in the file's order."""

    distributions: tuple
    source: str = '<dict>'

    @property
    def keys(self):
        """Return the key texts in order."""
        return tuple(d.key.text for d in self.distributions)

    @property
    def varied(self):
        """Return the distributions that are not fixed, in order."""
        return tuple(d for d in self.distributions if d.kind != 'fixed')

    @property
    def fixed(self):
        """Return {key text: value} of the fixed keys."""
        return {d.key.text: d.value for d in self.distributions if d.kind == 'fixed'}


def _number(where, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise HeadneckError(f'{where}: {value!r} is not a finite number')
    return float(value)


def _distribution(key, spec, where):
    if isinstance(spec, dict):
        if len(spec) != 1 or next(iter(spec)) not in KINDS:
            raise HeadneckError(f'{where}: expected {{uniform: [lo, hi]}}, '
                                f'{{normal: [mean, sd]}} or a fixed value, got {spec!r}')
        kind, args = next(iter(spec.items()))
        if not isinstance(args, (list, tuple)) or len(args) != 2:
            raise HeadneckError(f'{where}: {kind} takes a list of two numbers, got {args!r}')
        a, b = (_number(f'{where}: {kind}', v) for v in args)
        if not run_keys.is_numeric(key):
            raise HeadneckError(f'{where}: {key.text} takes a fixed value, not a distribution')
        if key.kind == 'run' and params.SPEC[key.name][1][0] == 'int':
            raise HeadneckError(f'{where}: {key.text} is an integer: give it a fixed value')
        if kind == 'uniform' and not a < b:
            raise HeadneckError(f'{where}: uniform [{a:g}, {b:g}] needs lo < hi')
        if kind == 'normal' and not b > 0.0:
            raise HeadneckError(f'{where}: normal [{a:g}, {b:g}] needs a standard deviation '
                                '> 0')
        return Distribution(key, kind, a, b)
    if isinstance(spec, (list, tuple)) or spec is None:
        raise HeadneckError(f'{where}: expected {{uniform: [lo, hi]}}, {{normal: [mean, sd]}} '
                            f'or a fixed value, got {spec!r}')
    return Distribution(key, 'fixed', value=spec)


def parse(tree, source='<dict>', run=None, impact=None):
    """
    Return the SweepSpec of a distribution tree (the YAML's content), checked.

    Parameters
    ----------
    tree : dict
        ``{'parameters': {key: distribution or value}}``.
    source : str
        Where it came from, for the messages.
    run : params.RunParams, optional
        The base run the fixed values and the uniform ranges' ends are checked on.
    impact : loads.Impact, optional
        The base impact (default: ``loads.Impact()``, as ``headneck simulate``).

    Returns
    -------
    SweepSpec
        The distributions in the file's order.

    """
    if not isinstance(tree, dict) or set(tree) != {'parameters'} \
            or not isinstance(tree['parameters'], dict) or not tree['parameters']:
        raise HeadneckError(f'{source}: expected one mapping "parameters:" of key: '
                            'distribution')
    out = []
    for text, spec in tree['parameters'].items():
        where = f'{source}: {text}'
        try:
            key = run_keys.parse_key(text)
        except HeadneckError as error:
            raise HeadneckError(f'{source}: {error}') from None
        if key.text == 'solver.method' and spec != 'dtm':
            raise HeadneckError(f'{where}: a sweep solves with dtm')
        if key.kind == run_keys.POSTURE:
            raise HeadneckError(f'{where}: a study key; a sweep sets initial.position[i] and '
                                'model.rest_position[i]')
        out.append(_distribution(key, spec, where))
    spec = SweepSpec(tuple(out), source)
    check(spec, run, impact)
    return spec


def check(spec, run=None, impact=None):
    """
    Check the fixed values together, then each uniform range's ends with them, by the rules.

    Raises HeadneckError naming the key and the rule.
    """
    fixed = spec.fixed
    try:
        run_keys.apply(fixed, run, impact)
    except HeadneckError as error:
        raise HeadneckError(f'{spec.source}: {error}') from None
    for dist in spec.varied:
        if dist.kind != 'uniform':
            continue
        for end in (dist.a, dist.b):
            try:
                run_keys.apply({**fixed, dist.key.text: end}, run, impact)
            except HeadneckError as error:
                raise HeadneckError(f'{spec.source}: {dist.key.text}: uniform '
                                    f'[{dist.a:g}, {dist.b:g}] reaches {end:g}: {error}') \
                    from None


def load(path, run=None, impact=None):
    """Read and parse a distribution file (YAML); one-line HeadneckError naming the file."""
    return parse(param_files.read_yaml(path, 'distribution file'), str(path), run, impact)


def unit_samples(n, dims, seed, sampling='random'):
    """
    Return n points of the unit hypercube [0, 1)^dims, drawn by ``sampling`` from ``seed``.

    random: numpy.random.default_rng(seed).random; lhs: qmc.LatinHypercube; sobol: scrambled
    qmc.Sobol (n need not be a power of two; its balance is best when it is).
    """
    if sampling not in SAMPLINGS:
        raise HeadneckError(f'sampling {sampling!r} is unknown: expected one of '
                            f'{", ".join(SAMPLINGS)}')
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise HeadneckError(f'samples must be an integer >= 1, got {n!r}')
    rng = np.random.default_rng(seed)
    if dims == 0:
        return np.zeros((n, 0))
    if sampling == 'random':
        return rng.random((n, dims))
    import warnings

    from scipy.stats import qmc
    if sampling == 'lhs':
        return qmc.LatinHypercube(d=dims, rng=rng).random(n)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')  # "balance properties ... power of 2"
        return qmc.Sobol(d=dims, scramble=True, rng=rng).random(n)


def draw(spec, n, seed=0, sampling='random'):
    """
    Return {key text: (n,) values} of every key (fixed ones repeated), in the spec's order.

    The unit samples of the distributed keys come first (:func:`unit_samples`), one column
    per key in order; the same arguments give the same values.
    """
    return values_at(spec, unit_samples(n, len(spec.varied), seed, sampling))


def values_at(spec, u):
    """
    Return {key text: (n,) values} of every key from unit samples ``u``, in the spec's order.

    ``u`` is (n, len(spec.varied)), one column per distributed key in order; each becomes its
    distribution's inverse CDF (:meth:`Distribution.quantile`), the fixed keys are repeated.
    The one place unit samples become values, for :func:`draw` and for designs made elsewhere
    (the Saltelli points of :mod:`headneck_ros.sensitivity`).
    """
    varied = spec.varied
    u = np.asarray(u, dtype=float)
    if u.ndim != 2 or u.shape[1] != len(varied):
        raise HeadneckError(f'unit samples of shape {u.shape}: expected (n, {len(varied)})')
    n = u.shape[0]
    # The unit samples stay inside (0, 1): a normal's inverse CDF is finite there.
    u = np.clip(u, np.finfo(float).tiny, 1.0 - np.finfo(float).eps)
    out = {}
    col = iter(range(len(varied)))
    for dist in spec.distributions:
        if dist.kind == 'fixed':
            value = dist.value
            dtype = object if isinstance(value, str) else \
                np.int64 if isinstance(value, int) and not isinstance(value, bool) else float
            out[dist.key.text] = np.full(n, value, dtype=dtype)
        else:
            out[dist.key.text] = dist.quantile(u[:, next(col)])
    return out


def default_impact():
    """Return the impact a sweep starts from: that of ``headneck simulate`` (loads.Impact())."""
    return loads.Impact()
