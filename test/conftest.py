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
Fixtures shared by the test modules: private ROS domains.

Every test that starts ROS 2 processes runs them on a domain that nothing else on the machine
holds (headneck_ros.nodes.dds.reserve_domain: another test run, ``headneck demo`` or a
benchmark), with localhost-only discovery (test/ros_helpers.ros_env). A domain stays held until
the test run exits, so a node that outlives its test cannot meet the next test's nodes.
"""

from headneck_ros.nodes.dds import reserve_domain
import pytest

TEST_DOMAINS = (60, 150)
"""The tests' domains; ``headneck demo`` and the benchmarks take [150, 230)."""


@pytest.fixture(scope='module')
def module_domain():
    """Return a ROS domain for the nodes a test module starts once for all its tests."""
    return reserve_domain(*TEST_DOMAINS)


@pytest.fixture
def domain():
    """Return a ROS domain of this test's own."""
    return reserve_domain(*TEST_DOMAINS)
