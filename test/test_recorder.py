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
The recorder node over real DDS: no loss at 1 kHz, clean close on signals, SIGKILL recovery.

Each test runs the recorder and the numbered-JointState publisher (test/pub_joint_states.py)
as separate processes on a ROS domain of its own, discovery limited to localhost. The publisher
starts after the recorder is up and publishes only once its subscription is matched, so every
published message is due in the bag.
"""

import itertools
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from headneck_ros.bag import load_params, PARAMS_KEY
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores
import yaml

pytestmark = pytest.mark.ros

HERE = Path(__file__).resolve().parent
PUBLISHER = HERE / 'pub_joint_states.py'
COUNT = 3000
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def ros_env(domain):
    """Return an environment with the test's private ROS domain (conftest.domain)."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONPATH'] = os.pathsep.join([str(HERE.parent), env.get('PYTHONPATH', '')])
    env['PYTHONUNBUFFERED'] = '1'
    return env


def wait_for(predicate, timeout, what):
    """Poll ``predicate`` until true; fail the test after ``timeout`` s (a hang guard)."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f'timed out waiting for {what}')
        time.sleep(0.05)


class Processes:
    """Started processes, killed at teardown whatever the test outcome."""

    def __init__(self):
        self.procs = []

    def start(self, args, env, **kwargs):
        proc = subprocess.Popen(args, env=env, text=True, **kwargs)
        self.procs.append(proc)
        return proc

    def stop_all(self):
        for proc in self.procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=10)


@pytest.fixture
def procs():
    started = Processes()
    yield started
    started.stop_all()


def start_recorder(procs, env, bag, *params):
    args = [sys.executable, '-m', 'headneck_ros.nodes.recorder', '--ros-args',
            '-p', f'output:={bag}']
    for param in params:
        args += ['-p', param]
    proc = procs.start(args, env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    # The recorder writes an empty metadata.yaml as soon as it has created the bag.
    wait_for(lambda: (bag / 'metadata.yaml').exists() or proc.poll() is not None, 30,
             'the recorder to create the bag')
    assert proc.poll() is None, proc.stdout.read()
    return proc


def metadata(bag):
    """Return the rosbag2_bagfile_information of a bag folder."""
    return yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def recorded_sequence(bag):
    """Return the position[0] sequence numbers of the joint states in a bag, in bag order."""
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        conns = [c for c in reader.connections if c.topic == '/joint_states']
        return [int(reader.deserialize(raw, c.msgtype).position[0])
                for c, _, raw in reader.messages(connections=conns)]


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_signal_closes_bag_without_loss(tmp_path, procs, sig, domain):
    env = ros_env(domain)
    bag = tmp_path / 'run'
    recorder = start_recorder(procs, env, bag)  # default topic list
    pub = procs.start([sys.executable, str(PUBLISHER), str(COUNT), '1000'], env,
                      stdout=subprocess.PIPE)
    out, _ = pub.communicate(timeout=60)
    assert pub.returncode == 0 and f'done {COUNT}' in out, out
    recorder.send_signal(sig)
    # The requirement: the bag is closed within 5 s of the signal.
    log, _ = recorder.communicate(timeout=5)
    assert recorder.returncode == 0, log
    assert 'Traceback' not in log
    assert recorded_sequence(bag) == list(range(COUNT))
    with Reader(bag) as reader:
        assert reader.message_count == COUNT
    assert len(metadata(bag)['files']) >= 2  # 3 s at 1 s segments: a multi-file bag
    assert not list(bag.glob('*.open'))


def test_sqlite3_storage_and_run_parameters(tmp_path, procs, domain):
    env = ros_env(domain)
    bag = tmp_path / 'run'
    recorder = start_recorder(procs, env, bag, 'storage:=sqlite3', 'topics:=[joint_states]',
                              'segment_duration:=0.5')
    pub = procs.start([sys.executable, str(PUBLISHER), '--as-simulator', str(COUNT), '1000'],
                      env, stdout=subprocess.PIPE)
    wait_for(lambda: (bag / 'params.yaml').exists() or pub.poll() is not None, 30,
             'the run parameters')
    out, _ = pub.communicate(timeout=60)
    assert pub.returncode == 0, out
    recorder.send_signal(signal.SIGINT)
    log, _ = recorder.communicate(timeout=5)
    assert recorder.returncode == 0, log
    assert sorted(p.suffix for p in bag.glob('run_*')) == ['.db3'] * len(list(bag.glob('run_*')))
    assert recorded_sequence(bag) == list(range(COUNT))
    stored = yaml.safe_load(metadata(bag)['custom_data'][PARAMS_KEY])
    expected = {'model.head_mass': 4.0, 'model.stiffness': [30.0, 20.0, 1.0e4],
                'solver.method': 'dtm'}
    assert {k: stored[k] for k in expected} == expected
    assert {k: load_params(bag)[k] for k in expected} == expected
    sidecar = yaml.safe_load((bag / 'params.yaml').read_text())
    assert sidecar['simulator']['ros__parameters']['model']['head_mass'] == 4.0


def test_sigkill_loses_at_most_the_open_segment(tmp_path, procs, domain):
    env = ros_env(domain)
    bag = tmp_path / 'run'
    recorder = start_recorder(procs, env, bag, 'topics:=[joint_states]',
                              'segment_duration:=0.5')
    pub = procs.start([sys.executable, str(PUBLISHER), '4000', '1000'], env,
                      stdout=subprocess.PIPE)
    for line in pub.stdout:
        if line.startswith('sent 2500'):
            break
    recorder.send_signal(signal.SIGKILL)
    recorder.wait(timeout=10)
    out, _ = pub.communicate(timeout=60)
    closed = sorted(bag.glob('run_*.mcap'))
    assert closed and list(bag.glob('run_*.open'))
    result = subprocess.run([sys.executable, '-m', 'headneck_ros.cli', 'bag', 'recover',
                             str(bag)], env=env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert 'Traceback' not in result.stderr
    report = result.stdout
    print(report)
    assert f'recovered {bag}' in report
    seq = recorded_sequence(bag)
    # Nothing lost in the middle: the bag holds messages 0..k-1 ...
    assert seq == list(range(len(seq)))
    with Reader(bag) as reader:
        assert reader.message_count == len(seq)
    per_file = [f['message_count'] for f in metadata(bag)['files']]
    # ... the closed segments are all there, and the missing tail of what was sent before the
    # kill (2500) is no more than one segment (plus as much again for messages in flight).
    assert len(per_file) >= len(closed) >= 2
    assert 2500 - len(seq) <= 2 * max(per_file)


def test_status_reports_what_is_received(tmp_path, procs, domain):
    from headneck_ros.nodes.observer import Observer
    env = ros_env(domain)
    bag = tmp_path / 'run'
    recorder = start_recorder(procs, env, bag, 'topics:=[joint_states]')
    pub = procs.start([sys.executable, str(PUBLISHER), '500', '1000'], env,
                      stdout=subprocess.PIPE)
    out, _ = pub.communicate(timeout=60)
    assert pub.returncode == 0, out
    # A late observer still gets the newest status (transient local); it is republished every
    # second, so it catches up with every message received.
    obs = Observer(int(env['ROS_DOMAIN_ID']))
    try:
        status = 'recorder/status'
        assert obs.wait(lambda: obs.count(status, '/joint_states received') == 500, 10), \
            obs.status
        assert obs.count(status, '/joint_states matched') == 0  # the publisher has gone
        assert obs.value(status, 'path') == str(bag)
    finally:
        obs.close()
    recorder.send_signal(signal.SIGINT)
    log, _ = recorder.communicate(timeout=5)
    assert recorder.returncode == 0, log
    assert len(recorded_sequence(bag)) == 500


def test_default_topics_record_the_simulator_neck_load(tmp_path, procs, domain):
    """With the default topic list the bag holds neck_load (WrenchStamped) beside joint_states."""
    from headneck_ros.bag import read_bag, WRENCH_STAMPED
    from headneck_ros.nodes.observer import Observer
    from headneck_ros.nodes.recorder import DEFAULT_TOPICS
    assert 'neck_load' in DEFAULT_TOPICS
    env = ros_env(domain)
    bag = tmp_path / 'run'
    recorder = start_recorder(procs, env, bag)  # default topic list
    sim = procs.start([sys.executable, '-m', 'headneck_ros.nodes.simulator'], env,
                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    obs = Observer(int(env['ROS_DOMAIN_ID']))
    try:
        assert obs.wait(lambda: obs.count('recorder/status', '/neck_load received') > 300, 60), \
            obs.status
    finally:
        obs.close()
    recorder.send_signal(signal.SIGINT)
    log, _ = recorder.communicate(timeout=5)
    assert recorder.returncode == 0, log
    sim.send_signal(signal.SIGINT)
    sim.communicate(timeout=10)
    read = read_bag(bag)
    assert read.topics['/neck_load'] == WRENCH_STAMPED and read.counts['/neck_load'] > 300
    stamps = np.rint(read.neck_load.t * 1e9).astype(np.int64)
    assert np.all(np.diff(stamps) == 1_000_000)   # every output instant, as joint_states
    js = set(np.rint(read.joint_states.t * 1e9).astype(np.int64).tolist())
    assert set(stamps.tolist()) & js
    # At rest upright: the head's weight in compression (DESIGN.md section 6).
    assert np.allclose(read.neck_load.linear[:, 2], -4.0 * 9.81, rtol=1e-3)
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        conns = [c for c in reader.connections if c.topic == '/neck_load']
        frames = {reader.deserialize(raw, c.msgtype).header.frame_id
                  for c, _, raw in itertools.islice(reader.messages(connections=conns), 10)}
    assert frames == {'head'}
