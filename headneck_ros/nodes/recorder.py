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
The ``recorder`` node: records topics into a segmented rosbag2 bag.

Thin glue over :class:`headneck_ros.bag.SegmentedBagWriter`: raw subscriptions (the CDR
bytes as received) hand each message with its receive time (system clock, ns) to the writer's
queue; the writer thread does the file work. A topic of the list is subscribed as soon as the
graph shows a publisher of it (polled at 10 Hz), with the type the graph reports. The run
parameters of the node ``simulator`` are fetched from its parameter services (asynchronously,
never blocking the recording; again after each of its parameter events) and stored in the bag.

Parameters (read once at start):

==================  ===========  ===========================================================
name                default      meaning
==================  ===========  ===========================================================
output              ``''``       bag folder to create; ``''``: ``headneck_<YYYYmmdd_HHMMSS>``
storage             ``mcap``     ``mcap`` or ``sqlite3``
topics              see below    topic names to record (relative names resolve in the node's
                                 namespace)
segment_duration    1.0          s; a segment file is closed after this long
segment_size        67108864     bytes of message data after which a segment file is closed
==================  ===========  ===========================================================

Default topics: joint_states, head_twist, head_accel, neck_load, simulator/wrench,
simulator/effort, load_input/impact, load_input/forcing, load_input/activation,
load_input/head_load, /clock, diagnostics.

QoS: reliable, volatile, keep last 10000 (headneck_ros.nodes.qos.RECORD). SIGINT or SIGTERM
stops the spin; then the bag is closed with every message received. A killed recorder leaves a
bag that ``headneck bag recover PATH`` repairs.

