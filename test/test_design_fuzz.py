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
Fuzz: 10,000 random design requests through the library (2,000 in the quick suite).

Every request either designs a shaper that meets its constraints (checked by
the independent :mod:`shaper_checks`) or is refused with a
:class:`ShaperDesignError` whose reason is one non-empty line. Any other
exception is a bug.

How the mix is chosen (seeded: every run draws the same requests; the quick
suite the first 2,000):

* method: 80 % a canonical name, 5 % an alias or a case / dash variant,
  5 % a bad name (garbage, empty, newlines, unicode), 10 % a wrong type.
* every numeric field: 88 % a value in its valid range, 12 % a hostile one
  (NaN, +-Inf, 0, negatives, 1e308, 5e-324, an int beyond float range, str,
  None, bool, complex, list, dict, numpy scalars and arrays).
* band: mostly absent; otherwise well formed, or malformed (wrong length,
  str, dict, number, nested, NaN, reversed, bool entries).

Closed forms (ZV, ZVD, ZVDD, undamped EI, undamped UM-ZV and SNA-ZV) and
refusals cost microseconds, so they take any values. The optimiser's
designs cost 10 ms to seconds each: for those methods (SI, UM-SI, SNA-SI,
damped or UM EI, UM-ZV(D), SNA-ZV(D) off their closed forms) a request that
passes validation draws its design values from a small pool (a few dampings,
vtols, A_max and bands, the last one infeasible), so the optimiser runs once
per pool entry and the rest hit the library's cache; its frequency stays
random, as designs are normalized. About 60 % of those requests carry a
hostile or out-of-range value and stop in validation, and 1 in 8 of the
rest draws the out-of-reach band. The whole run is about 2 s of CPU.
"""
import math
import random

from input_shaper_ros.shapers import (design, design_shaper, DesignRequest, METHODS,
                                      ShaperDesignError)
import numpy as np
import pytest
from shaper_checks import violations
from suite_size import size

REQUESTS = size(10_000, 2_000)
SEED = 20261215

HOSTILE = [float('nan'), float('inf'), -float('inf'), 0.0, -0.0, -1.0, -1e-300, 1e308,
           -1e308, 5e-324, 1.0, 2.0, 10 ** 400, -10 ** 400, 'abc', '0.5', '', None, True,
           False, 1 + 2j, complex(0.5, 0), [0.5], [], {}, {'a': 1}, (0.5,), b'0.5',
           np.float64('nan'), np.int64(-3), np.bool_(True), np.array([0.5, 0.6]),
           np.zeros((3, 3)), object()]
BAD_NAMES = ['', ' ', 'bogus', 'z v', 'zv\nzvd', 'ZV\r', 'um__zv', 'si;rm -rf', 'ëi', '\x00',
             'x' * 500, 'sna-si-', 'hump_ei', '4hump_ei']
WRONG_TYPES = [None, 1, 1.5, [], ['zv'], {}, {'method': 'zv'}, b'zv', True, 1j, np.str_('x')]
ALIASES = ['ZV', 'Zvd', 'UM-ZV', 'um-2hump-ei', 'two_hump_ei', 'um_three_hump_ei', ' sna_si ',
           'Three-Hump-EI', 'UM_SI']
BAD_BANDS = [(), (0.8,), (0.8, 1.2, 1.4), 'ab', '0.8,1.2', {'low': 0.8, 'high': 1.2}, 1.2,
             [[0.8, 1.2]], (float('nan'), 1.2), (0.8, float('inf')), (1.2, 0.8), (0.0, 1.2),
             (-0.5, 1.5), (0.8, 1.0), (1.0, 1.2), (True, 1.2), (0.8, None), (0.8, '1.2'),
             np.array([[0.8], [1.2]]), (0.5, 10 ** 400), (1e-300, 1e300), {0.8, 1.2}]

CHEAP = {'zv', 'zvd', 'zvdd'}
CHEAP_UNDAMPED = {'ei', '2hump_ei', '3hump_ei', 'um_zv', 'sna_zv'}
#: The optimiser's pool: (damping, vtol, negative_amplitude, insensitivity, band).
POOL = [(0.0, 0.05, 0.5, 0.5, None), (0.0, 0.05, 0.25, 0.3, None), (0.0, 0.05, 1.0, 0.65, None),
        (0.0, 0.05, 0.0, None, (0.7, 1.3)), (0.0, 0.02, 0.75, 0.4, None),
        (0.05, 0.05, 0.5, 0.5, None), (0.1, 0.05, 1.0, None, (0.8, 1.4)),
        (0.0, 0.05, 0.5, None, (0.05, 1.95))]  # the last is out of reach: a refusal


def hostile_or(rng, valid):
    return rng.choice(HOSTILE) if rng.random() < 0.12 else valid


def draw_method(rng):
    r = rng.random()
    if r < 0.80:
        return rng.choice(METHODS)
    if r < 0.85:
        return rng.choice(ALIASES)
    if r < 0.90:
        return rng.choice(BAD_NAMES)
    return rng.choice(WRONG_TYPES)


def draw_band(rng):
    r = rng.random()
    if r < 0.75:
        return None
    if r < 0.90:
        return (rng.uniform(0.01, 0.999), rng.uniform(1.001, 3.0))
    return rng.choice(BAD_BANDS)


def canonical_or_none(method):
    try:
        return DesignRequest(method).method
    except ShaperDesignError:
        return None


def draw_request(rng):
    """One request: keyword arguments for design_shaper."""
    method = draw_method(rng)
    kw = {'method': method,
          'frequency_hz': hostile_or(rng, 10 ** rng.uniform(-6.5, 6.5)),
          'damping_ratio': hostile_or(rng, rng.choice([0.0, rng.uniform(0.0, 0.999)])),
          'vtol': hostile_or(rng, 10 ** rng.uniform(-4.5, 0.0)),
          'insensitivity': hostile_or(rng, rng.choice([None, rng.uniform(0.0, 2.0)])),
          'band': draw_band(rng),
          'negative_amplitude': hostile_or(rng, rng.uniform(0.0, 1.0))}
    name = canonical_or_none(method)
    undamped = type(kw['damping_ratio']) is float and kw['damping_ratio'] == 0.0
    cheap = name in CHEAP or (name in CHEAP_UNDAMPED and undamped)
    if name is not None and not cheap and _passes_validation(kw):
        damping, vtol, a_max, width, band = rng.choice(POOL)
        kw.update(damping_ratio=damping, vtol=vtol, negative_amplitude=a_max,
                  insensitivity=width, band=band)
    return kw


def _passes_validation(kw):
    try:
        DesignRequest(**kw)
    except ShaperDesignError:
        return False
    return True


def one_line(message):
    return bool(message) and '\n' not in message and '\r' not in message


def test_random_requests_design_or_refuse_with_one_line():
    rng = random.Random(SEED)
    refused = accepted = 0
    checked = {}
    for k in range(REQUESTS):
        kw = draw_request(rng)
        try:
            request = DesignRequest(**kw)
            shaper = design(request)
        except ShaperDesignError as error:
            assert one_line(str(error)), (k, kw, str(error))
            refused += 1
            continue
        except Exception as error:  # anything else escaping is the bug under test
            pytest.fail(f'request {k} {kw!r} raised {type(error).__name__}: {error}')
        accepted += 1
        again = design_shaper(**kw)  # the public entry point agrees
        np.testing.assert_array_equal(again.amplitudes, shaper.amplitudes)
        # the band check costs ~50 ms: each distinct normalized design is checked
        # once (at its request's frequency; V depends on w t only)
        key = (request.method, request.damping_ratio, request.vtol, request.negative_amplitude,
               request.design_band if request.method.endswith('si') else None,
               tuple(np.round(shaper.times * request.frequency_hz, 12)))
        if key not in checked:
            checked[key] = violations(shaper, request.method, request.frequency_hz,
                                      request.damping_ratio, request.vtol, request.design_band,
                                      request.negative_amplitude)
        assert checked[key] == [], (k, kw, checked[key])
        assert np.all(np.isfinite(shaper.times)) and math.isfinite(shaper.duration)
    # the mix exercises both outcomes in earnest
    assert accepted > 0.2 * REQUESTS and refused > 0.3 * REQUESTS, (accepted, refused)
