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
Test helper process: publish numbered JointState messages at a fixed rate.

Message ``k`` (0-based) carries ``k`` in ``position[0]`` and ``header.stamp`` = k ms. Publishing
starts only once a subscription is matched (the DDS matched event, not the graph cache), so a
reliable subscriber receives every message. Prints ``matched``, ``sent K`` every 250 messages
and ``done N`` at the end, flushing each line.

With ``--as-simulator`` the node is named ``simulator`` and declares the parameters
:data:`SIMULATOR_PARAMS`, standing in for the simulator node whose run parameters the recorder
stores.

Usage: ``python pub_joint_states.py [--as-simulator] COUNT [RATE_HZ] [TOPIC]``.
"""

import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                 reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
SIMULATOR_PARAMS = {'model.head_mass': 4.0, 'model.stiffness': [30.0, 20.0, 1.0e4],
                    'solver.method': 'dtm'}


def main():
    """Publish COUNT messages at RATE_HZ on TOPIC once matched, then wait for the acks."""
    argv = [a for a in sys.argv[1:] if a != '--as-simulator']
    as_simulator = len(argv) < len(sys.argv) - 1
    count = int(argv[0])
    rate = float(argv[1]) if len(argv) > 1 else 1000.0
    topic = argv[2] if len(argv) > 2 else 'joint_states'
    rclpy.init()
    node = rclpy.create_node('simulator' if as_simulator else 'pub_joint_states')
    if as_simulator:
        for name, value in SIMULATOR_PARAMS.items():
            node.declare_parameter(name, value)
    matched = []
    pub = node.create_publisher(
        JointState, topic, QOS,
        event_callbacks=PublisherEventCallbacks(
            matched=lambda info: matched.append(info.current_count)))
    deadline = time.monotonic() + 30.0
    while not (matched and matched[-1] > 0):
        if time.monotonic() > deadline:
            print('no subscriber', flush=True)
            return 1
        rclpy.spin_once(node, timeout_sec=0.05)
    print('matched', flush=True)
    msg = JointState()
    msg.header.frame_id = 'torso'
    msg.name = ['neck_flexion', 'head_flexion', 'torso_translation']
    msg.velocity = [0.0, 0.0, 0.0]
    msg.effort = [0.0, 0.0, 0.0]
    start = time.monotonic()
    for k in range(count):
        # Absolute schedule, so the mean rate is exact whatever one sleep overshoots.
        # Spinning while waiting serves the parameter services of --as-simulator.
        delay = start + k / rate - time.monotonic()
        while delay > 0:
            rclpy.spin_once(node, timeout_sec=delay)
            delay = start + k / rate - time.monotonic()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 10**9)
        msg.position = [float(k), 0.0, 0.0]
        pub.publish(msg)
        if (k + 1) % 250 == 0:
            print(f'sent {k + 1}', flush=True)
    pub.wait_for_all_acked(Duration(seconds=5))
    print(f'done {count}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
