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
Identify the swing mode from one recorded move, in three steps.

No ROS here; :mod:`input_shaper_ros.tuner_node` is the adapter. The model
is :mod:`input_shaper_ros.swing_model`'s linearised pendulum driven by the
measured axis velocity.

The record is the whole move, transient included: a well-shaped move leaves
almost no residual swing, but the swing *during* the move is large and its
shape fixes w and z. It should start a second or so *before* the move: the
frames of the settled payload pin its initial state, which otherwise trades
off against the small residual after a well-shaped move (at 1.57 m, after
UM-ZV at the crane's own frequency, a 1 s lead-in takes the frequency's
standard deviation from 0.8 % to 0.12 %).

1. :func:`check_record`: the record is checked (finite, enough frames, few
   missing, no long gap, axes covering the frames, no hoist, an
   excitation) and put on a uniform grid.
2. :func:`fit_swing`: the linear parameters of each (f, z) are eliminated
   by separable least squares (variable projection, Golub and Pereyra):
   for each (f, z) they are solved exactly, and
   ``scipy.optimize.least_squares`` minimises the projected residual over
   (f, z), from the best point of a coarse frequency grid. The covariance
   of (f, z) is ``s^2 (J^T J)^-1`` with J the Jacobian of the projected
   residual at the optimum (to first order the marginal covariance, the
   linear parameters integrated out) and s^2 the residual variance.
3. :func:`accept_fit`: the estimate is believed only off the search
   range's edges, over enough periods, with the model explaining the swing
   and both parameters well determined.

