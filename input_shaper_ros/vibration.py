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
Residual vibration and the robustness measures built on it.

Everything here is the paper's Section II: the residual vibration of an
impulse sequence, eqs. (1)-(3), the sensitivity curve, Insensitivity I(Vtol),
the Efficiency of Insensitivity (Section V) and the average high-mode
excitation (Section VI). Functions take arrays, numpy style, and never import
ROS.
"""
import numpy as np
from scipy.optimize import brentq

__all__ = [
    'impulse_phasors', 'residual_vibration', 'sensitivity_curve', 'damping_sensitivity',
    'insensitivity', 'insensitivity_intervals', 'duration_periods',
    'efficiency', 'high_mode_excitation', 'measures',
]

#: Normalized-frequency range used for the average high-mode excitation.
HIGH_MODE_RANGE = (2.0, 10.0)


def _decay_and_phase(times, omega, damping_ratio):
    """
    exp(z w (t_i - t_n)) and w_d t_i, w_d = w sqrt(1 - z^2): the terms of eqs. (1)-(3).

    The exp(-z w t_n) of eq. (1) is folded into each term. `omega` and
    `damping_ratio` broadcast; the impulses are the last axis.
    """
    times = np.asarray(times, dtype=float)
    omega = np.asarray(omega, dtype=float)
    zeta = np.asarray(damping_ratio, dtype=float)
    if zeta.ndim:  # a scalar damping ratio (the solvers' case) needs no broadcast
        omega, zeta = np.broadcast_arrays(omega, zeta)
        zeta = zeta[..., None]
    w = omega[..., None]
    z = zeta
    omega_d = w * np.sqrt(1.0 - z ** 2)
    return np.exp(z * w * (times - times[-1])), omega_d * times


def impulse_phasors(times, omega, damping_ratio=0.0):
    """
    Return the terms of eqs. (2)-(3) as complex numbers, before the amplitudes.

    p_i(w) = exp(z w (t_i - t_n)) exp(j w_d t_i): ``p @ amplitudes`` is
    C + jS and V = |C + jS|. The solvers differentiate this form.
    """
    decay, phase = _decay_and_phase(times, omega, damping_ratio)
    return decay * np.exp(1j * phase)


def residual_vibration(amplitudes, times, omega, damping_ratio=0.0):
    """
    Residual vibration V(w, z) of an impulse sequence, eqs. (1)-(3).

    Parameters
    ----------
    amplitudes, times : array_like, shape (n,)
        Impulse amplitudes A_i and times t_i (seconds).
    omega : array_like
        Natural frequencies (rad/s) at which to evaluate V; any shape.
    damping_ratio : float or array_like
        Damping ratio z, broadcast against `omega`.

    Returns
    -------
    ndarray
        V as a fraction of the vibration of a unit impulse at t = 0, with the
        broadcast shape of `omega` and `damping_ratio`.

    """
    amplitudes = np.asarray(amplitudes, dtype=float)
    decay, phase = _decay_and_phase(times, omega, damping_ratio)
    c = np.sum(amplitudes * decay * np.cos(phase), axis=-1)  # eq. (2)
    s = np.sum(amplitudes * decay * np.sin(phase), axis=-1)  # eq. (3)
    return np.hypot(c, s)  # eq. (1)


def sensitivity_curve(amplitudes, times, frequency_hz, normalized_frequency,
                      damping_ratio=0.0):
    """V against actual / modeled frequency (the paper's sensitivity curve)."""
    omega = 2.0 * np.pi * frequency_hz * np.asarray(normalized_frequency, dtype=float)
    return residual_vibration(amplitudes, times, omega, damping_ratio)


def damping_sensitivity(amplitudes, times, frequency_hz, damping_ratios):
    """V at the modeled frequency against the actual damping ratio."""
    return residual_vibration(amplitudes, times, 2.0 * np.pi * frequency_hz,
                              np.asarray(damping_ratios, dtype=float))


def insensitivity_intervals(amplitudes, times, frequency_hz, vtol=0.05,
                            damping_ratio=0.0, span=(0.0, 2.0), points=6001,
                            slack=1e-7):
    """
    Intervals of normalized frequency in `span` where V <= vtol.

    The grid finds the sign changes of V - vtol; brentq refines each edge.
    Two intervals split only by a hump that touches vtol to within `slack`
    (as EI shapers' humps do by design) count as one.

    Returns
    -------
    list of (low, high) tuples, sorted.

    """
    def curve(r):
        return sensitivity_curve(amplitudes, times, frequency_hz, r, damping_ratio)

    def excess(r):
        return float(curve(r)) - vtol

    grid = np.linspace(span[0], span[1], points)
    inside = curve(grid) <= vtol
    edges = np.flatnonzero(np.diff(inside.astype(np.int8)))
    intervals = []
    low = grid[0] if inside[0] else None
    for k in edges:
        edge = brentq(excess, grid[k], grid[k + 1], xtol=1e-13)
        if inside[k]:
            intervals.append((low, edge))
        else:
            low = edge
    if inside[-1]:
        intervals.append((low, grid[-1]))
    merged = intervals[:1]
    for low, high in intervals[1:]:
        gap = np.linspace(merged[-1][1], low, 65)
        if np.max(curve(gap)) <= vtol + slack:
            merged[-1] = (merged[-1][0], high)
        else:
            merged.append((low, high))
    return merged


def insensitivity(amplitudes, times, frequency_hz, vtol=0.05, damping_ratio=0.0,
                  total=False, span=(0.0, 2.0)):
    """
    Insensitivity I(vtol): width of the V <= vtol band / modeled frequency.

    By default the contiguous band that holds the modeled frequency (0 if V
    there exceeds vtol). With ``total=True`` the summed width of every
    sub-vtol interval in `span`, which counts all humps of a multi-hump
    curve even where they do not touch.
    """
    intervals = insensitivity_intervals(amplitudes, times, frequency_hz, vtol,
                                        damping_ratio, span)
    return _total_width(intervals) if total else _contiguous_width(intervals)


def _contiguous_width(intervals):
    """Width of the interval that holds the modeled frequency (0 if none)."""
    for low, high in intervals:
        if low <= 1.0 <= high:
            return float(high - low)
    return 0.0


def _total_width(intervals):
    return float(sum(high - low for low, high in intervals))


def duration_periods(times, frequency_hz, damping_ratio=0.0):
    """Shaper duration normalized by the damped natural period (Section V)."""
    damped_period = 1.0 / (frequency_hz * np.sqrt(1.0 - damping_ratio ** 2))
    return float(np.max(times) / damped_period)


def efficiency(amplitudes, times, frequency_hz, vtol=0.05, damping_ratio=0.0):
    """Efficiency of Insensitivity: I(vtol) / normalized duration (Fig. 9)."""
    periods = duration_periods(times, frequency_hz, damping_ratio)
    if periods == 0.0:
        return 0.0
    return insensitivity(amplitudes, times, frequency_hz, vtol, damping_ratio) / periods


def high_mode_excitation(amplitudes, times, frequency_hz, damping_ratio=0.0,
                         span=HIGH_MODE_RANGE, points=8001):
    """Mean of V, in percent, over 2..10 times the modeled frequency (Fig. 10)."""
    grid = np.linspace(span[0], span[1], points)
    return float(100.0 * np.mean(sensitivity_curve(amplitudes, times, frequency_hz,
                                                   grid, damping_ratio)))


def measures(amplitudes, times, frequency_hz, damping_ratio=0.0, vtol=0.05):
    """
    Return the paper's figures of merit for one shaper, as a dict.

    duration_s, duration_periods, insensitivity (contiguous I(vtol)),
    insensitivity_total (every sub-vtol interval), efficiency and
    high_mode_excitation (percent).
    """
    periods = duration_periods(times, frequency_hz, damping_ratio)
    intervals = insensitivity_intervals(amplitudes, times, frequency_hz, vtol, damping_ratio)
    width = _contiguous_width(intervals)
    return {
        'duration_s': float(np.max(times)),
        'duration_periods': periods,
        'insensitivity': width,
        'insensitivity_total': _total_width(intervals),
        'efficiency': width / periods if periods > 0 else 0.0,
        'high_mode_excitation': high_mode_excitation(amplitudes, times, frequency_hz,
                                                     damping_ratio),
    }
