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
Writing bags: one-shot :func:`write_bag`, and :class:`SegmentedBagWriter` for recordings.

rosbags writes nothing durable until a bag is closed (sqlite3) or a 1 MiB chunk is full (MCAP),
so one long bag file would be lost whole by a SIGKILL. :class:`SegmentedBagWriter` therefore
splits a recording into segments, each its own storage file, closed after ``segment_duration``
seconds or ``segment_size`` bytes of message data, whichever comes first.

Layout of a bag folder ``NAME/`` while recording::

    NAME/metadata.yaml          rosbag2 metadata, format version 9, lists the closed files
    NAME/NAME_0.mcap            closed segments (or NAME_<i>.db3 with sqlite3 storage)
    NAME/NAME_1.mcap
    NAME/NAME_2.open/           the open segment: a rosbags sub-bag being written
    NAME/params.yaml            the run parameters (ROS layout), once known

A segment is a :class:`~headneck_ros.bag.segments.SegmentFile` on the sub-bag ``NAME_<i>.open``;
when it closes, its storage file becomes ``NAME_<i>.<ext>`` and ``metadata.yaml`` is rewritten
to list it. So the folder is a valid multi-file bag at every moment, missing only the open
segment (:func:`headneck_ros.bag.recover.recover_bag` rebuilds it after a kill). The file work
runs in a writer thread fed by a queue: :meth:`SegmentedBagWriter.write` only enqueues, so a
1 kHz subscription callback never waits for the disk.
"""

from pathlib import Path
import queue
import threading
import time

from headneck_ros.bag.common import (one_line, PARAMS_KEY, params_yaml, RawMessage, STORAGES,
                                     SUFFIXES, typestore, write_params_file)
from headneck_ros.bag.messages import message_definition, stamp_ns
from headneck_ros.bag.segments import SegmentFile, TopicInfo, write_metadata
from headneck_ros.errors import BagError
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.errors import WriterError

DEFAULT_SEGMENT_DURATION = 1.0
DEFAULT_SEGMENT_SIZE = 64 * 2**20
OPEN_SUFFIX = '.open'


def write_bag(path, messages, storage='mcap', params=None):
    """
    Write messages to a new rosbag2 bag (rosbags ``Writer(path, version=9)``, Jazzy types).

    Parameters
    ----------
    path : str or pathlib.Path
        Bag folder to create; it must not exist.
    messages : iterable
        Items ``(topic, msg)`` or ``(topic, msg, log_time_ns)`` with ``msg`` a typestore
        message (log time defaults to its header.stamp), or :class:`RawMessage`.
    storage : str
        ``'mcap'`` or ``'sqlite3'``.
    params : dict, optional
        Flat run parameters, stored as ``custom_data[PARAMS_KEY]``.

    Returns
    -------
    pathlib.Path
        The bag folder.

    Raises
    ------
    BagError
        Unknown storage, existing path, or a message without a log time.

    """
    path = Path(path)
    if storage not in STORAGES:
        raise BagError(f'{path}: unknown storage {storage!r}: expected mcap or sqlite3')
    store = typestore()
    try:
        writer = Writer(path, version=9, storage_plugin=STORAGES[storage])
    except WriterError as error:
        raise BagError(f'{path}: {one_line(error)}') from None
    if params is not None:
        writer.set_custom_data(PARAMS_KEY, params_yaml(params))
    connections = {}
    with writer:
        for item in messages:
            if isinstance(item, RawMessage):
                topic, msgtype, log_time, data = item.topic, item.msgtype, item.log_time, item.data
            else:
                topic, msg = item[0], item[1]
                msgtype = msg.__msgtype__
                log_time = item[2] if len(item) > 2 else stamp_ns(msg)
                data = store.serialize_cdr(msg, msgtype)
            if log_time is None:
                raise BagError(f'{path}: message on {topic} has no header and no log time')
            key = (topic, msgtype)
            if key not in connections:
                connections[key] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connections[key], int(log_time), data)
    return path


_ADD_TOPIC, _SET_CUSTOM, _FLUSH, _STOP = range(4)


class SegmentedBagWriter:
    """
    A rosbag2 bag written in segments by a background thread.

    :meth:`write` is safe to call from any thread and only enqueues; the writer thread opens a
    segment at its first message, closes it after ``segment_duration`` seconds (monotonic clock,
    from its opening) or ``segment_size`` bytes of message data, and rewrites ``metadata.yaml``
    after each closed segment. :meth:`close` drains the queue, closes the open segment and
    writes the final metadata.

    Parameters
    ----------
    path : str or Path
        Bag folder to create; it must not exist.
    storage : str
        ``'mcap'`` (default) or ``'sqlite3'``.
    segment_duration : float
        Maximum duration of a segment, s (> 0).
    segment_size : int
        Maximum message bytes of a segment (> 0).

    Raises
    ------
    BagError
        Bad storage or segment limits, or the folder exists or cannot be created.

    """

    def __init__(self, path, storage='mcap', segment_duration=DEFAULT_SEGMENT_DURATION,
                 segment_size=DEFAULT_SEGMENT_SIZE):
        if storage not in STORAGES:
            raise BagError(f'storage {storage!r} is not supported: expected one of '
                           f'{", ".join(STORAGES)}')
        if not segment_duration > 0 or segment_duration == float('inf'):
            raise BagError(f'segment_duration {segment_duration!r} must be a finite number > 0')
        if not isinstance(segment_size, int) or segment_size <= 0:
            raise BagError(f'segment_size {segment_size!r} must be an integer > 0 (bytes)')
        self.path = Path(path)
        self.storage = storage
        self.segment_duration = float(segment_duration)
        self.segment_size = segment_size
        try:
            self.path.mkdir(parents=True)
        except FileExistsError:
            raise BagError(f'{self.path}: exists already, not overwriting') from None
        except OSError as error:
            raise BagError(f'{self.path}: cannot create: {error.strerror}') from None
        self.topics = []
        self.segments = []
        self.custom = {}
        self.received = 0
        self.error = None
        self._names = {}
        self._lock = threading.Lock()
        self._queue = queue.SimpleQueue()
        self._segment = None
        self._closed = False
        write_metadata(self.path, storage, [], [])
        self._thread = threading.Thread(target=self._run, name='bag-writer', daemon=True)
        self._thread.start()

    def add_topic(self, name, msgtype, msgdef=None, rihs01=None):
        """
        Register a topic and return its id for :meth:`write`.

        Parameters
        ----------
        name : str
            Topic name.
        msgtype : str
            Message type, e.g. ``'sensor_msgs/msg/JointState'``.
        msgdef, rihs01 : str, optional
            Definition and hash; looked up with :func:`message_definition` if not given.

        Returns
        -------
        int
            The topic id.

        Raises
        ------
        BagError
            The topic is registered already or its type is unknown.

        """
        with self._lock:
            if name in self._names:
                raise BagError(f'topic {name!r} is recorded already')
            if msgdef is None or rihs01 is None:
                msgdef, rihs01 = message_definition(msgtype)
            topic = TopicInfo(name, msgtype, msgdef, rihs01)
            tid = len(self.topics)
            self.topics.append(topic)
            self._names[name] = tid
        self._queue.put((None, _ADD_TOPIC, tid))
        return tid

    def write(self, tid, timestamp, data):
        """
        Enqueue one serialized message (called from subscription callbacks).

        Parameters
        ----------
        tid : int
            Topic id from :meth:`add_topic`.
        timestamp : int
            Receive time, ns since the epoch.
        data : bytes
            The CDR bytes of the message.

        """
        self.received += 1
        self._queue.put((tid, timestamp, data))

    def set_params(self, flat):
        """
        Store the run parameters: custom metadata of the next segments and ``params.yaml``.

        Parameters
        ----------
        flat : dict
            Flat parameter dict.

        """
        write_params_file(self.path, flat)
        self._queue.put((None, _SET_CUSTOM, (PARAMS_KEY, params_yaml(flat))))

    def flush(self, timeout=None):
        """
        Wait until the writer thread has handled everything enqueued so far.

        Parameters
        ----------
        timeout : float, optional
            Seconds to wait at most.

        Returns
        -------
        bool
            True if the queue was drained in time.

        """
        done = threading.Event()
        self._queue.put((None, _FLUSH, done))
        return done.wait(timeout)

    def close(self, timeout=None):
        """
        Write everything enqueued, close the open segment and the metadata.

        Parameters
        ----------
        timeout : float, optional
            Seconds to wait for the writer thread at most.

        Raises
        ------
        BagError
            The writer thread failed or did not finish in time.

        """
        if not self._closed:
            self._closed = True
            self._queue.put((None, _STOP, None))
        self._thread.join(timeout)
        if self._thread.is_alive():
            raise BagError(f'{self.path}: the writer did not finish within {timeout} s')
        if self.error is not None:
            raise BagError(f'{self.path}: writing failed: {self.error}')

    @property
    def written(self):
        """Return the number of messages in closed segments."""
        return sum(s.message_count for s in self.segments)

    def _open_segment(self):
        name = f'{self.path.name}_{len(self.segments)}'
        return SegmentFile(self.path / (name + OPEN_SUFFIX),
                           self.path / (name + SUFFIXES[self.storage]), self.storage,
                           self.topics, self.custom)

    def _close_segment(self):
        segment, self._segment = self._segment, None
        self.segments.append(segment.close())
        write_metadata(self.path, self.storage, self.topics, self.segments, self.custom)

    def _run(self):
        try:
            self._loop()
        except Exception as error:  # reported by close(); the thread must not die silently
            self.error = error
            if self._segment is not None:
                self._segment.writer.abort()

    def _loop(self):
        get = self._queue.get
        while True:
            segment = self._segment
            if segment is None:
                item = get()
            else:
                remaining = segment.opened + self.segment_duration - time.monotonic()
                try:
                    item = get(timeout=max(remaining, 0.0))
                except queue.Empty:
                    self._close_segment()
                    continue
            tid, stamp, data = item
            if tid is not None:
                if segment is None:
                    segment = self._segment = self._open_segment()
                segment.write(tid, self.topics[tid].name, stamp, data)
                if (segment.size >= self.segment_size
                        or time.monotonic() - segment.opened >= self.segment_duration):
                    self._close_segment()
            elif stamp == _ADD_TOPIC:
                if segment is not None:
                    segment.add(data, self.topics[data])
            elif stamp == _SET_CUSTOM:
                self.custom[data[0]] = data[1]
                if segment is not None:
                    segment.writer.set_custom_data(*data)
                write_metadata(self.path, self.storage, self.topics, self.segments, self.custom)
            elif stamp == _FLUSH:
                data.set()
            else:
                if segment is not None:
                    self._close_segment()
                write_metadata(self.path, self.storage, self.topics, self.segments, self.custom)
                return
