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
Reading and writing rosbag2 bags of head-neck runs (MCAP and sqlite3), with a fast decoder.

Layout of a bag: a folder with ``metadata.yaml`` and one or more storage files (segments,
listed in ``relative_file_paths``), or a single ``.mcap`` / ``.db3`` file. Both are read here.

Reading. The storage files are scanned directly (MCAP records, the sqlite3 ``messages``
table) and the CDR payloads of a topic are decoded with numpy: a JointState of fixed joint
names has the same byte layout in every message, so equal-length payloads are stacked into an
(n, L) byte array, the layout (field offsets) is computed once from the first payload, every
row is checked to carry the same names / frame_id / lengths as that template, and the stamps
and doubles are sliced out as columns. A payload of any other layout goes through the rosbags
deserializer (Jazzy typestore). For MCAP the message index after each chunk gives the record
offsets, so no per-message Python runs on an intact file. Bags with message or file
compression in their metadata are read through ``rosbags.rosbag2.Reader``.

Damage. A missing path, a folder that is not a bag, an empty or unreadable file, or a bag
without the required topic raises :class:`~headneck_ros.errors.BagError` with a one-line message
naming the file. A file that is readable up to a damaged point (truncated MCAP without footer,
a corrupt chunk, a malformed sqlite3 page) gives what was read and a warning saying where the
reading stopped.

