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
``headneck bag recover PATH``: rebuild a readable bag from a killed recording.

Wraps :func:`headneck_ros.bag.recover_bag`: the closed segment files are kept, the open
or damaged MCAP files are read up to the first damaged record and rewritten (originals kept
under ``PATH/damaged/``), and ``metadata.yaml`` is regenerated. Prints the files, the messages
per topic and where each damaged file stopped. Errors are one line and exit code 2.
"""

import sys

from headneck_ros.bag import recover_bag


def add_arguments(parser):
    """
    Declare the sub-verbs of ``headneck bag``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The verb's parser.

    """
    sub = parser.add_subparsers(dest='bag_verb', metavar='SUBVERB', required=True)
    recover = sub.add_parser('recover', help='rebuild a readable bag from a killed recording',
                             description='Rebuild a readable bag from the closed segments and '
                                         'the readable part of open or damaged MCAP files.')
    recover.add_argument('path', metavar='PATH', help='bag folder written by the recorder')


def recover(path, stdout=None):
    """
    Recover the bag folder ``path`` and print the report; the testable body of the command.

    Parameters
    ----------
    path : str
        Bag folder.
    stdout : file, optional
        Where the report goes (default ``sys.stdout``).

    Returns
    -------
    int
        0 on success; errors raise :class:`headneck_ros.errors.BagError`.

    """
    report = recover_bag(path)
    print(report.text(), file=stdout or sys.stdout)
    return 0


def main(args):
    """
    Run ``headneck bag``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit code.

    """
    return recover(args.path)
