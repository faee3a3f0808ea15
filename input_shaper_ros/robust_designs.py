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
Robust designs per family: UM, SNA and SI (and damped EI), cached, normalized.

The designers the registry (:mod:`input_shaper_ros.shaper_registry`) names
for every method without a closed form. Each takes a validated
:class:`~input_shaper_ros.design_types.DesignRequest` and returns
``(amplitudes, times)`` in seconds. Designs are made in normalized units
(modeled frequency 1 Hz, :mod:`input_shaper_ros.band_optimiser`) and scaled
by 1 / frequency_hz; the normalized designs are cached, refusals too.
"""
from functools import lru_cache, wraps

import numpy as np

from . import closed_forms
from .amplitude_families import family_for, NEGLIGIBLE_AMPLITUDE
from .band_optimiser import (holds, MAX_IMPULSES, optimise, optimise_screened,
                             Spec, tidy, WARM_FTOL)
from .design_types import ShaperDesignError
from .ei_humps import ei_damped, um_ei_undamped
from .reach import band_reach
from .starting_guesses import band_guesses, sna_zvd_seed, table_guesses, witness_guesses

__all__ = ['si', 'um_si', 'sna_si', 'um_zv', 'um_zvd', 'sna_zv', 'sna_zvd', 'ei_family',
           'optimise_band', 'clear_caches']


def _cached(maxsize):
    """
    lru_cache that remembers refusals too: a refused request is refused again at once.

    The optimiser can take seconds to give up on a request; a node asked the
    same infeasible design twice (a retry, a parameter file reloaded) should
    not pay that again.
    """
    def decorate(function):
        @lru_cache(maxsize=maxsize)
        def outcome(*args):
            try:
                return True, function(*args)
            except ShaperDesignError as error:
                return False, str(error)

        @wraps(function)
        def cached(*args):
            designed, value = outcome(*args)
            if not designed:
                raise ShaperDesignError(value)
            return value
        cached.cache_clear = outcome.cache_clear
        return cached
    return decorate


def _band_refusal(amps, vtol, band, reach=None):
    """Return the reason; past the reach table, it names the widest ratio reached."""
    reason = (f'no {amps.name} shaper with at most {MAX_IMPULSES} impulses holds V <= '
              f'{vtol:g} over normalized band [{band[0]:g}, {band[1]:g}]')
    if reach is not None:
        sna = f' and A_max {reach.a_max_node:g}' if amps.kind == 'sna' else ''
        reason += (f' (ratio {band[1] / band[0]:.4g}): the widest band this library reaches '
                   f'at Vtol {reach.vtol_node:g}{sna} is ratio {reach.measured:.4g}')
    return ShaperDesignError(reason)


@_cached(maxsize=512)
def _normalized_band_design(kind, a_max, zeta, vtol, band):
    amps = family_for(kind, a_max)
    reach = band_reach(amps, zeta, vtol)
    if reach is not None and band[1] / band[0] > reach.bound:
        raise _band_refusal(amps, vtol, band, reach)
    spec = Spec('band', zeta, vtol, band)
    found = optimise_band(amps, spec)
    if found is None and reach is not None:
        found = _from_witnesses(amps, spec, reach.witnesses)
    if found is None:
        raise _band_refusal(amps, vtol, band)
    return found


def _from_witnesses(amps, spec, witnesses):
    """
    Design from the reach table's widest designs, when the usual starts found nothing.

    Inside the table's reach a design exists (the witness, stretched onto
    the band); the optimiser shortens it, and if that fails the stretched
    witness itself is the design.
    """
    guesses = witness_guesses(amps, spec.band, witnesses)
    found = optimise(spec, amps, guesses, ftol=WARM_FTOL) if guesses else None
    if found is None:
        found = next((d for d in (tidy(a, t) for a, t in guesses) if holds(spec, amps, *d)), None)
    return found


def optimise_band(amps, spec):
    """
    Run the optimiser alone, no feasibility bound: return (amplitudes, times) or None.

    Table starts first; outside the table's reach, the slower generic starts.
    """
    found = optimise_screened(spec, amps, table_guesses(amps, spec.band))
    if found is None:
        found = optimise(spec, amps, band_guesses(amps, spec.band))
    return found


@_cached(maxsize=128)
def _normalized_zero_design(kind, a_max, zeta, order):
    """Minimum-duration ZV (order 1) or ZVD (order 2) shaper, normalized."""
    amps = family_for(kind, a_max)
    spec = Spec('zv' if order == 1 else 'zvd', zeta)
    if zeta > 0.0:  # continue from the undamped design: one polish
        found = optimise(spec, amps, [_normalized_zero_design(kind, a_max, 0.0, order)])
        if found is not None:
            return found
    elif order == 2 and amps.kind != 'positive':
        found = optimise(spec, amps, [sna_zvd_seed(amps)])
        if found is not None:
            return found
    n = {1: 2 if amps.kind == 'positive' else 3, 2: 3 if amps.kind == 'positive' else 5}[order]
    rng = np.random.default_rng(7)
    guesses = []  # the family's own count: UM-ZV is three impulses, UM-ZVD five
    for duration in np.linspace(0.2, 1.2, 6) * order:
        guesses.append((amps.guess_amplitudes(n), np.linspace(0.0, duration, n)))
        times = np.sort(rng.uniform(0.0, duration, n))
        guesses.append((amps.guess_amplitudes(n), times - times[0]))
    found = optimise(spec, amps, guesses)
    if found is None:
        raise ShaperDesignError(
            f"no {amps.name} {'ZV' if order == 1 else 'ZVD'} shaper found for "
            f'damping ratio {zeta:g}' + (f' (A_max {a_max:g})' if amps.kind == 'sna' else ''))
    return found


@_cached(maxsize=128)
def _normalized_ei(humps, positive, vtol, zeta):
    if zeta > 0.0:
        amps0, times0 = _normalized_ei(humps, positive, vtol, 0.0)
        return ei_damped(amps0, times0, humps, positive, vtol, zeta)
    if positive:
        return closed_forms.ei_undamped(humps, 1.0, vtol)
    return um_ei_undamped(humps, vtol)


def _scaled(found, req):
    amplitudes, times = found
    return np.array(amplitudes, dtype=float), np.array(times, dtype=float) / req.frequency_hz


def _band_of(req):
    return tuple(round(b, 12) for b in req.design_band)


def si(req):
    """Design Specified Insensitivity: positive, minimum duration over the band."""
    return _scaled(_normalized_band_design('positive', 0.0, req.damping_ratio, req.vtol,
                                           _band_of(req)), req)


def um_si(req):
    """UM-SI: unity magnitude, minimum duration over the band (Fig. 5)."""
    return _scaled(_normalized_band_design('um', 1.0, req.damping_ratio, req.vtol,
                                           _band_of(req)), req)


def sna_si(req):
    """SNA-SI (Section IV): SNA amplitudes, eq. (6), minimum duration over the band."""
    return _scaled(_normalized_band_design('sna', req.negative_amplitude, req.damping_ratio,
                                           req.vtol, _band_of(req)), req)


def um_zv(req):
    """UM-ZV: the closed form undamped, minimum duration damped."""
    if req.damping_ratio == 0.0:
        return closed_forms.um_zv_undamped(req.frequency_hz)
    return _scaled(_normalized_zero_design('um', 1.0, req.damping_ratio, 1), req)


def um_zvd(req):
    """UM-ZVD: minimum duration, zero vibration and slope at the modeled frequency."""
    return _scaled(_normalized_zero_design('um', 1.0, req.damping_ratio, 2), req)


def sna_zv(req):
    """SNA-ZV: the closed form undamped (A_max > 0), minimum duration otherwise."""
    a_max = req.negative_amplitude
    if req.damping_ratio == 0.0 and a_max > NEGLIGIBLE_AMPLITUDE:
        return closed_forms.sna_zv_undamped(req.frequency_hz, a_max)
    return _scaled(_normalized_zero_design('sna', a_max, req.damping_ratio, 1), req)


def sna_zvd(req):
    """SNA-ZVD: minimum duration with SNA amplitudes, zero vibration and slope."""
    return _scaled(_normalized_zero_design('sna', req.negative_amplitude, req.damping_ratio, 2),
                   req)


def ei_family(humps, positive, req):
    """EI (positive; solved when damped) or UM-EI shaper with 1, 2 or 3 humps."""
    return _scaled(_normalized_ei(humps, positive, req.vtol, req.damping_ratio), req)


def clear_caches():
    """Forget cached designs (benchmarks time cold designs)."""
    for cached in (_normalized_band_design, _normalized_zero_design, _normalized_ei):
        cached.cache_clear()
