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
The reach table: refusals just past it, designs just inside, and its consistency.

The table (:mod:`input_shaper_ros.reach`) is measured offline; these tests
check that what it says holds: each witness design holds its band, a
request a little past the bound is refused with one line, a request at the
widest measured ratio is designed and meets its constraints
(:mod:`shaper_checks`), and, in the slow test, the optimiser's own starts
find nothing past the bound.
"""
from input_shaper_ros import reach, robust_designs
from input_shaper_ros.amplitude_families import family_for
from input_shaper_ros.band_optimiser import holds, MAX_IMPULSES, Spec
from input_shaper_ros.shapers import design_shaper, ShaperDesignError
from input_shaper_ros.starting_guesses import TABLE_A_MAX, TABLE_WIDTHS
import numpy as np
import pytest
from shaper_checks import violations


def placed(ratio, where):
    """Return a band of this ratio round 1: low end near 1 (0.2), centred (0.5) or high (0.8)."""
    low = ratio ** -where
    return (low, low * ratio)


def edge(a_max, vtol):
    return reach.band_reach(family_for('sna', a_max), 0.0, vtol)


def _tabulated():
    """List (method, A_max, Vtol) at every tabulated node, and between nodes and A_max."""
    band = reach.load_reach()['band']
    cases = []
    for key, rows in band.items():
        a_max = float(key)
        method = {0.0: 'si', 1.0: 'um_si'}.get(a_max, 'sna_si')
        vtols = [row['vtol'] for row in rows]
        between = [np.sqrt(x * y) for x, y in zip(vtols, vtols[1:])] + [max(1e-4, vtols[0] / 2)]
        cases += [(method, a_max, vtol) for vtol in vtols + between]
    keys = sorted(float(k) for k in band)
    for low, high in zip(keys, keys[1:]):
        common = ({r['vtol'] for r in band[f'{low:g}']}
                  & {r['vtol'] for r in band[f'{high:g}']})
        cases += [('sna_si', round(0.5 * (low + high), 3), vtol) for vtol in sorted(common)]
    return cases


def test_table_is_package_data_and_covers_the_paper_families_at_5_percent():
    table = reach.load_reach()
    assert reach.REACH_PATH.parent.name == 'data'
    assert {float(k) for k in table['band']} <= {0.0, 0.25, 0.5, 0.75, 1.0}
    assert edge(1.0, 0.05).measured > 3.0  # UM-SI at the paper's Vtol
    for rows in table['band'].values():
        assert all(row['ratio'] > 1.0 for row in rows)


@pytest.mark.parametrize('key', sorted(reach.load_reach()['band']))
def test_every_witness_holds_its_band(key):
    amps = family_for('sna', float(key))
    for row in reach.load_reach()['band'][key]:
        amplitudes, times = np.array(row['amplitudes']), np.array(row['times'])
        spec = Spec('band', 0.0, row['vtol'], tuple(row['band']))
        assert len(times) <= MAX_IMPULSES
        assert holds(spec, amps, amplitudes, times), (key, row['vtol'])
        assert row['band'][1] / row['band'][0] == pytest.approx(row['ratio'])


@pytest.mark.parametrize('method, a_max, vtol', _tabulated())
def test_just_past_the_reach_is_refused_in_one_line(method, a_max, vtol):
    past = edge(a_max, vtol)
    ratio = past.bound * 1.001
    for where in (0.2, 0.5, 0.8):
        robust_designs.clear_caches()
        band = placed(ratio, where)
        with pytest.raises(ShaperDesignError) as refusal:
            design_shaper(method, 0.6, 0.0, vtol, band=band, negative_amplitude=a_max)
        reason = str(refusal.value)
        assert '\n' not in reason
        assert f'the widest band this library reaches at Vtol {past.vtol_node:g}' in reason
        assert f'is ratio {past.measured:.4g}' in reason


@pytest.mark.parametrize('a_max', [float(k) for k in reach.load_reach()['band']])
def test_the_reach_never_falls_as_vtol_grows(a_max):
    """A witness at one Vtol holds at every larger one: the reach is the widest below."""
    rows = reach.load_reach()['band'][f'{a_max:g}']
    last = rows[-1]['vtol']
    assert reach.band_reach(family_for('sna', a_max), 0.0, last * 1.01) is None
    vtols = np.geomspace(1e-4, last, 60)
    bounds = [edge(a_max, vtol).bound for vtol in vtols]
    assert np.all(np.diff(bounds) >= 0.0)
    for row in rows:
        widest = max(r['ratio'] for r in rows if r['vtol'] <= row['vtol'])
        assert edge(a_max, row['vtol']).measured == widest
        assert edge(a_max, row['vtol']).bound == pytest.approx(reach.REACH_MARGIN * widest)


@pytest.mark.slow
@pytest.mark.parametrize('method, a_max, vtol',
                         [('um_si', 1.0, 0.05), ('si', 0.0, 0.05), ('sna_si', 0.5, 0.05),
                          # far past what a degree-30 polynomial reaches (ratio 71 at 0.5)
                          ('si', 0.0, 0.5), ('sna_si', 0.25, 0.8), ('um_si', 1.0, 0.95)])
def test_just_inside_the_reach_is_designed_and_holds(method, a_max, vtol):
    """At the widest measured ratio, where the optimiser's own starts may fail, a design."""
    band = placed(edge(a_max, vtol).measured * 0.999, 0.5)
    robust_designs.clear_caches()
    shaper = design_shaper(method, 0.6, 0.0, vtol, band=band, negative_amplitude=a_max)
    assert violations(shaper, method, 0.6, 0.0, vtol, band, a_max) == []
    assert len(shaper.times) <= MAX_IMPULSES


