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


"""Test doubles shared by the tests of the ROS-free node rules."""


class FakeClock:
    """A wall clock (a callable returning seconds) that moves only when told: ``clock.now``."""

    def __init__(self, start=100.0):
        self.now = start

    def __call__(self):
        return self.now
