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
Head-neck impact dynamics: model, DTM solver, ROS 2 nodes and bag analysis.

The Python API (README "Python API") is imported on first use, so that ``import headneck_ros``
loads nothing heavy: ``headneck_ros.simulate`` (:func:`headneck_ros.api.simulate`) and
``headneck_ros.sweep`` (:func:`headneck_ros.sweep_engine.sweep`).
"""

import importlib

_LAZY = {
    'simulate': 'headneck_ros.api',
    'sweep': 'headneck_ros.sweep_engine',
}
"""Public name -> the module that defines it, imported at the first access (PEP 562)."""


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted([*globals(), *_LAZY])
