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
The quick suite and the full one (``pytest --full``): how large a sweep or fuzz runs.

conftest sets :data:`FULL` from the command line before any test module is
imported, so a module may size its sweeps at import time.
"""

#: True under ``pytest --full`` (what CI runs): slow tests and full-size sweeps.
FULL = False


def size(full, quick):
    """Return `full` in the full suite, `quick` in the quick one (examples, requests, ...)."""
    return full if FULL else quick
