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
Reading head-neck runs from rosbag2 bags (MCAP and sqlite3): decoded series or raw messages.

:func:`read_bag` decodes ``joint_states``, ``head_twist``, ``head_accel`` and ``neck_load``
into numpy arrays (:mod:`headneck_ros.bag.decode`); :func:`read_raw` returns the serialised
messages of chosen topics (what the applied-load analysis reads, and copies rewrite). Both accept
a bag folder, its ``metadata.yaml`` or a single storage file (:mod:`headneck_ros.bag.locate`) and
survive damage (:mod:`headneck_ros.bag.storage_scan`): a missing path, a folder that is not a
bag, an empty or unreadable file, or a bag without the required topic raises
:class:`~headneck_ros.errors.BagError` with a one-line message naming the file; a file readable
up to a damaged point gives what was read and a warning saying where the reading stopped.

Run parameters: rosbags 0.11.9 writes ``custom_data`` into ``metadata.yaml`` and into the
metadata embedded in each storage file (MCAP metadata record ``rosbag2``, sqlite3 ``metadata``
table); its ``Reader`` has no public accessor, so both places are read here, then the
recorder's ``params.yaml``.
"""

from dataclasses import dataclass, field
from pathlib import Path

from headneck_ros import param_files
from headneck_ros.bag.common import (ACCEL_STAMPED, custom_params_text, JOINT_STATE,
                                     METADATA_FILE, PARAMS_FILE, params_from_yaml,
                                     parse_metadata, RawMessage, TWIST_STAMPED,
                                     WRENCH_STAMPED)
from headneck_ros.bag.decode import (decode_joint_states, decode_stamped_vectors, JointStates,
                                     StampedVectors)
from headneck_ros.bag.locate import locate
from headneck_ros.bag.storage_scan import scan
from headneck_ros.errors import BagError, HeadneckError

_MAX_WARNINGS = 20


@dataclass
class Bag:
    """
    What :func:`read_bag` read from one bag.

    ``topics`` maps each topic to its message type, ``counts`` to the number of its messages
    found in the storage files (every topic, decoded or not; absent if it could not be counted);
    ``params`` is the run's flat parameter dict (None if the bag has none); ``warnings`` lists
    damage found (one line each, naming the file and where reading stopped). ``neck_load``
    holds the upper-neck load (force: shear x, axial z; torque y: moment).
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
    neck_load: StampedVectors | None = None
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


def _pick(topics, suffix, msgtype):
    """Choose the topic named like ``suffix`` (``/suffix`` preferred) with the given type."""
    names = [t for t, ty in topics.items() if ty == msgtype
             and (t.strip('/') == suffix or t.endswith('/' + suffix))]
    names.sort(key=lambda t: (t.strip('/') != suffix, len(t), t))
    return names[0] if names else None


def _params_of(layout, sinks, warnings):
    """Return (flat params or None, their YAML text or None) of a scanned bag."""
    texts = []
    if layout.metadata is not None:
        text = custom_params_text(layout.metadata)
        if text is not None:
            texts.append((layout.path / METADATA_FILE, text))
    for path, sink in zip(layout.files, sinks):
        if texts:
            break
        if sink.metadata_text:
            try:
                text = custom_params_text(parse_metadata(sink.metadata_text))
            except BagError:
                continue
            if text is not None:
                texts.append((path, text))
    params_file = layout.path / PARAMS_FILE
    if not texts and layout.path.is_dir() and params_file.is_file():
        try:
            return param_files.read_file(params_file, node=None), None
        except HeadneckError:
            warnings.append(f'{params_file}: unreadable, run parameters unknown')
    if not texts:
        return None, None
    path, text = texts[0]
    try:
        return params_from_yaml(text), text
    except BagError as error:
        warnings.append(f'{path}: {error}')
        return None, text


def _collect_warnings(layout, sinks):
    warnings = list(layout.warnings)
    for sink in sinks:
        warnings.extend(sink.warnings)
    if len(warnings) > _MAX_WARNINGS:
        warnings = warnings[:_MAX_WARNINGS] + [f'... and {len(warnings) - _MAX_WARNINGS} more']
    return warnings


def _topics_of(sinks):
    topics = {}
    for sink in sinks:
        for topic, msgtype in sink.topics.items():
            topics.setdefault(topic, msgtype)
    return topics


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
        The decoded series (``head_twist``, ``head_accel``, ``neck_load`` None when absent)
        and warnings.

    Raises
    ------
    BagError
        Missing path, not a bag, an unreadable file, or no joint states.

    """
    layout = locate(path)

    def wanted(topic, msgtype):
        name = topic.strip('/').rsplit('/', 1)[-1]
        return (msgtype == JOINT_STATE and name == 'joint_states') \
            or (msgtype == TWIST_STAMPED and name == 'head_twist') \
            or (msgtype == ACCEL_STAMPED and name == 'head_accel') \
            or (msgtype == WRENCH_STAMPED and name == 'neck_load')

    sinks = scan(layout, wanted)
    topics = _topics_of(sinks)
    warnings = _collect_warnings(layout, sinks)
    # Every topic's messages, decoded or not (the scan counts what it skips too); a topic
    # whose count could not be had (a damaged sqlite3 file) is left out.
    counts = {}
    for sink in sinks:
        for topic, number in sink.counts.items():
            counts[topic] = counts.get(topic, 0) + number

    def batches_of(topic):
        return [(lt, rows) for sink in sinks for tp, _, lt, rows in sink.batches if tp == topic]

    decode_warnings = []
    js_topic = _pick(topics, 'joint_states', JOINT_STATE)
    joint_states = None
    if js_topic is not None:
        joint_states = decode_joint_states(batches_of(js_topic), decode_warnings)
    series = {}
    for name, msgtype in (('head_twist', TWIST_STAMPED), ('head_accel', ACCEL_STAMPED),
                          ('neck_load', WRENCH_STAMPED)):
        topic = _pick(topics, name, msgtype)
        series[name] = None if topic is None else decode_stamped_vectors(
            batches_of(topic), msgtype, decode_warnings)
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
               series['head_twist'], series['head_accel'], series['neck_load'], warnings)


def read_raw(path, topics=None):
    """
    Read the serialised messages of a bag, surviving damage (for the applied-load analysis).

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
    layout = locate(path)
    keep = None if topics is None else {t.strip('/') for t in topics}

    def wanted(topic, msgtype):
        return bool(msgtype) and (keep is None or topic.strip('/') in keep)

    sinks = scan(layout, wanted)
    messages = [RawMessage(topic, msgtype, int(lt), row.tobytes())
                for sink in sinks for topic, msgtype, log_times, rows in sink.batches
                for lt, row in zip(log_times, rows)]
    messages.sort(key=lambda m: m.log_time)
    warnings = _collect_warnings(layout, sinks)
    _, text = _params_of(layout, sinks, warnings)
    return RawBag(layout.path, layout.storage, layout.files, _topics_of(sinks), messages, text,
                  warnings)
