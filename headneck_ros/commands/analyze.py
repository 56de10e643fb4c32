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
``headneck analyze BAG [BAG ...]``: head-injury metrics of recorded runs.

Each bag (a rosbag2 folder, its metadata.yaml, or one .mcap / .db3 file) is read with
:func:`headneck_ros.bag.read_bag` and analysed with :func:`headneck_ros.analysis.analyze`.
Output is a table with one column per run, or with ``--json`` one JSON document
``{"runs": [...], "errors": [...]}`` on stdout; each run holds the head-injury metrics, the
message count of every recorded topic and the applied load (the ``simulator/wrench`` pulses:
peak force, impulse, start, duration; the ``load_input/impact`` commands). ``--plot OUT.png``
overlays the runs' time histories, one subplot per quantity, with the input force and a zoom
on the impact marking the HIC15 window. ``--csv OUT`` writes the decoded series of one bag to OUT;
with several bags, one file per bag, ``OUT`` with ``_<i>`` (1-based run number) before its
suffix (``runs.csv`` -> ``runs_1.csv``, ``runs_2.csv``).

The injury metrics (headneck_ros.recorded_metrics) come twice: *replayed*, the run solved
again from the bag's stored parameters and input samples and measured on the dense solution
(exact), when the replay reproduces the recorded joint states; and *sampled*, from the
recorded samples, filtered to ``--cfc`` when given. The table says which one applies.

A bag that cannot be read is reported on one line (``headneck analyze: error: ...``) and the
others are still analysed; the exit code is then 2. A bag read up to a damaged point is analysed
with what was read, and a warning line says where reading stopped.
"""

import json
from pathlib import Path
import sys

from headneck_ros import analysis, filters
from headneck_ros.bag import read_bag
from headneck_ros.errors import BagError, HeadneckError
import numpy as np


def add_arguments(parser):
    """
    Declare the arguments of ``headneck analyze``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The verb's parser.

    """
    parser.add_argument('bags', nargs='+', metavar='BAG',
                        help='rosbag2 bag folder, its metadata.yaml, or a .mcap / .db3 file')
    parser.add_argument('--json', action='store_true',
                        help='print machine-readable results (JSON) instead of the table')
    parser.add_argument('--plot', metavar='OUT.png',
                        help='write the time histories of the runs, overlaid, to this PNG')
    parser.add_argument('--csv', metavar='OUT',
                        help='write the decoded series to OUT (several bags: OUT_<i>.csv)')
    parser.add_argument('--cfc', type=int, choices=filters.CFC_CLASSES,
                        help='filter the recorded head acceleration, head angular '
                             'acceleration and neck loads to this SAE J211 channel frequency '
                             'class before the sampled metrics (CFC 1000 needs samples above '
                             '4155 Hz)')


def csv_paths(out, count):
    """
    Return the CSV file of each run for ``--csv OUT``.

    Parameters
    ----------
    out : str or pathlib.Path
        The ``--csv`` argument.
    count : int
        Number of runs.

    Returns
    -------
    list of pathlib.Path
        ``[OUT]`` for one run, ``OUT`` with ``_<i>`` inserted before the suffix otherwise.

    """
    out = Path(out)
    if count == 1:
        return [out]
    suffix = out.suffix or '.csv'
    return [out.with_name(f'{out.stem}_{i + 1}{suffix}') for i in range(count)]


def run(bags, as_json=False, plot=None, csv=None, stdout=None, stderr=None, cfc=None):
    """
    Analyse bags and print the results; the testable body of the command.

    Parameters
    ----------
    bags : list of str
        Bag paths.
    as_json : bool
        Print JSON instead of the table.
    plot : str, optional
        PNG path for the time histories.
    csv : str, optional
        CSV path (see :func:`csv_paths`).
    stdout, stderr : file, optional
        Streams (default sys.stdout, sys.stderr).
    cfc : int, optional
        Channel frequency class of the sampled metrics (``--cfc``); a bag whose record it
        cannot filter is an error of that bag.

    Returns
    -------
    int
        0 if every bag was analysed, 2 if any could not be read or analysed.

    """
    stdout = stdout or sys.stdout
    stderr = stderr or sys.stderr
    read, wrenches, results, errors = [], [], [], []
    for path in bags:
        try:
            bag = read_bag(path)
        except BagError as error:
            errors.append(str(error))
            print(f'headneck analyze: error: {error}', file=stderr)
            continue
        for warning in bag.warnings:
            print(f'headneck analyze: warning: {warning}', file=stderr)
        wrench = analysis.input_wrench(bag)
        try:
            result = analysis.analyze(bag, wrench, cfc=cfc)
        except HeadneckError as error:
            errors.append(f'{path}: {error}')
            print(f'headneck analyze: error: {path}: {error}', file=stderr)
            continue
        read.append(bag)
        wrenches.append(wrench)
        results.append(result)
    if as_json:
        json.dump({'runs': results, 'errors': errors}, stdout, indent=2, allow_nan=False,
                  default=_json_default)
        stdout.write('\n')
    elif results:
        print(analysis.format_table(results), file=stdout)
    if read and csv:
        for bag, out in zip(read, csv_paths(csv, len(read))):
            header, data = analysis.csv_table(bag)
            try:
                np.savetxt(out, data, delimiter=',', header=','.join(header), comments='',
                           fmt='%.10g')
            except OSError as error:
                raise HeadneckError(f'{out}: cannot write: {error.strerror or error}') from None
    if read and plot:
        analysis.plot(read, [f'run {i + 1}: {Path(b.path).name}' for i, b in enumerate(read)],
                      plot, results=results, wrenches=wrenches)
    return 2 if errors else 0


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (np.ndarray, tuple)):
        return list(value)
    return str(value)


def main(args):
    """
    Run ``headneck analyze`` from parsed arguments.

    Parameters
    ----------
    args : argparse.Namespace
        ``bags``, ``json``, ``plot``, ``csv``, ``cfc``.

    Returns
    -------
    int
        The exit code.

    """
    return run(args.bags, as_json=args.json, plot=args.plot, csv=args.csv, cfc=args.cfc)
