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
Running a node: ``--help`` without ROS, one-line errors, the Jazzy shutdown pattern.

Shared by the simulator, load_input and recorder executables.
"""

import sys

from headneck_ros.errors import HeadneckError
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor


def wants_help(argv):
    """Return True when the arguments before ``--ros-args`` ask for help."""
    user = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    return '-h' in user or '--help' in user


def spin(node_class, name, usage, args=None):
    """
    Run one node: ``--help`` prints ``usage`` without starting ROS; errors are one line.

    Parameters
    ----------
    node_class : type
        The Node subclass; its ``cfg['executor']`` picks the executor if present.
    name : str
        Executable name for messages.
    usage : str
        Text printed by ``--help``.
    args : list of str, optional
        Command-line arguments (default sys.argv[1:]).

    Returns
    -------
    int
        Exit code: 0, 2 on a bad parameter, 1 when closing the node failed.

    """
    argv = sys.argv[1:] if args is None else list(args)
    if wants_help(argv):
        print(f'usage: {name} [--ros-args --params-file FILE -p NAME:=VALUE ...]\n\n{usage}')
        return 0
    rclpy.init(args=[name, *argv])
    node = None
    status = 0
    try:
        try:
            node = node_class()
        except (HeadneckError, rclpy.exceptions.ParameterException) as error:
            print(f'{name}: error: {error}', file=sys.stderr)
            return 2
        kind = getattr(node, 'cfg', {}).get('executor', 'events')
        executor = EventsExecutor() if kind == 'events' else SingleThreadedExecutor()
        executor.add_node(node)
        # EventsExecutor.spin() busy-waits (a full core) and ignores its timers in this rclpy
        # build; spin_once with a timeout sleeps between events, and shutdown wakes it.
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.5)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except rclpy.exceptions.RCLError:
        # A callback that ran while SIGINT/SIGTERM was shutting the context down.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            # A node that holds data (the recorder's open bag) saves it in close().
            try:
                getattr(node, 'close', lambda: None)()
            except HeadneckError as error:
                print(f'{name}: error: {error}', file=sys.stderr)
                status = 1
            node.destroy_node()
        rclpy.try_shutdown()
    return status
