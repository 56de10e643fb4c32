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
One-parameter studies: the same run at several values of one key, its metrics and histories.

No ROS. A study (:func:`run_study`) takes a key of :mod:`headneck_ros.run_keys` (a run
parameter, ``name[i]``, an impact key or ``activation``), its values and a base Case; for each
value it solves the run twice from the same inputs: the metrics (``run_metrics.METRIC_KEYS``)
from the DTM's dense output (:func:`headneck_ros.run_metrics.dense_metrics`, exact), and time
histories at ``rate`` Hz for the plot. :func:`write_csv` writes one row per value (the key's
column, the metrics, the outcome), :func:`plot_study` the histories overlaid, as in the paper's
Figs 8-15, and each metric against the value.
"""

import csv
from dataclasses import dataclass
import math

from headneck_ros import run_keys, run_metrics, solvers
from headneck_ros.errors import HeadneckError
import numpy as np

HISTORY_RATE = 2000.0
"""Hz: the samples of the plotted time histories (the metrics do not use them)."""

PLOT_HISTORIES = (('xi', 'ξ (rad)'), ('psi', 'ψ (rad)'), ('chi', 'χ (m)'),
                  ('head_alpha', 'head α (rad/s²)'))
"""The histories of the figure, as the paper's figures show them, and their labels."""


@dataclass
class StudyRun:
    """One value of a study: its Case, its metrics (DenseMetrics) and its sampled Result."""

    value: object
    case: run_keys.Case
    metrics: run_metrics.DenseMetrics
    result: solvers.Result

    @property
    def outcome(self):
        """
        Return the solver's outcome in lower case ('success', 'step_limit', ...).

        The first failure of the two solutions: dense_metrics solves on its own grid, which
        ends where a failed first pass stopped, so its own outcome alone can read 'success'.
        """
        for outcome in (self.result.outcome, self.metrics.outcome):
            if outcome is not solvers.Outcome.SUCCESS:
                return outcome.name.lower()
        return 'success'

    @property
    def success(self):
        """Return True when both solutions reached t_end."""
        return self.outcome == 'success'


@dataclass
class Study:
    """A one-parameter study: its key, its runs in the order of the values, its end time."""

    key: run_keys.Key
    runs: list
    t_end: float

    @property
    def values(self):
        """Return the values, in order."""
        return [r.value for r in self.runs]

    def metric(self, name):
        """Return the metric ``name`` of every run, an array in the order of the values."""
        return np.array([r.metrics.values[name] for r in self.runs])

    @property
    def success(self):
        """Return True when every run reached t_end."""
        return all(r.success for r in self.runs)


def run_study(key, values, base=None, t_end=1.0, rate=HISTORY_RATE):
    """
    Solve the base case at each value of ``key``.

    Parameters
    ----------
    key : str or run_keys.Key
        What is varied (:mod:`headneck_ros.run_keys`).
    values : sequence
        Its values (numbers, or words for a choice); at least one.
    base : run_keys.Case, optional
        The run, impact and activation the values are set on (default: the defaults and the
        default impact of ``headneck simulate``).
    t_end : float
        End of each run, s.
    rate : float
        Hz of the sampled histories.

    Returns
    -------
    Study
        The runs, in the order of ``values``.

    """
    key = key if isinstance(key, run_keys.Key) else run_keys.parse_key(key)
    values = list(values)
    if not values:
        raise HeadneckError(f'study of {key.text}: no values given')
    if not (t_end > 0 and math.isfinite(t_end)):
        raise HeadneckError(f'--t-end ({t_end}) must be > 0')
    base = base if base is not None else run_keys.apply({})
    cases = [run_keys.apply({key: v}, base.run, base.impact, base.activation) for v in values]
    runs = []
    for value, case in zip(values, cases):
        case_loads = case.loads()
        dense = run_metrics.dense_metrics(case.run, case_loads, t_end)
        result = solvers.solve(case.run, case_loads, t_end, rate)
        runs.append(StudyRun(value, case, dense, result))
    return Study(key, runs, float(t_end))


def _cell(value):
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ('nan' if math.isnan(value) else
                                                         str(value))
    return str(value)


