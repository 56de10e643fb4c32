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
Launch the simulator and load_input nodes (ROS 2 installs only: needs the launch_ros package).

``ros2 launch headneck_ros headneck.launch.py [params_file:=FILE] [real_time_factor:=1.0]
[publish_clock:=false]``. The PyPI environment of ``make test`` has no launch_ros; there,
``headneck demo`` starts the same nodes as plain processes.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Return the simulator and load_input nodes with the parameter file of the package."""
    default_params = os.path.join(get_package_share_directory('headneck_ros'), 'config',
                                  'headneck.yaml')
    params_file = LaunchConfiguration('params_file')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS 2 parameter file of the simulator'),
        DeclareLaunchArgument('real_time_factor', default_value='1.0',
                              description='simulated s per wall s; 0 = as fast as possible'),
        DeclareLaunchArgument('publish_clock', default_value='false',
                              description='publish /clock on the simulation clock'),
        Node(package='headneck_ros', executable='simulator', name='simulator', output='screen',
             parameters=[params_file, {
                 'real_time_factor': LaunchConfiguration('real_time_factor'),
                 'publish_clock': LaunchConfiguration('publish_clock')}]),
        Node(package='headneck_ros', executable='load_input', name='load_input',
             output='screen'),
    ])
