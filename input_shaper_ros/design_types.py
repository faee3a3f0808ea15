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
The design library's shared vocabulary: requests, shapers, errors, defaults, ranges.

A leaf module: it imports nothing of the package, so every other module of
the library (the closed forms, the solvers, the registry, the façade
:mod:`input_shaper_ros.shapers`) can import it without a circle.

The method *names* live here because :class:`DesignRequest` checks them;
:mod:`input_shaper_ros.shaper_registry` maps each name to its designer and
refuses to import if a name has no row or a row no name.
"""
from dataclasses import dataclass
import math
import numbers

import numpy as np

__all__ = ['ShaperDesignError', 'Shaper', 'DesignRequest', 'merge_coincident', 'canonical_method',
           'METHODS', 'DEFAULT_METHOD', 'DEFAULT_FREQUENCY_HZ', 'DEFAULT_DAMPING_RATIO',
           'DEFAULT_VTOL', 'DEFAULT_NEGATIVE_AMPLITUDE', 'DEFAULT_INSENSITIVITY',
           'FREQUENCY_RANGE_HZ', 'DAMPING_RATIO_MAX', 'VTOL_RANGE', 'shown']


class ShaperDesignError(ValueError):
    """A design request that cannot be met; the message is one line."""


# --------------------------------------------------------------------------
# Defaults (the CLI, the node's parameters and the experiment SPEC read these)
# --------------------------------------------------------------------------
DEFAULT_METHOD = 'zv'
#: The paper's design point, Hz.
DEFAULT_FREQUENCY_HZ = 0.74
DEFAULT_DAMPING_RATIO = 0.0
#: Tolerable vibration of the EI and SI methods, fraction (the paper's 5 %).
DEFAULT_VTOL = 0.05
#: A_max of the SNA methods, eq. (5).
DEFAULT_NEGATIVE_AMPLITUDE = 0.5
#: I(vtol) used by the specified-insensitivity methods when none is given.
DEFAULT_INSENSITIVITY = 0.5

#: Modeled frequencies a design accepts, Hz: impulse times stay finite and resolvable.
FREQUENCY_RANGE_HZ = (1e-6, 1e6)
#: Largest modeled damping ratio: there the closed forms' decay K = exp(-z pi /
#: sqrt(1 - z^2)) is 3e-10 already; beyond, later impulses vanish beside the first
#: (and underflow to 0 near z = 0.99999): the designs degenerate.
DAMPING_RATIO_MAX = 0.99
#: vtol range [low, high): below 1e-4 the solvers' 1e-7 tolerance on V is no longer small.
VTOL_RANGE = (1e-4, 1.0)

# --------------------------------------------------------------------------
# Method names
# --------------------------------------------------------------------------
#: Every method, in the order the CLI and the node list them.
METHODS = ('zv', 'mzv', 'zvd', 'zvdd', 'ei', '2hump_ei', '3hump_ei', 'si',
           'um_zv', 'um_zvd', 'um_ei', 'um_2hump_ei', 'um_3hump_ei', 'um_si',
           'sna_zv', 'sna_zvd', 'sna_si')

_ALIASES = {'two_hump_ei': '2hump_ei', 'three_hump_ei': '3hump_ei',
            'um_two_hump_ei': 'um_2hump_ei', 'um_three_hump_ei': 'um_3hump_ei'}


def canonical_method(name):
    """Canonical method name: case-insensitive, '-' and '_' equal."""
    if not isinstance(name, str):
        raise ShaperDesignError(f'method must be a string, not {type(name).__name__}')
    key = name.strip().lower().replace('-', '_')
    key = _ALIASES.get(key, key)
    if key not in METHODS:
        raise ShaperDesignError(f'unknown method {shown(name)}; '
                                f"choose one of: {', '.join(METHODS)}")
    return key


# --------------------------------------------------------------------------
# Shapers
# --------------------------------------------------------------------------
def merge_coincident(amplitudes, times, time_tol=1e-9, amplitude_tol=1e-12,
                     keep_opposite=False):
    """
    Impulses within `time_tol` of each other merged, vanishing ones dropped.

    Coincident impulses are summed at the first instant. With
    ``keep_opposite`` (the solvers' tidying, which keeps a family's
    structure) only impulses of one sign are summed: an opposite pair is
    removed together if it cancels to within `amplitude_tol` and otherwise
    left as two impulses. Times are shifted to start at 0.

    Returns
    -------
    (amplitudes, times) : ndarray, ndarray

    """
    merged = []  # [amplitude, time] of each kept impulse
    for a, t in zip(np.asarray(amplitudes, dtype=float), np.asarray(times, dtype=float)):
        a, t = float(a), float(t)
        if merged and t - merged[-1][1] <= time_tol:
            top = merged[-1]
            if not keep_opposite:
                top[0] += a
                continue
            if abs(top[0] + a) <= amplitude_tol:
                merged.pop()
                continue
            if top[0] * a > 0:
                top[0] += a
                continue
        merged.append([a, t])
    kept = [(a, t) for a, t in merged if abs(a) > 1e-12]
    out_a = np.array([a for a, _ in kept])
    out_t = np.array([t for _, t in kept])
    return out_a, out_t - out_t[0]


def check_impulses(amplitudes, times, error=ShaperDesignError, unit_sum=False):
    """
    Return validated float arrays (amplitudes, times) of one impulse sequence.

    Raises `error` with a one-line reason: empty, mismatched, non-finite,
    times not starting at 0 or decreasing, or (``unit_sum``) amplitudes not
    summing to 1.
    """
    a = np.array(amplitudes, dtype=float).ravel()
    t = np.array(times, dtype=float).ravel()
    if a.size == 0 or a.shape != t.shape:
        raise error('a shaper needs as many amplitudes as times, at least one')
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(t))):
        raise error('shaper amplitudes and times must be finite')
    if t[0] != 0.0 or np.any(np.diff(t) < 0.0):
        raise error('shaper times must start at 0 and not decrease')
    if unit_sum and abs(a.sum() - 1.0) > 1e-9:
        raise error(f'shaper amplitudes must sum to 1, got {a.sum():.12g}')
    return a, t


@dataclass(frozen=True)
class Shaper:
    """An impulse sequence: amplitudes sum to 1, times start at 0 (seconds)."""

    amplitudes: np.ndarray
    times: np.ndarray
    method: str = 'custom'
    frequency_hz: float = float('nan')
    damping_ratio: float = 0.0

    def __post_init__(self):
        amplitudes, times = check_impulses(self.amplitudes, self.times)
        amplitudes.flags.writeable = False
        times.flags.writeable = False
        object.__setattr__(self, 'amplitudes', amplitudes)
        object.__setattr__(self, 'times', times)

    @property
    def duration(self):
        """Time of the last impulse, seconds."""
        return float(self.times[-1])

    def convolve(self, other):
        """Return the shaper for both modes: every impulse pair, times added (multi-mode)."""
        amplitudes = np.multiply.outer(self.amplitudes, other.amplitudes).ravel()
        times = np.add.outer(self.times, other.times).ravel()
        order = np.argsort(times, kind='stable')
        merged_a, merged_t = merge_coincident(amplitudes[order], times[order])
        return Shaper(merged_a, merged_t, f'{self.method}*{other.method}',
                      self.frequency_hz, self.damping_ratio)


# --------------------------------------------------------------------------
# Requests
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class DesignRequest:
    """
    A validated design request: the design parameters of the CLI, the node and the YAML.

    Every field is checked here, so a design function only ever sees finite
    numbers in range; anything else raises :class:`ShaperDesignError` with a
    one-line reason.
    """

    method: str = DEFAULT_METHOD
    frequency_hz: float = DEFAULT_FREQUENCY_HZ
    damping_ratio: float = DEFAULT_DAMPING_RATIO
    vtol: float = DEFAULT_VTOL
    insensitivity: float = None
    band: tuple = None
    negative_amplitude: float = DEFAULT_NEGATIVE_AMPLITUDE

    def __post_init__(self):
        object.__setattr__(self, 'method', canonical_method(self.method))
        for name in ('frequency_hz', 'damping_ratio', 'vtol', 'negative_amplitude'):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        low, high = FREQUENCY_RANGE_HZ
        if self.frequency_hz <= 0.0:
            raise ShaperDesignError(f'frequency_hz must be > 0, got {self.frequency_hz:g}')
        if not low <= self.frequency_hz <= high:
            raise ShaperDesignError(
                f'frequency_hz must be in [{low:g}, {high:g}] Hz, got {self.frequency_hz:g}')
        if not 0.0 <= self.damping_ratio < 1.0:
            raise ShaperDesignError(f'damping_ratio must be in [0, 1), got {self.damping_ratio:g}')
        if self.damping_ratio > DAMPING_RATIO_MAX:
            raise ShaperDesignError(f'damping_ratio must be at most {DAMPING_RATIO_MAX:g} '
                                    f'(the designs degenerate towards 1), got '
                                    f'{self.damping_ratio:g}')
        low, high = VTOL_RANGE
        if not 0.0 < self.vtol < 1.0:
            raise ShaperDesignError(f'vtol must be in (0, 1), got {self.vtol:g}')
        if self.vtol < low:
            raise ShaperDesignError(f"vtol must be at least {low:g} (below it the solvers' "
                                    f'tolerance is not small beside it), got {self.vtol:g}')
        if not 0.0 <= self.negative_amplitude <= 1.0:
            raise ShaperDesignError(
                f'negative_amplitude must be in [0, 1], got {self.negative_amplitude:g}')
        if self.insensitivity is not None:
            value = _finite('insensitivity', self.insensitivity)
            if not 0.0 < value < 2.0:
                raise ShaperDesignError(f'insensitivity must be in (0, 2), got {value:g}')
            object.__setattr__(self, 'insensitivity', value)
        if self.band is not None:
            object.__setattr__(self, 'band', _band(self.band))

    @property
    def design_band(self):
        """Return the normalized [low, high] the SI methods must hold V <= vtol over."""
        if self.band is not None:
            return self.band
        width = DEFAULT_INSENSITIVITY if self.insensitivity is None else self.insensitivity
        return (1.0 - width / 2.0, 1.0 + width / 2.0)


def shown(value, limit=60):
    """Return a value as it reads in a one-line reason: repr, one line, at most `limit` chars."""
    try:
        text = repr(value)
    except Exception:  # a foreign object's broken __repr__ must not hide the reason
        text = f'<{type(value).__name__}>'
    text = ' '.join(text.split())
    return text if len(text) <= limit else text[:limit - 3] + '...'


def _finite(name, value):
    """`value` as a finite float; a real number only (no bool, str, complex, None)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ShaperDesignError(f'{name} must be a number, got {shown(value)}')
    try:
        value = float(value)
    except (TypeError, ValueError, OverflowError):  # e.g. an int beyond float range
        raise ShaperDesignError(f'{name} must be a number, got {shown(value)}') from None
    if not math.isfinite(value):
        raise ShaperDesignError(f'{name} must be finite, got {value}')
    return value


def _band(band):
    """Return a band as (low, high) floats with 0 < low < 1 < high."""
    if isinstance(band, (str, bytes, dict, set)) or not hasattr(band, '__len__'):
        raise ShaperDesignError(f'band must be [low, high], got {shown(band)}')
    if len(band) != 2:
        raise ShaperDesignError(f'band must be [low, high], two numbers, got {shown(band)}')
    low, high = (_finite('band', b) for b in band)
    if not 0.0 < low < 1.0 < high:
        raise ShaperDesignError(
            f'band must be [low, high] normalized frequencies with 0 < low < 1 < high, '
            f'got {[low, high]}')
    return (low, high)
