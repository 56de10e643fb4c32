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
A sweep on a real Dask cluster: ``dask scheduler`` and ``dask worker`` as separate processes.

Both listen on free loopback ports only, every wait is bounded, and both processes are ended
(SIGTERM, then SIGKILL) whatever the test's result.
"""

import os
import signal
import socket
import subprocess
import sys
import time

from headneck_ros import sweep_engine, sweep_spec
from headneck_ros.errors import HeadneckError
import pandas as pd
import pytest

DASK = os.path.join(os.path.dirname(sys.executable), 'dask')
DIST = {'parameters': {'model.head_mass': {'uniform': [3.5, 5.0]},
                       'impact.force_x': {'uniform': [200.0, 1500.0]}}}


def _free_port():
    with socket.socket() as sock:
        sock.bind(('127.0.0.1', 0))
        return sock.getsockname()[1]


def _stop(proc):
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)


@pytest.fixture
def cluster(tmp_path):
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    common = {'cwd': tmp_path, 'stdout': subprocess.DEVNULL, 'stderr': subprocess.STDOUT,
              'start_new_session': True}
    procs = [subprocess.Popen([DASK, 'scheduler', '--host', '127.0.0.1', '--port', str(port),
                               '--no-dashboard', '--no-show'], **common)]
    try:
        from dask.distributed import Client
        deadline = time.monotonic() + 60
        while True:
            try:
                with socket.create_connection(('127.0.0.1', port), timeout=1):
                    break
            except OSError:
                if time.monotonic() > deadline or procs[0].poll() is not None:
                    pytest.fail('the dask scheduler did not start')
                time.sleep(0.2)
        procs.append(subprocess.Popen([DASK, 'worker', address, '--nthreads', '1',
                                       '--nworkers', '1', '--no-dashboard',
                                       '--memory-limit', '0', '--host', '127.0.0.1',
                                       '--local-directory', str(tmp_path)], **common))
        with Client(address, timeout=30) as client:
            client.wait_for_workers(1, timeout=90)
        yield address
    finally:
        for proc in reversed(procs):
            _stop(proc)


@pytest.mark.skipif(not os.path.exists(DASK), reason='the dask command is not installed')
def test_sweep_on_a_scheduler_and_worker_processes_equals_local_threads(cluster):
    spec = sweep_spec.parse(DIST)
    local = sweep_engine.run(spec, 96, seed=4, chunk=16)
    remote = sweep_engine.run(spec, 96, seed=4, chunk=16, scheduler=cluster)
    pd.testing.assert_frame_equal(local, remote)
    assert (remote['outcome'] == 'success').all()


def test_unreachable_scheduler_is_a_one_line_error():
    address = f'tcp://127.0.0.1:{_free_port()}'
    with pytest.raises(HeadneckError, match='cannot connect'):
        sweep_engine._run_dask(None, 0.3, address, 16, None, 1, timeout=2)
