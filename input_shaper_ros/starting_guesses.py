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
Starting points for the band optimiser: generic starts and the warm-start table.

Every guess is ``(amplitudes, times)`` in normalized units (modeled
frequency 1 Hz). Generic starts spread a family's bell-shaped amplitudes
evenly over a duration estimated from the band width; random ones are the
multistart. The warm-start table holds minimum-duration designs at the
paper's Vtol = 5 %, zero damping, symmetric bands, built once offline
(:mod:`input_shaper_ros.table_builder`); a request starts from its
neighbours there, so one or two SLSQP polishes replace a multistart:
milliseconds instead of seconds.
"""
from functools import lru_cache
import json
from pathlib import Path

import numpy as np

from .band_optimiser import MAX_IMPULSES, tidy

__all__ = ['band_guesses', 'random_guesses', 'table_guesses', 'witness_guesses', 'sna_zvd_seed',
           'TABLE_PATH', 'TABLE_A_MAX', 'TABLE_WIDTHS']


def _even_guesses(amps, n_values, durations):
    for n in n_values:
        for duration in durations:
            yield amps.guess_amplitudes(n), np.linspace(0.0, duration, n)


def _duration_estimate(amps, width):
    """Rough normalized duration for a band width (positive SI: ~0.5 + 1.2 I)."""
    return max(0.15, (0.45 + 1.25 * width) * amps.duration_shrink)


def impulse_counts(amps, width):
    """Impulse counts worth starting from for a band `width`."""
    base = amps.base_impulse_count(width)
    step = amps.step
    return [c for c in (base - step, base, base + step, base + 2 * step)
            if amps.valid_count(c) and c <= MAX_IMPULSES]


def band_guesses(amps, band):
    """Even starts: a few impulse counts times a few durations round the estimate."""
    width = band[1] - band[0]
    estimate = _duration_estimate(amps, width)
    return list(_even_guesses(amps, impulse_counts(amps, width),
                              (0.8 * estimate, estimate, 1.25 * estimate)))


def random_guesses(amps, band, count, rng):
    """Random restarts: random impulse count, duration and times."""
    width = band[1] - band[0]
    counts = impulse_counts(amps, width)
    estimate = _duration_estimate(amps, width)
    for _ in range(count):
        n = int(rng.choice(counts))
        times = np.sort(rng.uniform(0.0, estimate * rng.uniform(0.6, 1.6), n))
        yield amps.guess_amplitudes(n), times - times[0]


# --------------------------------------------------------------------------
# The warm-start table
# --------------------------------------------------------------------------
TABLE_PATH = Path(__file__).with_name('data') / 'si_table.json'
TABLE_A_MAX = (0.0, 0.25, 0.5, 0.75, 1.0)
TABLE_WIDTHS = tuple(round(0.04 * k, 2) for k in range(1, 31))


@lru_cache(maxsize=1)
def load_table():
    """{A_max: [(insensitivity, amplitudes, times), ...]} from :data:`TABLE_PATH`."""
    if not TABLE_PATH.exists():
        return {}
    raw = json.loads(TABLE_PATH.read_text())
    return {float(a_max): [(row['insensitivity'],) + tidy(row['amplitudes'], row['times'])
                           for row in rows]
            for a_max, rows in raw['families'].items()}


def table_guesses(amps, band):
    """Neighbouring table designs, rescaled to the band's centre and width."""
    table = load_table()
    if not table:
        return []
    centre = 0.5 * (band[0] + band[1])
    width = (band[1] - band[0]) / centre
    key = amps.table_key
    # positive designs are no start for negative ones, nor the reverse
    usable = [k for k in table if (k == 0.0) == (key == 0.0)]
    keys = [key] if key in table else sorted(usable, key=lambda k: abs(k - key))[:2]
    per_key = []
    for k in keys:
        rows = table[k]
        widths = np.array([row[0] for row in rows])
        upper = int(np.clip(np.searchsorted(widths, width), 1, len(rows) - 1))
        (w0, a0, t0), (w1, a1, t1) = rows[upper - 1], rows[upper]
        near = [(a1, t1), (a0, t0)] if w1 - width < width - w0 else [(a0, t0), (a1, t1)]
        if len(t0) == len(t1):
            f = np.clip((width - w0) / (w1 - w0), 0.0, 1.0)
            near.insert(0, ((1 - f) * a0 + f * a1, (1 - f) * t0 + f * t1))
        per_key.append(near)
    guesses = []
    if len(keys) == 2 and len(per_key[0][0][1]) == len(per_key[1][0][1]):
        # between two tabulated A_max with the same structure: interpolate there too
        f = float(np.clip((key - keys[0]) / (keys[1] - keys[0]), 0.0, 1.0))  # no extrapolation
        (a0, t0), (a1, t1) = per_key[0][0], per_key[1][0]
        guesses.append(((1 - f) * a0 + f * a1, (1 - f) * t0 + f * t1))
    for near in per_key:
        guesses.extend(near)
    out, counts = [], set()
    for full, times in guesses:
        n = len(times)
        if amps.valid_count(n) and n not in counts:  # one start per impulse count
            counts.add(n)
            full = full if len(full) == n else amps.guess_amplitudes(n)
            out.append((amps.conform(full), times / centre))
    return out


def witness_guesses(amps, band, witnesses):
    """
    Return the reach table's designs (band, amplitudes, times) stretched onto `band`.

    Undamped, V depends on w t only: a design holding [low0, high0] with
    times divided by c = low / low0 holds [low, low * high0 / low0], which
    covers `band` when its ratio is no larger.
    """
    out = []
    for (low0, high0), amplitudes, times in witnesses:
        if high0 / low0 >= band[1] / band[0]:
            out.append((amps.conform(amplitudes), np.asarray(times) * low0 / band[0]))
    return out


#: Undamped 5-impulse SNA-ZVD designs (periods; odd amplitudes) at A_max 0
#: (ZVD with empty negative slots), 0.5 and 1 (UM-ZVD), found by multistart;
#: other A_max start from their interpolation and need one polish.
SNA_ZVD_SEEDS = {
    0.0: ((0.0, 0.25, 0.5, 0.75, 1.0), (0.25, 0.5, 0.25)),
    0.5: ((0.0, 0.1342, 0.4037, 0.6731, 0.8073), (0.5822, 0.8356, 0.5822)),
    1.0: ((0.0, 0.0895, 0.3662, 0.6430, 0.7325), (1.0, 1.0, 1.0)),
}


def sna_zvd_seed(amps):
    """Interpolated :data:`SNA_ZVD_SEEDS` start (amplitudes, times) for this A_max (UM: 1)."""
    a_max = amps.a_max
    low = max(k for k in SNA_ZVD_SEEDS if k <= a_max)
    high = min(k for k in SNA_ZVD_SEEDS if k >= a_max)
    f = 0.0 if high == low else (a_max - low) / (high - low)
    (t_low, a_low), (t_high, a_high) = SNA_ZVD_SEEDS[low], SNA_ZVD_SEEDS[high]
    times = (1 - f) * np.array(t_low) + f * np.array(t_high)
    odd = (1 - f) * np.array(a_low) + f * np.array(a_high)
    free = np.clip(odd, a_max, 1.0) if amps.kind == 'sna' else []
    return amps.expand(5, free), times
