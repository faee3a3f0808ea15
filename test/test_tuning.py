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
The self-tuner's logic in a closed loop without ROS: crane, camera, tracker, shaper, tuner.

The loop of the experiment, in one process: the tuner's retune requests
redesign the shaper that shapes the next move.
"""
import math

from crane_sim.dynamics import natural_frequency_hz
from input_shaper_ros.shapers import design_shaper
from input_shaper_ros.tuning import (RecordOutcome, RetuneRequest, SelfTuner, settings_from_values,
                                     TunerSettings)
import numpy as np
import pytest
from swing_records import RATE_HZ, SimulatedCrane, VELOCITY


class Loop:
    """Crane + camera + tracker feeding a SelfTuner whose retunes redesign a ZV shaper."""

    def __init__(self, length, damping=0.0, settings=TunerSettings(), seed=1,
                 frame_filter=None):
        self.sim = SimulatedCrane(length, damping, seed)
        self.tuner = SelfTuner(settings)
        self.shaper = design_shaper('zv', 0.74)
        self.tuner.set_shaper(0.74, 0.0)
        self.records, self.retunes = [], []
        self.frame_filter = frame_filter or (lambda frame: frame)
        self.accept = True

    def run(self, duration, camera=True):
        end = self.sim.t + duration
        while self.sim.k / RATE_HZ <= end + 1e-9:
            axes, frame = self.sim.sample(camera)
            self.tuner.add_axes(*axes)
            self._handle()
            if frame is not None:
                frame = self.frame_filter(frame)
            if frame is not None:
                self.tuner.add_frame(*frame)
                self._handle()

    def _handle(self):
        for out in self.tuner.step():
            if isinstance(out, RecordOutcome):
                self.records.append(out)
            else:
                assert isinstance(out, RetuneRequest)
                self.retunes.append((self.sim.t, out))
                if self.accept:
                    z = out.damping_ratio if out.damping_ratio is not None else \
                        self.shaper.damping_ratio
                    self.shaper = design_shaper('zv', out.frequency_hz, damping_ratio=z)
                self.tuner.retune_done(self.accept, '' if self.accept else 'refused in test')

    def move(self, settle=None):
        """Run a start or a stop of the bridge, shaped by the current shaper, then wait."""
        new = 0.0 if self.sim.level else VELOCITY
        self.sim.step_velocity(self.sim.t + 1.0 / RATE_HZ, new, self.shaper)
        n = len(self.records)
        deadline = self.sim.t + 30.0
        while len(self.records) == n and self.sim.t < deadline:
            self.run(0.5)
        assert len(self.records) == n + 1, 'the tuner closed no record'
        return self.records[-1]


@pytest.mark.parametrize('length', [0.38, 1.57])
@pytest.mark.opencv
def test_retunes_after_a_move_at_a_new_length_and_then_holds(length):
    loop = Loop(length, settings=TunerSettings(mode='identify'))
    loop.run(2.0)
    assert loop.records == [] and loop.retunes == []
    f = natural_frequency_hz(length)
    first = loop.move()
    assert first.estimate is not None, first.reason
    assert abs(first.estimate.frequency_hz / f - 1) < 0.01
    assert len(loop.retunes) == 1
    assert abs(loop.shaper.frequency_hz / f - 1) < 0.01
    assert loop.tuner.shaper[0] == pytest.approx(loop.shaper.frequency_hz)
    for _ in range(2):        # shaped at the estimate now: nothing to change
        rec = loop.move()
        assert rec.estimate is not None, rec.reason
        assert abs(rec.estimate.frequency_hz / f - 1) < 0.01
    assert len(loop.retunes) == 1
    assert loop.tuner.stats['retunes_done'] == 1


@pytest.mark.opencv
def test_a_damped_crane_gets_its_damping_ratio():
    loop = Loop(0.6, damping=0.05, settings=TunerSettings(mode='identify'))
    loop.run(1.5)
    rec = loop.move()
    assert abs(rec.estimate.damping_ratio - 0.05) < 0.01
    assert len(loop.retunes) == 1
    assert abs(loop.retunes[0][1].damping_ratio - 0.05) < 0.01
    assert loop.shaper.damping_ratio == pytest.approx(loop.retunes[0][1].damping_ratio)


@pytest.mark.opencv
def test_an_undamped_crane_gets_no_damping_ratio():
    loop = Loop(0.6, settings=TunerSettings(mode='identify'))
    loop.run(1.5)
    loop.move()
    assert loop.retunes[0][1].damping_ratio == 0.0


@pytest.mark.parametrize('fault', ['nan', 'missing', 'camera_off', 'gap'])
@pytest.mark.opencv
def test_bad_camera_data_never_retunes(fault):
    rng = np.random.default_rng(5)
    state = {'n': 0}

    def faulty(frame):
        state['n'] += 1
        t, x, y = frame
        if fault == 'nan' and state['n'] == 80:
            return (t, math.nan, y)
        if fault == 'missing' and rng.random() < 0.3:
            return None
        if fault == 'gap' and 70 <= state['n'] < 82:    # 0.4 s
            return None
        return frame

    loop = Loop(1.0, settings=TunerSettings(mode='both'), frame_filter=faulty)
    loop.run(1.5, camera=fault != 'camera_off')
    new = VELOCITY
    loop.sim.step_velocity(loop.sim.t + 0.02, new, loop.shaper)
    loop.run(12.0, camera=fault != 'camera_off')
    assert len(loop.records) == 1
    rec = loop.records[0]
    assert rec.estimate is None
    expected = {'nan': 'non-finite', 'missing': 'missing', 'camera_off': 'camera frames',
                'gap': 'gap'}[fault]
    assert expected in rec.reason
    assert loop.retunes == [] and loop.tuner.stats['refused'] == 1
    assert loop.tuner.shaper == (0.74, 0.0)


@pytest.mark.opencv
def test_a_refused_retune_keeps_the_shaper_and_is_counted():
    loop = Loop(1.0, settings=TunerSettings(mode='identify'))
    loop.accept = False
    loop.run(1.5)
    loop.move()
    assert len(loop.retunes) == 1 and loop.tuner.shaper == (0.74, 0.0)
    assert loop.tuner.stats['retunes_failed'] == 1
    assert loop.tuner.last_retune_error == 'refused in test'


@pytest.mark.opencv
def test_schedule_follows_the_hoist_rate_limited_and_lands_on_the_final_length():
    rate_hz = 2.0
    loop = Loop(0.5, settings=TunerSettings(mode='schedule', max_retune_rate_hz=rate_hz))
    loop.run(0.5)
    # Length unchanged since start: nothing scheduled (the shaper is as the user set it).
    assert loop.retunes == []
    loop.sim.set_hoist(loop.sim.t, 0.2)
    loop.run(4.0)
    loop.sim.set_hoist(loop.sim.t, 0.0)
    loop.run(2.0)
    length = loop.sim.crane.state.length
    assert length == pytest.approx(1.3, abs=0.02)
    times = np.array([t for t, _ in loop.retunes])
    assert len(times) >= 4
    assert np.all(np.diff(times) >= 1.0 / rate_hz - 1e-9)
    assert all(r.damping_ratio is None and 'scheduled' in r.why for _, r in loop.retunes)
    assert loop.shaper.frequency_hz == pytest.approx(natural_frequency_hz(length), rel=0.01)
    # Descending frequencies as the cable pays out.
    assert np.all(np.diff([r.frequency_hz for _, r in loop.retunes]) < 0)


@pytest.mark.opencv
def test_identify_mode_does_not_schedule_and_off_does_nothing():
    for mode in ('identify', 'off'):
        loop = Loop(0.5, settings=TunerSettings(mode=mode))
        loop.run(0.5)
        loop.sim.set_hoist(loop.sim.t, 0.2)
        loop.run(3.0)
        assert loop.retunes == []
    loop.sim.set_hoist(loop.sim.t, 0.0)
    loop.sim.step_velocity(loop.sim.t + 0.1, VELOCITY, loop.shaper)
    loop.run(10.0)
    assert loop.records == [] and loop.retunes == []


def test_motion_that_never_stops_is_cut_into_records_while_frames_lag():
    """Axes always accelerating, frames 0.1 s behind them: a record every max_record_s."""
    tuner = SelfTuner(TunerSettings(mode='identify', max_record_s=6.0))
    tuner.set_shaper(0.74, 0.0)
    records = []
    for k in range(int(30 * 30)):
        t = k / 30
        tuner.add_axes(t, 0.1 * math.sin(t), 0.0, 1.0, 0.1 * math.cos(t), 0.0)
        if t >= 0.1:
            tuner.add_frame(t - 0.1, 0.0, 0.0)
        records += [o for o in tuner.step() if isinstance(o, RecordOutcome)]
    assert len(records) >= 4
    assert all(r.end - r.start <= 6.0 + tuner.settings.lead_in_s + 1e-6 for r in records)


def test_settings_are_checked_and_a_bad_set_changes_nothing():
    tuner = SelfTuner()
    for bad, match in (({'mode': 'auto'}, 'mode must be one of'),
                       ({'retune_threshold': 2.0}, 'retune_threshold must be in'),
                       ({'max_retune_rate_hz': math.nan}, 'max_retune_rate_hz'),
                       ({'frequency_range_hz': [2.0, 0.2]}, 'low < high'),
                       ({'frequency_range_hz': [0.2]}, 'low < high')):
        with pytest.raises(ValueError, match=match):
            tuner.update_settings(bad)
        assert tuner.settings == TunerSettings()
    tuner.update_settings({'mode': False})      # YAML's bare off
    assert tuner.settings.mode == 'off'
    tuner.update_settings({'mode': 'identify', 'length_offset_m': 0.1, 'use_sim_time': True})
    assert tuner.settings.mode == 'identify' and tuner.model.offset()[0] == 0.1
    assert settings_from_values({'frequency_range_hz': [0.3, 3]}).frequency_range_hz == (0.3, 3.0)
