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
Swing identification in its steps, and the length model, on moves of the simulated crane.

Camera records are made by the real dynamics, the camera renderer (2 grey
levels of pixel noise) and the OpenCV tracker, offline (test/swing_records.py);
the tests of each step use records of the true swing plus Gaussian noise,
which need no OpenCV.
"""
import dataclasses
import importlib.util
import math

from crane_sim.dynamics import DESIGN_LENGTH
from input_shaper_ros.identification import (accept_fit, check_record, fit_swing,
                                             IdentificationError, IdentificationLimits,
                                             identify_swing)
from input_shaper_ros.pendulum import LengthModel, natural_frequency_hz
from input_shaper_ros.shapers import design_shaper
from input_shaper_ros.swing_model import pendulum_velocity_response
import numpy as np
import pytest
from swing_records import simulate_move

UM_ZV_074 = design_shaper('um_zv', frequency_hz=0.74)

#: Tests on camera records: they need the OpenCV tracker.
camera = pytest.mark.opencv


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
@camera
def test_frequency_and_damping_from_one_move(length, shaped, damping):
    """Within 0.5 % and 0.01, from the whole move (at the design length UM-ZV leaves ~0.2 %)."""
    rec = simulate_move(length, UM_ZV_074 if shaped else None, damping, seed=3)
    est = identify(rec)
    f = natural_frequency_hz(length)
    assert abs(est.frequency_hz / f - 1.0) < 0.005
    assert abs(est.damping_ratio - damping) < 0.01
    assert est.relative_frequency_std < 0.005 and est.damping_std < 0.01
    assert est.cable_length_m == pytest.approx(length)


@camera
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


@camera
def test_the_stated_uncertainty_is_honest():
    """Over seeds, errors / stated std have an RMS near 1 (not 10 times too small)."""
    f = natural_frequency_hz(1.0)
    scores = []
    for seed in range(6):
        est = identify(simulate_move(1.0, UM_ZV_074, seed=20 + seed))
        scores.append((est.frequency_hz - f) / est.frequency_std_hz)
    rms = float(np.sqrt(np.mean(np.square(scores))))
    assert 0.3 < rms < 2.5, scores


@camera
def test_a_frequency_guess_only_speeds_the_search_up():
    """Right, 40 % high or three times too low: the same estimate."""
    rec = simulate_move(1.0, UM_ZV_074, seed=13)
    f = natural_frequency_hz(1.0)
    plain = identify(rec).frequency_hz
    for guess in (f, 1.4 * f, f / 3.0):
        assert identify(rec, frequency_guess_hz=guess).frequency_hz == pytest.approx(plain,
                                                                                     rel=1e-6)


# ------------------------------------------------------------- the three steps
TRUTH_NOISE_M = 5e-5       # about the tracker's noise at 1 m


@pytest.fixture(scope='module')
def truth():
    """Return a damped 1 m crane's start, seen as its true swing plus noise (no camera)."""
    return simulate_move(1.0, None, 0.05, seed=7, truth_noise_m=TRUTH_NOISE_M)


def checked(rec, **kw):
    return check_record(rec.frame_times, rec.displacement, rec.axis_times, rec.axis_positions,
                        rec.cable_lengths, **kw)


def test_check_record_puts_a_good_record_on_its_grid(truth):
    rec = checked(truth)
    t = truth.frame_times
    assert rec.n_frames == len(t) and rec.span_s == t[-1] - t[0]
    assert rec.cable_length_m == pytest.approx(1.0)
    swing = rec.swing
    assert swing.h <= 0.005 and swing.on_grid and swing.t_grid[-1] >= swing.t[-1] - 1e-9
    assert swing.forced_axes == [True, False]        # the bridge moved, the trolley did not
    assert abs(swing.u[0][0]) < 1e-6 and swing.u[0][-1] == pytest.approx(0.15, rel=1e-3)
    assert np.array_equal(swing.y, truth.displacement.T)


def test_check_record_refuses_before_any_fit(truth):
    t, d, ta, pos, lengths = (truth.frame_times, truth.displacement, truth.axis_times,
                              truth.axis_positions, truth.cable_lengths)
    still = np.repeat(pos[:1], len(ta), axis=0)
    gap = (t < t[0] + 1.0) | (t > t[0] + 1.4)
    bad = d.copy()
    bad[3, 1] = np.inf
    for args, reason in (((t, d, ta, still), 'no excitation'),
                         ((t[gap], d[gap], ta, pos), 'gap without camera frames'),
                         ((t, bad, ta, pos), '1 non-finite'),
                         ((t, d, ta, pos, lengths * np.linspace(1.0, 1.1, len(lengths))),
                          'hoisting'),
                         ((t[:29], d[:29], ta, pos), 'too few camera frames: 29 < 30')):
        with pytest.raises(IdentificationError, match=reason):
            check_record(*args)


