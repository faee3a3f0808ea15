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

"""Run a benchmark's own code against another checkout of the library, in a subprocess."""
import os
import pathlib
import subprocess
import sys

#: ``test/``: as the working directory of ``python -m benchmarks.x`` it puts
#: the benchmarks on the path, and no checkout's package.
TEST_DIR = pathlib.Path(__file__).resolve().parents[1]


def run_in_checkout(checkout, argv, cwd=TEST_DIR):
    """
    Run ``python argv...`` with `checkout` first on PYTHONPATH; return its stdout.

    The benchmarks compare this checkout with an older one in the same run
    (same machine, same load): each side imports its own library. A
    benchmark runs itself there as ``['-m', 'benchmarks.bench_x', ...]``.
    """
    env = dict(os.environ, PYTHONPATH=os.path.abspath(checkout))
    return subprocess.run([sys.executable, *argv], env=env, cwd=cwd, capture_output=True,
                          text=True, check=True).stdout
