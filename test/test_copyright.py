# Copyright 2026 The input_shaper_ros Authors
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
Every Python file carries the Apache-2.0 header (package.xml's licence).

The ament_python template runs ament_copyright here; it is not on PyPI, so
this checks the same header, the one ament_copyright's ``apache2`` licence
recognises, with plain pytest.
"""
from pathlib import Path
import re

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEADER = re.compile(
    r'(#!.*\n)?# Copyright \d{4}(-\d{4})? The input_shaper_ros Authors\n'
    r'#\n# Licensed under the Apache License, Version 2\.0 \(the "License"\);\n')


def _sources():
    for folder in ('input_shaper_ros', 'crane_sim', 'test'):
        yield from sorted((ROOT / folder).rglob('*.py'))
    yield ROOT / 'setup.py'


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright():
    missing = [str(p.relative_to(ROOT)) for p in _sources() if not HEADER.match(p.read_text())]
    assert not missing, 'No Apache-2.0 copyright header in:\n' + '\n'.join(missing)
    assert re.search(r'<license>Apache-2\.0</license>', (ROOT / 'package.xml').read_text())
