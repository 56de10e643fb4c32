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
Storage files of a multi-file bag and the ``metadata.yaml`` (rosbag2 version 9) listing them.

A storage file is written by a rosbags ``Writer`` on a sub-bag folder (rosbags writes a bag
folder, not a file); when it closes, its storage file is moved (``os.replace``) to its final
name in the bag folder and the sub-bag removed (:class:`SegmentFile`). :func:`write_metadata`
rewrites ``metadata.yaml`` atomically (temporary file + ``os.replace``), so a reader sees
either the old or the new list, never a partial file.
"""

from dataclasses import dataclass, field
import os
from pathlib import Path
import shutil
import time

from headneck_ros.bag.common import METADATA_FILE, replace_text, STORAGES, SUFFIXES
from rosbags.rosbag2 import Writer
import yaml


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


class SegmentFile:
    """
    A storage file being written: a rosbags Writer on the sub-bag ``subdir``.

    Parameters
    ----------
    subdir : pathlib.Path
        Sub-bag folder to create (it must not exist).
    final : pathlib.Path
        Where the storage file goes on :meth:`close`.
    storage : str
        ``'mcap'`` or ``'sqlite3'``.
    topics : list of TopicInfo
        Topics to add now; topic ids are their indices.
    custom : dict, optional
        Custom data (str to str) of the file's metadata.

    """

    def __init__(self, subdir, final, storage, topics, custom=None):
        self.subdir = Path(subdir)
        self.final = Path(final)
        self.suffix = SUFFIXES[storage]
        self.writer = Writer(self.subdir, version=9, storage_plugin=STORAGES[storage])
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
        """Add the connection of topic id ``tid`` (a TopicInfo), once."""
        # A topic registered while a segment opens is added by both paths; once is enough.
        if tid in self.connections:
            return
        self.connections[tid] = self.writer.add_connection(
            topic.name, topic.msgtype, msgdef=topic.msgdef, rihs01=topic.rihs01)

    def write(self, tid, topic, timestamp, data):
        """Write the CDR ``data`` of topic id ``tid`` (name ``topic``) at ``timestamp`` (ns)."""
        self.writer.write(self.connections[tid], timestamp, data)
        self.info.add(topic, timestamp)
        self.size += len(data)

    def close(self):
        """
        Close the writer and move the storage file to its final name.

        Returns
        -------
        SegmentInfo
            The file's name, time span and message counts.

        """
        self.writer.close()
        os.replace(self.subdir / (self.subdir.name + self.suffix), self.final)
        shutil.rmtree(self.subdir)
        return self.info


def write_metadata(folder, storage, topics, segments, custom=None):
    """
    Write a bag folder's ``metadata.yaml`` (rosbag2 format version 9) atomically.

    Parameters
    ----------
    folder : str or pathlib.Path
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
    replace_text(Path(folder) / METADATA_FILE, text)