def test_fit_swing_finds_the_frequency_damping_and_gain(truth):
    rec = checked(truth)
    fit = fit_swing(rec)
    assert fit.frequency_hz == pytest.approx(natural_frequency_hz(1.0), rel=0.002)
    assert fit.damping_ratio == pytest.approx(0.05, abs=0.003)
    assert 0.0 < fit.frequency_std_hz < 0.001 * fit.frequency_hz and 0.0 < fit.damping_std < 0.002
    # Bridge: gain, two initial-state terms, offset; trolley: no gain.
    assert [len(c) for c in fit.coefficients] == [4, 3]
    assert fit.coefficients[0][0] == pytest.approx(1.0, rel=0.02)
    assert fit.rms_residual_m == pytest.approx(TRUTH_NOISE_M, rel=0.2)
    assert fit.signal_rms_m > 100.0 * fit.rms_residual_m
    # A guess only speeds the search up.
    assert fit_swing(rec, frequency_guess_hz=0.3).frequency_hz == pytest.approx(
        fit.frequency_hz, rel=1e-6)


def test_fit_swing_refuses_a_record_with_fewer_frames_than_parameters(truth):
    t, d, ta, pos = truth.frame_times, truth.displacement, truth.axis_times, truth.axis_positions
    start = np.searchsorted(t, truth.move_start)
    short = check_record(t[start:start + 4], d[start:start + 4], ta, pos,
                         limits=IdentificationLimits(min_frames=4, max_gap_s=1.0))
    with pytest.raises(IdentificationError, match='too few camera frames for the model: 4'):
        fit_swing(short)


def test_accept_fit_returns_the_estimate_identify_swing_returns(truth):
    rec = checked(truth)
    fit = fit_swing(rec)
    est = accept_fit(rec, fit)
    assert est == identify_swing(truth.frame_times, truth.displacement, truth.axis_times,
                                 truth.axis_positions, truth.cable_lengths)
    assert (est.frequency_hz, est.frequency_std_hz, est.damping_ratio, est.damping_std) == (
        fit.frequency_hz, fit.frequency_std_hz, fit.damping_ratio, fit.damping_std)
    assert est.gain == (fit.coefficients[0][0],) and est.n_frames == rec.n_frames
    assert est.span_s == rec.span_s and est.cable_length_m == rec.cable_length_m


def test_accept_fit_refuses_each_doubtful_estimate(truth):
    rec = checked(truth)
    fit = fit_swing(rec)
    f = fit.frequency_hz
    limits = IdentificationLimits()
    periods = rec.span_s * f
    for changes, reason in (({'frequency_hz': limits.f_range_hz[0]}, 'edge of the search range'),
                            ({'frequency_hz': 0.999 * limits.f_range_hz[1]}, 'edge'),
                            ({'signal_rms_m': 9.9 * fit.rms_residual_m}, 'does not explain'),
                            ({'frequency_std_hz': 0.0051 * f}, 'frequency not identifiable'),
                            ({'damping_std': 0.011}, 'damping not identifiable')):
        with pytest.raises(IdentificationError, match=reason) as info:
            accept_fit(rec, dataclasses.replace(fit, **changes), limits)
        assert '\n' not in str(info.value)
    with pytest.raises(IdentificationError, match=f'{periods:.2f} swing periods'):
        accept_fit(rec, fit, dataclasses.replace(limits, min_periods=1.01 * periods))
    # Just inside every limit: accepted.
    edge = dataclasses.replace(fit, signal_rms_m=10.1 * fit.rms_residual_m,
                               frequency_std_hz=0.0049 * f, damping_std=0.0099)
    assert accept_fit(rec, edge, dataclasses.replace(limits, min_periods=0.99 * periods)) \
        .frequency_hz == f


@pytest.fixture(scope='module')
def good():
    if importlib.util.find_spec('cv2') is None:
        pytest.skip('camera records need OpenCV (the tracker)')
    return simulate_move(1.0, None, seed=7)


def refuse(match, *args, **kw):
    with pytest.raises(IdentificationError, match=match) as info:
        identify_swing(*args, **kw)
    assert '\n' not in str(info.value)
    return info.value


def test_refuses_when_the_axis_did_not_move(good):
    still = np.repeat(good.axis_positions[:1], len(good.axis_times), axis=0)
    refuse('no excitation', good.frame_times, good.displacement, good.axis_times, still)


@camera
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
    l0 = 0.12
    model = LengthModel()
    assert model.offset() == (0.0, math.inf)
    assert model.frequency_hz(1.0) == pytest.approx(natural_frequency_hz(1.0))
    rng = np.random.default_rng(2)
    for length in (0.4, 0.8, 1.2, 1.6):
        f = natural_frequency_hz(length + l0)
        model.add(length, f * (1 + 0.001 * rng.standard_normal()), 0.001 * f)
    # An uncertain outlier hardly moves it: its weight is 1/100^2 of the others'.
    model.add(1.0, 0.9 * natural_frequency_hz(1.12), 0.1)
    offset, std = model.offset()
    assert offset == pytest.approx(l0, abs=3 * std) and std < 0.003
    assert model.frequency_hz(2.0) == pytest.approx(natural_frequency_hz(2.12), rel=0.002)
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


@camera
def test_length_model_from_identified_moves_predicts_another_length():
    """Estimates at 0.38 and 1.0 m (the payload centre is at the cable length: l0 ~ 0)."""
    model = LengthModel()
    for length, seed in ((0.38, 11), (1.0, 12)):
        est = identify(simulate_move(length, UM_ZV_074, seed=seed))
        model.add(est.cable_length_m, est.frequency_hz, est.frequency_std_hz)
    assert abs(model.offset()[0]) < 0.005
    assert model.frequency_hz(1.57) == pytest.approx(natural_frequency_hz(1.57), rel=0.003)
