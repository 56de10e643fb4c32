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
Benchmark: how long a late subscriber (like the recorder) waits for joint_states (issue 7).

Per variant, the simulator runs (real time, 1 kHz) in its own process; then, ``--repeats``
times, a fresh subscriber process starts and subscribes to the 1 kHz streams (joint_states,
head_twist, head_accel) with the recorder's QoS: at once (``--mode early``), or, as the
recorder, once the graph shows their publishers (``--mode graph``). Measured per repeat, from
the creation of the subscriptions: (a) ``count``, the joint_states subscription's matched
publisher count is 1 (rmw, polled every 5 ms; the matched event's callback, ``matched``, runs
at the same time), (b) ``first``, its first message arrived; and ``total``, from the node's
creation to the first message (what a recorder started after the simulator loses). The
simulator and the subscribers use the variant's Fast DDS XML profile; the simulator's CPU use
over the run is printed too.

Variants (``--variants``, comma separated, ``+`` combines, e.g. ``hb0.1+period0.25``):

=============  ================================================================================
none           no XML profile (what the nodes did before issue 7)
shipped        config/fastdds.xml, the profile the nodes use by default
udp            UDPv4 only, no shared memory (honoured with ``--range SUBNET`` only: with
               LOCALHOST, rmw_fastrtps sets the transports itself)
shm            shared memory with a 4 MB segment and a 4096-message port queue (default 512 kB,
               512), plus UDPv4 (SUBNET only, as udp)
hb<s>          data writers' heartbeat period <s> s (default 3 s)
period<s>      participant announcement period <s> s (leaseAnnouncement, default 3 s)
announce       participant initial announcements: 10 every 0.05 s (default 5 every 0.1 s)
=============  ================================================================================

Findings (issue 7; 2 cores, Fast DDS 2.14.5, ``--mode graph``, ``total`` median / max in s,
late = over 1 s): none 0.33 / 3.23 (9 of 30 late); shipped 0.32 / 0.75 (0 of 30); period0.5
0.32 / 0.80 and period0.25 0.37 / 0.50 (0 of 20 each); hb0.1 1.08 / 2.39 (11 of 20); announce
0.17 / 1.76 (3 of 20); with ``--range SUBNET``: none 0.31 / 3.20 (7 of 20), udp 0.32 / 3.18
(6 of 20), shm 0.20 / 2.57 (4 of 20). With ``--mode early`` (from the subscription's creation
to its first message): none 0.15 / 3.07, shipped 0.29 / 0.70. Once the subscription exists it
matches and receives within about 0.1 s in every variant: the wait is participant discovery.
A new participant sends its first announcement before its receivers are registered (Fast DDS
RTPSParticipantImpl::enable()), so the running simulator's immediate reply is discarded about
half of the time; the simulator does not answer the later initial announcements (it knows the
new participant already), and the new one learns of it only at its next periodic
announcement, up to leaseAnnouncement (3 s) later. config/fastdds.xml sets that period to
0.25 s.