@pytest.mark.slow
@pytest.mark.parametrize('a_max, vtol', [(1.0, 0.05), (0.0, 0.05), (0.5, 0.05)])
def test_the_optimiser_alone_finds_nothing_past_the_reach(a_max, vtol):
    """What the table refuses, the optimiser's own starts do not design either."""
    amps = family_for('sna', a_max)
    band = placed(edge(a_max, vtol).bound * 1.001, 0.5)
    assert robust_designs.optimise_band(amps, Spec('band', 0.0, vtol, band)) is None


# --- the bound against requests designed elsewhere in the suite ------------
#: Requests the optimiser designs, at the edge of its reach (ratio high / low):
#: the bound must let every one through.
REACHED = [('si', 0.0, 0.05, (0.375, 1.625)),
           pytest.param('um_si', 1.0, 0.05, (0.35, 1.65), marks=pytest.mark.slow),  # 15 impulses
           ('si', 0.0, 0.5, (0.1, 1.9)), ('sna_si', 0.5, 0.05, (0.4, 1.6))]


@pytest.mark.parametrize('method,a_max,vtol,band', REACHED)
def test_the_bound_passes_what_the_optimiser_reaches(method, a_max, vtol, band):
    assert band[1] / band[0] <= edge(a_max, vtol).bound
    s = design_shaper(method, 1.0, vtol=vtol, band=band, negative_amplitude=a_max)
    assert violations(s, method, 1.0, 0.0, vtol, band, a_max) == []


def test_the_bound_passes_every_table_width_and_the_property_tests_ranges():
    for a_max in TABLE_A_MAX:
        for width in TABLE_WIDTHS:
            for vtol in (0.02, 0.05, 0.1):
                assert (1 + width / 2) / (1 - width / 2) <= edge(a_max, vtol).bound
        for low, high in [(0.6, 1.5), (0.6, 1.05), (0.95, 1.5)]:  # test_unsymmetric_bands' box
            assert high / low <= edge(a_max, 0.02).bound


def test_out_of_reach_bands_are_refused_by_the_bound_with_the_optimisers_reason():
    # the request took 2.5 s to refuse (the optimiser gave up); the
    # reach table refuses it before the optimiser starts (timed in bench_refusals.py)
    for method, family, a_max in [('si', 'positive', 0.0), ('um_si', 'unity-magnitude', 1.0),
                                  ('sna_si', 'specified-negative-amplitude', 0.5)]:
        assert 1.95 / 0.05 > edge(a_max, 0.05).bound
        with pytest.raises(ShaperDesignError) as error:
            design_shaper(method, 0.74, band=(0.05, 1.95), negative_amplitude=a_max)
        assert str(error.value).startswith(
            f'no {family} shaper with at most 15 impulses holds V <= 0.05 over normalized '
            'band [0.05, 1.95] (ratio 39): the widest band this library reaches at Vtol 0.05')
