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
Segmented rosbag2 recording on top of rosbags, and recovery of a killed recording.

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

A segment is written by a rosbags ``Writer`` on the sub-bag ``NAME_<i>.open``; when it closes,
its storage file is moved (``os.replace``) to ``NAME_<i>.<ext>`` and ``metadata.yaml`` is
rewritten atomically (temporary file + ``os.replace``) to list it. So the folder is a valid
multi-file bag at every moment, missing only the open segment. The file work runs in a writer
thread fed by a queue: :meth:`SegmentedBagWriter.write` only enqueues, so a 1 kHz subscription
callback never waits for the disk.

:func:`recover_bag` rebuilds a readable bag from what survived a kill: the closed segments
(whether or not the last ``metadata.yaml`` rewrite happened) and the readable part of any open
or damaged MCAP file, read record by record with the ``mcap`` library's record parsers, stopping
at the first damaged or truncated record (an MCAP without its footer is such a file). Damaged
originals are kept under ``NAME/damaged/``.

The run parameters are stored as the YAML text of the flat dict (``{'model.head_mass': 4.0}``)
in the bag's custom metadata under :data:`PARAMS_KEY`, and as ``params.yaml`` in the ROS
parameter-file layout (``simulator: ros__parameters: model: ...``).
"""

from dataclasses import dataclass, field
from io import BytesIO
import os
from pathlib import Path
import queue
import re
import shutil
import sys
import threading
import time

from headneck_ros.errors import BagError
from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapReader
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
import yaml

STORAGES = {'mcap': ('.mcap', StoragePlugin.MCAP), 'sqlite3': ('.db3', StoragePlugin.SQLITE3)}
DEFAULT_SEGMENT_DURATION = 1.0
DEFAULT_SEGMENT_SIZE = 64 * 2**20
PARAMS_KEY = 'headneck.params'
PARAMS_FILE = 'params.yaml'
METADATA_FILE = 'metadata.yaml'
OPEN_SUFFIX = '.open'
DAMAGED_DIR = 'damaged'
# A record larger than this in a damaged MCAP is taken as a corrupted length field.
MAX_RECORD = 512 * 2**20
_MCAP_MAGIC = b'\x89MCAP0\r\n'
_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_METADATA = 0x03, 0x04, 0x05, 0x06, 0x0C
_OP_FOOTER = 0x02

_TYPESTORE = None


def jazzy_typestore():
    """
    Return the shared Jazzy typestore of rosbags (built once).

    Returns
    -------
    rosbags.typesys.store.Typestore
        The ``Stores.ROS2_JAZZY`` typestore, extended by types registered by this module.

    """
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def _msg_search_dirs():
    prefixes = [sys.prefix] + os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
    return [Path(p) / 'share' for p in prefixes if p]


def message_definition(msgtype, msgdef=None):
    """
    Return the rosbag2 message definition and RIHS01 hash of a message type.

    Types of the Jazzy typestore are answered from it; another type (e.g. the head-load type of
    ``load_input/head_load``, whatever the graph says it is) is looked up as
    ``share/<package>/msg/<Name>.msg`` under ``sys.prefix`` and ``AMENT_PREFIX_PATH``, or taken
    from ``msgdef`` (the full concatenated definition, as stored in an MCAP schema), and
    registered in the typestore.

    Parameters
    ----------
    msgtype : str
        Type name such as ``'sensor_msgs/msg/JointState'``.
    msgdef : str, optional
        A known full definition, used when the type is not in the typestore.

    Returns
    -------
    tuple of (str, str)
        The definition text (with its dependencies) and the ``RIHS01_...`` hash.

    Raises
    ------
    BagError
        The type is unknown and no definition can be found.

    """
    store = jazzy_typestore()
    if msgtype not in store.fielddefs:
        text = msgdef
        if not text:
            pkg, _, name = msgtype.split('/') if msgtype.count('/') == 2 else ('', '', '')
            for share in _msg_search_dirs():
                candidate = share / pkg / 'msg' / f'{name}.msg'
                if pkg and candidate.is_file():
                    text = candidate.read_text()
                    break
        if not text:
            raise BagError(f'message type {msgtype!r} is unknown: no definition found')
        try:
            store.register(get_types_from_msg(text, msgtype))
        except Exception as error:  # the rosbags parser raises several types
            raise BagError(f'message type {msgtype!r}: bad definition: {error}') from None
    definition, _ = store.generate_msgdef(msgtype, ros_version=2)
    return definition, store.hash_rihs01(msgtype)


def nest_params(flat, node='simulator'):
    """
    Turn a flat parameter dict into the ROS parameter-file layout.

    Parameters
    ----------
    flat : dict
        ``{'model.head_mass': 4.0, ...}``.
    node : str
        Node name of the top level.

    Returns
    -------
    dict
        ``{node: {'ros__parameters': {'model': {'head_mass': 4.0}}}}``.

    """
    tree = {}
    for name, value in sorted(flat.items()):
        parts = name.split('.')
        level = tree
        for part in parts[:-1]:
            level = level.setdefault(part, {})
        level[parts[-1]] = value
    return {node: {'ros__parameters': tree}}


def flatten_params(tree, prefix=''):
    """
    Turn a nested parameter dict into a flat one with dotted names.

    Parameters
    ----------
    tree : dict
        Nested dict such as ``{'model': {'head_mass': 4.0}}``.
    prefix : str
        Name prefix of the level.

    Returns
    -------
    dict
        ``{'model.head_mass': 4.0}``.

    """
    flat = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            flat.update(flatten_params(value, name + '.'))
        else:
            flat[name] = value
    return flat


def params_yaml(flat):
    """
    Return the YAML text stored in the bag's custom metadata for a flat parameter dict.

    Parameters
    ----------
    flat : dict
        ``{'model.head_mass': 4.0, ...}``.

    Returns
    -------
    str
        YAML of the flat dict, keys sorted.

    """
    return yaml.safe_dump(dict(flat), default_flow_style=False, sort_keys=True)


def load_params(path):
    """
    Return the run parameters stored in a bag folder, as a flat dict.

    Parameters
    ----------
    path : str or Path
        Bag folder.

    Returns
    -------
    dict or None
        The flat parameter dict, or None if the bag stores none.

    """
    path = Path(path)
    try:
        meta = yaml.safe_load((path / METADATA_FILE).read_text())
        text = meta['rosbag2_bagfile_information']['custom_data'][PARAMS_KEY]
        flat = yaml.safe_load(text)
        if isinstance(flat, dict):
            return flat
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        pass
    try:
        tree = yaml.safe_load((path / PARAMS_FILE).read_text())
        node = next(iter(tree.values()))
        return flatten_params(node['ros__parameters'])
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError, StopIteration):
        return None


@dataclass
class TopicInfo:
    """A recorded topic: name, type and the definition written with it."""

    name: str
    msgtype: str
    msgdef: str
    rihs01: str


@dataclass
class SegmentInfo:
    """A closed storage file of a bag: its name, time span (ns) and messages per topic."""

    path: str
    start: int = 2**63 - 1
    end: int = 0
    counts: dict = field(default_factory=dict)

    @property
    def message_count(self):
        """Return the number of messages in the file."""
        return sum(self.counts.values())

    def add(self, topic, timestamp, number=1):
        """Count ``number`` messages of ``topic`` at ``timestamp`` (ns)."""
        self.counts[topic] = self.counts.get(topic, 0) + number
        self.start = min(self.start, timestamp)
        self.end = max(self.end, timestamp)


def write_metadata(folder, storage, topics, segments, custom=None):
    """
    Write a bag folder's ``metadata.yaml`` (rosbag2 format version 9) atomically.

    Parameters
    ----------
    folder : Path
        Bag folder.
    storage : str
        ``'mcap'`` or ``'sqlite3'``.
    topics : list of TopicInfo
        The topics, in connection order.
    segments : list of SegmentInfo
        The closed files, in order.
    custom : dict, optional
        Custom data (str to str).

    """
    folder = Path(folder)
    counts = {}
    for seg in segments:
        for topic, number in seg.counts.items():
            counts[topic] = counts.get(topic, 0) + number
    nonempty = [s for s in segments if s.message_count]
    start = min((s.start for s in nonempty), default=0)
    end = max((s.end for s in nonempty), default=0)

    def span(seg):
        if not seg.message_count:
            return {'nanoseconds_since_epoch': 0}, {'nanoseconds': 0}
        return {'nanoseconds_since_epoch': seg.start}, {'nanoseconds': seg.end - seg.start}

    files = []
    for seg in segments:
        begin, duration = span(seg)
        files.append({'path': seg.path, 'starting_time': begin, 'duration': duration,
                      'message_count': seg.message_count})
    info = {
        'version': 9,
        'storage_identifier': storage,
        'relative_file_paths': [s.path for s in segments],
        'duration': {'nanoseconds': end - start},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(counts.values()),
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.msgtype,
                                'serialization_format': 'cdr', 'offered_qos_profiles': [],
                                'type_description_hash': t.rihs01},
             'message_count': counts.get(t.name, 0)}
            for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'files': files,
        'custom_data': dict(custom) if custom else None,
        'ros_distro': 'jazzy',
    }
    text = yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False)
    tmp = folder / (METADATA_FILE + '.tmp')
    tmp.write_text(text)
    os.replace(tmp, folder / METADATA_FILE)


def write_params_file(folder, flat):
    """
    Write ``params.yaml`` (ROS parameter-file layout) into a bag folder atomically.

    Parameters
    ----------
    folder : Path
        Bag folder.
    flat : dict
        Flat parameter dict.

    """
    tmp = Path(folder) / (PARAMS_FILE + '.tmp')
    tmp.write_text(yaml.safe_dump(nest_params(flat), sort_keys=True))
    os.replace(tmp, Path(folder) / PARAMS_FILE)


class _Segment:
    """One open segment: a rosbags Writer on the sub-bag ``NAME_<i>.open``."""

    def __init__(self, folder, index, storage, topics, custom):
        name = f'{folder.name}_{index}'
        self.suffix, plugin = STORAGES[storage]
        self.subdir = folder / (name + OPEN_SUFFIX)
        self.final = folder / (name + self.suffix)
        self.writer = Writer(self.subdir, version=9, storage_plugin=plugin)
        for key, value in (custom or {}).items():
            self.writer.set_custom_data(key, value)
        self.writer.open()
        self.connections = {}
        self.info = SegmentInfo(self.final.name)
        self.size = 0
        self.opened = time.monotonic()
        for tid, topic in enumerate(list(topics)):
            self.add(tid, topic)

    def add(self, tid, topic):
        # A topic registered while this segment opened is added by both paths; once is enough.
        if tid in self.connections:
            return
        self.connections[tid] = self.writer.add_connection(
            topic.name, topic.msgtype, msgdef=topic.msgdef, rihs01=topic.rihs01)

    def write(self, tid, topic, timestamp, data):
        self.writer.write(self.connections[tid], timestamp, data)
        self.info.add(topic, timestamp)
        self.size += len(data)

    def close(self):
        self.writer.close()
        storage_file = self.subdir / (self.subdir.name + self.suffix)
        os.replace(storage_file, self.final)
        shutil.rmtree(self.subdir)
        return self.info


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
                    segment = self._segment = _Segment(
                        self.path, len(self.segments), self.storage, self.topics, self.custom)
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


# ---------------------------------------------------------------------------------------------
# Recovery


@dataclass
class FileReport:
    """What recovery made of one storage file."""

    name: str
    status: str          # 'ok', 'recovered', 'lost'
    messages: int = 0
    source: str = ''
    detail: str = ''


@dataclass
class RecoveryReport:
    """Result of :func:`recover_bag`."""

    path: Path
    storage: str
    files: list = field(default_factory=list)
    topics: list = field(default_factory=list)
    counts: dict = field(default_factory=dict)

    @property
    def message_count(self):
        """Return the number of messages in the recovered bag."""
        return sum(self.counts.values())

    def text(self):
        """
        Return the human-readable report.

        Returns
        -------
        str
            Several lines: files, then messages per topic.

        """
        kept = [f for f in self.files if f.status != 'lost']
        lines = [f'recovered {self.path}: {len(kept)} files, {self.message_count} messages '
                 f'({self.storage})']
        for rep in self.files:
            if rep.status == 'ok':
                lines.append(f'  {rep.name}: ok, {rep.messages} messages')
            elif rep.status == 'recovered':
                lines.append(f'  {rep.name}: recovered {rep.messages} messages from '
                             f'{rep.source} ({rep.detail})')
            else:
                lines.append(f'  {rep.source}: lost, no complete message ({rep.detail})')
        lines.append('topics:')
        for topic in self.topics:
            lines.append(f'  {topic.name} ({topic.msgtype}): {self.counts.get(topic.name, 0)}')
        return '\n'.join(lines)


def _natural_key(path):
    match = re.search(r'_(\d+)(?:\.open)?(?:\.mcap|\.db3)?$', path.name)
    return (int(match.group(1)) if match else -1, path.name)


def _read_complete(path, storage):
    """Read a complete storage file with rosbags; return (topics, messages) or raise."""
    reader = McapReader(path) if storage == 'mcap' else Sqlite3Reader(path)
    reader.open()
    try:
        topics = {c.id: TopicInfo(c.topic, c.msgtype, c.msgdef.data, c.digest)
                  for c in reader.connections}
        messages = [(topics[c.id].name, stamp, data)
                    for c, stamp, data in reader.messages(reader.connections)]
        return list(topics.values()), messages
    finally:
        reader.close()


def _read_damaged_mcap(path):
    """
    Read an MCAP record by record up to its first damaged or truncated record.

    Uses the record parsers of the ``mcap`` library (what its NonSeekingReader does), but frames
    the top-level records itself so that a record cut short is detected instead of parsed.
    Returns (topics, messages, stop_offset, reason, size); reason is '' for a complete file.
    """
    size = path.stat().st_size
    schemas, channels, topics, messages = {}, {}, {}, []
    with path.open('rb') as bio:
        if not size:
            return [], [], 0, 'empty file', size
        if bio.read(8) != _MCAP_MAGIC:
            return [], [], 0, 'not an MCAP file (bad magic)', size
        offset = 8
        reason = 'file ends without footer'
        while True:
            head = bio.read(9)
            if len(head) < 9:
                if head:
                    reason = 'truncated record header'
                break
            opcode, length = head[0], int.from_bytes(head[1:], 'little')
            if length > MAX_RECORD or offset + 9 + length > size:
                reason = f'truncated or corrupt record (opcode 0x{opcode:02x}, length {length})'
                break
            body = bio.read(length)
            try:
                records = _parse_record(opcode, body)
            except Exception as error:  # damaged bytes raise many types inside mcap
                reason = f'corrupt record (opcode 0x{opcode:02x}): {type(error).__name__}'
                break
            if records is None:
                reason = ''
                break
            pending = []
            try:
                for rec in records:
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        schema = schemas[rec.schema_id]
                        channels[rec.id] = rec.topic
                        if rec.topic not in topics:
                            msgtype = schema.name
                            msgdef, rihs01 = message_definition(msgtype, schema.data.decode())
                            topics[rec.topic] = TopicInfo(rec.topic, msgtype, msgdef, rihs01)
                    elif isinstance(rec, Message):
                        pending.append((channels[rec.channel_id], rec.log_time, rec.data))
            except (KeyError, BagError, UnicodeDecodeError) as error:
                reason = f'inconsistent record (opcode 0x{opcode:02x}): {error}'
                break
            messages.extend(pending)
            offset += 9 + length
    return list(topics.values()), messages, offset, reason, size


def _parse_record(opcode, body):
    """Return the records in one top-level MCAP record, or None at the footer."""
    if opcode == _OP_FOOTER:
        return None
    stream = ReadDataStream(BytesIO(body))
    if opcode == _OP_SCHEMA:
        return [Schema.read(stream)]
    if opcode == _OP_CHANNEL:
        return [Channel.read(stream)]
    if opcode == _OP_MESSAGE:
        return [Message.read(stream, len(body))]
    if opcode == _OP_CHUNK:
        chunk = Chunk.read(stream)
        if chunk.uncompressed_size != len(chunk.data) and not chunk.compression:
            raise ValueError('chunk size mismatch')
        return breakup_chunk(chunk)
    if opcode == _OP_METADATA:
        return [Metadata.read(stream)]
    return []


def _write_segment(folder, final, storage, topics, messages, custom):
    """Write messages into ``final`` via a rosbags sub-bag; return its SegmentInfo."""
    suffix, plugin = STORAGES[storage]
    subdir = folder / (final.stem + '.recover')
    if subdir.exists():
        shutil.rmtree(subdir)
    writer = Writer(subdir, version=9, storage_plugin=plugin)
    for key, value in (custom or {}).items():
        writer.set_custom_data(key, value)
    writer.open()
    conns = {t.name: writer.add_connection(t.name, t.msgtype, msgdef=t.msgdef, rihs01=t.rihs01)
             for t in topics}
    info = SegmentInfo(final.name)
    for topic, stamp, data in messages:
        writer.write(conns[topic], stamp, data)
        info.add(topic, stamp)
    writer.close()
    os.replace(subdir / (subdir.name + suffix), final)
    shutil.rmtree(subdir)
    return info


def _old_custom(folder):
    try:
        meta = yaml.safe_load((folder / METADATA_FILE).read_text())
        custom = meta['rosbag2_bagfile_information'].get('custom_data') or {}
        return {str(k): str(v) for k, v in custom.items()}
    except Exception:  # a damaged or missing metadata.yaml is what recovery replaces
        return {}


def recover_bag(path):
    """
    Rebuild a readable bag folder from what survived a killed recording.

    Closed segments are checked by reading them whole; an open segment (``NAME_<i>.open/``) or
    a damaged MCAP file is read up to its first damaged record and rewritten as
    ``NAME_<i>.mcap``, its original moved to ``damaged/``. Then ``metadata.yaml`` is
    regenerated from the files. Running it again on the result changes nothing.

    Parameters
    ----------
    path : str or Path
        The bag folder.

    Returns
    -------
    RecoveryReport
        Files, messages per topic, and where damaged files stopped.

    Raises
    ------
    BagError
        The path is not a folder, or holds no storage file to recover.

    """
    folder = Path(path)
    if not folder.exists():
        raise BagError(f'{folder}: no such bag folder')
    if not folder.is_dir():
        raise BagError(f'{folder}: not a bag folder (recover takes the folder of a recording)')
    candidates = []   # (final path, source path)
    for entry in sorted(folder.iterdir(), key=_natural_key):
        if entry.is_file() and entry.suffix in ('.mcap', '.db3'):
            candidates.append((entry, entry))
        elif entry.is_dir() and entry.name.endswith(OPEN_SUFFIX):
            stem = entry.name[:-len(OPEN_SUFFIX)]
            for suffix in ('.mcap', '.db3'):
                source = entry / (entry.name + suffix)
                if source.is_file():
                    candidates.append((folder / (stem + suffix), source))
    candidates.sort(key=lambda c: _natural_key(c[0]))
    suffixes = {final.suffix for final, _ in candidates}
    if not candidates:
        raise BagError(f'{folder}: no bag files (*.mcap, *.db3) to recover')
    if len(suffixes) > 1:
        raise BagError(f'{folder}: mixes MCAP and sqlite3 files; cannot make one bag of them')
    storage = 'mcap' if suffixes == {'.mcap'} else 'sqlite3'
    custom = _old_custom(folder)
    if PARAMS_KEY not in custom:
        flat = load_params(folder)
        if flat:
            custom[PARAMS_KEY] = params_yaml(flat)
    report = RecoveryReport(folder, storage)
    topics, segments = {}, []
    for final, source in candidates:
        rel = str(source.relative_to(folder))
        try:
            found, messages = _read_complete(source, storage)
            reason, detail = '', ''
        except Exception as error:  # any failure of the complete reader means damage
            reason = f'{type(error).__name__}: {error}'.splitlines()[0]
            found, messages, detail = [], [], reason
            if storage == 'mcap':
                found, messages, stop, why, size = _read_damaged_mcap(source)
                detail = f'stopped at byte {stop} of {size}: {why}'
        if not reason and source == final:
            info = SegmentInfo(final.name)
            for topic, stamp, _ in messages:
                info.add(topic, stamp)
            report.files.append(FileReport(final.name, 'ok', info.message_count))
        else:
            damaged = folder / DAMAGED_DIR / source.name
            damaged.parent.mkdir(exist_ok=True)
            os.replace(source, damaged)
            if source.parent != folder:
                shutil.rmtree(source.parent)
            rel_damaged = str(damaged.relative_to(folder))
            if not messages:
                report.files.append(FileReport(final.name, 'lost', 0, rel,
                                               f'{detail or "empty"}; kept as {rel_damaged}'))
                continue
            info = _write_segment(folder, final, storage, found, messages, custom)
            report.files.append(FileReport(final.name, 'recovered', info.message_count, rel,
                                           f'{detail or "complete"}; kept as {rel_damaged}'))
        for topic in found:
            topics.setdefault(topic.name, topic)
        segments.append(info)
    report.topics = list(topics.values())
    for seg in segments:
        for topic, number in seg.counts.items():
            report.counts[topic] = report.counts.get(topic, 0) + number
    write_metadata(folder, storage, report.topics, segments, custom)
    return report