Usage: ``.venv/bin/python bench/discovery.py [--repeats 20] [--variants none,shipped]
[--mode early|graph] [--range LOCALHOST|SUBNET] [-v]``. One line per variant:
``<variant> count median=<s> max=<s> first median=<s> max=<s> total median=<s> max=<s>
late(>1s)=<n>/<N> sim_cpu=<%>``.
"""

import argparse
import json
import os
from pathlib import Path
import signal
import statistics
import subprocess
import sys
import tempfile
import time

from headneck_ros.nodes import dds

REPO = Path(__file__).resolve().parent.parent
STREAMS = ('joint_states', 'head_twist', 'head_accel')
WARMUP = 3.0
CHILD_TIMEOUT = 20.0

_HEAD = ('<?xml version="1.0" encoding="UTF-8" ?>\n'
         '<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">\n')
_TAIL = '</profiles>\n'
_UDP = ('<transport_descriptor><transport_id>udp</transport_id><type>UDPv4</type>'
        '</transport_descriptor>')
_SHM = ('<transport_descriptor><transport_id>shm</transport_id><type>SHM</type>'
        '<segment_size>4194304</segment_size><port_queue_capacity>4096</port_queue_capacity>'
        '</transport_descriptor>')


def _duration(seconds):
    sec = int(seconds)
    return f'<sec>{sec}</sec><nanosec>{round((seconds - sec) * 1e9)}</nanosec>'


def variant_xml(name):
    """Return the XML profiles file text of variant ``name`` (see the module docstring)."""
    transports, discovery, writer = [], [], ''
    for part in name.split('+'):
        if part == 'udp':
            transports = [_UDP]
        elif part == 'shm':
            transports = [_SHM, _UDP]
        elif part.startswith('hb'):
            writer = ('<data_writer profile_name="bench_writer" is_default_profile="true">'
                      f'<times><heartbeatPeriod>{_duration(float(part[2:]))}</heartbeatPeriod>'
                      '</times></data_writer>\n')
        elif part.startswith('period'):
            discovery.append(
                f'<leaseAnnouncement>{_duration(float(part[6:]))}</leaseAnnouncement>')
        elif part == 'announce':
            discovery.append('<initialAnnouncements><count>10</count>'
                             f'<period>{_duration(0.05)}</period></initialAnnouncements>')
        elif part != 'none':
            raise SystemExit(f'unknown variant {part!r}')
    rtps = ''
    if discovery:
        rtps += f'<builtin><discovery_config>{"".join(discovery)}</discovery_config></builtin>'
    if transports:
        ids = ''.join(f'<transport_id>{t.split("<transport_id>")[1].split("<")[0]}'
                      '</transport_id>' for t in transports)
        rtps += (f'<userTransports>{ids}</userTransports>'
                 '<useBuiltinTransports>false</useBuiltinTransports>')
    text = _HEAD
    if transports:
        text += f'<transport_descriptors>{"".join(transports)}</transport_descriptors>\n'
    if rtps:
        text += ('<participant profile_name="bench_participant" is_default_profile="true">'
                 f'<rtps>{rtps}</rtps></participant>\n')
    return text + writer + _TAIL


def child(topics, mode):
    """
    Child mode: one late subscriber; print its times (s) as one JSON line.

    ``node``: rclpy initialised, the node (and with it the DDS participant) about to be
    created, from process start; ``graph``: the subscriptions created, from then. From their
    creation: ``count``: the joint_states subscription's matched-publisher count (rmw, polled)
    is 1; ``matched``: its matched event's callback ran; ``first``: its first message arrived.
    ``total``: node creation to the first message.
    """
    start = time.monotonic()
    import rclpy
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.experimental import EventsExecutor
    from headneck_ros.nodes import qos
    from headneck_ros.nodes.dds import use_default_profile
    from headneck_ros.nodes.recorder import message_class
    use_default_profile()
    rclpy.init()
    # rmw_fastrtps creates the DDS participant with the first node.
    t_node = time.monotonic()
    node = rclpy.create_node('discovery_probe')
    times = {'node': t_node - start}
    subscriptions = []

    def mark(key):
        def callback(*_):
            times.setdefault(key, time.monotonic() - t_subscribed)
        return callback

    def poll():
        # As the recorder: subscribe from a timer once the graph shows the publishers
        # (mode 'graph'), or at once (mode 'early', a subscriber that does not wait).
        nonlocal t_subscribed
        if subscriptions:
            if 'count' not in times and subscriptions[0].get_publisher_count():
                times['count'] = time.monotonic() - t_subscribed
            return
        types = dict(node.get_topic_names_and_types())
        if mode == 'graph' and not {'/' + t for t in topics} <= set(types):
            return
        t_subscribed = time.monotonic()
        times['graph'] = t_subscribed - t_node
        for topic in topics:
            msgtype = types.get('/' + topic, ['sensor_msgs/msg/JointState'])[0]
            suffix = '' if topic == 'joint_states' else '_' + topic
            events = SubscriptionEventCallbacks(matched=mark('matched' + suffix))
            subscriptions.append(node.create_subscription(
                message_class(msgtype), topic, mark('first' + suffix), qos.RECORD, raw=True,
                event_callbacks=events))

    t_subscribed = None
    node.create_timer(0.005, poll)
    executor = EventsExecutor()
    executor.add_node(node)
    while 'first' not in times and time.monotonic() - t_node < CHILD_TIMEOUT:
        executor.spin_once(timeout_sec=0.005)
    # The matched event (and the next count poll) may come after the first message.
    end = time.monotonic() + 0.3
    while not {'matched', 'count'} <= set(times) and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.005)
    if 'first' in times:
        times['total'] = times['first'] + times['graph']
    print(json.dumps(times), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def variant_env(name, index, discovery_range, tmpdir):
    """Return the environment (own domain, the variant's XML profile) of variant ``name``."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(dds.reserve_domain(150, 230)),
               ROS_AUTOMATIC_DISCOVERY_RANGE=discovery_range, PYTHONUNBUFFERED='1',
               PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get('PYTHONPATH', '')]))
    for key in ('FASTDDS_DEFAULT_PROFILES_FILE', 'FASTRTPS_DEFAULT_PROFILES_FILE',
                'RMW_FASTRTPS_USE_QOS_FROM_XML', 'ROS_STATIC_PEERS'):
        env.pop(key, None)
    # Fast DDS 2.14 reads FASTRTPS_DEFAULT_PROFILES_FILE. 'shipped' leaves it unset: the
    # simulator (runner.spin) and the subscribers (as the demo) call use_default_profile().
    # Every other variant sets it, so that they keep it ('none': a file without profiles).
    if name != 'shipped':
        path = Path(tmpdir) / f'variant{index}.xml'
        path.write_text(variant_xml(name))
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(path)
    return env