Run parameters are stored in the bag's metadata as rosbag2 ``custom_data`` (rosbags
``Writer.set_custom_data``): key :data:`PARAMS_KEY`, value the YAML text of the flat parameter
dict. rosbags 0.11.9 writes ``custom_data`` into ``metadata.yaml`` and into the metadata
embedded in each storage file (MCAP metadata record ``rosbag2``, sqlite3 ``metadata`` table);
its ``Reader`` has no public accessor, so both places are read here.
"""

from dataclasses import dataclass, field
import functools
import math
from pathlib import Path
import re
import sqlite3
import struct

from headneck_ros.errors import BagError
import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.rosbag2.errors import ReaderError, WriterError
from rosbags.rosbag2.storage_mcap import decompress as _mcap_decompress
from rosbags.typesys import get_typestore, Stores
import yaml

JOINT_NAMES = ('neck_flexion', 'head_flexion', 'torso_translation')
"""Joint names of ``joint_states``, in the order (xi, psi, chi)."""

PARAMS_KEY = 'headneck.params'
"""``custom_data`` key of the run parameters (YAML text of the flat parameter dict)."""

JOINT_STATE = 'sensor_msgs/msg/JointState'
TWIST_STAMPED = 'geometry_msgs/msg/TwistStamped'
ACCEL_STAMPED = 'geometry_msgs/msg/AccelStamped'

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
_SUFFIXES = {'.mcap': 'mcap', '.db3': 'sqlite3'}
_MCAP_MAGIC = b'\x89MCAP0\r\n'
_SQLITE_MAGIC = b'SQLite format 3\x00'
_MAX_WARNINGS = 20


@functools.lru_cache(maxsize=1)
def typestore():
    """
    Return the ROS 2 Jazzy typestore of rosbags (cached).

    Returns
    -------
    rosbags.typesys.store.Typestore
        The typestore holding the Jazzy standard messages.

    """
    return get_typestore(Stores.ROS2_JAZZY)


@dataclass(frozen=True)
class RawMessage:
    """One serialised message: topic, type, bag log time (ns) and CDR bytes."""

    topic: str
    msgtype: str
    log_time: int
    data: bytes


@dataclass
class JointStates:
    """
    Decoded ``sensor_msgs/JointState`` series, sorted by stamp.

    ``t`` (n,) is header.stamp in s; ``position``, ``velocity``, ``effort`` are (n, k) with the
    columns in the order of ``names`` (NaN where a message lacks a value); ``log_time`` (n,)
    is the bag's receive time in ns.
    """

    t: np.ndarray
    names: tuple
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    log_time: np.ndarray

    def __len__(self):
        """Return the number of samples."""
        return int(self.t.size)


@dataclass
class StampedVectors:
    """
    Decoded ``TwistStamped`` or ``AccelStamped`` series, sorted by stamp.

    ``t`` (n,) is header.stamp in s, ``linear`` and ``angular`` are (n, 3) (x, y, z),
    ``log_time`` (n,) the bag's receive time in ns.
    """

    t: np.ndarray
    linear: np.ndarray
    angular: np.ndarray
    log_time: np.ndarray

    def __len__(self):
        """Return the number of samples."""
        return int(self.t.size)


@dataclass
class Bag:
    """
    What :func:`read_bag` read from one bag.

    ``topics`` maps each topic to its message type, ``counts`` to the number of messages read;
    ``params`` is the run's flat parameter dict (None if the bag has none); ``warnings`` lists
    damage found (one line each, naming the file and where reading stopped).
    """

    path: Path
    storage: str
    files: list
    topics: dict
    counts: dict
    params: dict | None
    joint_states: JointStates | None
    head_twist: StampedVectors | None
    head_accel: StampedVectors | None
    warnings: list = field(default_factory=list)


@dataclass
class RawBag:
    """What :func:`read_raw` read: topics, messages sorted by log time, params and warnings."""

    path: Path
    storage: str
    files: list
    topics: dict
    messages: list
    params_text: str | None
    warnings: list = field(default_factory=list)


# --------------------------------------------------------------------------------------------
# Parameters


def params_yaml(params):
    """
    Serialise a flat parameter dict to the YAML text stored under :data:`PARAMS_KEY`.

    Parameters
    ----------
    params : dict
        Flat ROS-style parameter names to values, e.g. ``{'model.head_mass': 4.0}``.

    Returns
    -------
    str
        YAML text (keys sorted, tuples and numpy values as plain lists and numbers).

    """
    return yaml.safe_dump(_plain(dict(params)), sort_keys=True, default_flow_style=None)


def params_from_yaml(text):
    """
    Parse the YAML text of :func:`params_yaml` back into a flat dict.

    Parameters
    ----------
    text : str
        YAML text of a mapping.

    Returns
    -------
    dict
        The flat parameter dict.

    Raises
    ------
    BagError
        The text is not YAML of a mapping.

    """
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise BagError(f'run parameters are not valid YAML: {_one_line(error)}') from None
    if not isinstance(value, dict):
        raise BagError('run parameters are not a YAML mapping')
    return value


def _plain(value):
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


# --------------------------------------------------------------------------------------------
# Message constructors and writing


def _stamp(t):
    store = typestore()
    sec = math.floor(t)
    nanosec = int(round((t - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return store.types['builtin_interfaces/msg/Time'](sec=int(sec), nanosec=nanosec)


def _header(t, frame_id):
    return typestore().types['std_msgs/msg/Header'](stamp=_stamp(t), frame_id=frame_id)


def joint_state(t, position, velocity, effort, names=JOINT_NAMES, frame_id='torso'):
    """
    Build a Jazzy ``sensor_msgs/msg/JointState`` (rosbags typestore object).

    Parameters
    ----------
    t : float
        header.stamp, s.
    position, velocity, effort : array_like, shape (k,)
        Joint values in the order of ``names`` (rad or m, rad/s or m/s, N m or N).
    names : sequence of str
        Joint names.
    frame_id : str
        header.frame_id.

    Returns
    -------
    object
        The message.

    """
    return typestore().types[JOINT_STATE](
        header=_header(t, frame_id), name=list(names),
        position=np.asarray(position, dtype=np.float64),
        velocity=np.asarray(velocity, dtype=np.float64),
        effort=np.asarray(effort, dtype=np.float64))


def _vector3(values):
    x, y, z = (float(v) for v in values)
    return typestore().types['geometry_msgs/msg/Vector3'](x=x, y=y, z=z)


def twist_stamped(t, linear, angular, frame_id='world'):
    """
    Build a Jazzy ``geometry_msgs/msg/TwistStamped``.

    Parameters
    ----------
    t : float
        header.stamp, s.
    linear, angular : array_like, shape (3,)
        Linear (m/s) and angular (rad/s) velocity.
    frame_id : str
        header.frame_id.

    Returns
    -------
    object
        The message.

    """
    types = typestore().types
    twist = types['geometry_msgs/msg/Twist'](linear=_vector3(linear), angular=_vector3(angular))
    return types[TWIST_STAMPED](header=_header(t, frame_id), twist=twist)


def accel_stamped(t, linear, angular, frame_id='world'):
    """
    Build a Jazzy ``geometry_msgs/msg/AccelStamped``.

    Parameters
    ----------
    t : float
        header.stamp, s.
    linear, angular : array_like, shape (3,)
        Linear (m/s^2) and angular (rad/s^2) acceleration.
    frame_id : str
        header.frame_id.

    Returns
    -------
    object
        The message.

    """
    types = typestore().types
    accel = types['geometry_msgs/msg/Accel'](linear=_vector3(linear), angular=_vector3(angular))
    return types[ACCEL_STAMPED](header=_header(t, frame_id), accel=accel)


def serialize(msg):
    """
    Serialise a typestore message to CDR bytes (Jazzy typestore).

    Parameters
    ----------
    msg : object
        A rosbags typestore message.

    Returns
    -------
    bytes
        The CDR payload (little endian, with its 4-byte encapsulation header).

    """
    return bytes(typestore().serialize_cdr(msg, msg.__msgtype__))


def _stamp_ns(msg):
    header = getattr(msg, 'header', None)
    if header is None:
        return None
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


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
        raise BagError(f'{path}: {_one_line(error)}') from None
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
                log_time = item[2] if len(item) > 2 else _stamp_ns(msg)
                data = store.serialize_cdr(msg, msgtype)
            if log_time is None:
                raise BagError(f'{path}: message on {topic} has no header and no log time')
            key = (topic, msgtype)
            if key not in connections:
                connections[key] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connections[key], int(log_time), data)
    return path


# --------------------------------------------------------------------------------------------
# Locating the storage files


def _one_line(error):
    text = ' '.join(str(error).split())
    return text or type(error).__name__


def _natural_key(path):
    return [int(s) if s.isdigit() else s for s in re.split(r'(\d+)', path.name)]


def _sniff(path):
    """Return 'mcap', 'sqlite3' or None from a file's magic bytes."""
    try:
        with path.open('rb') as stream:
            head = stream.read(16)
    except OSError as error:
        raise BagError(f'{path}: cannot read: {error.strerror or error}') from None
    if head.startswith(_MCAP_MAGIC):
        return 'mcap'
    if head.startswith(_SQLITE_MAGIC):
        return 'sqlite3'
    return None


def _file_storage(path):
    """Return the storage of one file from suffix or magic, raising BagError if none."""
    try:
        size = path.stat().st_size
    except OSError as error:
        raise BagError(f'{path}: cannot read: {error.strerror or error}') from None
    if size == 0:
        raise BagError(f'{path}: empty file')
    storage = _SUFFIXES.get(path.suffix) or _sniff(path)
    if storage is None:
        raise BagError(f'{path}: not a rosbag2 storage file (expected .mcap or .db3)')
    return storage


@dataclass
class _Layout:
    """Where a bag's storage files are and what its metadata.yaml says."""

    path: Path
    storage: str
    files: list
    metadata: dict | None
    warnings: list