:func:`identify_swing` runs the three. Each refusal is an
:class:`IdentificationError` with a one-line reason. While the hoist moves
the frequency changes during the record and the constant-frequency model
does not hold: such a record is refused ("hoisting") and the frequency is
scheduled from the cable length instead
(:class:`input_shaper_ros.pendulum.LengthModel`).
"""
from dataclasses import dataclass
import math

import numpy as np
from scipy.optimize import least_squares

from .pendulum import LengthModel  # noqa: F401 (the tuner takes it from here)
from .swing_model import discrete_response, pendulum_velocity_response, SwingRecord  # noqa: F401

__all__ = ['IdentificationError', 'IdentificationLimits', 'SwingEstimate', 'CheckedRecord',
           'SwingFit', 'check_record', 'fit_swing', 'accept_fit', 'identify_swing']

#: Longest step of the grid the pendulum is simulated on, s.
_GRID_STEP_S = 0.005


class IdentificationError(ValueError):
    """The record cannot identify the swing mode; the message is one line (the reason)."""


@dataclass(frozen=True)
class IdentificationLimits:
    """
    What a record must hold before its estimate is believed.

    Attributes
    ----------
    f_range_hz : (float, float)
        Frequencies searched, Hz. An estimate on either bound is refused.
    min_frames : int
        Fewest camera frames.
    min_periods : float
        Shortest record, in periods of the estimated frequency.
    max_missing_fraction : float
        Largest share of frames missing (lost by the tracker) in the record.
    max_gap_s : float
        Longest time without a frame, s.
    min_velocity_change : float
        Least change of an axis velocity over the record, m/s: below it the
        move did not excite the swing.
    max_length_change : float
        Largest relative change of the cable length over the record; more is
        a hoist, which this constant-frequency model cannot fit.
    max_frequency_std : float
        Largest relative standard deviation of the frequency estimate.
    max_damping_std : float
        Largest standard deviation of the damping-ratio estimate.
    min_signal_to_noise : float
        Least ratio of the fitted swing's RMS to the fit residual's RMS.
    damping_bounds : (float, float)
        Damping ratios searched (slightly below 0 so that an undamped mode
        is not pinned to a bound).

    """

    f_range_hz: tuple = (0.2, 2.0)
    min_frames: int = 30
    min_periods: float = 1.0
    max_missing_fraction: float = 0.1
    max_gap_s: float = 0.3
    min_velocity_change: float = 0.01
    max_length_change: float = 0.01
    max_frequency_std: float = 0.005
    max_damping_std: float = 0.01
    min_signal_to_noise: float = 10.0
    damping_bounds: tuple = (-0.1, 0.7)


@dataclass(frozen=True)
class SwingEstimate:
    """
    The identified swing mode of one record.

    Attributes
    ----------
    frequency_hz, frequency_std_hz : float
        Undamped natural frequency and its standard deviation, Hz.
    damping_ratio, damping_std : float
        Damping ratio and its standard deviation.
    gain : tuple of float
        Fitted gain b per excited axis (1 for a point mass on a cable).
    rms_residual_m : float
        RMS of the fit residual (camera noise plus unmodelled motion), m.
    signal_rms_m : float
        RMS of the fitted swing (offset removed), m.
    n_frames : int
        Frames used.
    span_s : float
        Time from the first to the last frame, s.
    cable_length_m : float or None
        Mean cable length over the record, when given.

    """

    frequency_hz: float
    frequency_std_hz: float
    damping_ratio: float
    damping_std: float
    gain: tuple
    rms_residual_m: float
    signal_rms_m: float
    n_frames: int
    span_s: float
    cable_length_m: float = None

    @property
    def relative_frequency_std(self):
        return self.frequency_std_hz / self.frequency_hz


@dataclass(frozen=True)
class CheckedRecord:
    """
    A record that passed :func:`check_record`, on its uniform grid.

    Attributes
    ----------
    swing : SwingRecord
        Frames, axis velocity on the grid, design matrices and residual.
    n_frames : int
        Frames in the record.
    span_s : float
        Time from the first to the last frame, s.
    cable_length_m : float or None
        Mean cable length over the record, when given.

    """

    swing: SwingRecord
    n_frames: int
    span_s: float
    cable_length_m: float = None


@dataclass(frozen=True)
class SwingFit:
    """
    The least-squares fit of one record (:func:`fit_swing`), not yet accepted.

    Attributes
    ----------
    frequency_hz, frequency_std_hz : float
        Natural frequency and its standard deviation, Hz.
    damping_ratio, damping_std : float
        Damping ratio and its standard deviation.
    coefficients : list of ndarray
        Linear parameters per axis (gain first on an excited axis, offset last).
    signal_rms_m : float
        RMS of the fitted swing (offsets removed), m.
    rms_residual_m : float
        RMS of the fit residual, m.

    """

    frequency_hz: float
    frequency_std_hz: float
    damping_ratio: float
    damping_std: float
    coefficients: list
    signal_rms_m: float
    rms_residual_m: float


def _coarse_minimum(rec, grid):
    """Return the grid frequency of least projected cost (undamped)."""
    bs, as_ = discrete_response(2.0 * math.pi * grid, 0.0, rec.h)
    costs = [float(np.sum(rec.solve(f, 0.0, (b, a))[1] ** 2)) for f, b, a in zip(grid, bs, as_)]
    return float(grid[int(np.argmin(costs))])


def _as_axes(values, n, what):
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] != n:
        raise IdentificationError(f'{what} needs one row per sample ({n}), got shape '
                                  f'{np.shape(values)}')
    return arr.T


def check_record(frame_times, displacement, axis_times, axis_positions, cable_lengths=None,
                 limits=IdentificationLimits()):
    """
    Check a recorded move and put it on a uniform grid (step 1 of :func:`identify_swing`).

    The arguments are :func:`identify_swing`'s. Returns a :class:`CheckedRecord`.

    Raises
    ------
    IdentificationError
        A malformed or non-finite record, too few frames, frames missing or a
        long gap, axes not covering the frames, a hoist, no excitation.

    """
    t = np.asarray(frame_times, dtype=float).ravel()
    n = t.size
    ys = _as_axes(displacement, n, 'displacement')
    ta = np.asarray(axis_times, dtype=float).ravel()
    us = _as_axes(axis_positions, ta.size, 'axis_positions')
    if us.shape[0] != ys.shape[0]:
        raise IdentificationError(f'{ys.shape[0]} swing axes but {us.shape[0]} axis positions')
    lengths = None if cable_lengths is None else np.asarray(cable_lengths, dtype=float).ravel()
    arrays = (t, ys, ta, us) if lengths is None else (t, ys, ta, us, lengths)
    bad = sum(int(np.count_nonzero(~np.isfinite(a))) for a in arrays)
    if bad:
        raise IdentificationError(f'the record holds {bad} non-finite values (NaN or Inf)')
    if n < limits.min_frames:
        raise IdentificationError(f'too few camera frames: {n} < {limits.min_frames}')
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        raise IdentificationError('frame stamps do not increase')
    if ta.size < 4 or np.any(np.diff(ta) <= 0.0):
        raise IdentificationError('axis stamps do not increase (need four or more)')
    period = float(np.median(steps))
    span = float(t[-1] - t[0])
    expected = int(round(span / period)) + 1
    missing = expected - n
    if missing > limits.max_missing_fraction * expected:
        raise IdentificationError(f'{missing} of {expected} camera frames missing '
                                  f'(more than {100 * limits.max_missing_fraction:g} %)')
    if steps.max() > limits.max_gap_s:
        raise IdentificationError(f'a {steps.max():.3f} s gap without camera frames '
                                  f'(more than {limits.max_gap_s:g} s)')
    if ta[0] > t[0] + 0.5 * period or ta[-1] < t[-1] - 0.5 * period:
        raise IdentificationError(f'the axis record ({ta[0]:.3f}-{ta[-1]:.3f} s) does not cover '
                                  f'the frames ({t[0]:.3f}-{t[-1]:.3f} s)')
    length = None
    if lengths is not None and lengths.size:
        length = float(lengths.mean())
        if length <= 0.0:
            raise IdentificationError(f'cable length must be > 0, got {length:g} m')
        if np.ptp(lengths) > limits.max_length_change * length:
            raise IdentificationError(
                f'hoisting: the cable length changed by {np.ptp(lengths):.3f} m during the '
                f'record; the frequency is scheduled from the length model instead')

    # A grid a few ms fine: the velocity is smooth on it, and every frame on it.
    rec = SwingRecord(t, ys, ta, us, period / max(1, math.ceil(period / _GRID_STEP_S)))
    change = float(np.max(np.ptp(rec.u, axis=1)))
    if change < limits.min_velocity_change:
        raise IdentificationError(f'no excitation: the axis velocity changed by {change:.4f} m/s '
                                  f'(less than {limits.min_velocity_change:g} m/s)')
    return CheckedRecord(rec, n, span, length)


def fit_swing(record, limits=IdentificationLimits(), frequency_guess_hz=None):
    """
    Fit (f, z) and their covariance to a :class:`CheckedRecord` (step 2); a :class:`SwingFit`.

    Searches `limits`' ``f_range_hz`` and ``damping_bounds``; `frequency_guess_hz`
    as in :func:`identify_swing`.

    Raises
    ------
    IdentificationError
        Too few frames for the model's parameters, or a singular Jacobian.

    """
    rec, n, span = record.swing, record.n_frames, record.span_s
    f_lo, f_hi = limits.f_range_hz
    z_lo, z_hi = limits.damping_bounds
    # Coarse grid (undamped): the projected cost has a minimum about every
    # 1 / span Hz, so steps of a quarter of that land in the right basin.
    grid = np.arange(f_lo, f_hi, 1.0 / (4.0 * span))
    window = np.ones(grid.size, dtype=bool)
    if frequency_guess_hz is not None and math.isfinite(frequency_guess_hz) \
            and frequency_guess_hz > 0:
        window = (grid >= frequency_guess_hz / 1.5) & (grid <= frequency_guess_hz * 1.5)
    f0 = _coarse_minimum(rec, grid[window]) if window.sum() >= 3 else None
    if f0 is None or (f0 in (grid[window][0], grid[window][-1]) and not window.all()):
        f0 = _coarse_minimum(rec, grid)
    fit = least_squares(lambda q: rec.solve(q[0], q[1])[1], x0=[f0, 0.0],
                        bounds=([f_lo, z_lo], [f_hi, z_hi]), x_scale=[0.01 * f0, 0.01],
                        method='trf', xtol=1e-8, ftol=1e-10)
    f, zeta = (float(v) for v in fit.x)
    coefs, res = rec.solve(f, zeta)
    dof = res.size - 2 - rec.n_linear
    if dof <= 0:
        raise IdentificationError(f'too few camera frames for the model: {n}')
    s2 = float(res @ res) / dof
    jtj = fit.jac.T @ fit.jac
    try:
        cov = s2 * np.linalg.inv(jtj)
    except np.linalg.LinAlgError:
        raise IdentificationError('the swing mode is not identifiable from this record '
                                  '(singular Jacobian)') from None
    f_std, z_std = (float(math.sqrt(max(c, 0.0))) for c in np.diag(cov))
    model = np.concatenate([a @ c for a, c in zip(rec.design(f, zeta), coefs)])
    offsets = np.concatenate([np.full(n, c[-1]) for c in coefs])
    signal_rms = float(np.sqrt(np.mean((model - offsets) ** 2)))
    noise_rms = float(np.sqrt(np.mean(res ** 2)))
    return SwingFit(f, f_std, zeta, z_std, coefs, signal_rms, noise_rms)


def accept_fit(record, fit, limits=IdentificationLimits()):
    """
    Believe `fit` of `record` or refuse it (step 3); the :class:`SwingEstimate`.

    Raises
    ------
    IdentificationError
        An estimate on the edge of the search range, a record shorter than
        ``min_periods`` periods, a model that does not explain the swing, or
        a frequency or damping ratio not well determined.

    """
    f, f_std, zeta, z_std = fit.frequency_hz, fit.frequency_std_hz, fit.damping_ratio, \
        fit.damping_std
    span, signal_rms, noise_rms = record.span_s, fit.signal_rms_m, fit.rms_residual_m
    f_lo, f_hi = limits.f_range_hz
    if not (f_lo * 1.001 < f < f_hi * 0.999):
        raise IdentificationError(f'the frequency estimate {f:.4f} Hz is at the edge of the '
                                  f'search range {f_lo:g}-{f_hi:g} Hz')
    if span * f < limits.min_periods:
        raise IdentificationError(f'record too short: {span:.2f} s is {span * f:.2f} swing '
                                  f'periods (less than {limits.min_periods:g})')
    if signal_rms < limits.min_signal_to_noise * noise_rms:
        raise IdentificationError(f'the pendulum model does not explain the swing: signal '
                                  f'{1e3 * signal_rms:.2f} mm RMS against a residual of '
                                  f'{1e3 * noise_rms:.2f} mm')
    if f_std > limits.max_frequency_std * f:
        raise IdentificationError(f'frequency not identifiable: {f:.4f} +- {f_std:.4f} Hz '
                                  f'({100 * f_std / f:.2f} %, more than '
                                  f'{100 * limits.max_frequency_std:g} %)')
    if z_std > limits.max_damping_std:
        raise IdentificationError(f'damping not identifiable: {zeta:.4f} +- {z_std:.4f} '
                                  f'(more than {limits.max_damping_std:g})')
    gains = tuple(float(c[0]) for c, e in zip(fit.coefficients, record.swing.forced_axes) if e)
    return SwingEstimate(frequency_hz=f, frequency_std_hz=f_std, damping_ratio=zeta,
                         damping_std=z_std, gain=gains, rms_residual_m=noise_rms,
                         signal_rms_m=signal_rms, n_frames=record.n_frames, span_s=span,
                         cable_length_m=record.cable_length_m)


def identify_swing(frame_times, displacement, axis_times, axis_positions, cable_lengths=None,
                   limits=IdentificationLimits(), frequency_guess_hz=None):
    """
    Natural frequency and damping ratio of the swing from one move.

    Parameters
    ----------
    frame_times : array_like, shape (N,)
        Camera frame stamps, s, increasing. Frames the tracker lost are
        simply absent (the gaps are checked against `limits`).
    displacement : array_like, shape (N,) or (N, k)
        Payload displacement relative to the suspension point per frame, m,
        one column per horizontal axis (camera x = bridge, y = trolley).
    axis_times : array_like, shape (M,)
        Stamps of the measured axis positions, s; they must cover the frames.
    axis_positions : array_like, shape (M,) or (M, k)
        Measured axis positions (bridge, trolley; e.g. ``joint_states``), m,
        the same axes as `displacement`. The velocity is the derivative of
        their cubic spline.
    cable_lengths : array_like, optional
        Cable lengths seen over the record, m: checked for a hoist, and their
        mean is reported.
    limits : IdentificationLimits
        What a record must hold before its estimate is believed.
    frequency_guess_hz : float, optional
        A prior guess (e.g. the length model's): the coarse search starts
        within a factor 1.5 of it, and widens to the whole range if its best
        point lies on that window's edge. Only a speed-up: the estimate is
        the same.

    Returns
    -------
    SwingEstimate

    Raises
    ------
    IdentificationError
        With a one-line reason when the record cannot identify the mode: a
        non-finite sample, too few frames or too short, too many frames
        missing, no excitation, a hoist during the record, a poor fit or an
        uncertain estimate.

    """
    record = check_record(frame_times, displacement, axis_times, axis_positions, cable_lengths,
                          limits)
    return accept_fit(record, fit_swing(record, limits, frequency_guess_hz), limits)
