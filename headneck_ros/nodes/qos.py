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
Named QoS profiles of the headneck_ros topics.

Every publisher is reliable, so that reliable subscribers (the recorder) and best-effort ones
(RViz, PlotJuggler) both match it. Keep-last histories never block a publisher.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def _reliable(depth, durability=DurabilityPolicy.VOLATILE):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE, durability=durability)


# joint_states, head_twist, head_accel, neck_load: 1 kHz streams; 1000 samples cover a 1 s
# subscriber stall.
STREAM = _reliable(1000)
# /clock at the output rate.
CLOCK = _reliable(100)
# simulator/wrench and simulator/effort: bursts of samples (a 10 ms pulse sampled every 10 us is
# about 1000 messages), all of which must arrive.
INPUT_SAMPLES = _reliable(5000)
# What the recorder subscribes with: reliable, deep enough for a stalled recorder to lose nothing
# of a 1 s burst at 1 kHz or of an impact's 1001 input samples (depth 1000 once dropped one).
RECORD = _reliable(10000)
# load_input commands (impact, forcing, activation, head_load): a few messages.
COMMAND = _reliable(10)
# diagnostics (about 1 Hz) and head_neck_markers (about 30 Hz).
DIAGNOSTICS = _reliable(10)
MARKERS = _reliable(5)
# recorder/status and load_input/status: the newest state, kept for late subscribers (latched).
STATUS = _reliable(1, DurabilityPolicy.TRANSIENT_LOCAL)
# What a follower of joint_states (load_input, the demo) uses: the newest stamp only.
LATEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                    reliability=ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.VOLATILE)