def _locate(path):
    """Resolve a bag path (folder, metadata.yaml or storage file) to its storage files."""
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such file or directory')
    if path.is_file() and path.name == 'metadata.yaml':
        path = path.parent
    if path.is_file():
        return _Layout(path, _file_storage(path), [path], None, [])
    if not path.is_dir():
        raise BagError(f'{path}: not a file or directory')
    warnings = []
    found = sorted((p for p in path.iterdir() if p.suffix in _SUFFIXES and p.is_file()),
                   key=_natural_key)
    metapath = path / 'metadata.yaml'
    metadata = None
    if metapath.exists():
        try:
            loaded = yaml.safe_load(metapath.read_text())
            metadata = loaded['rosbag2_bagfile_information']
            names = [str(Path(x).name) for x in metadata['relative_file_paths']]
            storage = str(metadata['storage_identifier'])
            if storage not in STORAGES:
                raise BagError(f'{metapath}: unsupported storage {storage!r}')
        except BagError:
            raise
        except yaml.YAMLError as error:
            mark = getattr(error, 'problem_mark', None)
            where = f' at line {mark.line + 1}' if mark is not None else ''
            problem = getattr(error, 'problem', None) or 'error'
            warnings.append(f'{metapath}: not valid YAML ({problem}{where}); '
                            'reading the storage files directly')
            metadata = None
        except (OSError, KeyError, TypeError, ValueError) as error:
            warnings.append(f'{metapath}: unreadable ({_one_line(error)}); '
                            'reading the storage files directly')
            metadata = None
    if metadata is None:
        if not found:
            what = 'unreadable metadata.yaml' if metapath.exists() else 'no metadata.yaml'
            raise BagError(f'{path}: not a rosbag2 bag ({what} and no .mcap or .db3 file)')
        if not metapath.exists():
            warnings.append(f'{path}: no metadata.yaml; reading {len(found)} storage file(s) '
                            'directly')
        storages = {_SUFFIXES[p.suffix] for p in found}
        if len(storages) > 1:
            raise BagError(f'{path}: both .mcap and .db3 files and no metadata.yaml')
        return _Layout(path, storages.pop(), found, None, warnings)
    files = []
    for name in names:
        candidate = path / name
        if candidate.exists():
            files.append(candidate)
        elif storage == 'mcap' and (path / (name + '.zstd')).exists():
            files.append(path / (name + '.zstd'))
        else:
            warnings.append(f'{candidate}: listed in metadata.yaml but missing')
    for sub in sorted(path.glob('*.open')):
        if sub.is_dir():
            warnings.append(f'{sub}: open segment (recording running or killed), not read; '
                            'see headneck bag recover')
    listed = {p.name for p in files}
    for extra in found:
        if extra.name not in listed:
            warnings.append(f'{extra}: not listed in metadata.yaml, not read (a segment whose '
                            'recording was killed? see headneck bag recover)')
    if not names:
        raise BagError(f'{path}: metadata.yaml lists no storage file (empty recording?)')
    if not files:
        raise BagError(f'{path}: none of the storage files in metadata.yaml exists')
    return _Layout(path, storage, files, metadata, warnings)


# --------------------------------------------------------------------------------------------
# Scanning storage files into batches of equal-length payloads


class _Sink:
    """Collects what a scan of one storage file finds, for the topics a caller wants."""

    def __init__(self, wanted):
        self.wanted = wanted          # callable(topic, msgtype) -> bool
        self.topics = {}              # topic -> msgtype, every topic seen
        self.batches = []             # (topic, msgtype, log_times int64 (n,), rows uint8 (n, L))
        self.metadata_text = None     # embedded rosbag2 metadata YAML
        self.warnings = []
        self.count = 0
        self.last_time = None

    def add_list(self, topic, msgtype, log_times, payloads):
        """Group payloads by length into (n, L) row arrays."""
        if not payloads:
            return
        log_times = np.asarray(log_times, dtype=np.int64)
        lengths = np.fromiter(map(len, payloads), dtype=np.int64, count=len(payloads))
        for length in np.unique(lengths):
            idx = np.flatnonzero(lengths == length)
            if idx.size == len(payloads):
                blob = b''.join(payloads)
            else:
                blob = b''.join([payloads[i] for i in idx])
            rows = np.frombuffer(blob, dtype=np.uint8).reshape(idx.size, int(length))
            self.add_rows(topic, msgtype, log_times[idx], rows)

    def add_rows(self, topic, msgtype, log_times, rows):
        if len(log_times):
            self.batches.append((topic, msgtype, log_times, rows))
            self.count += len(log_times)
            last = int(log_times.max())
            self.last_time = last if self.last_time is None else max(self.last_time, last)

    def stopped(self, path, where, reason):
        read = f'{self.count} message(s) read'
        if self.last_time is not None:
            read += f', last log time {self.last_time / 1e9:.6f} s'
        self.warnings.append(f'{path}: stopped at {where} ({reason}); {read}')


_REC = struct.Struct('<BQ')


def _string(buf, pos):
    (size,) = struct.unpack_from('<I', buf, pos)
    end = pos + 4 + size
    if end > len(buf):
        raise ValueError('string runs past its record')
    return bytes(buf[pos + 4:end]).decode(), end


