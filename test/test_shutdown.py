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
Shutdown under load (issue 7): SIGINT or SIGTERM right after a burst of 10 000 inputs.

The simulator, load_input and the recorder run as processes on a private domain. Right after a
burst of 10 000 inputs -- invalid samples for the simulator, commands for load_input, among them
two valid impacts of 10 s (a million samples each, which load_input is still sending) -- each
node gets the signal. Each must exit within 2 s of it (the issue's bound: measured from the
signal to the exit, per process), with exit code 0 and no traceback or callback exception in
its output; the recorder's bag holds every message it received: its closing line's count is the
bag's, and per topic no less than it had reported before the signal.
"""

import re
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from headneck_ros.nodes import qos
import pytest
from ros_helpers import Follower, NodeProcess
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

pytestmark = pytest.mark.ros

BURST = 10_000
EXIT_BOUND = 2.0        # s from the signal to the exit: the requirement
WAIT = 60.0             # s: hang guards only
RECORDED = ['/joint_states', '/head_twist', '/head_accel', '/diagnostics', '/simulator/wrench',
            '/simulator/effort', '/load_input/impact', '/load_input/forcing',
            '/load_input/activation', '/load_input/head_load']
CLOSING = re.compile(r'recorder: closed (\S+): (\d+) messages in (\d+) files')


def _values(msg):
    return {kv.key: kv.value for kv in msg.status[0].values}


def _burst(pubs):
    """Publish BURST inputs back to back over all six input topics."""
    impact = WrenchStamped()
    impact.header.frame_id = 'duration=10'   # valid: 1e6 samples that load_input sends
    impact.wrench.force.x = 10.0
    pubs['load_input/impact'].publish(impact)
    bad_wrench = WrenchStamped()
    bad_wrench.header.frame_id = 'head@'
    bad_wrench.wrench.force.x = 1.0
    bad_effort = JointState(name=['elbow'], effort=[1.0])
    bad_impact = WrenchStamped()
    bad_impact.wrench.force.x = -1e12
    commands = [('load_input/impact', bad_impact),
                ('load_input/forcing', Float64MultiArray(data=[0.0, 1.0])),
                ('load_input/activation', Float64(data=2.0)),
                ('load_input/head_load', Float64MultiArray(data=[1.0]))]
    for i in range(BURST - 2):
        if i % 3 == 0:
            pubs['simulator/wrench'].publish(bad_wrench)
        elif i % 3 == 1:
            pubs['simulator/effort'].publish(bad_effort)
        else:
            topic, msg = commands[i % 4]
            pubs[topic].publish(msg)
    pubs['load_input/impact'].publish(impact)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_nodes_exit_promptly_after_a_burst(tmp_path, sig, domain):
    bag = tmp_path / 'bag'
    procs = {
        'simulator': NodeProcess('headneck_ros.nodes.simulator', [], domain,
                                 tmp_path / 'simulator.log'),
        'load_input': NodeProcess('headneck_ros.nodes.load_input', [], domain,
                                  tmp_path / 'load_input.log'),
        'recorder': NodeProcess('headneck_ros.nodes.recorder',
                                ['--ros-args', '-p', f'output:={bag}'], domain,
                                tmp_path / 'recorder.log'),
    }
    follower = Follower(domain, 'burster')
    try:
        for topic in ('recorder/status', 'load_input/status'):
            follower.subscribe(DiagnosticArray, topic, qos.STATUS)
        types = {'simulator/wrench': WrenchStamped, 'simulator/effort': JointState,
                 'load_input/impact': WrenchStamped, 'load_input/forcing': Float64MultiArray,
                 'load_input/activation': Float64, 'load_input/head_load': Float64MultiArray}
        pubs = {topic: follower.node.create_publisher(
            msg_type, topic, qos.INPUT_SAMPLES if topic.startswith('sim') else qos.COMMAND)
            for topic, msg_type in types.items()}

        def status(topic):
            msgs = follower.peek(topic)
            return _values(msgs[-1]) if msgs else {}

        def recording():
            values = status('recorder/status')
            return all(int(values.get(f'{t} matched', 0)) > 0 for t in RECORDED) and \
                int(values.get('/joint_states received', 0)) > 0

        logs = '\n'.join(p.log() for p in procs.values())
        assert follower.wait_for(lambda: status('load_input/status').get('following')
                                 == 'true', WAIT), logs
        assert follower.wait_for(recording, WAIT), (status('recorder/status'), logs)
        for pub in pubs.values():
            assert follower.wait_for(lambda pub=pub: pub.get_subscription_count() > 0, WAIT)
        _burst(pubs)
        assert follower.wait_for(
            lambda: status('load_input/status').get('impacts') not in (None, '0'), WAIT)
        reported = status('recorder/status')

        # The signal, then each process's exit time from it.
        start = time.monotonic()
        for proc in procs.values():
            proc.proc.send_signal(sig)
        exited = {}
        while len(exited) < len(procs) and time.monotonic() - start < WAIT:
            for name, proc in procs.items():
                if name not in exited and proc.proc.poll() is not None:
                    exited[name] = time.monotonic() - start
            time.sleep(0.005)
        print({name: f'{s:.2f} s' for name, s in exited.items()})
        for name, proc in procs.items():
            code, log = proc.stop(), proc.log()
            assert name in exited and code == 0, (name, code, log[-3000:])
            assert exited[name] <= EXIT_BOUND, (name, exited[name], log[-3000:])
            for needle in ('Traceback', 'Exception in', 'Error occurred', 'Failed to publish'):
                assert needle not in log, (name, needle, log[-3000:])
    finally:
        follower.close()
        for proc in procs.values():
            proc.stop()

    # The recorder lost nothing it had received.
    closing = CLOSING.findall(procs['recorder'].log())
    assert len(closing) == 1 and closing[0][0] == str(bag), procs['recorder'].log()[-2000:]
    count = int(closing[0][1])
    with Reader(bag) as reader:
        assert reader.message_count == count
        per_topic = {c.topic: c.msgcount for c in reader.connections}
    assert count >= int(reported['received'])
    for topic in RECORDED:
        assert per_topic.get(topic, 0) >= int(reported.get(f'{topic} received', 0)), topic
    assert not list(bag.glob('*.open'))
