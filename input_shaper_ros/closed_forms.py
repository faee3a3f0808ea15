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
Closed-form shapers, Klipper style: each a short function of the modeled mode.

ZV, MZV, ZVD, ZVDD, undamped EI / UM-ZV / SNA-ZV. Every function takes the
modeled frequency (Hz) and damping ratio (and vtol where the method has one)
and returns ``(amplitudes, times)``, times in seconds from 0.
K = exp(-z pi / sqrt(1 - z^2)) is the decay over half a damped period; Td is
the damped period. Nothing of the package is imported.
"""
import math

import numpy as np

__all__ = ['zv', 'mzv', 'zvd', 'zvdd', 'ei_undamped', 'um_zv_undamped', 'sna_zv_undamped']

TWO_PI = 2.0 * math.pi


def decay_and_period(frequency_hz, damping_ratio):
    """(K, Td): decay over half a damped period, and the damped period (s)."""
    root = math.sqrt(1.0 - damping_ratio ** 2)
    return math.exp(-damping_ratio * math.pi / root), 1.0 / (frequency_hz * root)


def _binomial(order, frequency_hz, damping_ratio):
    """ZV (order 1), ZVD (2), ZVDD (3): (1 + K z^-1)^order, normalized."""
    k, period = decay_and_period(frequency_hz, damping_ratio)
    coefficients = np.array([math.comb(order, i) * k ** i for i in range(order + 1)])
    return coefficients / coefficients.sum(), 0.5 * period * np.arange(order + 1)


def zv(frequency_hz, damping_ratio):
    """Zero vibration: two impulses half a damped period apart."""
    return _binomial(1, frequency_hz, damping_ratio)


def mzv(frequency_hz, damping_ratio):
    """
    Design the modified ZV (Klipper's MZV): three impulses at 0, 3/8 and 3/4 of the damped period.

    The impulses sit at damped phases 0, 3 pi / 4 and 3 pi / 2. With
    c = (1 - 1/sqrt2, sqrt2 - 1, 1 - 1/sqrt2) the vectors c_i exp(j phi_i)
    sum to zero (real: c1 - c2/sqrt2 = 0; imaginary: c2/sqrt2 - c3 = 0) and
    sum(c) = 1. Damped, eqs. (1)-(3) weigh impulse i by exp(z w t_i), so
    A_i = c_i K^i, K = exp(-(3/4) z pi / sqrt(1 - z^2)) the decay over 3/8 of
    a damped period, makes the weighted sum c_i exp(j phi_i) again: V = 0 at
    the modeled frequency and damping. Normalized to sum 1.
    """
    root = math.sqrt(1.0 - damping_ratio ** 2)
    k = math.exp(-0.75 * damping_ratio * math.pi / root)
    outer = 1.0 - 1.0 / math.sqrt(2.0)
    amplitudes = np.array([outer, (math.sqrt(2.0) - 1.0) * k, outer * k * k])
    period = 1.0 / (frequency_hz * root)
    return amplitudes / amplitudes.sum(), np.array([0.0, 0.375, 0.75]) * period


def zvd(frequency_hz, damping_ratio):
    """Zero vibration and derivative: three impulses, 1 : 2K : K^2."""
    return _binomial(2, frequency_hz, damping_ratio)


def zvdd(frequency_hz, damping_ratio):
    """ZVDD: four impulses, 1 : 3K : 3K^2 : K^3."""
    return _binomial(3, frequency_hz, damping_ratio)


def ei_undamped(humps, frequency_hz, vtol):
    """EI with 1, 2 or 3 humps of height vtol, zero damping (Singhose et al. 1997)."""
    v = vtol
    if humps == 1:
        a = [(1 + v) / 4, (1 - v) / 2, (1 + v) / 4]
    elif humps == 2:
        x = (v * v * (math.sqrt(1 - v * v) + 1)) ** (1.0 / 3.0)
        a1 = (3 * x * x + 2 * x + 3 * v * v) / (16 * x)
        a = [a1, 0.5 - a1, 0.5 - a1, a1]
    else:
        a1 = (1 + 3 * v + 2 * math.sqrt(2 * (v * v + v))) / 16
        a2 = (1 - v) / 4
        a = [a1, a2, 1 - 2 * (a1 + a2), a2, a1]
    return np.array(a), 0.5 / frequency_hz * np.arange(len(a))


def um_zv_undamped(frequency_hz):
    """UM-ZV, zero damping: 1, -1, 1 at 0, T/6, T/3."""
    return np.array([1.0, -1.0, 1.0]), np.array([0.0, 1 / 6, 1 / 3]) / frequency_hz


def sna_zv_undamped(frequency_hz, a_max):
    """SNA-ZV, zero damping: (1+A)/2, -A, (1+A)/2; t3 = 2 acos(A / (1 + A)) / w."""
    t3 = 2.0 * math.acos(a_max / (1.0 + a_max)) / TWO_PI
    return (np.array([(1 + a_max) / 2, -a_max, (1 + a_max) / 2]),
            np.array([0.0, t3 / 2, t3]) / frequency_hz)
