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

"""The paper's numbers and statements, and every family's constraints."""
import re

from input_shaper_ros import ei_humps, robust_designs, vibration
from input_shaper_ros.shapers import (canonical_method, design_shaper, METHODS, Shaper,
                                      ShaperDesignError)
from input_shaper_ros.table_builder import random_restart_design
import numpy as np
import pytest
from shaper_checks import violations

F = 0.74  # the paper's crane


def measured(s, vtol=0.05):
    return vibration.measures(s.amplitudes, s.times, s.frequency_hz, s.damping_ratio, vtol)


# --- Section II: the paper's own numbers ----------------------------------
def test_zv_and_zvd_insensitivity_match_fig_2():
    assert round(measured(design_shaper('zv', F))['insensitivity'], 2) == 0.06
    assert round(measured(design_shaper('zvd', F))['insensitivity'], 2) == 0.29


def test_um_zv_undamped_times_are_0_t6_t3():
    s = design_shaper('um_zv', F)
    period = 1 / F
    np.testing.assert_allclose(s.times, [0, period / 6, period / 3], rtol=1e-12)
    np.testing.assert_array_equal(s.amplitudes, [1, -1, 1])


@pytest.mark.parametrize('method', ['zv', 'zvd', 'zvdd', 'ei', '2hump_ei', '3hump_ei', 'si'])
def test_positive_shapers_never_exceed_100_percent_high_mode(method):
    s = design_shaper(method, F)
    grid = np.linspace(2, 10, 4001)
    assert np.max(vibration.sensitivity_curve(s.amplitudes, s.times, F, grid)) <= 1 + 1e-12
    assert measured(s)['high_mode_excitation'] < 100


@pytest.mark.parametrize('method', ['um_zv', 'um_zvd', 'um_ei', 'um_2hump_ei', 'um_3hump_ei',
                                    'um_si'])
def test_unity_magnitude_shapers_exceed_100_percent_high_mode(method):
    assert measured(design_shaper(method, F))['high_mode_excitation'] > 100


def test_more_robust_um_shapers_excite_high_modes_more():
    hm = [measured(design_shaper(m, F))['high_mode_excitation']
          for m in ('um_zv', 'um_ei', 'um_2hump_ei', 'um_3hump_ei')]
    assert hm == sorted(hm)


@pytest.mark.parametrize('a_max', [0.0, 0.25, 0.5, 0.75, 1.0])
def test_insensitivity_grows_with_duration_fig_7_8(a_max):
    widths = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
    durations, achieved = [], []
    for w in widths:
        s = design_shaper('sna_si', F, insensitivity=w, negative_amplitude=a_max)
        m = measured(s)
        durations.append(m['duration_periods'])
        achieved.append(m['insensitivity'])
    assert np.all(np.diff(durations) > 0)
    assert np.all(np.array(achieved) >= np.array(widths) - 1e-6)


def test_larger_negative_amplitude_gives_shorter_sna_si():
    durations = [design_shaper('sna_si', F, insensitivity=0.5, negative_amplitude=a).duration
                 for a in (0.0, 0.25, 0.5, 0.75, 1.0)]
    assert np.all(np.diff(durations) < 0)


@pytest.mark.parametrize('width', [0.5, 0.65])
def test_efficiency_and_high_mode_rise_with_negative_amplitude_fig_9_10(width):
    rows = [measured(design_shaper('sna_si', F, insensitivity=width, negative_amplitude=a))
            for a in (0.0, 0.25, 0.5, 0.75, 1.0)]
    efficiency = [r['efficiency'] for r in rows]
    high_mode = [r['high_mode_excitation'] for r in rows]
    assert np.all(np.diff(efficiency) > 0), efficiency
    assert np.all(np.diff(high_mode) > 0), high_mode


def test_sna_si_zero_is_si_and_one_is_um_si():
    for width in (0.3, 0.5, 0.65):
        si = design_shaper('si', F, insensitivity=width)
        sna0 = design_shaper('sna_si', F, insensitivity=width, negative_amplitude=0.0)
        np.testing.assert_allclose(sna0.times, si.times, atol=1e-9)
        np.testing.assert_allclose(sna0.amplitudes, si.amplitudes, atol=1e-9)
        um = design_shaper('um_si', F, insensitivity=width)
        sna1 = design_shaper('sna_si', F, insensitivity=width, negative_amplitude=1.0)
        np.testing.assert_allclose(sna1.times, um.times, atol=1e-9)
        np.testing.assert_array_equal(sna1.amplitudes, um.amplitudes)


