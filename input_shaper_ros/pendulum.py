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
The payload's pendulum: gravity, its frequency at a cable length, and the length model.

A point mass on a cable of length L swings at ``f = sqrt(g / L) / (2 pi)``
(small swings). While the hoist moves, the identified frequency cannot be
measured and is instead *scheduled* from the cable length by
:class:`LengthModel`::

    f(L) = sqrt(g / (L + l0)) / (2 pi)

with the offset l0 (hook, rigging, payload centre below the measured
cable) fitted from the estimates made at the lengths seen so far.

No ROS here.
"""
from dataclasses import dataclass, field
import math

import numpy as np

__all__ = ['GRAVITY', 'natural_frequency_hz', 'length_for_frequency', 'LengthModel']

#: Standard gravity, m/s^2.
GRAVITY = 9.80665


def natural_frequency_hz(length, g=GRAVITY):
    """Small-swing natural frequency of a simple pendulum, sqrt(g / L) / 2 pi (Hz)."""
    length = np.asarray(length, dtype=float)
    if np.any(length <= 0):
        raise ValueError('cable length must be > 0')
    f = np.sqrt(g / length) / (2.0 * math.pi)
    return float(f) if f.ndim == 0 else f


def length_for_frequency(frequency_hz, g=GRAVITY):
    """Cable length whose pendulum frequency is `frequency_hz`: g / (2 pi f)^2 (m)."""
    f = np.asarray(frequency_hz, dtype=float)
    if np.any(f <= 0):
        raise ValueError('frequency must be > 0')
    length = g / (2.0 * math.pi * f) ** 2
    return float(length) if length.ndim == 0 else length


@dataclass
class LengthModel:
    """
    f(L) = sqrt(g / (L + l0)) / 2 pi, with the offset l0 fitted from estimates.

    Each estimate (cable length L_i, frequency f_i +- s_i) is an effective
    pendulum length ``g / (2 pi f_i)^2 = L_i + l0`` with standard deviation
    ``2 (g / (2 pi f_i)^2) s_i / f_i``; l0 is their weighted least-squares
    fit (the inverse-variance weighted mean of ``g / (2 pi f_i)^2 - L_i``).
    Until an estimate comes, l0 is `prior_offset_m`.

    Parameters
    ----------
    prior_offset_m : float
        l0 before any estimate, m.
    max_estimates : int
        Only the newest estimates count (a payload change moves l0).
    g : float

    """

    prior_offset_m: float = 0.0
    max_estimates: int = 20
    g: float = GRAVITY
    _points: list = field(default_factory=list, repr=False)

    def add(self, cable_length_m, frequency_hz, frequency_std_hz):
        """Add one estimate made at `cable_length_m`."""
        values = (float(cable_length_m), float(frequency_hz), float(frequency_std_hz))
        if not all(math.isfinite(v) for v in values) or min(values[:2]) <= 0 \
                or values[2] <= 0:
            raise ValueError(f'a length-model point needs L > 0, f > 0 and std > 0, '
                             f'got {values}')
        self._points.append(values)
        del self._points[:-self.max_estimates]

    def __len__(self):
        return len(self._points)

    def clear(self):
        self._points.clear()

    def offset(self):
        """(l0, its standard deviation) in m; the std is inf before any estimate."""
        if not self._points:
            return float(self.prior_offset_m), math.inf
        lengths, f, s = (np.array(c) for c in zip(*self._points))
        effective = length_for_frequency(f, self.g)
        weights = 1.0 / (2.0 * effective * s / f) ** 2
        l0 = float(np.sum(weights * (effective - lengths)) / np.sum(weights))
        return l0, float(1.0 / math.sqrt(np.sum(weights)))

    def frequency_hz(self, cable_length_m):
        """Predicted natural frequency at `cable_length_m`, Hz."""
        l0, _ = self.offset()
        total = float(cable_length_m) + l0
        if not (math.isfinite(total) and total > 0.0):
            raise ValueError(f'no pendulum at cable length {cable_length_m!r} m '
                             f'(offset {l0:.3f} m)')
        return natural_frequency_hz(total, self.g)
