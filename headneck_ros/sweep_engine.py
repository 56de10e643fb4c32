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
Sweeps: many runs drawn from a distribution file, their metrics in one table.

No ROS. :func:`sweep` draws every sample up front (:func:`headneck_ros.sweep_spec.draw`), turns
the whole table into the kernel's arrays at once (:func:`build_batch`: the parameter vectors,
initial states, solver settings and impact pieces of all rows, with numpy, no per-row
Python), cuts it into chunks of :data:`CHUNK` rows and runs each chunk through the compiled
batch kernel (:func:`headneck_ros.sweep_kernel.run_batch`): on local threads (the kernel
releases the GIL), or on a Dask distributed cluster (``scheduler`` an address, or ``'local'``
for a LocalCluster). A row's result depends only on its own inputs, so the table is the same
whatever the chunks, the workers or the scheduler. :func:`run_values` runs rows whose values
were chosen elsewhere (the Saltelli design of :mod:`headneck_ros.sensitivity`) the same way.

The columns: ``sample`` (0..n-1), one per key of the file (the drawn or fixed values), the
metrics of :data:`headneck_ros.run_metrics.METRIC_KEYS` and ``outcome``: ``success``,
``step_limit``, ``non_finite`` (the integration stopped) or ``invalid`` (the row's values are
rejected by the rules of what they set: params.SPEC and the model's own checks, loads.Impact,
loads.Activation). Every failed row has NaN metrics; none is an exception.

The values a row would give through the per-run path, :func:`reference_case` and
:func:`headneck_ros.run_metrics.dense_metrics`, are the definition; the kernel's are within
0.1% of them at the sweep's default tolerance :data:`TOLERANCE` (README "Sweeps").
"""

import os
import sys

from headneck_ros import param_files, params, sweep_kernel, sweep_metrics, sweep_spec
from headneck_ros.errors import HeadneckError
from headneck_ros.run_metrics import METRIC_KEYS
from headneck_ros.sweep_batch import build_batch, reference_case
import numpy as np

TOLERANCE = 1e-6
"""
The sweep's default DTM tolerance (order 8); README "Sweeps" gives its metric error.