def test_sna_zv_spans_zv_to_um_zv():
    zv, um = design_shaper('zv', F), design_shaper('um_zv', F)
    np.testing.assert_allclose(design_shaper('sna_zv', F, negative_amplitude=0).times, zv.times)
    np.testing.assert_allclose(design_shaper('sna_zv', F, negative_amplitude=1).times, um.times,
                               atol=1e-12)


# --- every family's constraints -------------------------------------------
CASES = [(m, {}) for m in METHODS if not m.endswith('si')] + [
    ('si', {'insensitivity': 0.4}), ('um_si', {'insensitivity': 0.5}),
    ('um_si', {'band': (0.8, 1.4)}),
    # Vtol 2 %: past the warm-start table, the generic multistart (tens of seconds).
    pytest.param('um_si', {'insensitivity': 0.3, 'vtol': 0.02}, marks=pytest.mark.slow),
    ('sna_si', {'insensitivity': 0.5, 'negative_amplitude': 0.25}),
    ('sna_si', {'insensitivity': 0.65, 'negative_amplitude': 0.6}),
    ('sna_si', {'band': (0.7, 1.2), 'negative_amplitude': 0.5}),
    ('sna_zv', {'negative_amplitude': 0.3}), ('sna_zvd', {'negative_amplitude': 0.7}),
]


@pytest.mark.parametrize('damping', [0.0, 0.1])
@pytest.mark.parametrize('method,kw', CASES,
                         ids=[f'{m}-{k}' for m, k in (getattr(c, 'values', c) for c in CASES)])
def test_every_design_satisfies_its_constraints(method, kw, damping):
    s = design_shaper(method, F, damping_ratio=damping, **kw)
    vtol = kw.get('vtol', 0.05)
    band = kw.get('band') or (1 - kw.get('insensitivity', 0.5) / 2,
                              1 + kw.get('insensitivity', 0.5) / 2)
    assert violations(s, method, F, damping, vtol, band, kw.get('negative_amplitude', 0.5)) == []


@pytest.mark.parametrize('method', ['ei', '2hump_ei', '3hump_ei', 'um_ei', 'um_2hump_ei',
                                    'um_3hump_ei'])
@pytest.mark.parametrize('damping', [0.0, 0.1])
def test_ei_humps_touch_vtol_and_never_exceed_it(method, damping):
    s = design_shaper(method, F, damping_ratio=damping, vtol=0.05)
    low, high = [(lo, h) for lo, h in vibration.insensitivity_intervals(
        s.amplitudes, s.times, F, 0.05, damping) if lo <= 1 <= h][0]
    grid = np.linspace(low, high, 4001)
    v = vibration.sensitivity_curve(s.amplitudes, s.times, F, grid, damping)
    assert v.max() <= 0.05 + 1e-6
    assert v.max() >= 0.05 - 1e-6  # the humps are at Vtol: as robust as allowed
    humps = method.count('hump') and int(method.split('hump')[0][-1]) or 1
    peaks = np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:]) & (v[1:-1] > 0.04))
    assert len(peaks) == humps


def test_designs_scale_with_frequency():
    for method, kw in [('um_si', {'insensitivity': 0.5}), ('sna_zvd', {}), ('um_ei', {})]:
        base = design_shaper(method, 1.0, **kw)
        other = design_shaper(method, 2.5, **kw)
        np.testing.assert_allclose(other.times, base.times / 2.5, rtol=1e-12)


def test_convolving_shapers_cancels_both_modes():
    two = design_shaper('zv', 0.74).convolve(design_shaper('um_zv', 2.9))
    assert abs(two.amplitudes.sum() - 1) < 1e-12
    for f in (0.74, 2.9):
        assert vibration.residual_vibration(two.amplitudes, two.times, 2 * np.pi * f) < 1e-12


