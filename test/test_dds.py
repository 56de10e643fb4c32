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
The shipped Fast DDS profile (issue 7): the helper that selects it, and a late reader over DDS.

Without config/fastdds.xml a participant started next to the running simulator missed its
first discovery reply about half of the time and waited for the next periodic announcement
(up to 3 s) before it saw joint_states; bench/discovery.py measures it.
"""

from pathlib import Path
import shutil
import statistics
import time
import xml.etree.ElementTree as ElementTree

from headneck_ros.nodes import dds, qos
import pytest
from ros_helpers import Follower, NodeProcess
from sensor_msgs.msg import JointState

REPO = Path(__file__).resolve().parents[1]
REPEATS = 5
# Generous: before the fix a late reader waited up to about 3 s; now about 0.3 s (median).
BOUND = 2.0


@pytest.mark.parametrize('name', dds.PROFILE_VARIABLES)
@pytest.mark.parametrize('value', ['/home/user/my_profile.xml', ''])
def test_a_user_set_profile_variable_is_kept(name, value):
    env = {name: value}
    assert dds.use_default_profile(env) is None
    assert env == {name: value}


def test_the_shipped_profile_is_set_when_none_was():
    env = {'OTHER': '1'}
    path = dds.use_default_profile(env)
    assert path == str(REPO / 'config' / 'fastdds.xml')
    # Fast DDS 2.14 (Jazzy) reads FASTRTPS_DEFAULT_PROFILES_FILE only.
    assert env == {'OTHER': '1', 'FASTRTPS_DEFAULT_PROFILES_FILE': path}


def test_the_profile_shortens_the_participant_announcement_period():
    root = ElementTree.parse(dds.profile_path()).getroot()
    ns = {'p': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
    participant = root.find('p:participant', ns)
    assert participant.get('is_default_profile') == 'true'
    period = participant.find('p:rtps/p:builtin/p:discovery_config/p:leaseAnnouncement', ns)
    seconds = int(period.find('p:sec', ns).text) + int(period.find('p:nanosec', ns).text) * 1e-9
    assert 0 < seconds < 1.0
    # Participant discovery and the writers' heartbeat only: no topic QoS that ROS sets, so
    # RMW_FASTRTPS_USE_QOS_FROM_XML is not needed.
    assert [child.tag.split('}')[1] for child in root] == ['participant', 'data_writer']
    writer = root.find('p:data_writer', ns)
    assert writer.get('is_default_profile') == 'true'
    assert [child.tag.split('}')[1] for child in writer] == ['times']
    beat = writer.find('p:times/p:heartbeatPeriod', ns)
    seconds = int(beat.find('p:sec', ns).text) + int(beat.find('p:nanosec', ns).text) * 1e-9
    # Well inside the 1 s keep-last history of the 1 kHz streams (qos.STREAM).
    assert 0 < seconds <= 0.1


def test_the_profile_is_found_in_an_install_prefix(tmp_path):
    """The layout of a colcon (or pip) install: the module under lib/, the file under share/."""
    module = tmp_path / 'lib' / 'python3' / 'site-packages' / 'headneck_ros' / 'nodes' / 'dds.py'
    module.parent.mkdir(parents=True)
    shutil.copy(dds.__file__, module)
    share = tmp_path / 'share' / 'headneck_ros' / 'config'
    share.mkdir(parents=True)
    shutil.copy(REPO / 'config' / 'fastdds.xml', share)
    namespace = {'__file__': str(module), '__name__': 'installed_dds'}
    exec(compile(module.read_text(), str(module), 'exec'), namespace)
    assert namespace['profile_path']() == str(share / 'fastdds.xml')
    assert 'config/*.xml' in (REPO / 'setup.py').read_text()


@pytest.mark.ros
def test_a_late_reader_receives_joint_states_soon(tmp_path, monkeypatch, domain):
    for name in dds.PROFILE_VARIABLES:
        monkeypatch.delenv(name, raising=False)  # the simulator picks the shipped profile
    sim = NodeProcess('headneck_ros.nodes.simulator', [], domain, tmp_path / 'simulator.log')
    waits = []
    try:
        deadline = time.monotonic() + 20.0
        while 'simulating at' not in sim.log() and time.monotonic() < deadline:
            assert sim.proc.poll() is None, sim.log()
            time.sleep(0.1)
        assert 'simulating at' in sim.log(), sim.log()
        time.sleep(1.0)  # the reader joins late, as the recorder of the demo
        for _ in range(REPEATS):
            start = time.monotonic()
            reader = Follower(domain, 'late_reader')  # a new DDS participant each time
            try:
                reader.subscribe(JointState, 'joint_states', qos.RECORD)
                received = reader.wait_for(lambda: reader.peek('joint_states'), BOUND)
                waits.append(time.monotonic() - start if received else None)
            finally:
                reader.close()
    finally:
        sim.stop()
    print(f'late reader, participant creation to first joint_states (s): {waits}')
    assert None not in waits, f'no joint_states within {BOUND} s in some repeats: {waits}'
    print(f'median {statistics.median(waits):.3f} s, max {max(waits):.3f} s')


def test_reserved_domains_are_not_shared_between_processes():
    """A domain reserved by one process is skipped by another until the first one exits."""
    import subprocess
    import sys
    code = ('import sys; from headneck_ros.nodes import dds; print(dds.reserve_domain(240, 243));'
            'sys.stdout.flush(); sys.stdin.readline()')
    holders = [subprocess.Popen([sys.executable, '-c', code], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, text=True) for _ in range(3)]
    try:
        held = [int(proc.stdout.readline()) for proc in holders]
        assert sorted(held) == [240, 241, 242]
        with pytest.raises(RuntimeError, match=r'every ROS domain in \[240, 243\) is held'):
            dds.reserve_domain(240, 243)
        holders[0].stdin.close()
        holders[0].wait(30)
        # The exited process's domain is free again.
        assert dds.reserve_domain(240, 243) == held[0]
    finally:
        for proc in holders:
            proc.kill()
            proc.wait(30)
