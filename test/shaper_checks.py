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
Independent checks of a designed shaper's constraints.

Written from the paper's definitions, not from the design code: the only
thing shared with the library is numpy.
"""
import numpy as np

POSITIVE = {'zv', 'mzv', 'zvd', 'zvdd', 'ei', '2hump_ei', '3hump_ei', 'si'}
UNITY = {'um_zv', 'um_zvd', 'um_ei', 'um_2hump_ei', 'um_3hump_ei', 'um_si'}
SNA = {'sna_zv', 'sna_zvd', 'sna_si'}
ZERO_VIBRATION = {'zv', 'mzv', 'zvd', 'zvdd', 'um_zv', 'um_zvd', 'sna_zv', 'sna_zvd'}
BAND_METHODS = {'si', 'um_si', 'sna_si'}


def residual(amplitudes, times, omega, zeta):
    """Eqs. (1)-(3), written out once more, for a vector of frequencies."""
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    wd = omega * np.sqrt(1 - zeta ** 2)
    c = np.array([np.sum(amplitudes * np.exp(zeta * w * times) * np.cos(d * times))
                  for w, d in zip(omega, wd)])
    s = np.array([np.sum(amplitudes * np.exp(zeta * w * times) * np.sin(d * times))
                  for w, d in zip(omega, wd)])
    return np.exp(-zeta * omega * times[-1]) * np.hypot(c, s)


def violations(shaper, method, frequency_hz, zeta=0.0, vtol=0.05, band=None,
               a_max=None):
    """List of broken constraints (empty when the shaper is valid)."""
    a = np.asarray(shaper.amplitudes)
    t = np.asarray(shaper.times)
    bad = []
    if abs(a.sum() - 1.0) > 1e-9:
        bad.append(f'amplitudes sum to {a.sum()}')
    if t[0] != 0.0 or np.any(np.diff(t) < 0):
        bad.append('times do not start at 0 and increase')
    if method in POSITIVE and np.any(a <= 0):
        bad.append('positive shaper has a non-positive impulse')
    if method in UNITY:
        expected = (-1.0) ** np.arange(len(a))
        if not np.allclose(a, expected, atol=1e-12):
            bad.append(f'UM amplitudes do not alternate +1/-1: {a}')
    if method in SNA and a_max > 1e-9:  # below that, SNA designs as the positive shaper
        odd, even = a[0::2], a[1::2]
        if np.any(odd <= 0) or np.any(odd > 1 + 1e-12):
            bad.append(f'SNA odd impulses outside (0, 1]: {odd}')
        if not np.allclose(even, -a_max, atol=1e-12):
            bad.append(f'SNA even impulses are not -A_max: {even}')
        running = np.cumsum(a)
        if np.any(running < -1e-9) or np.any(running > 1 + 1e-9):
            bad.append(f'running sums outside [0, 1] (eq. 6): {running}')
        window = 0.02 / frequency_hz  # a short window of the period
        for start in t:
            inside = (t >= start) & (t < start + window)
            if a[inside].sum() < -a_max - 1e-9:
                bad.append(f'net {a[inside].sum():.4f} below -A_max within {window:.3g} s')
                break
    omega_m = 2 * np.pi * frequency_hz
    if method in ZERO_VIBRATION:
        v = residual(a, t, omega_m, zeta)[0]
        if v >= 1e-9:
            bad.append(f'V(w_m) = {v:.3g}, not zero')
    if method in BAND_METHODS:
        grid = np.linspace(band[0], band[1], 4001)
        v = residual(a, t, omega_m * grid, zeta)
        if v.max() > vtol + 1e-6:
            bad.append(f'V = {v.max():.6f} > Vtol over the band at {grid[v.argmax()]:.4f}')
    return bad