# --- bad requests ---------------------------------------------------------
@pytest.mark.parametrize('kw,fragment', [
    ({'method': 'bogus'}, "unknown method 'bogus'"),
    ({'frequency_hz': 0.0}, 'frequency_hz must be > 0'),
    ({'frequency_hz': float('nan')}, 'frequency_hz must be finite'),
    ({'damping_ratio': 1.0}, 'damping_ratio must be in [0, 1)'),
    ({'damping_ratio': -0.1}, 'damping_ratio must be in [0, 1)'),
    ({'vtol': 0.0}, 'vtol must be in (0, 1)'),
    ({'vtol': 1.5}, 'vtol must be in (0, 1)'),
    ({'method': 'sna_si', 'negative_amplitude': 1.2}, 'negative_amplitude must be in [0, 1]'),
    ({'method': 'si', 'insensitivity': -0.2}, 'insensitivity must be in (0, 2)'),
    ({'method': 'um_si', 'band': (1.1, 1.4)}, 'band must be'),
    ({'method': 'um_si', 'band': (0.05, 1.95)}, 'no unity-magnitude'),
    ({'frequency_hz': 1e7}, 'frequency_hz must be in [1e-06, 1e+06] Hz, got 1e+07'),
    ({'frequency_hz': 1e-300}, 'frequency_hz must be in'),
    ({'damping_ratio': 0.995}, 'damping_ratio must be at most 0.99'),
    ({'vtol': 1e-9}, 'vtol must be at least 0.0001'),
    ({'frequency_hz': '0.74'}, "frequency_hz must be a number, got '0.74'"),
    ({'frequency_hz': None}, 'frequency_hz must be a number, got None'),
    ({'vtol': True}, 'vtol must be a number, got True'),
    ({'damping_ratio': 0.1j}, 'damping_ratio must be a number'),
    ({'negative_amplitude': [0.5]}, 'negative_amplitude must be a number'),
    ({'frequency_hz': 10 ** 400}, 'frequency_hz must be a number'),
    ({'vtol': np.zeros((3, 3))}, 'vtol must be a number, got array([[0., 0., 0.], [0., 0.'),
    ({'method': 'um_si', 'band': 2.5}, 'band must be [low, high], got 2.5'),
    ({'method': 'um_si', 'band': '0.8 1.2'}, 'band must be [low, high]'),
    ({'method': 'um_si', 'band': {'low': 0.8}}, 'band must be [low, high]'),
    ({'method': 'um_si', 'band': (0.8, 1.2, 1.3)}, 'two numbers'),
    ({'method': 'um_si', 'band': (0.8, None)}, 'band must be a number, got None'),
    ({'method': 'um_si', 'band': (0.0, 1.2)}, 'band must be [low, high] normalized'),
    ({'method': 'zv\nzvd'}, "unknown method 'zv\\nzvd'"),
    ({'method': ['zv']}, 'method must be a string, not list'),
])
def test_bad_requests_get_one_line_reasons(kw, fragment):
    with pytest.raises(ShaperDesignError) as error:
        design_shaper(**kw)
    message = str(error.value)
    assert fragment in message and '\n' not in message


def test_long_values_are_shortened_in_reasons():
    with pytest.raises(ShaperDesignError) as error:
        design_shaper('x' * 500)
    assert len(str(error.value)) < 300


def test_numpy_numbers_are_numbers():
    s = design_shaper('zvd', np.float32(0.74), np.float64(0.1), vtol=np.float64(0.05))
    assert s.frequency_hz == pytest.approx(0.74) and s.damping_ratio == 0.1


def named_limit(reason):
    """Return the damping ratio a damped-EI refusal says the equations are solved up to."""
    return float(re.search(r'solved up to damping ratio about (0\.\d\d) only', reason)[1])


@pytest.mark.parametrize('method', ['ei', 'um_ei', 'um_2hump_ei'])
def test_damped_ei_refusal_names_what_was_asked_and_the_real_limit(method):
    with pytest.raises(ShaperDesignError) as error:
        design_shaper(method, F, damping_ratio=0.9)
    message = str(error.value)
    assert 'no solution at damping ratio 0.9 (vtol 0.05)' in message
    limit = named_limit(message)
    # the limit is real: just below it the equations are solved, and the design holds
    s = design_shaper(method, F, damping_ratio=limit - 0.01)
    assert violations(s, method, F, limit - 0.01) == []
    # beyond what the library designs at all, the range says so
    with pytest.raises(ShaperDesignError, match=r'at most 0\.99 .*got 0\.999'):
        design_shaper(method, F, damping_ratio=0.999)


@pytest.mark.parametrize('humps', [1, 2, 3])
@pytest.mark.parametrize('positive', [True, False])
def test_damped_hump_jacobian_is_the_derivative_of_the_equations(humps, positive):
    amplitudes, times = robust_designs._normalized_ei(humps, positive, 0.05, 0.0)
    equations, z = ei_humps._DampedHumps.from_undamped(amplitudes, times, humps, positive, 0.05)
    z = z + 1e-3 * np.random.default_rng(humps).standard_normal(len(z))
    for zeta in (0.0, 0.3):
        jacobian = equations.jacobian(z, zeta)
        assert jacobian.shape == (len(z), len(z))  # as many equations as unknowns
        h = 1e-6
        numeric = np.column_stack([
            (equations.residual(z + h * e, zeta) - equations.residual(z - h * e, zeta)) / (2 * h)
            for e in np.eye(len(z))])
        assert np.abs(jacobian - numeric).max() < 1e-6 * np.abs(numeric).max()


