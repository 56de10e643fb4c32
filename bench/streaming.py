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
Benchmark: the simulator streaming at 1 kHz in real time, against a bare node, followed.

Each repeat, per executor, runs three phases, each with a raw joint_states subscriber in a
second process:

1. the simulator at real_time_factor 1 for ``--duration`` s: ticks received over expected
   (wall window x publish_rate; target >= 0.999), subscriber inter-arrival p50/p99 and the
   simulator's CPU over the window from /proc;
2. the *bare* node for as long: an rclpy node run by the same runner and executor that only
   publishes the same three pre-encoded messages (joint_states, head_twist, head_accel) from a
   1 kHz timer, the instants due by the wall clock: the floor of what streaming costs in
   rclpy. Targets: simulator CPU at most 1.5x the bare node's (cpu_ratio), p99 within 1.1x of
   the bare node's (p99_ratio);
3. the simulator at real_time_factor 0 with /clock for ``--ftrt-duration`` s: the
   faster-than-real-time factor is the stamp advance of the joint states the subscriber
   received over the wall time it took (target >= 50).

The subscriber takes joint_states only. The simulator publishes a stream only while a
subscription matches it, so it skips head_twist, head_accel and /clock here, while the bare
node publishes all three; with ``--all-topics`` the subscriber takes every stream (as the
recorder does) and both publish everything. The machine is shared and noisy: the phases of a
repeat run back to back, the ratios are taken within a repeat, and the summary gives the median
over the repeats with the spread (min-max).
Profile the node with ``HEADNECK_PROFILE=out.prof`` (see headneck_ros.nodes.simulator).

