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
The soak benchmark in CI: nothing lost, the envelope, exact travel, the debt paid, memory.

Runs ``python -m benchmarks.bench_soak --duration 40 --input-rate 250`` (real
shaper node, relay, sender and retuner processes; four 10.5 s moves with a
retune every 0.5 s, keep_travel on, then a settle tail of four moves
without retunes) and asserts its figures. Every reader and writer on
the way is deep enough that a descheduled process loses nothing: the
sender's writers and the receiver's readers hold 10000 messages, the node
(input_queue_depth) and the relay ten seconds of input (at a load of
16-20 on 2 cores the node falls up to ~1 s of input behind for seconds;
with depth 10 it lost 402 of 15000 inputs at load 14, with 250 one).
250 Hz keeps the CI's CPU share small.
Latency is the benchmark's to print, not CI's.

The travel is checked exactly, from the node's own stream: its outputs are
stamped with the node time they were evaluated at and name the input they
follow, and /diagnostics gives each retune's activation time, so the
benchmark replays the node's events (inputs, timer outputs, retunes in
their place) through the library's CommandStream. Every published output
must be the replay's at its stamp (1e-12 x speed: the node's seconds and
the replay's differ by the rounding of an unknown epoch), and the replay's
output, integrated exactly between events, plus the keeper's debt must be
the input's travel (as the node held it) at every move boundary to 1e-9 of
the move, and a move that starts and ends without debt must keep its own.
The settle tail gives the keeper the moves it needs to pay what the
retunes left owing (each move pays up to 0.4 m): at the node's last output
the total travel out must be the total travel in, to 1e-9 of a move, with
no debt left (1e-12 m).
"""
import json
import os
import pathlib
import signal
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.ros]
TEST_DIR = pathlib.Path(__file__).resolve().parent


@pytest.fixture(scope='module')
def soak(tmp_path_factory):
    out = tmp_path_factory.mktemp('soak') / 'soak.json'
    # Its own process group: on a timeout its node, relay and sender go too.
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(TEST_DIR.parent), str(TEST_DIR)] + [p for p in [os.environ.get('PYTHONPATH')] if p]))
    proc = subprocess.Popen([sys.executable, '-m', 'benchmarks.bench_soak', '--duration', '40',
                             '--warmup', '15', '--input-rate', '250', '--json', str(out)],
                            cwd=TEST_DIR.parent, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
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
    assert soak['lost'] == 0 and soak['answered_in_order'], soak
    # One request every 0.5 s, or on the last one's answer if the design took longer,
    # for the 42 s of retuned moves less the 2 s the retuner stops before the tail.
    retunes = soak['retunes']
    assert retunes['answered'] >= 40 and retunes['accepted'] == retunes['answered'], retunes


def test_soak_every_output_is_the_librarys_at_its_stamp(soak):
    off = (soak.get('replay_worst_abs'), soak.get('replay_worst_at'))
    assert soak['replay_ok'], soak.get('replay_skipped', off)
    assert soak['replay_worst_abs'] <= 1e-12 * 0.4, soak['replay_worst_abs']
    # Every retune the node latched was placed and replayed, none hidden.
    assert soak['retunes_replayed'] == soak['designs_accepted'] >= soak['retunes']['accepted']
    assert soak['activation_ties'] == 0


def test_soak_keeps_the_travel_exactly(soak):
    moves = soak['travel']
    assert len(moves) == 8, moves                # four retuned, four in the tail
    for m, _, travel_in, travel_out, debt, err, debt_free_err in moves:
        # travel out + debt = travel in at every move end, per move where it owes nothing
        assert err <= 1e-9, (m, travel_in, travel_out, debt)
        assert debt_free_err is None or debt_free_err <= 1e-9, (m, travel_in, travel_out)
    assert soak['travel_ok']


def test_soak_pays_its_debt_in_the_tail_and_ends_where_commanded(soak):
    assert soak['retunes_in_tail'] == 0, soak['retunes_in_tail']
    # travel out = travel in over the whole soak, and nothing owed at the end
    assert soak['end_travel_rel'] <= 1e-9, (soak['total_travel_out'], soak['total_travel_in'])
    assert abs(soak['final_debt']) <= 1e-12, soak['final_debt']
    assert soak['tail_moves_taken'] is not None and soak['tail_moves_taken'] <= 4, soak['travel']
    print(f"debt paid in {soak['tail_moves_taken']} tail moves; largest debt carried "
          f"{soak['max_debt']:.3f} m")
    assert soak['tail_ok']


def test_soak_output_stays_in_the_envelope(soak):
    assert soak['envelope_worst_excess'] <= 1e-9, soak['envelope_worst_excess']


def test_soak_node_memory_does_not_grow(soak):
    assert soak['rss_growth_mb'] < 5.0, (soak['rss_start_kb'], soak['rss_end_kb'])
