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
Swing identification and the length model, on moves of the simulated crane seen by the camera.

Every record is made by the real dynamics, the camera renderer (2 grey
levels of pixel noise) and the OpenCV tracker, offline (test/swing_records.py).
"""
import math

from crane_sim.dynamics import DESIGN_LENGTH, natural_frequency_hz
from input_shaper_ros.identification import (IdentificationError, IdentificationLimits,
                                             identify_swing, LengthModel,
                                             pendulum_velocity_response)
from input_shaper_ros.shapers import design_shaper
import numpy as np
import pytest
from swing_records import simulate_move

UM_ZV_074 = design_shaper('um_zv', frequency_hz=0.74)


def identify(rec, **kw):
    return identify_swing(rec.frame_times, rec.displacement, rec.axis_times, rec.axis_positions,
                          rec.cable_lengths, **kw)


def test_discrete_response_matches_the_continuous_pendulum():
    """The closed-form first-order-hold recursion against scipy's lsim of -s/(s^2 + 2zws + w^2)."""
    from scipy import signal
    h = 0.01
    t = np.arange(600) * h
    v = np.where(t > 0.5, 0.15, 0.0) + 0.05 * np.sin(3.0 * t)
    for f, zeta in ((0.4, 0.0), (0.74, 0.05), (2.0, 0.3)):
        w = 2 * math.pi * f
        _, x, _ = signal.lti([-1.0, 0.0], [1.0, 2 * zeta * w, w * w]).output(v - v[0], t)
        assert np.max(np.abs(pendulum_velocity_response(v, h, f, zeta) - x)) < 1e-12


@pytest.mark.parametrize('damping', [0.0, 0.05])
@pytest.mark.parametrize('shaped', [False, True], ids=['unshaped', 'um_zv_0.74'])
@pytest.mark.parametrize('length', [0.38, DESIGN_LENGTH, 1.0, 1.57])
def test_frequency_and_damping_from_one_move(length, shaped, damping):
    """Within 0.5 % and 0.01, from the whole move (at the design length UM-ZV leaves ~0.2 %)."""
    rec = simulate_move(length, UM_ZV_074 if shaped else None, damping, seed=3)
    est = identify(rec)
    f = natural_frequency_hz(length)
    assert abs(est.frequency_hz / f - 1.0) < 0.005
    assert abs(est.damping_ratio - damping) < 0.01
    assert est.relative_frequency_std < 0.005 and est.damping_std < 0.01
    assert est.cable_length_m == pytest.approx(length)


def test_a_well_shaped_move_has_almost_no_residual_and_is_still_identified():
    """UM-ZV at the crane's own frequency: the residual a sinusoid fit would need is ~0.2 %."""
    from crane_sim.tracker import residual_amplitude
    f = natural_frequency_hz(DESIGN_LENGTH)
    shaper = design_shaper('um_zv', frequency_hz=f)
    shaped, unshaped = simulate_move(DESIGN_LENGTH, shaper, seed=4), simulate_move(
        DESIGN_LENGTH, None, seed=5)
    late = shaped.frame_times > shaped.move_start + shaper.duration + 0.4
    resid = residual_amplitude(shaped.frame_times[late], *shaped.displacement[late].T,
                               f_range_hz=(0.2, 2.0))
    late_u = unshaped.frame_times > unshaped.move_start + 0.4
    ref = residual_amplitude(unshaped.frame_times[late_u], *unshaped.displacement[late_u].T,
                             f_range_hz=(0.2, 2.0))
    assert resid.amplitude < 0.01 * ref.amplitude
    est = identify(shaped)
    assert abs(est.frequency_hz / f - 1.0) < 0.005
    assert abs(est.damping_ratio) < 0.01


def test_the_stated_uncertainty_is_honest():
    """Over seeds, errors / stated std have an RMS near 1 (not 10 times too small)."""
    f = natural_frequency_hz(1.0)
    scores = []
    for seed in range(6):
        est = identify(simulate_move(1.0, UM_ZV_074, seed=20 + seed))
        scores.append((est.frequency_hz - f) / est.frequency_std_hz)
    rms = float(np.sqrt(np.mean(np.square(scores))))
    assert 0.3 < rms < 2.5, scores


def test_a_frequency_guess_only_speeds_the_search_up():
    """Right, 40 % high or three times too low: the same estimate."""
    rec = simulate_move(1.0, UM_ZV_074, seed=13)
    f = natural_frequency_hz(1.0)
    plain = identify(rec).frequency_hz
    for guess in (f, 1.4 * f, f / 3.0):
        assert identify(rec, frequency_guess_hz=guess).frequency_hz == pytest.approx(plain,
                                                                                     rel=1e-6)


@pytest.fixture(scope='module')
def good():
    return simulate_move(1.0, None, seed=7)


def refuse(match, *args, **kw):
    with pytest.raises(IdentificationError, match=match) as info:
        identify_swing(*args, **kw)
    assert '\n' not in str(info.value)
    return info.value


def test_refuses_when_the_axis_did_not_move(good):
    still = np.repeat(good.axis_positions[:1], len(good.axis_times), axis=0)
    refuse('no excitation', good.frame_times, good.displacement, good.axis_times, still)


