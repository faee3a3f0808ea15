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
The ament_python template's flake8 check, with ament's settings.

flake8 checks files in a pool of forked processes. A process that has run
ROS tests (rclpy and the DDS threads loaded) must not fork: the child can
crash or hang. So the check runs in a fresh interpreter of its own.
"""
from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
RUN = ('import sys; from ament_flake8.main import main_with_errors; '
       'rc, errors = main_with_errors(argv=sys.argv[1:]); '
       'print(len(errors)); sys.exit(rc)')


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    paths = [str(ROOT / p) for p in ('input_shaper_ros', 'crane_sim', 'test', 'setup.py')]
    res = subprocess.run([sys.executable, '-c', RUN, *paths], cwd=ROOT, capture_output=True,
                         text=True, timeout=600)
    assert res.returncode == 0, \
        'Found code style errors / warnings:\n' + res.stdout[-20000:] + res.stderr[-5000:]
