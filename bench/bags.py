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
Benchmark: write a bag of 10^6 JointState messages with rosbags, decode it with headneck_ros.bag.

Writing: one JointState is serialised once with the Jazzy typestore; for each message the
stamp (sec, nanosec at bytes 4..12) and the three positions are patched into a copy of those
CDR bytes with ``struct.pack_into`` (the layout is fixed: same names, same frame_id), and the
bytes go to ``rosbags.rosbag2.Writer.write`` (MCAP, version 9). The rate includes patching and
the writer's work. Decoding: :func:`headneck_ros.bag.read_bag` on the bag folder (file read,
MCAP record walk, numpy decode, sort check), verified against the values written; the
median of ``--repeat`` runs is reported. A per-message rosbags baseline is printed too.

Last line: ``write=<msg/s> decode=<msg/s>``.
"""

import argparse
from pathlib import Path
import shutil
import struct
import sys
import tempfile
import time

from headneck_ros.bag import JOINT_STATE, joint_state, read_bag, serialize, typestore
from headneck_ros.bag.cdr import joint_state_layout
import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer


def write(path, count, storage):
    store = typestore()
    template = bytearray(serialize(joint_state(
        0.0, [0.0] * 3, [0.5] * 3, [-1.0] * 3)))
    position_offset = joint_state_layout(bytes(template))[0][0][0]
    plugin = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}[storage]
    stamp = struct.Struct('<iI')
    triple = struct.Struct('<ddd')
    start = time.perf_counter()
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        conn = writer.add_connection('/joint_states', JOINT_STATE, typestore=store)
        for i in range(count):
            ns = i * 1_000_000  # 1 kHz
            stamp.pack_into(template, 4, ns // 1_000_000_000, ns % 1_000_000_000)
            x = i * 1e-6
            triple.pack_into(template, position_offset, x, -x, 2.0 * x)
            writer.write(conn, ns, bytes(template))
    return time.perf_counter() - start


def baseline(path, count):
    """Print the rate of rosbags' Reader plus per-message deserialize_cdr, for comparison."""
    from rosbags.rosbag2 import Reader
    store = typestore()
    start = time.perf_counter()
    n = 0
    with Reader(path) as reader:
        for conn, _, data in reader.messages():
            msg = store.deserialize_cdr(data, conn.msgtype)
            _ = (msg.header.stamp, msg.position, msg.velocity, msg.effort)
            n += 1
            if n == count:
                break
    elapsed = time.perf_counter() - start
    print(f'baseline: rosbags Reader + deserialize_cdr per message: {n / elapsed:,.0f} msg/s '
          f'(first {n} messages)')


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--count', type=int, default=10**6)
    parser.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    parser.add_argument('--repeat', type=int, default=3, help='decode runs (median reported)')
    parser.add_argument('--baseline', type=int, default=100_000,
                        help='messages for the per-message rosbags deserialisation baseline')
    args = parser.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix='headneck_bench_'))
    try:
        path = tmp / 'bench'
        seconds = write(path, args.count, args.storage)
        size = sum(f.stat().st_size for f in path.iterdir())
        write_rate = args.count / seconds
        print(f'wrote {args.count} JointState ({args.storage}, {size / 2**20:.1f} MiB) in '
              f'{seconds:.2f} s: {write_rate:,.0f} msg/s')
        times = []
        for k in range(args.repeat):
            start = time.perf_counter()
            bag = read_bag(path)
            times.append(time.perf_counter() - start)
            print(f'decode run {k + 1}: {times[-1]:.3f} s ({args.count / times[-1]:,.0f} msg/s)')
        baseline(path, args.baseline)
        js = bag.joint_states
        x = np.arange(args.count) * 1e-6
        assert len(js) == args.count and not bag.warnings
        assert np.array_equal(js.position[:, 0], x) and np.array_equal(js.position[:, 1], -x)
        assert np.allclose(js.t, np.arange(args.count) * 1e-3, rtol=0, atol=1e-9)
        decode_rate = args.count / float(np.median(times))
        print('decoded values verified against the written ones')
        print(f'write={write_rate:.0f} decode={decode_rate:.0f}')
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
