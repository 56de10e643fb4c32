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
Errors of the package, in one place.

Every error a user can cause (a bad parameter, load, file or argument) is a ``HeadneckError``;
the command line prints its message on one line and exits non-zero, nodes reject the input with
it. Anything else is a bug and keeps its traceback.
"""


class HeadneckError(Exception):
    """Base class of the errors a user can cause."""


class ParameterError(HeadneckError, ValueError):
    """A model, solver or node parameter is out of its accepted range."""

    def __init__(self, name, value, accepted):
        super().__init__(f'parameter {name}={value!r} is invalid: expected {accepted}')
        self.name = name
        self.value = value
        self.accepted = accepted


class LoadError(HeadneckError, ValueError):
    """A load (impact, forcing, activation, head load) is malformed."""


class BagError(HeadneckError):
    """A bag cannot be read, written or recovered."""
