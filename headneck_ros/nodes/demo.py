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
The ROS part of ``headneck demo``: nodes in separate processes, an impact over a topic, peaks.

:func:`run_demo` starts every process of :data:`PROCESSES` (the simulator, load_input and the
recorder) on a private ROS domain with localhost-only discovery, waits for ``joint_states`` and
for the recorder to subscribe to it, publishes the default impact (400 N, 10 ms half-sine at
the head COM, headneck_ros.loads.Impact) on ``load_input/impact``, follows ``joint_states`` and
``head_accel`` from this process for ``t_end`` s of simulation time after the pulse start,
prints the peak head angle (xi + psi), angular velocity and angular acceleration, ends every
process (the recorder closes its bag on SIGINT) and analyses the recorded bag
(``headneck analyze``).
"""

import csv
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

from geometry_msgs.msg import AccelStamped, WrenchStamped
from headneck_ros.commands import analyze
from headneck_ros.errors import HeadneckError
from headneck_ros.nodes import qos
import rclpy
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState

NS = 1_000_000_000
# (name, python module, extra arguments): started in this order, stopped in reverse.
# ``{bag}`` is replaced by the bag folder of the run.
PROCESSES = [
    ('simulator', 'headneck_ros.nodes.simulator', []),
    ('load_input', 'headneck_ros.nodes.load_input', []),
    ('recorder', 'headneck_ros.nodes.recorder', ['--ros-args', '-p', 'output:={bag}']),
]
START_TIMEOUT = 20.0    # wall s for the nodes to come up
FOLLOW_TIMEOUT = 20.0   # wall s for the run to reach t_end
STOP_TIMEOUT = 5.0      # wall s for a node to exit after SIGINT
IMPACT_FORCE = 400.0    # N, force.x of the default impact (headneck_ros.loads.Impact)


def demo_domain():
    """Return a ROS domain id of this process in [150, 230)."""
    return 150 + os.getpid() % 80


def _stamp(stamp):
    return stamp.sec * NS + stamp.nanosec


class _Follower:
    """This process's node: publishes the impact, records the streams it follows."""

    def __init__(self, domain):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('demo', context=self.context)
        self.lock = threading.Lock()
        self.joints, self.accel, self.wrench = [], [], []
        self.node.create_subscription(JointState, 'joint_states', self._on_joint, qos.STREAM)
        self.node.create_subscription(AccelStamped, 'head_accel', self._on_accel, qos.STREAM)
        self.node.create_subscription(WrenchStamped, 'simulator/wrench', self._on_wrench,
                                      qos.INPUT_SAMPLES)
        self.impact = self.node.create_publisher(WrenchStamped, 'load_input/impact', qos.COMMAND)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.1)
            except Exception:  # noqa: B902 - a shutdown race ends the thread
                if self.context.ok():
                    raise
                return

    def _on_joint(self, msg):
        with self.lock:
            self.joints.append((_stamp(msg.header.stamp), *msg.position, *msg.velocity))

    def _on_accel(self, msg):
        with self.lock:
            self.accel.append((_stamp(msg.header.stamp), msg.accel.angular.y))

    def _on_wrench(self, msg):
        with self.lock:
            self.wrench.append(_stamp(msg.header.stamp))

    def wait(self, predicate, timeout):
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            time.sleep(0.02)
        return True

    def close(self):
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self.thread.join(2.0)


def _start(domain, logs, bag):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    procs = []
    for name, module, args in PROCESSES:
        args = [arg.replace('{bag}', bag) for arg in args]
        log = open(os.path.join(logs, f'{name}.log'), 'w') if logs else subprocess.DEVNULL
        procs.append((name, subprocess.Popen([sys.executable, '-m', module, *args], env=env,
                                             stdout=log, stderr=subprocess.STDOUT), log))
    return procs


def _stop(procs):
    """SIGINT every process (reverse order), kill the stragglers; return {name: code}."""
    for _, proc, _ in reversed(procs):
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    codes = {}
    for name, proc, log in reversed(procs):
        try:
            codes[name] = proc.wait(STOP_TIMEOUT)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(STOP_TIMEOUT)
            codes[name] = 'killed'
        if log is not subprocess.DEVNULL:
            log.close()
    return codes


