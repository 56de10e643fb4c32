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
Benchmark: the simulator streaming at 1 kHz in real time, followed from another process.

Phase 1 (per executor): the simulator at real_time_factor 1 for ``--duration`` s with a raw
joint_states subscriber in a second process. Reported: ticks received over expected
(wall window x publish_rate; target >= 0.999), subscriber inter-arrival p50/p99 (target
p99 <= 1.5 ms) and simulator CPU over the window from /proc (target <= 35 % of a core).
Phase 2: real_time_factor 0 with /clock; the faster-than-real-time factor is the stamp advance
of the joint states the subscriber received over the wall time it took (target >= 20).

Usage: ``.venv/bin/python bench/streaming.py [--duration 60]
[--executors events,single_threaded]``.
Last line: ``ticks=<fraction> p99_ms=<x> cpu=<pct> ftrt=<x>`` for the first executor.
"""

import argparse
import json
import os
import signal
import struct
import subprocess
import sys
import time

import numpy as np

WARMUP = 4.0


def subscriber(duration, topic):
    """Child mode: record (receive time, stamp) of ``topic`` and print the statistics."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from headneck_ros.nodes import qos
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = rclpy.create_node('bench_subscriber')
    arrivals, stamps = [], []

    def on_joint(data):
        arrivals.append(time.monotonic())
        sec, nsec = struct.unpack_from('<iI', data, 4)
        stamps.append(sec * 1_000_000_000 + nsec)

    node.create_subscription(JointState, topic, on_joint, qos.STREAM, raw=True)
    executor = EventsExecutor()
    executor.add_node(node)
    end = None
    while end is None or time.monotonic() < end:
        executor.spin_once(timeout_sec=0.1)
        if end is None and arrivals:
            end = time.monotonic() + duration
    print(json.dumps({'arrivals': arrivals, 'stamps': stamps}))
    node.destroy_node()
    rclpy.try_shutdown()


def _cpu_seconds(pid):
    with open(f'/proc/{pid}/stat') as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def run_phase(executor, rtf, duration, env):
    args = ['-p', f'executor:={executor}', '-p', f'real_time_factor:={rtf}']
    if rtf == 0:
        args += ['-p', 'publish_clock:=true']
    sim = subprocess.Popen([sys.executable, '-m', 'headneck_ros.nodes.simulator', '--ros-args',
                            *args], env=env, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    sub = subprocess.Popen([sys.executable, __file__, '--subscriber', str(duration + WARMUP)],
                           env=env, stdout=subprocess.PIPE, text=True)
    # Measure CPU over the window the subscriber records after its warm-up.
    time.sleep(WARMUP + 3.0)
    cpu0, wall0 = _cpu_seconds(sim.pid), time.monotonic()
    time.sleep(duration - 1.0)
    cpu1, wall1 = _cpu_seconds(sim.pid), time.monotonic()
    out, _ = sub.communicate(timeout=duration + 120)
    sim.send_signal(signal.SIGINT)
    sim.wait(20)
    data = json.loads(out)
    arrivals = np.array(data['arrivals'])
    stamps = np.array(data['stamps'])
    keep = arrivals >= arrivals[0] + WARMUP
    arrivals, stamps = arrivals[keep], stamps[keep]
    gaps = np.diff(arrivals) * 1e3
    span = arrivals[-1] - arrivals[0]
    # Simulated seconds delivered to the subscriber per wall second.
    ftrt = (stamps[-1] - stamps[0]) / 1e9 / span
    return {
        'executor': executor, 'rtf': rtf,
        'ticks': (stamps.size - 1) / (span * 1000.0),
        'lost': int((stamps[-1] - stamps[0]) // 1_000_000 + 1 - stamps.size),
        'p50_ms': float(np.percentile(gaps, 50)), 'p99_ms': float(np.percentile(gaps, 99)),
        'max_ms': float(gaps.max()),
        'cpu': 100.0 * (cpu1 - cpu0) / (wall1 - wall0), 'ftrt': ftrt,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=60.0, help='s per real-time phase')
    parser.add_argument('--ftrt-duration', type=float, default=10.0, help='s of the rtf=0 phase')
    parser.add_argument('--executors', default='events,single_threaded')
    parser.add_argument('--subscriber', type=float, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.subscriber is not None:
        subscriber(args.subscriber, 'joint_states')
        return 0
    env = dict(os.environ, ROS_DOMAIN_ID=str(200 + os.getpid() % 30),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    results = []
    for executor in args.executors.split(','):
        real = run_phase(executor, 1.0, args.duration, env)
        fast = run_phase(executor, 0.0, args.ftrt_duration, env)
        real['ftrt'] = fast['ftrt']
        real['cpu_fast'] = fast['cpu']
        results.append(real)
        print(f'{executor:16s} ticks={real["ticks"]:.5f} lost={real["lost"]} '
              f'p50_ms={real["p50_ms"]:.3f} p99_ms={real["p99_ms"]:.3f} '
              f'max_ms={real["max_ms"]:.1f} cpu={real["cpu"]:.1f}% ftrt={real["ftrt"]:.1f} '
              f'(cpu at rtf 0: {fast["cpu"]:.0f}%)', flush=True)
    best = results[0]
    print(f'ticks={best["ticks"]:.5f} p99_ms={best["p99_ms"]:.3f} cpu={best["cpu"]:.1f} '
          f'ftrt={best["ftrt"]:.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