def stated_limit(method, damping_ratio):
    with pytest.raises(ShaperDesignError) as error:
        design_shaper(method, F, damping_ratio=damping_ratio)
    return named_limit(str(error.value))


@pytest.mark.parametrize('method', ['ei', 'um_ei'])
def test_damped_ei_limit_is_the_same_whatever_is_asked_and_designs_there(method):
    # every request walks the same damping grid, so the limit does not move with it
    limit = stated_limit(method, 0.9)
    assert stated_limit(method, limit + 0.02) == limit
    s = design_shaper(method, F, damping_ratio=limit)
    assert violations(s, method, F, limit) == []


def test_a_design_that_tidying_would_break_is_refused_not_returned():
    # Heavily damped, the optimum is one impulse plus one of ~0 long after: the
    # tiny last impulse is what V is measured from (eq. 1); without it V = 1.
    for method, kw in [('um_zvd', {'damping_ratio': 0.99}),
                       ('si', {'damping_ratio': 0.9, 'band': (0.05, 1.95)})]:
        try:
            s = design_shaper(method, F, **kw)
        except ShaperDesignError as error:
            assert 'shaper' in str(error)
            continue
        band = kw.get('band', (0.75, 1.25))
        assert violations(s, method, F, kw['damping_ratio'], 0.05, band, 0.5) == []


def test_method_names_are_case_and_dash_insensitive():
    assert canonical_method('UM-2hump-EI') == 'um_2hump_ei'
    assert canonical_method('Sna_Si') == 'sna_si'


def test_shaper_rejects_malformed_sequences():
    with pytest.raises(ShaperDesignError):
        Shaper([0.5, 0.5], [0.1, 0.5])
    with pytest.raises(ShaperDesignError):
        Shaper([0.5, 0.5], [0.0, float('inf')])


@pytest.mark.slow
@pytest.mark.parametrize('kind,a_max,width', [('um', 1.0, 0.5), ('sna', 0.5, 0.65),
                                              ('positive', 0.0, 0.5)])
def test_designs_are_no_longer_than_the_best_of_random_restarts(kind, a_max, width):
    band = (1 - width / 2, 1 + width / 2)
    _, best_times = random_restart_design(kind, a_max, band, restarts=16, seed=5)
    s = design_shaper('sna_si', 1.0, insensitivity=width, negative_amplitude=a_max)
    assert s.duration <= best_times[-1] + 1e-6


# --- MZV (Klipper's modified ZV) ------------------------------------------
@pytest.mark.parametrize('zeta', [0.0, 0.05, 0.2, 0.6])
def test_mzv_has_zero_vibration_at_the_modeled_mode_damped_and_undamped(zeta):
    s = design_shaper('mzv', F, damping_ratio=zeta)
    assert violations(s, 'mzv', F, zeta) == []  # independent eqs. (1)-(3)
    assert vibration.residual_vibration(s.amplitudes, s.times, 2 * np.pi * F, zeta) < 1e-12
    damped_period = 1.0 / (F * np.sqrt(1 - zeta ** 2))
    np.testing.assert_allclose(s.times, [0.0, 0.375 * damped_period, 0.75 * damped_period],
                               rtol=1e-12)
    # not zero vibration elsewhere: the zero is the modeled mode's
    assert vibration.residual_vibration(s.amplitudes, s.times, 2 * np.pi * 1.3 * F, zeta) > 1e-3


def test_mzv_undamped_is_klippers_closed_form():
    s = design_shaper('mzv', 1.0)
    r = 1.0 / np.sqrt(2.0)
    np.testing.assert_allclose(s.amplitudes, [1 - r, np.sqrt(2) - 1, 1 - r], rtol=1e-12)
    np.testing.assert_allclose(s.times, [0.0, 0.375, 0.75], rtol=1e-12)


def test_mzv_damped_amplitudes_fall_with_the_decay_over_three_eighths_of_a_period():
    zeta = 0.1
    s = design_shaper('mzv', 1.0, damping_ratio=zeta)
    k = np.exp(-0.75 * zeta * np.pi / np.sqrt(1 - zeta ** 2))
    c = np.array([1 - 1 / np.sqrt(2), np.sqrt(2) - 1, 1 - 1 / np.sqrt(2)]) * [1, k, k * k]
    np.testing.assert_allclose(s.amplitudes, c / c.sum(), rtol=1e-12)
    # a mis-modeled damping leaves vibration: the damping is designed in, not ignored
    assert vibration.residual_vibration(s.amplitudes, s.times, 2 * np.pi, 0.0) > 1e-3