def test_refuses_a_move_too_small_to_see():
    """A 2 mm/s creep: its ~0.4 mm swing is under the camera's noise at 1.57 m."""
    rec = simulate_move(1.57, None, seed=8, velocity=0.012)
    refuse('does not explain|not identifiable', rec.frame_times, rec.displacement,
           rec.axis_times, rec.axis_positions)


def test_refuses_short_records(good):
    n = 20
    refuse('too few camera frames', good.frame_times[:n], good.displacement[:n],
           good.axis_times, good.axis_positions)
    long_cable = simulate_move(1.57, None, seed=9, preroll=0.0)
    n = int(1.2 * 30)      # 1.2 s from the step: half a period at 0.4 Hz
    refuse('too short|not identifiable|does not explain', long_cable.frame_times[:n],
           long_cable.displacement[:n], long_cable.axis_times, long_cable.axis_positions)


def test_refuses_missing_frames_and_gaps(good):
    rng = np.random.default_rng(1)
    keep = np.sort(rng.choice(len(good.frame_times), int(0.8 * len(good.frame_times)),
                              replace=False))
    refuse('camera frames missing', good.frame_times[keep], good.displacement[keep],
           good.axis_times, good.axis_positions)
    t = good.frame_times
    gap = (t < t[0] + 1.0) | (t > t[0] + 1.4)
    refuse('gap without camera frames', t[gap], good.displacement[gap], good.axis_times,
           good.axis_positions)


@pytest.mark.parametrize('where', ['frame_times', 'displacement', 'axis_positions', 'lengths'])
def test_refuses_non_finite_samples(good, where):
    arrays = {'frame_times': good.frame_times.copy(), 'displacement': good.displacement.copy(),
              'axis_positions': good.axis_positions.copy(), 'lengths': good.cable_lengths.copy()}
    arrays[where].flat[10] = np.nan if where != 'axis_positions' else np.inf
    refuse('non-finite', arrays['frame_times'], arrays['displacement'], good.axis_times,
           arrays['axis_positions'], arrays['lengths'])


def test_refuses_a_hoist_and_an_axis_record_that_does_not_cover_the_frames(good):
    hoisted = simulate_move(0.5, None, seed=10, hoist_rate=0.2)
    assert np.ptp(hoisted.cable_lengths) > 0.3
    refuse('hoisting', hoisted.frame_times, hoisted.displacement, hoisted.axis_times,
           hoisted.axis_positions, hoisted.cable_lengths)
    half = good.axis_times < good.axis_times[len(good.axis_times) // 2]
    refuse('does not cover', good.frame_times, good.displacement, good.axis_times[half],
           good.axis_positions[half])


def test_refuses_an_estimate_on_the_search_bound(good):
    """A 0.5 Hz crane searched over 0.6-2 Hz only: the fit runs into the bound."""
    refuse('edge of the search range', good.frame_times, good.displacement, good.axis_times,
           good.axis_positions, limits=IdentificationLimits(f_range_hz=(0.6, 2.0)))


def test_error_is_a_value_error_and_shapes_are_checked(good):
    assert issubclass(IdentificationError, ValueError)
    refuse('one row per sample', good.frame_times, good.displacement[:-1], good.axis_times,
           good.axis_positions)
    refuse('swing axes', good.frame_times, good.displacement, good.axis_times,
           good.axis_positions[:, 0])


# ------------------------------------------------------------------ length model
def test_length_model_fits_the_offset_with_uncertainty_weights():
    g = 9.80665
    l0 = 0.12
    model = LengthModel()
    assert model.offset() == (0.0, math.inf)
    assert model.frequency_hz(1.0) == pytest.approx(natural_frequency_hz(1.0))
    rng = np.random.default_rng(2)
    for length in (0.4, 0.8, 1.2, 1.6):
        f = math.sqrt(g / (length + l0)) / (2 * math.pi)
        model.add(length, f * (1 + 0.001 * rng.standard_normal()), 0.001 * f)
    # An uncertain outlier hardly moves it: its weight is 1/100^2 of the others'.
    model.add(1.0, 0.9 * math.sqrt(g / 1.12) / (2 * math.pi), 0.1)
    offset, std = model.offset()
    assert offset == pytest.approx(l0, abs=3 * std) and std < 0.003
    assert model.frequency_hz(2.0) == pytest.approx(math.sqrt(g / 2.12) / (2 * math.pi),
                                                    rel=0.002)
    with pytest.raises(ValueError):
        model.add(1.0, float('nan'), 0.01)
    assert len(model) == 5


def test_length_model_keeps_only_the_newest_estimates():
    model = LengthModel(max_estimates=3)
    for _ in range(5):
        model.add(1.0, natural_frequency_hz(1.5), 0.001)     # an old payload, 0.5 m lower
    for _ in range(3):
        model.add(1.0, natural_frequency_hz(1.1), 0.001)     # the new one
    assert model.offset()[0] == pytest.approx(0.1, abs=1e-9)


def test_length_model_from_identified_moves_predicts_another_length():
    """Estimates at 0.38 and 1.0 m (the payload centre is at the cable length: l0 ~ 0)."""
    model = LengthModel()
    for length, seed in ((0.38, 11), (1.0, 12)):
        est = identify(simulate_move(length, UM_ZV_074, seed=seed))
        model.add(est.cable_length_m, est.frequency_hz, est.frequency_std_hz)
    assert abs(model.offset()[0]) < 0.005
    assert model.frequency_hz(1.57) == pytest.approx(natural_frequency_hz(1.57), rel=0.003)
