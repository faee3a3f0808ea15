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

"""Vibration measures (eqs. 1-3, Sections II, V, VI) without ROS."""
from input_shaper_ros import vibration
import numpy as np
import pytest
from shaper_checks import residual


def test_single_impulse_is_the_unshaped_reference():
    w = np.linspace(0.1, 30, 50)
    np.testing.assert_allclose(vibration.residual_vibration([1.0], [0.0], w, 0.1), 1.0)


def test_matches_the_written_out_equations_with_damping():
    rng = np.random.default_rng(0)
    a = rng.normal(size=5)
    a /= a.sum()
    t = np.sort(rng.uniform(0, 2, 5))
    t -= t[0]
    w = np.linspace(0.5, 20, 40)
    for zeta in (0.0, 0.05, 0.3):
        np.testing.assert_allclose(vibration.residual_vibration(a, t, w, zeta),
                                   residual(a, t, w, zeta), rtol=1e-12, atol=1e-14)


def test_broadcasts_over_frequency_and_damping_arrays():
    v = vibration.residual_vibration([0.5, 0.5], [0, 0.5], np.ones((3, 1)) * 2 * np.pi,
                                     np.array([0.0, 0.1]))
    assert v.shape == (3, 2)
    assert v[0, 0] < 1e-15 < v[0, 1]


def test_zv_sensitivity_is_cos_of_half_the_phase():
    r = np.linspace(0, 3, 301)
    v = vibration.sensitivity_curve([0.5, 0.5], [0, 0.5], 1.0, r)
    np.testing.assert_allclose(v, np.abs(np.cos(np.pi * r / 2)), atol=1e-12)


def test_insensitivity_of_zv_is_analytic():
    # |cos(pi r / 2)| <= V  <=>  |r - 1| <= 1 - 2 acos(V) / pi
    expected = 2 * (1 - 2 * np.arccos(0.05) / np.pi)
    assert vibration.insensitivity([0.5, 0.5], [0, 0.5], 1.0, 0.05) == pytest.approx(
        expected, abs=1e-9)


def test_insensitivity_zero_when_the_model_frequency_vibrates():
    assert vibration.insensitivity([1.0], [0.0], 1.0, 0.05) == 0.0


def test_total_insensitivity_adds_separate_intervals():
    # a shaper whose V dips below Vtol twice around w_m but not at it
    a, t = np.array([0.5, 0.5]), np.array([0.0, 0.5])
    two_modes = (np.multiply.outer(a, a).ravel(), np.add.outer(t, t / 1.6).ravel())
    order = np.argsort(two_modes[1])
    amps, times = two_modes[0][order], two_modes[1][order]
    intervals = vibration.insensitivity_intervals(amps, times, 1.0, 0.05)
    total = vibration.insensitivity(amps, times, 1.0, 0.05, total=True)
    assert len(intervals) >= 2
    assert total == pytest.approx(sum(h - lo for lo, h in intervals))


def test_damping_sensitivity_zero_at_design_damping():
    k = np.exp(-0.1 * np.pi / np.sqrt(1 - 0.01))
    a = np.array([1, k]) / (1 + k)
    t = np.array([0, 0.5 / np.sqrt(1 - 0.01)])
    v = vibration.damping_sensitivity(a, t, 1.0, [0.0, 0.1, 0.2])
    assert v[1] < 1e-12 and v[0] > 1e-3 and v[2] > 1e-3


def test_high_mode_excitation_of_a_single_impulse_is_100_percent():
    assert vibration.high_mode_excitation([1.0], [0.0], 0.74) == pytest.approx(100.0)


def test_efficiency_is_insensitivity_over_duration():
    a, t = [0.25, 0.5, 0.25], [0.0, 0.5, 1.0]
    assert vibration.efficiency(a, t, 1.0) == pytest.approx(
        vibration.insensitivity(a, t, 1.0) / 1.0)
    assert vibration.duration_periods([0, 2.0], 0.5) == pytest.approx(1.0)