Usage: ``.venv/bin/python bench/streaming.py [--duration 60] [--repeats 3]
[--executors events,single_threaded] [--all-topics]``.
Last line, medians for the first executor:
``ticks=<fraction> p99_ms=<x> cpu=<pct> cpu_ratio=<x> ftrt=<x>``.
"""

import argparse
import json
import os
import signal
import struct
import subprocess
import sys
import time

from headneck_ros.nodes import dds
import numpy as np

WARMUP = 4.0
RATE = 1000.0


def subscriber(duration, topic, all_topics=False):
    """Child mode: record (receive time, stamp) of ``topic`` and print them as JSON."""
    import rclpy
    from geometry_msgs.msg import AccelStamped, TwistStamped
    from rclpy.experimental import EventsExecutor
    from headneck_ros.nodes import qos
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = rclpy.create_node('bench_subscriber')
    arrivals, stamps, others = [], [], [0]

    def on_joint(data):
        arrivals.append(time.monotonic())
        sec, nsec = struct.unpack_from('<iI', data, 4)
        stamps.append(sec * 1_000_000_000 + nsec)

    def on_other(data):
        others[0] += 1

    node.create_subscription(JointState, topic, on_joint, qos.STREAM, raw=True)
    if all_topics:
        # What the recorder takes: every stream the simulator publishes.
        for msg_type, name in ((TwistStamped, 'head_twist'), (AccelStamped, 'head_accel'),
                               (Clock, '/clock')):
            node.create_subscription(msg_type, name, on_other, qos.STREAM, raw=True)
    executor = EventsExecutor()
    executor.add_node(node)
    end = None
    while end is None or time.monotonic() < end:
        executor.spin_once(timeout_sec=0.1)
        if end is None and arrivals:
            end = time.monotonic() + duration
    print(json.dumps({'arrivals': arrivals, 'stamps': stamps, 'others': others[0]}))
    node.destroy_node()
    rclpy.try_shutdown()


def bare(args):
    """Child mode: the bare streaming node (module docstring), run like the simulator."""
    from geometry_msgs.msg import AccelStamped, TwistStamped
    from headneck_ros.nodes import qos
    from headneck_ros.nodes.runner import spin
    from headneck_ros.nodes.templates import joint_state_template, vector6_template
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    class BareStreamer(Node):

        def __init__(self):
            super().__init__('bare_streamer')
            self.cfg = {'executor': self.declare_parameter('executor', 'events').value}
            self.k = 0
            self.msgs = []
            for msg_type, topic, template in ((JointState, 'joint_states', joint_state_template),
                                              (TwistStamped, 'head_twist', vector6_template),
                                              (AccelStamped, 'head_accel', vector6_template)):
                buf, stamp = template()[:2]
                pub = self.create_publisher(msg_type, topic, qos.STREAM)
                self.msgs.append((pub, buf, stamp))
            self.w0 = time.monotonic()
            self.create_timer(1.0 / RATE, self.tick)

        def tick(self):
            # The instants due by the wall clock, as the simulator paces (rclpy skips the
            # periods of a late timer): both publish as many messages.
            due = min(int((time.monotonic() - self.w0) * RATE), self.k + 50)
            for k in range(self.k + 1, due + 1):
                sec, nsec = divmod(k * 1_000_000, 1_000_000_000)
                for pub, buf, stamp in self.msgs:
                    struct.pack_into('<iI', buf, stamp, sec, nsec)
                    pub.publish(bytes(buf))
            self.k = max(self.k, due)

    return spin(BareStreamer, 'bare_streamer', 'the bare streaming node', args)


def _cpu_seconds(pid):
    with open(f'/proc/{pid}/stat') as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def run_phase(node, executor, rtf, duration, env, all_topics=False):
    """Run ``node`` ('simulator' or 'bare') with a subscriber; return the statistics."""
    args = ['--ros-args', '-p', f'executor:={executor}']
    if node == 'bare':
        cmd = [sys.executable, __file__, '--bare', *args]
    else:
        args += ['-p', f'real_time_factor:={rtf}']
        if rtf == 0:
            args += ['-p', 'publish_clock:=true']
        cmd = [sys.executable, '-m', 'headneck_ros.nodes.simulator', *args]
    pub = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sub = subprocess.Popen([sys.executable, __file__, '--subscriber', str(duration + WARMUP)]
                           + (['--all-topics'] if all_topics else []),
                           env=env, stdout=subprocess.PIPE, text=True)
    # Measure CPU over the window the subscriber records after its warm-up.
    time.sleep(WARMUP + 3.0)
    cpu0, wall0 = _cpu_seconds(pub.pid), time.monotonic()
    time.sleep(duration - 1.0)
    cpu1, wall1 = _cpu_seconds(pub.pid), time.monotonic()
    out, _ = sub.communicate(timeout=duration + 120)
    pub.send_signal(signal.SIGINT)
    pub.wait(20)
    data = json.loads(out)
    arrivals = np.array(data['arrivals'])
    stamps = np.array(data['stamps'])
    keep = arrivals >= arrivals[0] + WARMUP
    arrivals, stamps = arrivals[keep], stamps[keep]
    gaps = np.diff(arrivals) * 1e3
    span = arrivals[-1] - arrivals[0]
    return {
        'ticks': (stamps.size - 1) / (span * RATE),
        'lost': int((stamps[-1] - stamps[0]) // 1_000_000 + 1 - stamps.size),
        'p50_ms': float(np.percentile(gaps, 50)), 'p99_ms': float(np.percentile(gaps, 99)),
        'max_ms': float(gaps.max()),
        'cpu': 100.0 * (cpu1 - cpu0) / (wall1 - wall0),
        # Simulated seconds delivered to the subscriber per wall second.
        'ftrt': (stamps[-1] - stamps[0]) / 1e9 / span,
    }


def repeat(executor, args, env):
    """Return the figures of one repeat of the three phases for ``executor``."""
    real = run_phase('simulator', executor, 1.0, args.duration, env, args.all_topics)
    base = run_phase('bare', executor, 1.0, args.duration, env, args.all_topics)
    fast = run_phase('simulator', executor, 0.0, args.ftrt_duration, env, args.all_topics)
    return {**real, 'bare_cpu': base['cpu'], 'bare_p99_ms': base['p99_ms'],
            'bare_ticks': base['ticks'], 'cpu_ratio': real['cpu'] / base['cpu'],
            'p99_ratio': real['p99_ms'] / base['p99_ms'], 'ftrt': fast['ftrt'],
            'cpu_fast': fast['cpu']}


def _spread(runs, key, fmt):
    values = np.array([run[key] for run in runs])
    return (f'{key}={np.median(values):{fmt}} '
            f'[{values.min():{fmt}}-{values.max():{fmt}}]')


def main():
    """Run the benchmark (or a child mode); return the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=60.0, help='s per real-time phase')
    parser.add_argument('--ftrt-duration', type=float, default=10.0, help='s of the rtf=0 phase')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--executors', default='events,single_threaded')
    parser.add_argument('--all-topics', action='store_true',
                        help='the subscriber also takes head_twist, head_accel and /clock')
    parser.add_argument('--subscriber', type=float, help=argparse.SUPPRESS)
    parser.add_argument('--bare', action='store_true', help=argparse.SUPPRESS)
    args, ros_args = parser.parse_known_args()
    if args.bare:
        return bare(ros_args)
    if args.subscriber is not None:
        subscriber(args.subscriber, 'joint_states', args.all_topics)
        return 0
    env = dict(os.environ, ROS_DOMAIN_ID=str(dds.reserve_domain(150, 230)),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    summary = {}
    for executor in args.executors.split(','):
        runs = []
        for i in range(args.repeats):
            run = repeat(executor, args, env)
            runs.append(run)
            print(f'{executor:16s} #{i + 1} ticks={run["ticks"]:.5f} lost={run["lost"]} '
                  f'p50_ms={run["p50_ms"]:.3f} p99_ms={run["p99_ms"]:.3f} '
                  f'max_ms={run["max_ms"]:.1f} cpu={run["cpu"]:.1f}% | bare: '
                  f'ticks={run["bare_ticks"]:.5f} p99_ms={run["bare_p99_ms"]:.3f} '
                  f'cpu={run["bare_cpu"]:.1f}% | cpu_ratio={run["cpu_ratio"]:.2f} '
                  f'p99_ratio={run["p99_ratio"]:.2f} | ftrt={run["ftrt"]:.1f} '
                  f'(cpu at rtf 0: {run["cpu_fast"]:.0f}%)', flush=True)
        print(f'{executor:16s} median [min-max] of {len(runs)}: ' + ' '.join(
            _spread(runs, key, fmt) for key, fmt in (
                ('ticks', '.5f'), ('p99_ms', '.3f'), ('bare_p99_ms', '.3f'), ('p99_ratio', '.2f'),
                ('cpu', '.1f'), ('bare_cpu', '.1f'), ('cpu_ratio', '.2f'), ('ftrt', '.1f'))),
              flush=True)
        summary[executor] = {key: float(np.median([run[key] for run in runs]))
                             for key in runs[0]}
    best = summary[args.executors.split(',')[0]]
    print(f'ticks={best["ticks"]:.5f} p99_ms={best["p99_ms"]:.3f} cpu={best["cpu"]:.1f} '
          f'cpu_ratio={best["cpu_ratio"]:.2f} ftrt={best["ftrt"]:.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
