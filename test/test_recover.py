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
Segmented bag writing and ``headneck bag recover``, without a ROS graph.

Bags are written by :class:`SegmentedBagWriter` (in this process, or in a child process that
SIGKILLs itself mid-segment) and read back with rosbags' ``Reader`` and ``AnyReader``; recovery
is run on killed, truncated, bit-flipped, emptied and metadata-less bags.
"""

import os
from pathlib import Path
import random
import shutil
import signal
import subprocess
import sys

from headneck_ros import cli
from headneck_ros.bag import load_params, PARAMS_KEY, recover_bag, SegmentedBagWriter, typestore
from headneck_ros.errors import BagError
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
import yaml

JS = 'sensor_msgs/msg/JointState'
HERE = Path(__file__).resolve().parent


def joint_state(k, width=3):
    """Return the CDR bytes of a JointState numbered ``k`` (position[0] = k)."""
    store = typestore()
    types = store.types
    header = types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=0, nanosec=0), frame_id='torso')
    position = np.zeros(width)
    position[0] = k
    msg = types[JS](header=header, name=['a', 'b', 'c'], position=position,
                    velocity=np.zeros(3), effort=np.zeros(3))
    return bytes(store.serialize_cdr(msg, JS))


def sequence(bag):
    """Return position[0] of the joint_states messages, in bag order."""
    with AnyReader([bag], default_typestore=typestore()) as reader:
        conns = [c for c in reader.connections if c.topic == 'joint_states']
        return [int(reader.deserialize(raw, JS).position[0])
                for _, _, raw in reader.messages(connections=conns)]


def write_bag(path, count, storage='mcap', segment_size=50_000, params=None):
    """Write ``count`` joint states (1 ms apart) and a few Float64 into a segmented bag."""
    writer = SegmentedBagWriter(path, storage=storage, segment_size=segment_size)
    tid = writer.add_topic('joint_states', JS)
    if params:
        writer.set_params(params)
    for k in range(count):
        writer.write(tid, 10**18 + k * 10**6, joint_state(k))
        if k == count // 2:
            fid = writer.add_topic('load_input/activation', 'std_msgs/msg/Float64')
        if k > count // 2 and k % 100 == 0:
            writer.write(fid, 10**18 + k * 10**6, bytes(typestore().serialize_cdr(
                typestore().types['std_msgs/msg/Float64'](data=0.5),
                'std_msgs/msg/Float64')))
    writer.close(timeout=60)
    return writer


def metadata(bag):
    return yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_segmented_round_trip(tmp_path, storage):
    bag = tmp_path / 'run'
    params = {'model.head_mass': 4.0, 'solver.method': 'dtm'}
    writer = write_bag(bag, 3000, storage, params=params)
    meta = metadata(bag)
    assert len(meta['relative_file_paths']) == len(writer.segments) > 3
    assert meta['version'] == 9 and meta['storage_identifier'] == storage
    assert sequence(bag) == list(range(3000))
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert reader.message_count == sum(counts.values())
    assert counts['joint_states'] == 3000
    assert counts['load_input/activation'] == 14
    assert yaml.safe_load(meta['custom_data'][PARAMS_KEY]) == params
    assert load_params(bag) == params
    assert not list(bag.glob('*.open'))


def test_segments_open_in_the_independent_mcap_reader(tmp_path):
    bag = tmp_path / 'run'
    write_bag(bag, 2000)
    seq = []
    for name in metadata(bag)['relative_file_paths']:
        with (bag / name).open('rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            seq += [int(msg.position[0]) for _, channel, _, msg in
                    reader.iter_decoded_messages() if channel.topic == 'joint_states']
    assert seq == list(range(2000))


def test_bad_writer_arguments_are_one_line_errors(tmp_path):
    with pytest.raises(BagError, match='storage'):
        SegmentedBagWriter(tmp_path / 'a', storage='rosbag1')
    with pytest.raises(BagError, match='segment_duration'):
        SegmentedBagWriter(tmp_path / 'b', segment_duration=0.0)
    with pytest.raises(BagError, match='segment_size'):
        SegmentedBagWriter(tmp_path / 'c', segment_size=-1)
    (tmp_path / 'd').mkdir()
    with pytest.raises(BagError, match='exists'):
        SegmentedBagWriter(tmp_path / 'd')
    writer = SegmentedBagWriter(tmp_path / 'e')
    with pytest.raises(BagError, match='unknown'):
        writer.add_topic('x', 'nope_msgs/msg/Nope')
    writer.close(timeout=10)


CRASH = """
import os, signal, sys
sys.path.insert(0, {test_dir!r})
from test_recover import joint_state
from headneck_ros.bag import SegmentedBagWriter
writer = SegmentedBagWriter({bag!r}, segment_size=3 * 2**20, segment_duration=1000.0)
tid = writer.add_topic('joint_states', 'sensor_msgs/msg/JointState')
for k in range({count}):
    writer.write(tid, 10**18 + k * 10**6, joint_state(k, width=1000))
