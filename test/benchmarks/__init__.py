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
The benchmarks, run from the repository root with ``test`` on the path.

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_shaper_node --quick

(``test`` on the path also gives them the tests' helpers, ``exact_travel``
and ``node_harness``; the repository root, first on the path under ``-m``,
gives this checkout's package.) :mod:`benchmarks.harness` holds what the
node benchmarks share.
"""
