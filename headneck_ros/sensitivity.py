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
Sobol' sensitivity indices of the metrics over a distribution file (SALib on the sweep engine).

No ROS. The varied inputs are the distributed (not fixed) keys of a sweep_spec.SweepSpec, D of
them. SALib's Saltelli design (``SALib.sample.sobol.sample``, scrambled Sobol' points, second
order on) gives N (2D + 2) points of the unit hypercube for a base sample N, in blocks of
2D + 2 rows (A, the D rows A with column j from B, the D rows B with column j from A, B);
sweep_spec.values_at turns them into values by each key's inverse CDF, the same map as a
sweep's draw, so a uniform is its range and a normal its mean and sd. The rows run on the
sweep engine (sweep_engine.run_values: local threads, or a Dask cluster), and
``SALib.analyze.sobol.analyze`` gives, per metric and key, the first-order index S1 and the
total index ST (Saltelli et al. 2010, CPC 181:259, the estimators SALib implements) with the
half-widths of their 95% bootstrap confidence intervals (:data:`RESAMPLES` resamples of the N
blocks).

A failed run (outcome not ``success``, or a non-finite metric) leaves its block without the
values the estimators pair, and dropping a block conditions the inputs on the model's success,
which is no longer the file's distribution. So by default a failed run is an error that counts
the failures by outcome and gives the first invalid row's reason; ``drop_failed=True`` drops
every block holding one and reports how many, the indices then being those of the inputs
conditioned on success (README "Sensitivity"). A metric constant over the runs has no
variance to share: its indices are NaN, and it is reported.
"""

from dataclasses import dataclass
import math
import warnings

from headneck_ros import sweep_batch, sweep_engine, sweep_spec
from headneck_ros.errors import HeadneckError
from headneck_ros.run_metrics import METRIC_KEYS, UNITS
import numpy as np

COLUMNS = ('metric', 'parameter', 'S1', 'S1_conf', 'ST', 'ST_conf')
"""The columns of sobol.csv, in order."""

CONF_LEVEL = 0.95
"""Level of the bootstrap confidence intervals (``*_conf`` are their half-widths)."""

RESAMPLES = 100
"""Bootstrap resamples of the base samples (SALib's default)."""


@dataclass(frozen=True)
class Sensitivity:
    """
    The indices of a Sobol' analysis and the runs they came from.

    ``table`` has :data:`COLUMNS`, one row per metric and key (metrics in the order asked,
    keys in the file's order); ``runs`` is the engine's table of the N (2D + 2) Saltelli rows;
    ``used`` maps each metric to the base samples its indices use (N unless blocks were
    dropped); ``failed`` maps each outcome other than success to its count of runs;
    ``constant`` lists the metrics without variance (NaN indices).
    """

    table: object
    runs: object
    samples: int
    keys: tuple
    used: dict
    failed: dict
    constant: tuple

    @property
    def n_runs(self):
        """Return the number of model runs, N (2D + 2)."""
        return len(self.runs)


def runs_for(samples, dims):
    """Return the model runs of a base sample N with D varied keys: N (2D + 2)."""
    return samples * (2 * dims + 2)


def check_metrics(names):
    """Return the metric names in order without repeats; one-line HeadneckError if unknown."""
    out = []
    for name in names:
        if name not in METRIC_KEYS:
            raise HeadneckError(f'unknown metric {name!r}: expected one of '
                                f'{", ".join(METRIC_KEYS)}')
        if name not in out:
            out.append(name)
    if not out:
        raise HeadneckError('give at least one metric')
    return tuple(out)


def problem(spec):
    """
    Return SALib's problem of a spec: its varied keys on the unit interval.

    The unit samples become values in sweep_spec.values_at, so a normal needs no SALib
    ``dists`` and every distribution maps the same way as in a sweep.
    """
    keys = [d.key.text for d in spec.varied]
    return {'num_vars': len(keys), 'names': keys, 'bounds': [[0.0, 1.0]] * len(keys)}


def design(spec, samples, seed=0):
    """
    Return {key text: (N (2D + 2),) values} of the Saltelli design, rows in SALib's order.

    The unit points are ``SALib.sample.sobol.sample(problem, N, calc_second_order=True,
    scramble=True, seed=seed)``; the same arguments give the same values.
    """
    from SALib.sample import sobol as sobol_sample
    _check_samples(samples, seed)
    with warnings.catch_warnings():
        # scipy's "balance properties of Sobol' points require n to be a power of 2": the
        # estimators hold for any N, the --help says a power of two is best.
        warnings.simplefilter('ignore', UserWarning)
        unit = sobol_sample.sample(problem(spec), int(samples), calc_second_order=True,
                                   scramble=True, seed=int(seed))
    return sweep_spec.values_at(spec, unit)


def _check_samples(samples, seed):
    if not (isinstance(samples, (int, np.integer)) and samples >= 2):
        raise HeadneckError(f'samples (the base sample N) must be an integer >= 2, got '
                            f'{samples!r}')
    if not (isinstance(seed, (int, np.integer)) and seed >= 0):
        raise HeadneckError(f'seed must be an integer >= 0, got {seed!r}')


def _failure_message(spec, runs, failed, run_params, blocks):
    counts = ', '.join(f'{n} {name}' for name, n in failed.items())
    text = (f'{sum(failed.values())} of {len(runs)} runs failed ({counts}) in {blocks} of '
            f'the base samples')
    invalid = runs.index[runs['outcome'] == 'invalid']
    if len(invalid):
        values = {key: runs[key].to_numpy() for key in spec.keys}
        case = sweep_batch.reference_case(spec.fixed, run_params, sweep_spec.default_impact())
        reason = sweep_batch.invalid_reason(values, int(invalid[0]), case)
        text += f'; the first invalid (run {int(invalid[0])}): {reason}'
    return (text + '. Sobol indices need every run of a base sample: narrow the '
            'distribution (or raise solver.max_steps), or drop those base samples with '
            '--drop-failed (the indices are then conditional on success)')


def indices(spec, runs, metrics, samples, seed=0, drop_failed=False):
    """
    Return (table, used, constant): the Sobol' indices of the metrics of the Saltelli runs.

    ``runs`` is the engine's table of :func:`design`'s rows. A block with a non-finite value
    of a metric is an error, or with ``drop_failed`` left out of that metric's indices.
    ``used`` maps each metric to its blocks used; ``constant`` lists metrics without
    variance.
    """
    import pandas as pd
    from SALib.analyze import sobol as sobol_analyze
    prob = problem(spec)
    dims = prob['num_vars']
    width = 2 * dims + 2
    rows, used, constant = [], {}, []
    for metric in metrics:
        y = runs[metric].to_numpy(dtype=float).reshape(samples, width)
        whole = np.isfinite(y).all(axis=1)
        if not whole.all() and not drop_failed:
            raise HeadneckError(f'{metric}: {int((~whole).sum())} of {samples} base samples '
                                'have a non-finite value; pass --drop-failed to leave them out')
        y = y[whole]
        used[metric] = int(y.shape[0])
        if y.shape[0] < 2:
            raise HeadneckError(f'{metric}: {y.shape[0]} complete base samples of {samples}: '
                                'too few for Sobol indices')
        if np.ptp(y) == 0.0:
            constant.append(metric)
            found = {name: np.full(dims, math.nan) for name in COLUMNS[2:]}
        else:
            # SALib's analyze falls back to the unseeded global generator for a seed of 0.
            found = sobol_analyze.analyze(prob, y.ravel(), calc_second_order=True,
                                          num_resamples=RESAMPLES, conf_level=CONF_LEVEL,
                                          seed=int(seed) + 1)
        for j, key in enumerate(prob['names']):
            rows.append((metric, key, *(float(found[name][j]) for name in COLUMNS[2:])))
    table = pd.DataFrame(rows, columns=list(COLUMNS))
    return table, used, tuple(constant)


def run(spec, samples, metrics, seed=0, run_params=None, t_end=sweep_engine.T_END,
        tolerance=None, scheduler=None, workers=None, progress=False, drop_failed=False):
    """
    Run a Sobol' analysis of the metrics over a spec's varied keys; return a Sensitivity.

    Parameters
    ----------
    spec : sweep_spec.SweepSpec
        The distributions; its fixed keys are set in every run.
    samples : int
        SALib's base sample N (>= 2; a power of two is best): N (2D + 2) runs.
    metrics : sequence of str
        Metric keys (run_metrics.METRIC_KEYS).
    seed : int
        Seed of the Saltelli design and of the bootstrap (>= 0).
    run_params : params.RunParams, optional
        The base run (default: the defaults).
    t_end : float
        End of every run, s.
    tolerance : float, optional
        DTM tolerance (sweep_engine.TOLERANCE by default; a ``solver.tolerance`` key wins).
    scheduler : str, optional
        None: local threads; 'local': a Dask LocalCluster; otherwise a Dask scheduler address.
    workers : int, optional
        Threads (or LocalCluster processes); default: every core.
    progress : bool
        Show the engine's progress bar on stderr.
    drop_failed : bool
        Leave out the base samples that hold a failed run instead of raising.

    Returns
    -------
    Sensitivity
        The indices and the runs.

    """
    metrics = check_metrics(metrics)
    if not spec.varied:
        raise HeadneckError(f'{spec.source}: no key has a distribution: Sobol indices need '
                            'at least one')
    _check_samples(samples, seed)
    values = design(spec, samples, seed)
    runs = sweep_engine.run_values(spec, values, run_params, t_end, tolerance, scheduler,
                                   workers, progress=progress)
    runs.attrs.update(samples=int(samples), seed=int(seed), sampling='saltelli')
    outcome = runs['outcome']
    failed = {name: int(n) for name, n in outcome[outcome != 'success'].value_counts().items()}
    if failed and not drop_failed:
        blocks = int(np.unique(runs.index[outcome != 'success'] // runs_for(1, len(spec.varied)))
                     .size)
        raise HeadneckError(_failure_message(spec, runs, failed, run_params, blocks))
    table, used, constant = indices(spec, runs, metrics, samples, seed, drop_failed)
    return Sensitivity(table, runs, int(samples), tuple(d.key.text for d in spec.varied), used,
                       failed, constant)


def write_csv(table, path):
    """Write the indices table as CSV (:data:`COLUMNS`); one-line HeadneckError if it cannot."""
    try:
        table.to_csv(path, index=False, columns=list(COLUMNS), float_format='%.6g')
    except OSError as error:
        raise HeadneckError(f'cannot write {path}: {error.strerror}') from None


def format_table(table):
    """Return the indices as a text table, one line per metric and key."""
    width = max([len('parameter'), *(len(p) for p in table['parameter'])])
    mwidth = max([len('metric'), *(len(m) for m in table['metric'])])
    lines = [f'{"metric":<{mwidth}}  {"parameter":<{width}}  {"S1":>7} {"±conf":>7}  '
             f'{"ST":>7} {"±conf":>7}']
    for row in table.itertuples(index=False):
        lines.append(f'{row.metric:<{mwidth}}  {row.parameter:<{width}}  {row.S1:7.3f} '
                     f'{row.S1_conf:7.3f}  {row.ST:7.3f} {row.ST_conf:7.3f}')
    return '\n'.join(lines)


def plot(result, path, dpi=100):
    """
    Write the bar chart: S1 and ST per key, one panel per metric, error bars the conf.

    Returns the matplotlib Figure (closed).
    """
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot

    table = result.table
    metrics = list(dict.fromkeys(table['metric']))
    keys = list(result.keys)
    columns = min(3, len(metrics))
    rows = -(-len(metrics) // columns)
    height = 0.5 + 0.45 * len(keys)
    figure, axes = pyplot.subplots(rows, columns, figsize=(4.6 * columns, height * rows + 1.2),
                                   squeeze=False)
    y = np.arange(len(keys))
    bar = 0.38
    try:
        for ax, metric in zip(axes.flat, metrics):
            part = table[table['metric'] == metric].set_index('parameter').loc[keys]
            ax.barh(y - bar / 2, part['S1'], bar, xerr=part['S1_conf'], label='S1 (first order)',
                    color='#4c72b0', capsize=2, error_kw={'elinewidth': 0.8})
            ax.barh(y + bar / 2, part['ST'], bar, xerr=part['ST_conf'], label='ST (total)',
                    color='#dd8452', capsize=2, error_kw={'elinewidth': 0.8})
            unit = UNITS[metric]
            note = ' (constant: no indices)' if metric in result.constant else ''
            ax.set_title(f'{metric}' + ('' if unit == '1' else f' ({unit})') + note,
                         fontsize='medium')
            ax.axvline(0.0, color='0.3', linewidth=0.6)
            ax.set_xlim(min(-0.05, float(np.nanmin(part['S1'] - part['S1_conf']))
                            if part['S1'].notna().any() else -0.05),
                        max(1.05, 0.03 + float(np.nanmax(part['ST'] + part['ST_conf']))
                            if part['ST'].notna().any() else 1.05))
            ax.grid(True, axis='x', alpha=0.3)
            first = ax in axes[:, 0]
            ax.set_yticks(y, keys if first else [''] * len(keys), fontsize='small')
            ax.invert_yaxis()
        handles, labels = axes.flat[0].get_legend_handles_labels()
        figure.legend(handles, labels, loc='upper right', ncols=2, fontsize='small')
        for ax in list(axes.flat)[len(metrics):]:
            ax.set_visible(False)
        used = min(result.used.values())
        dropped = '' if used == result.samples else f', {result.samples - used} dropped'
        figure.suptitle(f"Sobol' indices, N = {result.samples}{dropped} ({result.n_runs} runs),"
                        f' {CONF_LEVEL:.0%} bootstrap intervals', fontsize='medium', x=0.02,
                        ha='left')
        figure.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.45 / figure.get_figheight()))
        try:
            figure.savefig(path, dpi=dpi)
        except OSError as error:
            raise HeadneckError(f'cannot write {path}: {error.strerror}') from None
    finally:
        pyplot.close(figure)
    return figure


__all__ = ['check_metrics', 'COLUMNS', 'CONF_LEVEL', 'design', 'format_table', 'indices',
           'plot', 'problem', 'RESAMPLES', 'run', 'runs_for', 'Sensitivity', 'write_csv']