class _McapScan:
    """
    A sequential MCAP reader that survives damage (MCAP spec, https://mcap.dev/spec).

    Walks the records from the magic; a chunk's messages are located with the message index
    records that follow it (vectorised) or, without them, by walking the chunk. A truncated
    file (no footer, a record cut short) ends the walk with a warning giving the byte
    offset; a chunk that fails to decompress is skipped with a warning.
    """

    def __init__(self, path, sink):
        self.path = path
        self.sink = sink
        self.schemas = {}       # id -> name
        self.channels = {}      # id -> (topic, msgtype)
        self.pending = None     # [chunk records, file offset, {channel: offsets}, index ok]

    def run(self):
        with self.path.open('rb') as stream:
            buf = stream.read(len(_MCAP_MAGIC))
            if not buf:
                raise BagError(f'{self.path}: empty file')
            if buf != _MCAP_MAGIC:
                raise BagError(f'{self.path}: not an MCAP file (bad magic)')
            stream.seek(0)
            buf = stream.read()
        size = len(buf)
        view = memoryview(buf)
        pos = len(_MCAP_MAGIC)
        clean = False
        while True:
            if pos + 9 > size:
                self._flush()
                if pos == size:
                    self.sink.stopped(self.path, f'byte {pos} of {size}',
                                      'end of file without MCAP footer: truncated')
                else:
                    self.sink.stopped(self.path, f'byte {pos} of {size}',
                                      'record header cut short: truncated')
                break
            op, length = _REC.unpack_from(buf, pos)
            body_start = pos + 9
            if not 0x01 <= op <= 0x10:
                self._flush()
                self.sink.stopped(self.path, f'byte {pos} of {size}',
                                  f'invalid record opcode 0x{op:02x}: corrupted')
                break
            if body_start + length > size:
                self._flush()
                reached = self._salvage_chunk(view[body_start:]) if op == 0x06 else None
                if reached:
                    self.sink.stopped(self.path, f'byte {body_start + reached} of {size}',
                                      f'chunk at byte {pos} cut short: truncated; its complete '
                                      'messages were read')
                else:
                    self.sink.stopped(self.path, f'byte {pos} of {size}',
                                      f'record of {length} bytes cut short: truncated')
                break
            body = view[body_start:body_start + length]
            if op != 0x07:
                self._flush()
            try:
                done = self._record(op, body, pos)
            except (ValueError, struct.error, UnicodeDecodeError, ReaderError) as error:
                if op == 0x07:
                    if self.pending is not None:
                        self.pending[3] = False  # walk the chunk instead of trusting its index
                elif op == 0x06:
                    self.sink.warnings.append(
                        f'{self.path}: chunk at byte {pos} damaged ({_one_line(error)}); '
                        'its messages skipped')
                    self.pending = None
                else:
                    self.sink.stopped(self.path, f'byte {pos} of {size}',
                                      f'damaged record 0x{op:02x}: {_one_line(error)}')
                    break
            else:
                if done:
                    clean = True
                    if not buf.endswith(_MCAP_MAGIC):
                        self.sink.warnings.append(
                            f'{self.path}: data section complete but the summary after byte '
                            f'{body_start + length} is cut short (truncated file)')
                    break
            pos = body_start + length
        self._flush()
        return clean

    def _record(self, op, body, pos):
        if op == 0x03:       # Schema
            (sid,) = struct.unpack_from('<H', body, 0)
            name, _ = _string(body, 2)
            self.schemas[sid] = name
        elif op == 0x04:     # Channel
            cid, sid = struct.unpack_from('<HH', body, 0)
            topic, _ = _string(body, 4)
            msgtype = self.schemas.get(sid, '')
            self.channels[cid] = (topic, msgtype)
            self.sink.topics.setdefault(topic, msgtype)
        elif op == 0x05:     # Message outside a chunk
            cid, _, log_time = struct.unpack_from('<HIQ', body, 0)
            topic, msgtype = self.channels.get(cid, ('', ''))
            if self.sink.wanted(topic, msgtype):
                self.sink.add_list(topic, msgtype, [log_time], [bytes(body[22:])])
        elif op == 0x06:     # Chunk
            _, _, usize, crc = struct.unpack_from('<QQQI', body, 0)
            compression, p = _string(body, 28)
            (csize,) = struct.unpack_from('<Q', body, p)
            if p + 8 + csize > len(body):
                raise ValueError('chunk records exceed the chunk record')
            records = body[p + 8:p + 8 + csize]
            if compression == '' and csize == usize and not crc:
                data = records  # uncompressed, no checksum: use the file's bytes in place
            else:
                data = _mcap_decompress(bytes(records), compression, usize, crc)
            self.pending = [data, pos, {}, True]
        elif op == 0x07:     # Message index of the preceding chunk
            if self.pending is not None and self.pending[3]:
                (cid,) = struct.unpack_from('<H', body, 0)
                (nbytes,) = struct.unpack_from('<I', body, 2)
                if 6 + nbytes > len(body) or nbytes % 16:
                    raise ValueError('message index length is inconsistent')
                pairs = np.frombuffer(body, dtype='<u8', count=nbytes // 8, offset=6)
                self.pending[2][cid] = pairs[1::2]
        elif op == 0x0C:     # Metadata
            name, p = _string(body, 0)
            if name == 'rosbag2':
                p += 4  # map byte length
                while p < len(body):
                    key, p = _string(body, p)
                    value, p = _string(body, p)
                    if key == 'serialized_metadata':
                        self.sink.metadata_text = value
        elif op in (0x0F, 0x02):  # Data End, Footer: the summary section follows
            return True
        return False

    def _flush(self):
        """Extract the wanted messages of the pending chunk."""
        if self.pending is None:
            return
        data, pos, index, index_ok = self.pending
        self.pending = None
        try:
            if index and index_ok and self._indexed(data, index):
                return
            self._walk(data)
        except (ValueError, struct.error, IndexError) as error:
            self.sink.warnings.append(f'{self.path}: chunk at byte {pos} damaged '
                                      f'({_one_line(error)}); its messages skipped')

    def _indexed(self, data, index):
        """Gather the messages of a chunk at the offsets of its message index (vectorised)."""
        arr = np.frombuffer(data, dtype=np.uint8)
        found = []
        spans = []
        for cid, offsets in index.items():
            if not offsets.size:
                continue
            offsets = offsets.astype(np.int64)
            if offsets.min() < 0 or offsets.max() + 31 > arr.size:
                return False
            # Message record: opcode 0x05, u64 length, u16 channel, u32 sequence,
            # u64 log_time, u64 publish_time, data (MCAP spec).
            steps = np.diff(offsets)
            if offsets.size > 1 and np.all(steps == steps[0]) and steps[0] >= 31:
                head = np.lib.stride_tricks.as_strided(  # equally spaced: a view, no gather
                    arr[offsets[0]:], shape=(offsets.size, 31), strides=(int(steps[0]), 1))
            else:
                head = arr[offsets[:, None] + np.arange(31)]
            if np.any(head[:, 0] != 0x05):
                return False
            lengths = head[:, 1:9].view('<u8')[:, 0].astype(np.int64)
            channel = head[:, 9:11].view('<u2')[:, 0]
            if np.any(channel != cid) or np.any(lengths < 22) \
                    or np.any(offsets + 9 + lengths > arr.size):
                return False
            log_times = head[:, 15:23].view('<u8')[:, 0].astype(np.int64)
            found.append((cid, offsets, lengths - 22, log_times))
            spans.append(np.stack([offsets, offsets + 9 + lengths], axis=1))
        # Schema and channel records may sit in the chunk (rosbags writes them there): walk
        # the gaps between the indexed message records, normally a few bytes.
        spans = np.concatenate(spans) if spans else np.zeros((0, 2), dtype=np.int64)
        spans = spans[np.argsort(spans[:, 0])]
        gap_starts = np.concatenate(([0], spans[:, 1]))
        gap_stops = np.concatenate((spans[:, 0], [arr.size]))
        for lo, hi in zip(gap_starts, gap_stops):
            if hi > lo:
                self._walk(data[int(lo):int(hi)], messages=False)
        for cid, offsets, sizes, log_times in found:
            topic, msgtype = self.channels.get(cid, ('', ''))
            if not self.sink.wanted(topic, msgtype):
                continue
            for size in np.unique(sizes):
                sel = np.flatnonzero(sizes == size)
                start = offsets[sel] + 31
                if sel.size > 1 and np.all(np.diff(start) == size + 31):
                    # Contiguous records of one size: a strided view, no gather.
                    rows = np.lib.stride_tricks.as_strided(
                        arr[start[0]:], shape=(sel.size, int(size)),
                        strides=(int(size) + 31, 1))
                else:
                    rows = arr[start[:, None] + np.arange(int(size))]
                self.sink.add_rows(topic, msgtype, log_times[sel], rows)
        return True

    def _walk(self, data, partial=False, messages=True):
        """Walk the records of a chunk (no usable message index, or its non-message gaps)."""
        per_channel = {}
        pos, size = 0, len(data)
        while pos + 9 <= size:
            op, length = _REC.unpack_from(data, pos)
            end = pos + 9 + length
            if end > size:
                if partial:
                    break
                raise ValueError(f'record at chunk byte {pos} runs past the chunk')
            if op == 0x05 and length >= 22 and messages:
                cid, _, log_time = struct.unpack_from('<HIQ', data, pos + 9)
                entry = per_channel.get(cid)
                if entry is None:
                    entry = per_channel[cid] = ([], [])
                entry[0].append(log_time)
                entry[1].append(bytes(data[pos + 31:end]))
            elif op in (0x03, 0x04):
                self._record(op, memoryview(data)[pos + 9:end], pos)
            pos = end
        for cid, (log_times, payloads) in per_channel.items():
            topic, msgtype = self.channels.get(cid, ('', ''))
            if self.sink.wanted(topic, msgtype):
                self.sink.add_list(topic, msgtype, log_times, payloads)
        return pos

    def _salvage_chunk(self, body):
        """Read the complete records of an uncompressed chunk cut short; return bytes used."""
        try:
            compression, p = _string(body, 28)
            if compression:
                return None
            return p + 8 + self._walk(bytes(body[p + 8:]), partial=True)
        except (ValueError, struct.error):
            return None


def _scan_mcap(path, sink):
    _McapScan(path, sink).run()


def _scan_sqlite(path, sink):
    """Read the wanted topics of a rosbag2 sqlite3 file, stopping at a damaged page."""
    try:
        con = sqlite3.connect(f'file:{path}?mode=ro&immutable=1', uri=True)
    except sqlite3.Error as error:
        raise BagError(f'{path}: cannot open as sqlite3: {_one_line(error)}') from None
    try:
        try:
            topics = con.execute('SELECT id, name, type FROM topics').fetchall()
        except sqlite3.Error as error:
            raise BagError(f'{path}: not a rosbag2 sqlite3 file ({_one_line(error)})') from None
        ids = {}
        for tid, name, msgtype in topics:
            sink.topics.setdefault(name, msgtype)
            if sink.wanted(name, msgtype):
                ids[tid] = (name, msgtype)
        try:
            row = con.execute('SELECT metadata FROM metadata').fetchone()
            sink.metadata_text = row[0] if row else None
        except sqlite3.Error:
            pass  # older bag versions have no metadata table
        if not ids:
            return
        for tid, (name, msgtype) in ids.items():
            log_times, payloads = [], []
            cursor = con.execute('SELECT timestamp, data FROM messages WHERE topic_id = ?',
                                 (tid,))
            try:
                while True:
                    rows = cursor.fetchmany(50000)
                    if not rows:
                        break
                    stamps, blobs = zip(*rows)
                    log_times.extend(stamps)
                    payloads.extend(blobs)
            except sqlite3.Error as error:
                sink.warnings.append(f'{path}: stopped after {len(payloads)} message(s) of '
                                     f'{name} ({_one_line(error)})')
            sink.add_list(name, msgtype, log_times, payloads)
    except sqlite3.Error as error:
        raise BagError(f'{path}: unreadable sqlite3 file ({_one_line(error)})') from None
    finally:
        con.close()


def _scan_rosbags(path, sink):
    """Read through rosbags' Reader (bags with message or file compression)."""
    got = {}
    try:
        with Reader(path) as reader:
            for conn in reader.connections:
                sink.topics.setdefault(conn.topic, conn.msgtype)
            conns = [c for c in reader.connections if sink.wanted(c.topic, c.msgtype)]
            if conns:
                for conn, timestamp, data in reader.messages(connections=conns):
                    entry = got.setdefault((conn.topic, conn.msgtype), ([], []))
                    entry[0].append(timestamp)
                    entry[1].append(bytes(data))
    except (ReaderError, OSError, ValueError) as error:
        if not got:
            raise BagError(f'{path}: {_one_line(error)}') from None
        sink.stopped(path, 'a damaged record', _one_line(error))
    for (topic, msgtype), (log_times, payloads) in got.items():
        sink.add_list(topic, msgtype, log_times, payloads)


def _scan(layout, wanted):
    """Scan every storage file of a bag; return the sinks, one per file."""
    compressed = False
    if layout.metadata is not None:
        mode = str(layout.metadata.get('compression_mode') or '').lower()
        compressed = mode not in ('', 'none')
    if compressed:
        sink = _Sink(wanted)
        _scan_rosbags(layout.path, sink)
        return [sink]
    sinks = []
    for path in layout.files:
        sink = _Sink(wanted)
        storage = _file_storage(path)
        try:
            if storage == 'mcap':
                _scan_mcap(path, sink)
            else:
                _scan_sqlite(path, sink)
        except OSError as error:
            raise BagError(f'{path}: cannot read: {error.strerror or error}') from None
        except MemoryError:
            raise BagError(f'{path}: too large to read into memory') from None
        sinks.append(sink)
    return sinks


# --------------------------------------------------------------------------------------------
# Fast CDR decoding of fixed-layout messages


def _align(pos, size):
    # CDR aligns relative to the byte after the 4-byte encapsulation header (XCDR1).
    return 4 + ((pos - 4 + size - 1) // size) * size


def _u32(buf, pos):
    if pos + 4 > len(buf):
        raise ValueError('message too short')
    return struct.unpack_from('<I', buf, pos)[0]


def _header_end(buf):
    if len(buf) < 16 or buf[0] != 0 or buf[1] != 1:
        raise ValueError('not little-endian CDR')
    size = _u32(buf, 12)
    end = 16 + size
    if size == 0 or end > len(buf) or buf[end - 1] != 0:
        raise ValueError('bad frame_id')
    return end


def _joint_state_layout(buf):
    """Return (double blocks [(offset, count)] for position/velocity/effort, names) of a row."""
    pos = _header_end(buf)
    pos = _align(pos, 4)
    count = _u32(buf, pos)
    if count > 1024:
        raise ValueError('implausible name count')
    pos += 4
    names = []
    for _ in range(count):
        pos = _align(pos, 4)
        size = _u32(buf, pos)
        end = pos + 4 + size
        if size == 0 or end > len(buf) or buf[end - 1] != 0:
            raise ValueError('bad joint name')
        names.append(bytes(buf[pos + 4:end - 1]).decode())
        pos = end
    blocks = []
    for _ in range(3):
        pos = _align(pos, 4)
        n = _u32(buf, pos)
        pos += 4
        if n:
            pos = _align(pos, 8)
        if pos + 8 * n > len(buf):
            raise ValueError('array runs past the message')
        blocks.append((pos, n))
        pos += 8 * n
    if pos != len(buf):
        raise ValueError('trailing bytes')
    return blocks, tuple(names)


def _vectors_layout(buf):
    """Return the offset of the six doubles of a TwistStamped / AccelStamped row."""
    pos = _align(_header_end(buf), 8)
    if pos + 48 != len(buf):
        raise ValueError('unexpected length')
    return pos


# The row arrays are (n, L) byte views whose last axis is contiguous, so a byte span can be
# reinterpreted in place (numpy allows a dtype view when the last axis is contiguous); the
# values are unaligned, so they are copied out with astype.


def _columns(rows, offset, count):
    """Return rows[:, offset:offset + 8 count] as float64 (n, count)."""
    return rows[:, offset:offset + 8 * count].view('<f8').astype(np.float64)


def _stamps(rows):
    sec = rows[:, 4:8].view('<i4')[:, 0].astype(np.float64)
    nsec = rows[:, 8:12].view('<u4')[:, 0].astype(np.float64)
    return sec + nsec * 1e-9


def _matching(rows, template, variable):
    """Rows equal to the template outside the variable byte spans [(start, stop)]."""
    ok = np.ones(rows.shape[0], dtype=bool)
    fixed = []
    start = 0
    for lo, hi in sorted(variable) + [(rows.shape[1], rows.shape[1])]:
        if lo > start:
            fixed.append((start, lo))
        start = max(start, hi)
    words = template.view(np.uint8)
    for lo, hi in fixed:
        if hi - lo < 8:
            ok &= (rows[:, lo:hi] == words[lo:hi]).all(axis=1)
            continue
        # Compare 8 bytes at a time; the last word overlaps the previous one.
        for at in list(range(lo, hi - 7, 8)) + ([hi - 8] if (hi - lo) % 8 else []):
            ok &= rows[:, at:at + 8].view('<u8')[:, 0] == words[at:at + 8].view('<u8')[0]
    return ok


def _decode_groups(rows, layout_of, decode_fast, decode_slow):
    """
    Decode rows of one length: fast for rows sharing a verified template, slow for the rest.

    Returns a list of (row indices, decoded dict) pieces and the number of undecodable rows.
    """
    pieces = []
    remaining = np.arange(rows.shape[0])
    for _ in range(4):
        if not remaining.size:
            break
        template = np.asarray(rows[remaining[0]])
        try:
            layout = layout_of(template.tobytes())
        except (ValueError, UnicodeDecodeError, struct.error):
            layout = None
        if layout is None:
            break
        sub = rows[remaining]
        match = _matching(sub, template, layout[0])
        pieces.append((remaining[match], decode_fast(sub[match], layout)))
        remaining = remaining[~match]
    bad = 0
    for index in remaining:
        try:
            pieces.append((np.array([index]), decode_slow(bytes(rows[index]))))
        except Exception:  # noqa: B902 - any failure of the deserializer means a damaged message
            bad += 1
    return pieces, bad


def _bad_warning(warnings, bad, label):
    if bad:
        warnings.append(f'{bad} {label} message(s) could not be decoded (damaged), skipped')


def _js_layout(buf):
    blocks, names = _joint_state_layout(buf)
    variable = [(4, 12)] + [(off, off + 8 * n) for off, n in blocks if n]
    return variable, blocks, names


def _js_fast(rows, layout):
    _, blocks, names = layout
    values = [_columns(rows, off, n) for off, n in blocks]
    return {'t': _stamps(rows), 'names': names, 'arrays': values}


def _js_slow(data):
    msg = typestore().deserialize_cdr(data, JOINT_STATE)
    stamp = msg.header.stamp
    names = tuple(msg.name)
    arrays = [np.asarray(a, dtype=np.float64).reshape(1, -1)
              for a in (msg.position, msg.velocity, msg.effort)]
    return {'t': np.array([stamp.sec + stamp.nanosec * 1e-9]), 'names': names, 'arrays': arrays}


def _vec_layout(buf):
    off = _vectors_layout(buf)
    return [(4, 12), (off, off + 48)], off


def _vec_fast(rows, layout):
    values = _columns(rows, layout[1], 6)
    return {'t': _stamps(rows), 'linear': values[:, :3], 'angular': values[:, 3:]}


def _vec_slow_for(msgtype):
    member = 'twist' if msgtype == TWIST_STAMPED else 'accel'

    def slow(data):
        msg = typestore().deserialize_cdr(data, msgtype)
        body = getattr(msg, member)
        stamp = msg.header.stamp
        lin, ang = body.linear, body.angular
        return {'t': np.array([stamp.sec + stamp.nanosec * 1e-9]),
                'linear': np.array([[lin.x, lin.y, lin.z]]),
                'angular': np.array([[ang.x, ang.y, ang.z]])}
    return slow


def decode_joint_states(batches, warnings=None):
    """
    Decode JointState CDR payloads into arrays (fast path described in the module docstring).

    Parameters
    ----------
    batches : iterable of (log_times, rows)
        ``log_times`` int64 (n,) ns and ``rows`` uint8 (n, L) equal-length CDR payloads, or
        ``rows`` a list of ``bytes`` of any lengths.
    warnings : list, optional
        Receives a line per group of undecodable (damaged) messages.

    Returns
    -------
    JointStates or None
        The series sorted by stamp; None if nothing decoded.

    """
    warnings = [] if warnings is None else warnings
    pieces = []
    bad = 0
    for log_times, rows in _as_row_batches(batches):
        decoded_groups, failed = _decode_groups(rows, _js_layout, _js_fast, _js_slow)
        bad += failed
        for index, decoded in decoded_groups:
            if index.size:
                pieces.append((log_times[index], decoded))
    _bad_warning(warnings, bad, 'joint_states')
    if not pieces:
        return None
    names = next((d['names'] for _, d in pieces if set(JOINT_NAMES) <= set(d['names'])),
                 pieces[0][1]['names'])
    columns = {name: i for i, name in enumerate(names)}
    t = np.concatenate([d['t'] for _, d in pieces])
    log_time = np.concatenate([lt for lt, _ in pieces])
    out = []
    for k in range(3):
        parts = []
        for _, decoded in pieces:
            values = decoded['arrays'][k]
            if decoded['names'] != names or values.shape[1] != len(names):
                mapped = np.full((values.shape[0], len(names)), np.nan)
                for j, name in enumerate(decoded['names']):
                    if name in columns and j < values.shape[1]:
                        mapped[:, columns[name]] = values[:, j]
                values = mapped
            parts.append(values)
        out.append(np.concatenate(parts))
    order = _order(t, log_time)
    return JointStates(t[order], names, out[0][order], out[1][order], out[2][order],
                       log_time[order])


def decode_stamped_vectors(batches, msgtype, warnings=None):
    """
    Decode TwistStamped or AccelStamped CDR payloads into arrays.

    Parameters
    ----------
    batches : iterable of (log_times, rows)
        As for :func:`decode_joint_states`.
    msgtype : str
        :data:`TWIST_STAMPED` or :data:`ACCEL_STAMPED`.
    warnings : list, optional
        Receives a line per group of undecodable (damaged) messages.

    Returns
    -------
    StampedVectors or None
        The series sorted by stamp; None if nothing decoded.

    """
    warnings = [] if warnings is None else warnings
    label = msgtype.rsplit('/', 1)[-1]
    pieces = []
    bad = 0
    for log_times, rows in _as_row_batches(batches):
        decoded_groups, failed = _decode_groups(rows, _vec_layout, _vec_fast,
                                                _vec_slow_for(msgtype))
        bad += failed
        for index, decoded in decoded_groups:
            if index.size:
                pieces.append((log_times[index], decoded))
    _bad_warning(warnings, bad, label)
    if not pieces:
        return None
    t = np.concatenate([d['t'] for _, d in pieces])
    log_time = np.concatenate([lt for lt, _ in pieces])
    order = _order(t, log_time)
    linear = np.concatenate([d['linear'] for _, d in pieces])[order]
    angular = np.concatenate([d['angular'] for _, d in pieces])[order]
    return StampedVectors(t[order], linear, angular, log_time[order])


def _order(t, log_time):
    """Return the sort order by (stamp, log time), skipping the sort when already sorted."""
    if t.size < 2 or (np.all(t[1:] > t[:-1])):
        return slice(None)
    return np.lexsort((log_time, t))


def _as_row_batches(batches):
    for log_times, rows in batches:
        if isinstance(rows, np.ndarray):
            yield np.asarray(log_times, dtype=np.int64), rows
        else:
            sink = _Sink(lambda topic, msgtype: True)
            sink.add_list('', '', log_times, list(rows))
            for _, _, lt, r in sink.batches:
                yield lt, r


# --------------------------------------------------------------------------------------------
# Public readers


def _pick(topics, suffix, msgtype):
    """Choose the topic named like ``suffix`` (``/suffix`` preferred) with the given type."""
    names = [t for t, ty in topics.items() if ty == msgtype
             and (t.strip('/') == suffix or t.endswith('/' + suffix))]
    names.sort(key=lambda t: (t.strip('/') != suffix, len(t), t))
    return names[0] if names else None


def _params_of(layout, sinks, warnings):
    texts = []
    if layout.metadata is not None:
        custom = layout.metadata.get('custom_data') or {}
        if isinstance(custom, dict) and PARAMS_KEY in custom:
            texts.append((layout.path / 'metadata.yaml', custom[PARAMS_KEY]))
    for path, sink in zip(layout.files, sinks):
        if texts:
            break
        if sink.metadata_text:
            try:
                custom = (yaml.safe_load(sink.metadata_text) or {}).get('custom_data') or {}
            except (yaml.YAMLError, AttributeError):
                continue
            if isinstance(custom, dict) and PARAMS_KEY in custom:
                texts.append((path, custom[PARAMS_KEY]))
    if not texts and layout.path.is_dir() and (layout.path / 'params.yaml').is_file():
        # The recorder's ROS-layout copy (``node: ros__parameters: {model: {...}}``).
        try:
            tree = yaml.safe_load((layout.path / 'params.yaml').read_text())
            node = next(iter(tree.values()))['ros__parameters']
            return _flatten(node), None
        except (OSError, yaml.YAMLError, AttributeError, KeyError, TypeError, StopIteration):
            warnings.append(f'{layout.path / "params.yaml"}: unreadable, run parameters unknown')
    if not texts:
        return None, None
    path, text = texts[0]
    try:
        return params_from_yaml(text), text
    except BagError as error:
        warnings.append(f'{path}: {error}')
        return None, text


def _flatten(tree, prefix=''):
    flat = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            flat.update(_flatten(value, name + '.'))
        else:
            flat[name] = value
    return flat


def _collect_warnings(layout, sinks):
    warnings = list(layout.warnings)
    for sink in sinks:
        warnings.extend(sink.warnings)
    if len(warnings) > _MAX_WARNINGS:
        warnings = warnings[:_MAX_WARNINGS] + [f'... and {len(warnings) - _MAX_WARNINGS} more']
    return warnings


def read_bag(path, require_joint_states=True):
    """
    Read a head-neck run from a bag: joint states, head kinematics and run parameters.

    Parameters
    ----------
    path : str or pathlib.Path
        A bag folder (``metadata.yaml`` plus one or more segment files), its metadata.yaml, or
        a single ``.mcap`` / ``.db3`` file.
    require_joint_states : bool
        Raise BagError when the bag has no decodable ``joint_states``.

    Returns
    -------
    Bag
        The decoded series (``head_twist`` / ``head_accel`` None when absent) and warnings.

    Raises
    ------
    BagError
        Missing path, not a bag, an unreadable file, or no joint states.

    """
    layout = _locate(path)

    def wanted(topic, msgtype):
        name = topic.strip('/').rsplit('/', 1)[-1]
        return (msgtype == JOINT_STATE and name == 'joint_states') \
            or (msgtype == TWIST_STAMPED and name == 'head_twist') \
            or (msgtype == ACCEL_STAMPED and name == 'head_accel')

    sinks = _scan(layout, wanted)
    topics = {}
    for sink in sinks:
        for topic, msgtype in sink.topics.items():
            topics.setdefault(topic, msgtype)
    warnings = _collect_warnings(layout, sinks)
    counts = {}
    for sink in sinks:
        for topic, _, log_times, _ in sink.batches:
            counts[topic] = counts.get(topic, 0) + len(log_times)

    def batches_of(topic):
        return [(lt, rows) for sink in sinks for tp, _, lt, rows in sink.batches if tp == topic]

    decode_warnings = []
    js_topic = _pick(topics, 'joint_states', JOINT_STATE)
    joint_states = None
    if js_topic is not None:
        joint_states = decode_joint_states(batches_of(js_topic), decode_warnings)
    twist_topic = _pick(topics, 'head_twist', TWIST_STAMPED)
    accel_topic = _pick(topics, 'head_accel', ACCEL_STAMPED)
    head_twist = head_accel = None
    if twist_topic is not None:
        head_twist = decode_stamped_vectors(batches_of(twist_topic), TWIST_STAMPED,
                                            decode_warnings)
    if accel_topic is not None:
        head_accel = decode_stamped_vectors(batches_of(accel_topic), ACCEL_STAMPED,
                                            decode_warnings)
    warnings.extend(f'{layout.path}: {w}' for w in decode_warnings)
    if require_joint_states and joint_states is None:
        where = '; '.join(warnings[:1])
        if js_topic is None:
            problem = 'no joint_states topic (sensor_msgs/msg/JointState)'
        else:
            problem = f'no readable message on {js_topic}'
        raise BagError(f'{layout.path}: {problem}' + (f' [{where}]' if where else ''))
    params, _ = _params_of(layout, sinks, warnings)
    return Bag(layout.path, layout.storage, layout.files, topics, counts, params, joint_states,
               head_twist, head_accel, warnings)


def read_raw(path, topics=None):
    """
    Read the raw messages of a bag, surviving damage (what ``bag recover`` rewrites).

    Parameters
    ----------
    path : str or pathlib.Path
        A bag folder (with or without metadata.yaml), or a single storage file.
    topics : collection of str, optional
        Topics to keep (all when None).

    Returns
    -------
    RawBag
        Topics seen (topic -> type), the messages sorted by log time, the stored parameter
        YAML text and the warnings.

    Raises
    ------
    BagError
        Missing path, not a bag, or an unreadable file.

    """
    layout = _locate(path)
    keep = None if topics is None else {t.strip('/') for t in topics}

    def wanted(topic, msgtype):
        return bool(msgtype) and (keep is None or topic.strip('/') in keep)

    sinks = _scan(layout, wanted)
    seen = {}
    messages = []
    for sink in sinks:
        for topic, msgtype in sink.topics.items():
            seen.setdefault(topic, msgtype)
        for topic, msgtype, log_times, rows in sink.batches:
            messages.extend(RawMessage(topic, msgtype, int(lt), row.tobytes())
                            for lt, row in zip(log_times, rows))
    messages.sort(key=lambda m: m.log_time)
    warnings = _collect_warnings(layout, sinks)
    _, text = _params_of(layout, sinks, warnings)
    return RawBag(layout.path, layout.storage, layout.files, seen, messages, text, warnings)
