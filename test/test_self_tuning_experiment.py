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
crane-experiment --moves / --auto-tune / --hoist: the tuner in the loop, on topics.

Everything real: shaper node, crane with camera, tracker and shaper_tuner as
processes under simulated time; the residual is measured by the camera.
"""
import json
import subprocess
import sys

from crane_sim.dynamics import natural_frequency_hz
from crane_sim.experiment import main
from node_harness import ROOT
import pytest

pytestmark = pytest.mark.ros


@pytest.mark.parametrize('argv, text', [
    (['--shaper', 'zv', '--lengths', '0.5', '--moves', '0'], '--moves must be >= 1'),
    (['--shaper', 'zv', '--lengths', '0.5', '--hoist', '5'], 'cable length 5 m is outside'),
])
def test_bad_session_flags_are_one_line_errors(argv, text, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and text in err[0]


def run_cli(*argv, timeout=400):
    res = subprocess.run([sys.executable, '-m', 'crane_sim.experiment', *argv, '--json'],
                         cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout)


@pytest.mark.slow
def test_auto_tune_identifies_on_move_1_and_shapes_the_next_moves_at_it(tmp_path):
    plot = tmp_path / 'tuned.png'
    length = 1.2
    rows = run_cli('--shaper', 'zv', '--lengths', str(length), '--trials', '1', '--moves', '3',
                   '--auto-tune', '--plot', str(plot))
    f = natural_frequency_hz(length)
    assert [r['move'] for r in rows] == [1, 2, 3]
    assert all(r['auto_tune'] for r in rows)
    first, *later = rows
    assert first['shaper_frequency_hz'] == 0.74
    assert first['measured_vibration'] > 30.0            # 0.74 Hz ZV on a 0.455 Hz crane
    assert abs(first['estimated_frequency_hz'] / f - 1) < 0.01
    for r in later:
        assert abs(r['shaper_frequency_hz'] / f - 1) < 0.01
        assert r['measured_vibration'] < 2.0
        assert abs(r['measured_vibration'] - r['theoretical_vibration']) < 2.0
    assert plot.stat().st_size > 10_000


@pytest.mark.slow
def test_moves_without_the_tuner_keep_the_shaper():
    rows = run_cli('--shaper', 'zv', '--lengths', '1.0', '--trials', '1', '--moves', '2')
    assert [r['move'] for r in rows] == [1, 2]
    for r in rows:
        assert r['shaper_frequency_hz'] == 0.74 and r['estimated_frequency_hz'] is None
        assert not r['auto_tune']
        assert r['measured_vibration'] == pytest.approx(r['theoretical_vibration'], abs=2.0)


@pytest.mark.slow
def test_hoisting_the_scheduled_shaper_beats_the_fixed_one():
    from crane_sim.analysis import parse_spec
    from crane_sim.rig import Rig
    from crane_sim.tuning_session import run_session
    with Rig(log=lambda msg: None) as rig:
        rows = run_session(rig, [(parse_spec('zv'), True), (parse_spec('zv'), False)], [0.5],
                           moves=2, hoist_to=1.3, log=lambda msg: None)
    tuned = [r for r in rows if r['auto_tune']]
    fixed = [r for r in rows if not r['auto_tune']]
    assert len(tuned) == len(fixed) == 2
    for r in rows:
        assert r['length_at_move_m'] == pytest.approx(1.3, abs=0.01)
    for r in tuned:
        f = natural_frequency_hz(r['length_at_move_m'])
        assert abs(r['shaper_frequency_hz'] / f - 1) < 0.01
        assert r['measured_vibration'] < 5.0
    worst_tuned = max(r['measured_vibration'] for r in tuned)
    assert worst_tuned < min(r['measured_vibration'] for r in fixed) / 3.0
    assert all(r['shaper_frequency_hz'] == 0.74 for r in fixed)
