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
Copyright and license header check.

ament_copyright has no PyPI wheel, so this is its check written out: every Python file of the
package, its tests, benchmarks and launch files starts with the project's copyright line and the
Apache-2.0 notice that package.xml declares.
"""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ['headneck_ros', 'test', 'bench', 'launch', 'setup.py']


def _python_files():
    for name in SOURCES:
        path = ROOT / name
        if path.is_file():
            yield path
        elif path.is_dir():
            yield from sorted(path.rglob('*.py'))


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright():
    missing = []
    for path in _python_files():
        head = path.read_text(encoding='utf-8')[:1000]
        if not head.startswith('# Copyright 20') or 'Apache License, Version 2.0' not in head:
            missing.append(str(path.relative_to(ROOT)))
    assert not missing, 'Files without the copyright and license header: ' + ', '.join(missing)