def run_demo(t_end=1.0, output=None, logs=None, out=sys.stdout):
    """
    Run the demo; return 0 when every process ended cleanly and the peaks were measured.

    Parameters
    ----------
    t_end : float
        Simulated s to follow after the impact start (> 0).
    output : str, optional
        Folder (created) for the recorded bag ``bag/``, ``joint_states.csv`` (the followed
        joint states: stamp_s, xi, psi, chi, dxi, dpsi, dchi) and the node logs
        ``<name>.log``; None: a temporary folder, removed at the end.
    logs : str, optional
        Folder for the node logs (default: ``output``; both None: discarded).
    out : file
        Where the report goes.

    Returns
    -------
    int
        0 on success; a HeadneckError is raised when the nodes do not come up or respond.

    """
    if not t_end > 0 or not math.isfinite(t_end):
        raise HeadneckError(f't_end={t_end} must be a finite number > 0 s')
    if output is None:
        with tempfile.TemporaryDirectory(prefix='headneck_demo_') as folder:
            return run_demo(t_end, folder, logs, out)
    try:
        os.makedirs(output, exist_ok=True)
    except OSError as error:
        raise HeadneckError(f'cannot create {output}: {error.strerror}') from None
    bag = os.path.join(output, 'bag')
    if os.path.exists(bag):
        raise HeadneckError(f'{bag} exists: choose another --output folder or remove it')
    logs = logs or output
    domain = demo_domain()
    began = time.monotonic()
    procs = _start(domain, logs, bag)
    follower = None
    try:
        follower = _Follower(domain)
        # Up: joint_states flows, load_input listens, the recorder subscribed (after us).
        if not follower.wait(lambda: follower.joints and
                             follower.impact.get_subscription_count() > 0 and
                             follower.node.count_subscribers('joint_states') >= 2,
                             START_TIMEOUT):
            raise HeadneckError('the simulator, load_input or recorder did not come up within '
                                f'{START_TIMEOUT:g} s (ROS domain {domain})')
        msg = WrenchStamped()
        msg.wrench.force.x = IMPACT_FORCE
        # load_input needs a joint_states stamp before it can schedule; retry until it has one.
        for _ in range(10):
            follower.impact.publish(msg)
            if follower.wait(lambda: follower.wrench, 1.0):
                break
        else:
            raise HeadneckError('load_input did not send the impact to the simulator')
        start = follower.wrench[0]
        end = start + int(round(t_end * NS))
        if not follower.wait(lambda: follower.joints[-1][0] >= end and follower.accel and
                             follower.accel[-1][0] >= end, FOLLOW_TIMEOUT + t_end):
            raise HeadneckError(f'joint_states did not reach {t_end:g} s after the impact')
        with follower.lock:
            joints = [row for row in follower.joints if start <= row[0] <= end]
            accel = [row for row in follower.accel if start <= row[0] <= end]
    finally:
        if follower is not None:
            follower.close()
        codes = _stop(procs)
    peak = _peaks(joints, accel)
    print(f'impact: {IMPACT_FORCE:g} N, 10 ms half-sine at the head COM, at stamp '
          f'{start / NS:.3f} s; followed {len(joints)} joint states over {t_end:g} s', file=out)
    print(f'peak head angle (xi + psi): {peak["angle"]:.4f} rad ({math.degrees(peak["angle"]):.2f}'
          f' deg) at {peak["angle_t"]:.4f} s', file=out)
    print(f'peak head angular velocity: {peak["omega"]:.3f} rad/s at {peak["omega_t"]:.4f} s',
          file=out)
    print(f'peak head angular acceleration: {peak["alpha"]:.1f} rad/s^2 at '
          f'{peak["alpha_t"]:.4f} s', file=out)
    path = os.path.join(output, 'joint_states.csv')
    with open(path, 'w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(['stamp_s', 'xi', 'psi', 'chi', 'dxi', 'dpsi', 'dchi'])
        writer.writerows([(row[0] / NS, *row[1:]) for row in joints])
    print(f'wrote {path}', file=out)
    bad = {name: code for name, code in codes.items() if code != 0}
    print(f'processes ended: {", ".join(f"{n} {c}" for n, c in codes.items())}; '
          f'{time.monotonic() - began:.1f} s', file=out)
    print(f'\nrecorded bag {bag}:', file=out)
    analyzed = analyze.run([bag], plot=os.path.join(output, 'analysis.png'), stdout=out)
    return 1 if bad or analyzed else 0


def _peaks(joints, accel):
    """Peak |xi + psi|, |dxi + dpsi| and |head angular acceleration| with their times (s)."""
    t0 = joints[0][0]

    def peak(rows, value):
        best = max(rows, key=lambda row: abs(value(row)))
        return value(best), (best[0] - t0) / NS

    angle, angle_t = peak(joints, lambda r: r[1] + r[2])
    omega, omega_t = peak(joints, lambda r: r[4] + r[5])
    alpha, alpha_t = peak(accel, lambda r: r[1])
    return {'angle': angle, 'angle_t': angle_t, 'omega': omega, 'omega_t': omega_t,
            'alpha': alpha, 'alpha_t': alpha_t}