def rows(study):
    """Return the CSV rows: the header (key, METRIC_KEYS, outcome), then one row per value."""
    out = [[study.key.text, *run_metrics.METRIC_KEYS, 'outcome']]
    for r in study.runs:
        out.append([_cell(r.value), *(_cell(r.metrics.values[k])
                                      for k in run_metrics.METRIC_KEYS), r.outcome])
    return out


def write_csv(path, study):
    """Write ``rows(study)`` to ``path`` (floats with all their digits, ``repr``)."""
    try:
        with open(path, 'w', newline='', encoding='utf-8') as stream:
            csv.writer(stream).writerows(rows(study))
    except OSError as error:
        raise HeadneckError(f'cannot write {path}: {error.strerror}') from None


def label(key, value):
    """Return the legend text of one value: ``model.body_mass=50``."""
    return f'{key.text}={value:g}' if isinstance(value, (int, float)) else f'{key.text}={value}'


FLAT_SPAN = 0.05
"""A metric axis spans at least this fraction of the metric's magnitude: a change of 1e-5 looks
flat, as it is, instead of filling the axis."""


def _flat_unless_varied(ax, y):
    y = y[np.isfinite(y)]
    ax.ticklabel_format(axis='y', useOffset=False)
    if not y.size:
        return
    centre, span = 0.5 * (y.max() + y.min()), y.max() - y.min()
    least = FLAT_SPAN * np.abs(y).max()
    if span < least:
        ax.set_ylim(centre - 0.6 * least, centre + 0.6 * least)


def _to_palette(path, colours):
    # A figure of lines on white holds few colours: a palette PNG is a third of the size.
    from PIL import Image
    with Image.open(path) as image:
        small = image.convert('RGB').quantize(colors=colours)
    small.save(path, optimize=True)


def plot_study(path, study, title=None, metrics=run_metrics.METRIC_KEYS, dpi=100,
               palette=None):
    """
    Write the study's figure: the histories overlaid, then each metric against the value.

    Parameters
    ----------
    path : str or pathlib.Path
        PNG to write.
    study : Study
        The study.
    title : str, optional
        Figure title (default: the key).
    metrics : sequence of str
        The metrics plotted against the value, in this order.
    dpi : int
        Resolution of the PNG.
    palette : int, optional
        Store the PNG with this many colours (smaller files).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (closed: its axes and lines can still be inspected).

    """
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot

    columns = len(PLOT_HISTORIES)
    metric_rows = -(-len(metrics) // columns)
    figure, axes = pyplot.subplots(1 + metric_rows, columns,
                                   figsize=(3.6 * columns, 2.5 * (1 + metric_rows) + 0.6),
                                   squeeze=False)
    numeric = run_keys.is_numeric(study.key)
    x = np.array(study.values, dtype=float) if numeric else np.arange(len(study.runs))
    colours = pyplot.get_cmap('viridis')(np.linspace(0.0, 0.9, len(study.runs)))
    try:
        for ax, (name, text) in zip(axes[0], PLOT_HISTORIES):
            for r, colour in zip(study.runs, colours):
                cols = r.result.columns()
                ax.plot(cols['t'], cols[name], color=colour, linewidth=1.0,
                        label=label(study.key, r.value))
            ax.set_xlabel('t (s)')
            ax.set_ylabel(text)
            ax.grid(True, alpha=0.3)
        axes[0][0].legend(loc='best', fontsize='x-small')
        for ax, name in zip(axes[1:].flat, metrics):
            y = study.metric(name)
            ax.plot(x, y, color='0.6', linewidth=0.8)
            ax.scatter(x, y, c=colours, s=18, zorder=3)
            _flat_unless_varied(ax, y)
            ax.set_ylabel(f'{name} ({run_metrics.UNITS[name]})', fontsize='small')
            ax.set_xlabel(study.key.text, fontsize='small')
            if not numeric:
                ax.set_xticks(x, [str(v) for v in study.values], fontsize='x-small')
            ax.grid(True, alpha=0.3)
        for ax in list(axes[1:].flat)[len(metrics):]:
            ax.set_visible(False)
        figure.suptitle(title or f'study of {study.key.text}')
        figure.tight_layout()
        try:
            figure.savefig(path, dpi=dpi)
            if palette:
                _to_palette(path, palette)
        except OSError as error:
            raise HeadneckError(f'cannot write {path}: {error.strerror}') from None
    finally:
        pyplot.close(figure)
    return figure