def _cpu_seconds(pid):
    with open(f'/proc/{pid}/stat') as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def run_variant(name, env, args):
    """Run the simulator and ``args.repeats`` late subscribers; return the child times."""
    log = tempfile.TemporaryFile('w+')
    sim = subprocess.Popen([sys.executable, '-m', 'headneck_ros.nodes.simulator'], cwd=REPO,
                           env=env, stdout=log, stderr=subprocess.STDOUT)
    results = []
    try:
        time.sleep(WARMUP)
        if sim.poll() is not None:
            log.seek(0)
            raise SystemExit(f'{name}: the simulator exited ({sim.returncode}):\n{log.read()}')
        cpu0, wall0 = _cpu_seconds(sim.pid), time.monotonic()
        for index in range(args.repeats):
            proc = subprocess.run([sys.executable, __file__, '--child', args.topics,
                                   '--mode', args.mode],
                                  cwd=REPO, env=env, capture_output=True, text=True,
                                  timeout=CHILD_TIMEOUT * 3)
            lines = [line for line in proc.stdout.splitlines() if line.startswith('{')]
            times = json.loads(lines[-1]) if lines else {}
            results.append(times)
            if args.verbose:
                print(f'  {name} #{index}: ' + ' '.join(
                    f'{k}={v:.3f}' for k, v in sorted(times.items())), flush=True)
        cpu = 100.0 * (_cpu_seconds(sim.pid) - cpu0) / (time.monotonic() - wall0)
        if sim.poll() is not None:
            raise SystemExit(f'{name}: the simulator exited ({sim.returncode}) during the run')
    finally:
        sim.send_signal(signal.SIGINT)
        try:
            sim.wait(10)
        except subprocess.TimeoutExpired:
            sim.kill()
            sim.wait(5)
        log.close()
    return results, cpu


def summary(name, results, cpu):
    """Return the one-line summary of a variant (a missing time counts as CHILD_TIMEOUT)."""
    def stats(key):
        values = [r.get(key, CHILD_TIMEOUT) for r in results]
        return f'{key} median={statistics.median(values):.3f} max={max(values):.3f}'

    late = sum(r.get('total', CHILD_TIMEOUT) > 1.0 for r in results)
    return (f'{name:10s} {stats("count")} {stats("first")} {stats("total")} '
            f'late(>1s)={late}/{len(results)} sim_cpu={cpu:.0f}%')


def main():
    """Run the variants, or one late subscriber with ``--child``."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=20)
    parser.add_argument('--variants', default='none,shipped',
                        help='comma separated; combine with +, e.g. hb+announce')
    parser.add_argument('--range', default='LOCALHOST', choices=('LOCALHOST', 'SUBNET'),
                        help='ROS_AUTOMATIC_DISCOVERY_RANGE of every process')
    parser.add_argument('--topics', default=','.join(STREAMS),
                        help='topics the late subscriber subscribes (joint_states first)')
    parser.add_argument('--mode', default='early', choices=('early', 'graph'),
                        help='subscribe at once (early) or once the graph shows the publishers')
    parser.add_argument('-v', '--verbose', action='store_true', help='print every repeat')
    parser.add_argument('--child', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:
        child(args.child.split(','), args.mode)
        return 0
    print(f'{args.repeats} late subscribers per variant, mode {args.mode}, '
          f'ROS_AUTOMATIC_DISCOVERY_RANGE={args.range}; times in s', flush=True)
    with tempfile.TemporaryDirectory() as tmpdir:
        for index, name in enumerate(args.variants.split(',')):
            env = variant_env(name, index, args.range, tmpdir)
            print(summary(name, *run_variant(name, env, args)), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