writer.flush(timeout=60)
print(len(writer.segments), writer.written, flush=True)
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_recover_after_sigkill_keeps_closed_segments_and_flushed_chunks(tmp_path):
    bag = tmp_path / 'killed'
    # 8 kB messages, 3 MiB segments: 3 closed segments and an open one with 2 full chunks.
    count = 1400
    proc = subprocess.run(
        [sys.executable, '-c', CRASH.format(test_dir=str(HERE), bag=str(bag), count=count)],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    closed, written = map(int, proc.stdout.split())
    assert closed == 3
    with Reader(bag) as reader:  # the closed segments are a valid bag even before recovery
        assert reader.message_count == written
    report = recover_bag(bag)
    statuses = [f.status for f in report.files]
    assert statuses == ['ok', 'ok', 'ok', 'recovered']
    assert 'stopped at byte' in report.files[-1].detail
    seq = sequence(bag)
    assert seq == list(range(len(seq)))
    assert written < len(seq) < count
    assert report.counts == {'joint_states': len(seq)}
    assert (bag / 'damaged' / 'killed_3.open.mcap').exists()
    # A second recovery finds a clean bag and changes nothing.
    again = recover_bag(bag)
    assert [f.status for f in again.files] == ['ok'] * 4
    assert sequence(bag) == seq


def test_recover_without_metadata_and_with_truncated_segment(tmp_path):
    bag = tmp_path / 'run'
    write_bag(bag, 3000, params={'model.head_mass': 4.5})
    (bag / 'metadata.yaml').unlink()
    files = sorted(bag.glob('run_*.mcap'), key=lambda p: int(p.stem.split('_')[1]))
    last = files[-1]
    os.truncate(last, last.stat().st_size // 2)
    report = recover_bag(bag)
    assert report.files[-1].status == 'lost'
    assert [f.status for f in report.files[:-1]] == ['ok'] * (len(files) - 1)
    seq = sequence(bag)
    assert seq == list(range(len(seq))) and len(seq) < 3000
    assert load_params(bag) == {'model.head_mass': 4.5}


def test_recover_corrupted_corpus_never_tracebacks(tmp_path, capsys):
    source = tmp_path / 'source'
    write_bag(source, 1500, segment_size=3 * 2**20)  # one segment with two MCAP chunks
    with Reader(source) as reader:
        total = reader.message_count
    rng = random.Random(4)
    size = next(source.glob('*.mcap')).stat().st_size
    damages = ([('truncate', rng.randrange(0, size)) for _ in range(12)]
               + [('flip', rng.randrange(0, size)) for _ in range(12)]
               + [('empty', 0), ('no-metadata', 0)])
    for i, (kind, offset) in enumerate(damages):
        bag = tmp_path / f'case{i}'
        shutil.copytree(source, bag)
        target = next(bag.glob('*.mcap'))
        if kind == 'truncate':
            os.truncate(target, offset)
        elif kind == 'flip':
            data = bytearray(target.read_bytes())
            data[offset] ^= 0xFF
            target.write_bytes(bytes(data))
        elif kind == 'empty':
            target.write_bytes(b'')
        else:
            (bag / 'metadata.yaml').unlink()
        code = cli.main(['bag', 'recover', str(bag)])
        out, err = capsys.readouterr()
        assert 'Traceback' not in out + err
        assert code == 0, err
        assert out.startswith(f'recovered {bag}')
        # Whatever survived is a readable bag. rosbags writes no CRCs, so a flipped byte inside
        # a message payload goes undetected: those cases are only read raw.
        with Reader(bag) as reader:
            raw = list(reader.messages())
            assert len(raw) == reader.message_count <= total
        if kind != 'flip':
            seq = sequence(bag)
            assert seq == list(range(len(seq)))


@pytest.mark.parametrize('make, message', [
    (lambda p: p / 'missing', 'no such bag folder'),
    (lambda p: (p / 'file.txt').write_text('x') and p / 'file.txt', 'not a bag folder'),
    (lambda p: (p / 'empty').mkdir() or p / 'empty', 'no bag files'),
])
def test_recover_bad_paths_are_one_line_errors(tmp_path, capsys, make, message):
    path = make(tmp_path)
    assert cli.main(['bag', 'recover', str(path)]) == 2
    out, err = capsys.readouterr()
    assert err.count('\n') == 1 and message in err and 'Traceback' not in err


def test_recover_command_line_process(tmp_path):
    result = subprocess.run([sys.executable, '-m', 'headneck_ros.cli', 'bag', 'recover',
                             str(tmp_path / 'missing')], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 2
    assert result.stderr.strip().count('\n') == 0 and 'Traceback' not in result.stderr
