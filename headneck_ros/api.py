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
The Python API for notebooks: ``headneck_ros.simulate(...)`` returns a pandas DataFrame.

No ROS. ``import headneck_ros`` stays light: the package's ``__getattr__`` imports this module
(and with it numpy, numba's kernels and pandas) at the first ``headneck_ros.simulate``.
"""

import pathlib

from headneck_ros import loads as loads_mod
from headneck_ros import params as params_mod
from headneck_ros import run_keys, run_metrics, solvers


def _base_run(params):
    if params is None:
        return params_mod.RunParams()
    if isinstance(params, params_mod.RunParams):
        return params
    if isinstance(params, dict):
        return params_mod.from_flat(params)
    if isinstance(params, (str, pathlib.Path)):
        return params_mod.load_file(params)[0]
    raise TypeError(f'params: a RunParams, a flat dict or a parameter file, not {params!r}')


def case_of(settings=None, params=None, impact=True):
    """
    Return the run_keys.Case of :func:`simulate`'s arguments.

    ``settings`` keys are those of run_keys; a whole array parameter without ``[i]``
    (``'model.stiffness': [30, 5, 0]``) is set as a whole.
    """
    run = _base_run(params)
    if impact is True:
        base_impact = loads_mod.Impact()
    elif isinstance(impact, loads_mod.Impact):
        base_impact = impact
    elif impact in (False, None):
        base_impact = loads_mod.Impact(force=(0.0, 0.0))
    else:
        raise TypeError(f'impact: True, False or a loads.Impact, not {impact!r}')
    settings = dict(settings or {})
    arrays = {k: v for k, v in settings.items()
              if k in params_mod.SPEC and params_mod.SPEC[k][1][0] == 'list'}
    if arrays:
        run = params_mod.from_flat({k: list(v) for k, v in arrays.items()}, run)
    rest = {k: v for k, v in settings.items() if k not in arrays}
    return run_keys.apply(rest, run, base_impact)


def simulate(settings=None, *, params=None, impact=True, loads=(), t_end=1.0, rate=1000.0,
             metrics=True):
    """
    Solve one run and return its time histories as a pandas DataFrame.

    Parameters
    ----------
    settings : dict, optional
        ``{key: value}`` with the keys of ``headneck study`` and ``--set``
        (:mod:`headneck_ros.run_keys`): run parameters (``'model.body_mass': 80``,
        ``'model.stiffness[0]': 30``, or a whole array ``'model.damping': [1, 0.5, 0]``),
        impact keys (``'impact.force_x': 800``, ``'impact.point_d': 0.1``, ...) and
        ``'activation'`` (0..1 over the run).
    params : RunParams, dict, str or pathlib.Path, optional
        The base run: RunParams, a flat dict (``{'model.head_mass': 4.5}``) or a ROS 2
        parameter file (the layout of config/headneck.yaml). Default: the defaults.
    impact : bool or loads.Impact
        True: the default impact of ``headneck simulate`` (400 N forward, 10 ms half-sine at
        the head COM from 0.05 s), which the ``impact.*`` settings change; a loads.Impact: that
        one; False: none.
    loads : sequence
        Further loads of headneck_ros.loads (FourierForcing, ConstantForcing, SampledWrench,
        ActivationStep, ...).
    t_end : float
        End of the run, s.
    rate : float
        Output samples per second (the rows of the frame).
    metrics : bool
        Compute the injury metrics (run_metrics.dense_metrics, exact; about 0.2 s per run).

    Returns
    -------
    pandas.DataFrame
        One row per sample, indexed by ``t`` (s): the columns of ``solvers.Result.columns()``
        (``xi, psi, chi, dxi, dpsi, dchi``, the head kinematics, the neck loads) and
        ``effort_<joint>``. ``.attrs``: ``metrics`` (``{key: float}`` in the order of
        run_metrics.METRIC_KEYS; ``{}`` with ``metrics=False``), ``units`` (of the metrics),
        ``outcome`` ('success', 'step_limit', 'non_finite'), ``params`` (the run's flat
        parameters), ``impact`` (the impact's fields, or None) and ``activation``.

    Raises
    ------
    HeadneckError
        A bad key or value (one line, naming it).

    """
    import pandas

    case = case_of(settings, params, impact)
    run_loads = case.loads() + list(loads)
    result = solvers.solve(case.run, run_loads, t_end, rate)
    cols = result.columns()
    for i, name in enumerate(solvers.JOINT_NAMES):
        cols[f'effort_{name}'] = result.effort[:, i]
    frame = pandas.DataFrame(cols).set_index('t')
    values = {}
    outcome = result.outcome
    if metrics:
        dense = run_metrics.dense_metrics(case.run, run_loads, t_end)
        values = dense.values
        if outcome is solvers.Outcome.SUCCESS:
            outcome = dense.outcome
    imp = case.loads()[0] if case.loads() and isinstance(case.loads()[0], loads_mod.Impact) \
        else None
    frame.attrs.update({
        'metrics': values, 'units': dict(run_metrics.UNITS), 'outcome': outcome.name.lower(),
        'params': case.run.to_flat(),
        'impact': None if imp is None else {
            'force_x': imp.force[0], 'force_z': imp.force[1], 'moment': imp.moment,
            'start': imp.start, 'duration': imp.duration, 'shape': imp.shape,
            'point': None if imp.point is None else list(imp.point), 'frame': imp.frame},
        'activation': case.activation})
    return frame
