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
The soak benchmark for 60 s, in CI: nothing lost, the envelope, memory.

Runs ``test/benchmarks/bench_soak.py --duration 60 --input-rate 250`` (real
shaper node, relay, sender and retuner processes; moves, a retune every
0.5 s, keep_travel on) and asserts its figures. Every reader and writer on
the way is deep enough that a descheduled process loses nothing: the
sender's writers and the receiver's readers hold 10000 messages, the node
(input_queue_depth) and the relay ten seconds of input (at a load of
16-20 on 2 cores the node falls up to ~1 s of input behind for seconds;
with depth 10 it lost 402 of 15000 inputs at load 14, with 250 one).
250 Hz keeps the CI's CPU share small.
Latency is the benchmark's to print, not CI's.

The travel is not asserted here. The keeper promises travel so far + debt
= unshaped travel, the debt paid in a later move when a move cannot pay it
(retunes every 0.5 s keep the stream from settling on a 2.5 s plateau), so
per move the two differ by the debt carried in and out, which the stream
does not show; and outputs held between their stamps resolve travel only to
about sum |change| x output interval. The exact check (1e-9) is
test/test_travel.py, which integrates the shaped output between its
breakpoints; the benchmark prints the per-move figures.
"""
import json
import os
import pathlib
import signal
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.ros]
BENCH = pathlib.Path(__file__).resolve().parent / 'benchmarks' / 'bench_soak.py'


@pytest.fixture(scope='module')
def soak(tmp_path_factory):
    out = tmp_path_factory.mktemp('soak') / 'soak.json'
    # Its own process group: on a timeout its node, relay and sender go too.
    proc = subprocess.Popen([sys.executable, str(BENCH), '--duration', '60', '--warmup', '15',
                             '--input-rate', '250', '--json', str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=240)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            stdout, stderr = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            stdout, stderr = proc.communicate()
    assert out.exists(), stdout[-3000:] + stderr[-3000:]
    print(stdout)
    return json.loads(out.read_text())


def test_soak_loses_nothing(soak):
    assert soak['first_sequence_is_1'] and soak['sequence_gaps'] == 0, soak
    assert soak['lost'] == 0 and soak['unanswered'] == 0, soak
    # One request every 0.5 s, or on the last one's answer if the design took longer.
    retunes = soak['retunes']
    assert retunes['answered'] >= 60 and retunes['accepted'] == retunes['answered'], retunes


def test_soak_output_stays_in_the_envelope(soak):
    assert soak['envelope_worst_excess'] <= 1e-9, soak['envelope_worst_excess']


def test_soak_node_memory_does_not_grow(soak):
    assert soak['rss_growth_mb'] < 5.0, (soak['rss_start_kb'], soak['rss_end_kb'])