Status: ``~/status`` (``/recorder/status``, diagnostic_msgs/DiagnosticArray, reliable,
transient local, depth 1: a late subscriber gets the newest one) says what is actually being
recorded. It is published every second, at each topic's first received message and at each
match event. One DiagnosticStatus ``recorder`` with the values ``path``, ``received`` (all
topics), ``written`` (in closed segment files) and, per subscribed topic ``T``,
``T received`` (messages received so far) and ``T matched`` (publishers matched by the
subscription). A topic is being recorded once its ``received`` is above zero: the publisher's
side has matched too (a subscription's own match event is not proof that the publisher sends to
it yet).
"""

from datetime import datetime
import importlib
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from headneck_ros.bag import (DEFAULT_SEGMENT_DURATION, DEFAULT_SEGMENT_SIZE,
                              SegmentedBagWriter)
from headneck_ros.errors import BagError
from headneck_ros.nodes import qos
from headneck_ros.nodes.runner import spin
from rcl_interfaces.msg import ParameterDescriptor, ParameterEvent, ParameterType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

DEFAULT_TOPICS = [
    'joint_states', 'head_twist', 'head_accel', 'neck_load', 'simulator/wrench',
    'simulator/effort', 'load_input/impact', 'load_input/forcing', 'load_input/activation',
    'load_input/head_load', '/clock', 'diagnostics',
]
GRAPH_PERIOD = 0.1
PARAMS_NODE = 'simulator'
PARAMS_TIMEOUT = 2.0
CLOSE_TIMEOUT = 4.0
STATUS_PERIOD = 1.0
USAGE = __doc__.split('Parameters (read once at start):', 1)[1].strip()


def message_class(msgtype):
    """
    Return the Python class of a ROS message type name.

    Parameters
    ----------
    msgtype : str
        E.g. ``'sensor_msgs/msg/JointState'``.

    Returns
    -------
    type
        The generated message class.

    """
    pkg, sub, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{sub}'), name)


class Recorder(Node):
    """Record a list of topics into a segmented bag."""

    def __init__(self):
        super().__init__('recorder')
        stamp = datetime.now().strftime('%Y%m%d_%H%M%S')
        output = self._declare('output', '', 'bag folder to create (empty: headneck_<time>)')
        storage = self._declare('storage', 'mcap', 'storage plugin: mcap or sqlite3')
        topics = self._declare('topics', list(DEFAULT_TOPICS), 'topic names to record')
        duration = self._declare('segment_duration', DEFAULT_SEGMENT_DURATION,
                                 'segment file duration, s (> 0)')
        size = self._declare('segment_size', DEFAULT_SEGMENT_SIZE,
                             'segment file size, bytes of message data (> 0)')
        self.bag = SegmentedBagWriter(output or f'headneck_{stamp}', storage, duration, size)
        self._wanted = {self.resolve_topic_name(t) for t in topics}
        self._subscriptions_by_topic = {}
        self._received = {}     # topic name -> messages received
        self._matched = {}      # topic name -> publishers matched
        self._status = self.create_publisher(DiagnosticArray, '~/status', qos.STATUS)
        self.create_timer(STATUS_PERIOD, self.publish_status)
        self._params_client = AsyncParameterClient(self, PARAMS_NODE)
        self._params_state = 'stale'
        self._params_sent = 0.0
        self.create_subscription(ParameterEvent, '/parameter_events', self._on_parameter_event,
                                 10)
        self.create_timer(GRAPH_PERIOD, self._poll)
        self.get_logger().info(
            f'recording to {self.bag.path} ({storage}), waiting for {len(self._wanted)} topics')
        self._poll()

    def _declare(self, name, default, text):
        descriptor = ParameterDescriptor(description=text, read_only=True)
        return self.declare_parameter(name, default, descriptor).value

    def _poll(self):
        for name, types in self.get_topic_names_and_types():
            if name in self._wanted and name not in self._subscriptions_by_topic:
                self._subscribe(name, types[0])
        self._poll_params()

    def _subscribe(self, name, msgtype):
        try:
            tid = self.bag.add_topic(name, msgtype)
            cls = message_class(msgtype)
        except (BagError, ImportError, AttributeError, ValueError) as error:
            self.get_logger().warning(f'not recording {name}: {error}')
            self._wanted.discard(name)
            return
        write, now = self.bag.write, time.time_ns
        received, matched = self._received, self._matched
        received[name] = matched[name] = 0
        logger = self.get_logger()

        def on_message(data, name=name, tid=tid):
            write(tid, now(), data)
            received[name] += 1
            if received[name] == 1:
                self.publish_status()

        def on_matched(info, name=name):
            matched[name] = info.current_count
            logger.info(f'{name}: {info.current_count} publishers matched')
            self.publish_status()

        self._subscriptions_by_topic[name] = self.create_subscription(
            cls, name, on_message, qos.RECORD, raw=True,
            event_callbacks=SubscriptionEventCallbacks(matched=on_matched))
        logger.info(f'subscribed {name} ({msgtype})')

    def publish_status(self):
        """Publish ``~/status``: per topic, messages received and publishers matched."""
        values = {'path': str(self.bag.path), 'received': str(self.bag.received),
                  'written': str(self.bag.written)}
        for name in sorted(self._received):
            values[f'{name} received'] = str(self._received[name])
            values[f'{name} matched'] = str(self._matched[name])
        status = DiagnosticStatus(name='recorder', hardware_id='headneck_ros',
                                  level=DiagnosticStatus.OK, message='recording',
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._status.publish(msg)

    def _on_parameter_event(self, event):
        if event.node == f'/{PARAMS_NODE}':
            self._params_state = 'stale'

    def _poll_params(self):
        waiting = self._params_state == 'waiting'
        if waiting and time.monotonic() - self._params_sent > PARAMS_TIMEOUT:
            self._params_state = 'stale'
        if self._params_state != 'stale' or not self._params_client.services_are_ready():
            return
        self._params_state = 'waiting'
        self._params_sent = time.monotonic()
        self._params_client.list_parameters(callback=self._on_list)

    def _on_list(self, future):
        if self._params_state != 'waiting' or future.result() is None:
            return
        names = sorted(future.result().result.names)
        self._params_client.get_parameters(
            names, callback=lambda f: self._on_values(names, f))

    def _on_values(self, names, future):
        if self._params_state != 'waiting' or future.result() is None:
            return
        flat = {}
        for name, value in zip(names, future.result().values):
            if value.type == ParameterType.PARAMETER_NOT_SET:
                continue
            value = parameter_value_to_python(value)
            flat[name] = list(value) if not isinstance(value, (str, bytes)) and hasattr(
                value, '__len__') else value
        self.bag.set_params(flat)
        self._params_state = 'done'
        self.get_logger().info(f'stored {len(flat)} parameters of {PARAMS_NODE}')

    def close(self):
        """Stop the subscriptions and close the bag with every received message."""
        for sub in self._subscriptions_by_topic.values():
            self.destroy_subscription(sub)
        self._subscriptions_by_topic.clear()
        self.bag.close(CLOSE_TIMEOUT)
        # Printed, not logged: after SIGINT the context (and /rosout) is shut down already.
        print(f'recorder: closed {self.bag.path}: {self.bag.written} messages in '
              f'{len(self.bag.segments)} files', file=sys.stderr, flush=True)


def main(args=None):
    """Run the recorder until SIGINT or SIGTERM, then close the bag."""
    return spin(Recorder, 'recorder', USAGE, args)


if __name__ == '__main__':
    sys.exit(main())
