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
The ``headneck`` command line.

Each verb lives in ``headneck_ros.commands.<verb>`` as ``add_arguments(parser)`` and
``main(args) -> int``, in the manner of ros2cli: argparse only wraps them, and a
``HeadneckError`` becomes a one-line message and exit code 2.
"""

import argparse
import importlib
import os
import sys

from headneck_ros.errors import HeadneckError

VERBS = {
    'simulate': 'Simulate the head-neck model and write a CSV of the trajectory.',
    'validate': "Compare DTM and RK4 in the layout of the paper's Tables 2-4.",
    'demo': 'Run the simulator and load_input nodes, inject an impact, report the peaks.',
    'analyze': 'Report head-injury metrics (HIC, BrIC, peaks) of recorded bags.',
    'bag': 'Bag utilities: recover a bag whose recording was killed.',
    'study': "Vary one parameter, or run the paper's parametric studies, and report metrics.",
    'sweep': 'Run many runs drawn from a distribution file; write their metrics as Parquet.',
    'sensitivity': "Sobol' sensitivity indices of metrics over a distribution file (SALib).",
}


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, ``headneck VERB: error: ...``."""

    def error(self, message):
        self.exit(2, f'{self.prog}: error: {message}\n')


def build_parser(verb=None):
    """
    Return the parser; only the module of ``verb`` is imported, to keep start-up fast.

    The other verbs get their help line, which is all ``headneck --help`` shows.
    """
    parser = _Parser(
        prog='headneck', description='Head-neck impact dynamics (DTM), ROS 2 streaming and '
                                     'bag analysis.')
    sub = parser.add_subparsers(dest='verb', metavar='VERB', required=True)
    for name, text in VERBS.items():
        verb_parser = sub.add_parser(name, help=text, description=text)
        if name == verb:
            module = importlib.import_module(f'headneck_ros.commands.{name}')
            module.add_arguments(verb_parser)
            verb_parser.set_defaults(main=module.main)
    return parser


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    verb = next((arg for arg in argv if not arg.startswith('-')), None)
    parser = build_parser(verb)
    args = parser.parse_args(argv)
    args.argv = argv  # the command line, for outputs that say how they were made
    try:
        return args.main(args)
    except HeadneckError as error:
        print(f'headneck {args.verb}: error: {error}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # The reader of stdout went away (``headneck ... | head``): end quietly. stdout goes to
        # devnull so that the interpreter's final flush does not raise again (Python docs,
        # "Note on SIGPIPE").
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == '__main__':
    sys.exit(main())
