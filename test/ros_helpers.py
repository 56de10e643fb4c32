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
Helpers of the ROS tests: node processes on a private domain and an in-test follower node.

Every test module gets its own ROS_DOMAIN_ID (derived from the pid and a per-module offset) and
localhost-only discovery, so parallel runs cannot cross-talk. All waits are bounded.
"""

import os
import signal
import subprocess
import sys

from headneck_ros.nodes.observer import BackgroundNode
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def ros_env(domain):
    """Return os.environ with the isolated domain and localhost-only discovery."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    env.pop('ROS_STATIC_PEERS', None)
    return env


class NodeProcess:
    """A node started as ``python -m MODULE ARGS`` with its output in a log file."""

    def __init__(self, module, args, domain, log_path):
        self.log_path = log_path
        self._log = open(log_path, 'w')
        self.proc = subprocess.Popen([sys.executable, '-m', module, *args], cwd=REPO,
                                     env=ros_env(domain), stdout=self._log,
                                     stderr=subprocess.STDOUT)

    def log(self):
        """Return the output so far."""
        with open(self.log_path) as stream:
            return stream.read()

    def stop(self, timeout=10.0):
        """SIGINT, then wait; kill after ``timeout``. Returns the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self._log.close()
        return self.proc.returncode


class Follower(BackgroundNode):
    """A node in the test process, spun by a background thread, in its own context."""

    def __init__(self, domain, name='follower'):
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        super().__init__(domain, name)
        self.messages = {}
        self.start()

    def subscribe(self, msg_type, topic, qos):
        """Collect every message of ``topic`` into ``self.messages[topic]``."""
        store = self.messages.setdefault(topic, [])

        def keep(msg):
            with self.lock:
                store.append(msg)

        return self.node.create_subscription(msg_type, topic, keep, qos)

    def take(self, topic):
        """Return and clear the messages of ``topic`` received so far."""
        with self.lock:
            store = self.messages.setdefault(topic, [])
            out = list(store)
            store.clear()
            return out

    def peek(self, topic):
        """Return the messages of ``topic`` received so far."""
        with self.lock:
            return list(self.messages.get(topic, []))

    def wait_for(self, predicate, timeout):
        """Poll ``predicate`` until it is true or ``timeout`` s passed; return its value."""
        return self.wait(predicate, timeout)

    def call(self, srv_type, name, request, timeout=10.0):
        """Call a service; return the response or None after ``timeout``."""
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                return None
            future = client.call_async(request)
            self.wait_for(future.done, timeout)
            return future.result() if future.done() else None
        finally:
            self.node.destroy_client(client)

    def set_parameters(self, node_name, values, timeout=10.0):
        """Set parameters of ``node_name``; return the SetParametersResult list or None."""
        client = AsyncParameterClient(self.node, node_name)
        if not client.wait_for_services(timeout_sec=timeout):
            return None
        future = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        self.wait_for(future.done, timeout)
        return future.result().results if future.done() else None

    def get_parameters(self, node_name, names, timeout=10.0):
        """Return the values of parameters of ``node_name`` (plain Python) or None."""
        from rclpy.parameter import parameter_value_to_python
        client = AsyncParameterClient(self.node, node_name)
        if not client.wait_for_services(timeout_sec=timeout):
            return None
        future = client.get_parameters(names)
        self.wait_for(future.done, timeout)
        if not future.done():
            return None
        return [parameter_value_to_python(v) for v in future.result().values]

    def close(self):
        """Destroy the node and shut its context down."""
        super().close(timeout=5.0)


def stamp_ns(stamp):
    """Return a builtin_interfaces/Time as integer ns."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec
