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

"""Time-history plots: one subplot per quantity, runs overlaid (matplotlib, Agg backend)."""

from headneck_ros.errors import HeadneckError


def plot_histories(path, runs, title=None, columns=1):
    """
    Write a PNG of time histories.

    Parameters
    ----------
    path : str or pathlib.Path
        PNG file to write.
    runs : dict
        {label: {quantity: (t, values)}}; the subplots follow the quantities of the first run.
    title : str, optional
        Title above the first subplot.
    columns : int
        Subplot columns.

    """
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot

    quantities = list(next(iter(runs.values())))
    rows = -(-len(quantities) // columns)
    figure, axes = pyplot.subplots(rows, columns, figsize=(5.5 * columns + 2.5, 2.2 * rows + 1),
                                   sharex=True, squeeze=False)
    try:
        for label, histories in runs.items():
            for ax, quantity in zip(axes.flat, quantities):
                t, values = histories[quantity]
                ax.plot(t, values, label=label, linewidth=1.0)
        for ax, quantity in zip(axes.flat, quantities):
            ax.set_ylabel(quantity)
            ax.grid(True, alpha=0.3)
        for ax in axes[-1]:
            ax.set_xlabel('t (s)')
        if title:
            axes.flat[0].set_title(title)
        axes.flat[0].legend(loc='best', fontsize='small')
        figure.tight_layout()
        try:
            figure.savefig(path, dpi=100)
        except OSError as error:
            raise HeadneckError(f'cannot write {path}: {error.strerror}') from None
    finally:
        pyplot.close(figure)
