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
rosbag2 bags of head-neck runs (MCAP and sqlite3): reading, writing, recording, recovery.

Modules, each importable on its own:

==============  ==============================================================================
common          typestore, topic and type names, file names, metadata.yaml parsing, run
                parameters in custom_data and params.yaml
messages        message builders (JointState, Twist-, Accel-, WrenchStamped), CDR, definitions
cdr             fast numpy decoding of fixed-layout CDR payloads (layouts, template matching)
decode          CDR payloads -> JointStates / StampedVectors (cdr, else the rosbags decoder)
mcap_scan       one damage-tolerant MCAP record walk, for the reader and for recovery
locate          bag path -> storage files and metadata.yaml
storage_scan    storage files -> batches of payloads (MCAP via mcap_scan, sqlite3 tables,
                rosbags for compressed bags)
reader          :func:`read_bag` (decoded series), :func:`read_raw` (serialised messages)
segments        storage files of a multi-file bag and its metadata.yaml
writer          :func:`write_bag`, :class:`SegmentedBagWriter` (recordings in segments)
recover         :func:`recover_bag` (rebuild a bag after a killed recording)
==============  ==============================================================================

The public names are re-exported here.
"""

from headneck_ros.bag.common import (ACCEL_STAMPED, JOINT_STATE, load_params, params_from_yaml,
                                     PARAMS_KEY, params_yaml, RawMessage, TWIST_STAMPED,
                                     typestore, WRENCH_STAMPED, write_params_file)
from headneck_ros.bag.decode import (decode_joint_states, decode_stamped_vectors, JointStates,
                                     StampedVectors)
from headneck_ros.bag.messages import (accel_stamped, joint_state, message_definition,
                                       serialize, twist_stamped, wrench_stamped)
from headneck_ros.bag.reader import Bag, RawBag, read_bag, read_raw
from headneck_ros.bag.recover import FileReport, recover_bag, RecoveryReport
from headneck_ros.bag.segments import SegmentInfo, TopicInfo, write_metadata
from headneck_ros.bag.writer import (DEFAULT_SEGMENT_DURATION, DEFAULT_SEGMENT_SIZE,
                                     SegmentedBagWriter, write_bag)
from headneck_ros.params import JOINT_NAMES

__all__ = [
    'ACCEL_STAMPED', 'accel_stamped', 'Bag', 'decode_joint_states', 'decode_stamped_vectors',
    'DEFAULT_SEGMENT_DURATION', 'DEFAULT_SEGMENT_SIZE', 'FileReport', 'JOINT_NAMES',
    'JOINT_STATE', 'joint_state', 'JointStates', 'load_params', 'message_definition',
    'PARAMS_KEY', 'params_from_yaml', 'params_yaml', 'RawBag', 'RawMessage',
    'read_bag', 'read_raw', 'recover_bag', 'RecoveryReport', 'SegmentedBagWriter',
    'SegmentInfo', 'serialize', 'StampedVectors', 'TopicInfo', 'TWIST_STAMPED',
    'twist_stamped', 'typestore', 'WRENCH_STAMPED', 'wrench_stamped', 'write_bag',
    'write_metadata', 'write_params_file',
]