The metrics' error is that of reading them from a few samples a step (about 1e-4, the same
at 1e-8 and 1e-12: bench/sweeps.py), not the tolerance's; order 8 costs a third less than 11.
"""

T_END = 0.3
"""s: the default end of every run."""

CHUNK = 256
"""Rows per kernel call and per Dask task."""


def run_chunk(batch, t_end, per_step=sweep_kernel.PER_STEP):
    """
    Run the rows of a Batch through the compiled kernel; return (outcome, steps, metrics).

    The unit of work of a thread or a Dask task: it takes and returns numpy arrays only.
    """
    outcome = batch.outcome.copy()
    steps = np.zeros((len(batch), 2), dtype=np.int64)
    metrics = np.empty((len(batch), sweep_kernel.N_METRICS))
    sweep_kernel.run_batch(batch.x0, batch.p, batch.pieces, batch.n_pieces, batch.points,
                           batch.breaks, batch.n_breaks, float(t_end), batch.order,
                           batch.max_step, batch.min_step, batch.rk4_step, batch.max_steps,
                           per_step, sweep_kernel.LAYOUT, sweep_metrics.CONSTS, outcome, steps,
                           metrics)
    return outcome, steps, metrics


def _chunks(n, chunk):
    return [(lo, min(lo + chunk, n)) for lo in range(0, n, chunk)]


def _progress(total, enabled):
    if not enabled:
        return None
    from tqdm import tqdm
    return tqdm(total=total, unit='run', file=sys.stderr, dynamic_ncols=True)


def _run_local(batch, t_end, workers, chunk, bar):
    from concurrent.futures import ThreadPoolExecutor
    spans = _chunks(len(batch), chunk)
    results = [None] * len(spans)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(run_chunk, batch.rows(lo, hi), t_end): i
                   for i, (lo, hi) in enumerate(spans)}
        from concurrent.futures import as_completed
        for future in as_completed(futures):
            i = futures[future]
            results[i] = future.result()
            if bar is not None:
                bar.update(spans[i][1] - spans[i][0])
    return results


def _run_dask(batch, t_end, scheduler, chunk, bar, workers, timeout=30):
    try:
        from dask.distributed import as_completed, Client, LocalCluster
    except ImportError as error:  # pragma: no cover - a declared dependency
        raise HeadneckError(f'--scheduler needs dask.distributed: {error}') from None
    cluster = None
    try:
        if scheduler == 'local':
            cluster = LocalCluster(n_workers=workers or os.cpu_count(), threads_per_worker=1,
                                   processes=True, dashboard_address=None)
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError) as error:
        if cluster is not None:
            cluster.close()
        raise HeadneckError(f'cannot connect to the Dask scheduler {scheduler}: {error}') \
            from None
    try:
        spans = _chunks(len(batch), chunk)
        futures = [client.submit(run_chunk, batch.rows(lo, hi), t_end, pure=False)
                   for lo, hi in spans]
        index = {future.key: i for i, future in enumerate(futures)}
        results = [None] * len(spans)
        for future in as_completed(futures):
            i = index[future.key]
            results[i] = future.result()
            if bar is not None:
                bar.update(spans[i][1] - spans[i][0])
        return results
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run(spec, samples, seed=0, sampling='random', run_params=None, t_end=T_END,
        tolerance=None, scheduler=None, workers=None, chunk=CHUNK, progress=False):
    """
    Run a sweep; return its table as a pandas DataFrame (module docstring has the columns).

    Parameters
    ----------
    spec : sweep_spec.SweepSpec
        The distributions.
    samples : int
        Rows to draw.
    seed : int
        Seed of the draw.
    sampling : str
        'random', 'lhs' or 'sobol' (sweep_spec.SAMPLINGS).
    run_params : params.RunParams, optional
        The base run (default: the defaults).
    t_end : float
        End of every run, s.
    tolerance : float, optional
        DTM tolerance (default :data:`TOLERANCE`; a ``solver.tolerance`` key of the file wins).
    scheduler : str, optional
        None: local threads; 'local': a Dask LocalCluster; otherwise a Dask scheduler address.
    workers : int, optional
        Threads (or LocalCluster processes); default: every core.
    chunk : int
        Rows per kernel call / task.
    progress : bool
        Show a progress bar on stderr.

    Returns
    -------
    pandas.DataFrame
        One row per sample; ``attrs`` holds the sweep's settings.

    """
    _check_settings(t_end, chunk)
    columns = sweep_spec.draw(spec, samples, seed, sampling)
    frame = run_values(spec, columns, run_params, t_end, tolerance, scheduler, workers, chunk,
                       progress)
    frame.attrs = {'source': spec.source, 'samples': int(samples), 'seed': int(seed),
                   'sampling': sampling, 't_end': frame.attrs['t_end'],
                   'tolerance': frame.attrs['tolerance']}
    return frame


def _check_settings(t_end, chunk):
    if not t_end > 0.0:
        raise HeadneckError(f't_end must be > 0 s, got {t_end!r}')
    if not (isinstance(chunk, int) and chunk >= 1):
        raise HeadneckError(f'chunk must be an integer >= 1, got {chunk!r}')


def run_values(spec, columns, run_params=None, t_end=T_END, tolerance=None, scheduler=None,
               workers=None, chunk=CHUNK, progress=False):
    """
    Run the rows of given values (a design made elsewhere); return the table as :func:`run`.

    ``columns`` maps every key of ``spec`` to its (n,) values, as sweep_spec.draw or
    sweep_spec.values_at return them; the other arguments are those of :func:`run`.
    """
    import pandas as pd
    _check_settings(t_end, chunk)
    samples = len(next(iter(columns.values())))
    run_params = run_params if run_params is not None else params.RunParams()
    tol = TOLERANCE if tolerance is None else tolerance
    run_params = params.from_flat({'solver.tolerance': tol}, run_params)
    case = reference_case(spec.fixed, run_params, sweep_spec.default_impact())
    varied = {d.key.text: columns[d.key.text] for d in spec.varied}
    batch = build_batch(varied, samples, case)
    workers = workers or os.cpu_count() or 1
    bar = _progress(samples, progress)
    try:
        if scheduler is None:
            results = _run_local(batch, t_end, workers, chunk, bar)
        else:
            results = _run_dask(batch, t_end, scheduler, chunk, bar, workers)
    finally:
        if bar is not None:
            bar.close()
    outcome = np.concatenate([r[0] for r in results])
    metrics = np.concatenate([r[2] for r in results])
    table = {'sample': np.arange(samples, dtype=np.int64)}
    table.update({key: columns[key] for key in spec.keys})
    table.update({key: metrics[:, i] for i, key in enumerate(METRIC_KEYS)})
    table['outcome'] = [sweep_kernel.OUTCOMES[int(code)] for code in outcome]
    frame = pd.DataFrame(table)
    frame.attrs = {'source': spec.source, 'samples': int(samples), 't_end': float(t_end),
                   'tolerance': float(tol)}
    return frame


def load_params(params_file):
    """Return the RunParams of a ROS 2 parameter file (None: the defaults)."""
    if params_file is None:
        return params.RunParams()
    return param_files.load_file(params_file)[0]


def sweep(dist, samples, seed=0, sampling='random', params_file=None, t_end=T_END,
          tolerance=None, scheduler=None, workers=None, progress=False):
    """
    Run a sweep from a distribution file or tree; return a pandas DataFrame (one row a sample).

    ``dist`` is a path to the YAML file, its content as a dict (``{'parameters': {...}}``)
    or a SweepSpec; ``params_file`` a ROS 2 parameter file for the base run, or a RunParams.
    The other arguments are those of :func:`run`. Same arguments, same table, whatever the
    scheduler and the workers.
    """
    run_params = params_file if isinstance(params_file, params.RunParams) \
        else load_params(params_file)
    case_impact = sweep_spec.default_impact()
    if isinstance(dist, sweep_spec.SweepSpec):
        spec = dist
        sweep_spec.check(spec, run_params, case_impact)
    elif isinstance(dist, dict):
        spec = sweep_spec.parse(dist, run=run_params, impact=case_impact)
    else:
        spec = sweep_spec.load(dist, run=run_params, impact=case_impact)
    return run(spec, samples, seed, sampling, run_params, t_end, tolerance, scheduler,
               workers, progress=progress)


def write_parquet(frame, path):
    """Write the table as Parquet (pyarrow); one-line HeadneckError if it cannot."""
    try:
        frame.to_parquet(path, engine='pyarrow', index=False)
    except OSError as error:
        raise HeadneckError(f'cannot write {path}: {error}') from None


__all__ = ['CHUNK', 'load_params', 'run', 'run_chunk', 'run_values', 'sweep', 'T_END', 'TOLERANCE',
           'write_parquet']
