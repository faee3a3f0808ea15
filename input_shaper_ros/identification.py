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
Identify the swing mode from one recorded move, and the cable-length model.

No ROS here; :mod:`input_shaper_ros.tuner_node` is the adapter.

Grey-box model
--------------
The payload's displacement x relative to the suspension point (what a
camera on the trolley sees, metres) obeys the linearised pendulum driven by
the trolley's acceleration a = v'::

    x'' + 2 z w x' + w^2 x = -b a(t)

with natural frequency w = 2 pi f, damping ratio z and gain b (1 for a point
mass on a cable; fitted, so a camera scale error does not bias f). The
input is the measured axis *position* (an encoder, ``joint_states``): its
cubic spline is smooth where the servo is, and its derivative is the
velocity v on a uniform grid a few milliseconds fine. (Interpolating a
velocity sampled at the camera's 30 Hz linearly instead biases f by up to
1 % after a well-shaped move, whose residual is a near-cancellation.) In
terms of v the transfer function is ``X(s) / V(s) = -b s / (s^2 + 2 z w s
+ w^2)``: v, linear between grid points (a first-order hold, discretised
exactly with a matrix exponential), is filtered by the resulting
second-order recursion (``scipy.signal.lfilter``).

The record is the whole move, transient included: a well-shaped move leaves
almost no residual swing, but the swing *during* the move is large and its
shape fixes w and z. It should start a second or so *before* the move: the
frames of the settled payload pin its initial state, which otherwise trades
off against the small residual after a well-shaped move (at 1.57 m, after
UM-ZV at the crane's own frequency, a 1 s lead-in takes the frequency's
standard deviation from 0.8 % to 0.12 %). Per axis the fit has four linear parameters: the gain
b, two for the initial swing state (a damped cosine and sine: whatever the
payload did before the record) and a constant camera offset. These are
eliminated by separable least squares (variable projection, Golub and
Pereyra): for each (f, z) they are solved exactly, and
``scipy.optimize.least_squares`` minimises the projected residual over
(f, z), from the best point of a coarse frequency grid. The covariance of
(f, z) is ``s^2 (J^T J)^-1`` with J the Jacobian of the projected residual
at the optimum (to first order the marginal covariance, the linear
parameters integrated out) and s^2 the residual variance.

Variable length
---------------
While the hoist moves, w changes during the record and this constant-w
model does not hold; :func:`identify_swing` refuses such a record
(:class:`IdentificationError`, reason "hoisting") and the frequency is then
*scheduled* from the cable length by :class:`LengthModel`::

    f(L) = sqrt(g / (L + l0)) / (2 pi)

with the offset l0 (hook, rigging, payload centre below the measured
cable) fitted from the estimates made at the lengths seen so far.

Why over ~400 lines: mostly explanation; the model, its discretisation and
each refusal are described where they are coded.
"""
from dataclasses import dataclass, field
import math

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import least_squares
from scipy.signal import lfilter

__all__ = ['GRAVITY', 'IdentificationError', 'IdentificationLimits', 'SwingEstimate',
           'identify_swing', 'pendulum_velocity_response', 'LengthModel']

#: Standard gravity, m/s^2.
GRAVITY = 9.80665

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


def _discrete_response(omega, zeta, h):
    """
    Return lfilter (b, a) of X/V = -s / (s^2 + 2 z w s + w^2), first-order hold, step h.

    State s = (y, y') with y'' + 2 z w y' + w^2 y = -v and x = y', so
    ``s' = A s + B v`` with ``A = [[0, 1], [-w^2, -2 z w]]``, ``B = (0, -1)``.
    Over one step with v linear between samples (v_k + r t, r = dv / h)::

        s_{k+1} = Phi s_k + Psi B v_k + (h Psi - h A^-1 Phi + A^-1 Psi) B r,
        Phi = e^{A h},  Psi = A^-1 (Phi - I)

    i.e. ``s_{k+1} = Phi s_k + G0 v_k + G1 v_{k+1}``, whose transfer function
    to x = s[1] is ``N(z) / det(zI - Phi)``. In closed form (the matrix
    exponential of the underdamped oscillator) rather than with
    ``scipy.linalg.expm``, whose LAPACK calls crawl on a loaded machine.
    `omega` and `zeta` (< 1) broadcast: b and a have their shape plus a last
    axis of 3.
    """
    w, z = np.broadcast_arrays(np.asarray(omega, dtype=float), np.asarray(zeta, dtype=float))
    sigma = z * w
    wd = w * np.sqrt(1.0 - z * z)
    decay, c, s = np.exp(-sigma * h), np.cos(wd * h), np.sin(wd * h)
    p00, p01 = decay * (c + s * sigma / wd), decay * s / wd
    p10, p11 = -decay * s * w * w / wd, decay * (c - s * sigma / wd)

    def a_inv(x0, x1):          # A^-1 = [[-2 sigma, -1], [w^2, 0]] / w^2
        return (-2.0 * sigma * x0 - x1) / (w * w), x0

    # Only column 1 of each matrix is needed: B = -e_1.
    psi = a_inv(p01, p11 - 1.0)
    a_inv_phi = a_inv(p01, p11)
    a_inv_psi = a_inv(*psi)
    gamma_v = [-psi[i] for i in (0, 1)]
    gamma_r = [-(h * psi[i] - h * a_inv_phi[i] + a_inv_psi[i]) / h for i in (0, 1)]
    g0 = [gamma_v[i] - gamma_r[i] for i in (0, 1)]
    g1 = gamma_r
    b = np.stack([g1[1], p10 * g1[0] + g0[1] - p00 * g1[1], p10 * g0[0] - p00 * g0[1]], axis=-1)
    a = np.stack([np.ones_like(p00), -(p00 + p11), p00 * p11 - p01 * p10], axis=-1)
    return b, a


def pendulum_velocity_response(velocity, h, frequency_hz, damping_ratio=0.0, _filter=None):
    """
    Swing displacement (m) forced by an axis velocity sampled every `h` s, from rest.

    The linearised pendulum's response (gain 1) to `velocity` linearly
    interpolated between samples; the velocity before the first sample is
    taken as its first value (a steady coast leaves the payload at rest).
    """
    v = np.asarray(velocity, dtype=float)
    b, a = _filter if _filter is not None else _discrete_response(
        2.0 * math.pi * frequency_hz, damping_ratio, h)
    return lfilter(b, a, v - v[..., :1], axis=-1)


def _linear_least_squares(a, y):
    """
    Return argmin |a c - y| for a few well-scaled columns: normal equations, columns normalised.

    (``np.linalg.lstsq`` goes through a threaded LAPACK SVD that takes 10x
    longer on a loaded two-core machine; four unit columns keep the normal
    equations well conditioned.)
    """
    scale = np.sqrt(np.einsum('ij,ij->j', a, a))
    scale[scale == 0.0] = 1.0
    an = a / scale
    return np.linalg.solve(an.T @ an, an.T @ y) / scale


class _Record:
    """A checked record on a uniform grid, and the variable-projection residual."""

    def __init__(self, frame_times, displacement, axis_times, axis_positions, grid_step):
        self.t = frame_times - frame_times[0]
        self.y = displacement                          # (k, N)
        self.h = grid_step
        n_grid = int(math.ceil(self.t[-1] / grid_step - 1e-9)) + 1
        self.t_grid = np.arange(n_grid) * grid_step
        self.on_grid = np.allclose(self.t / grid_step, np.round(self.t / grid_step), atol=1e-6)
        self.index = np.round(self.t / grid_step).astype(int)
        # The velocity as the derivative of a cubic spline through the measured
        # positions: sampled at the camera's rate, linear interpolation of the
        # velocity itself biases f by up to 1 % after a well-shaped move.
        spline = CubicSpline(axis_times - frame_times[0], axis_positions, axis=1)
        self.u = spline(self.t_grid, 1)
        # An axis whose velocity never changes has no forced column.
        self.forced_axes = [np.ptp(u) > 1e-12 for u in self.u]

    def design(self, f, zeta, _filter=None):
        """Design matrices (one per axis) for the linear parameters at (f, zeta)."""
        w = 2.0 * math.pi * f
        wd = w * math.sqrt(max(1.0 - zeta * zeta, 1e-12))
        decay = np.exp(-zeta * w * self.t)
        homogeneous = [decay * np.cos(wd * self.t), decay * np.sin(wd * self.t),
                       np.ones_like(self.t)]
        forced = pendulum_velocity_response(self.u, self.h, f, zeta, _filter)
        mats = []
        for j, excited in enumerate(self.forced_axes):
            cols = list(homogeneous)
            if excited:
                x = forced[j][self.index] if self.on_grid else np.interp(self.t, self.t_grid,
                                                                         forced[j])
                cols.insert(0, x)
            mats.append(np.stack(cols, axis=1))
        return mats

    def solve(self, f, zeta, _filter=None):
        """Linear parameters and residual (stacked over axes) at (f, zeta)."""
        coefs, res = [], []
        for a, y in zip(self.design(f, zeta, _filter), self.y):
            coefs.append(_linear_least_squares(a, y))
            res.append(y - a @ coefs[-1])
        return coefs, np.concatenate(res)

    @property
    def n_linear(self):
        return sum(4 if e else 3 for e in self.forced_axes)


def _coarse_minimum(rec, grid):
    """Return the grid frequency of least projected cost (undamped)."""
    bs, as_ = _discrete_response(2.0 * math.pi * grid, 0.0, rec.h)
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
    rec = _Record(t, ys, ta, us, period / max(1, math.ceil(period / _GRID_STEP_S)))
    change = float(np.max(np.ptp(rec.u, axis=1)))
    if change < limits.min_velocity_change:
        raise IdentificationError(f'no excitation: the axis velocity changed by {change:.4f} m/s '
                                  f'(less than {limits.min_velocity_change:g} m/s)')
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
    gains = tuple(float(c[0]) for c, e in zip(coefs, rec.forced_axes) if e)
    return SwingEstimate(frequency_hz=f, frequency_std_hz=f_std, damping_ratio=zeta,
                         damping_std=z_std, gain=gains, rms_residual_m=noise_rms,
                         signal_rms_m=signal_rms, n_frames=n, span_s=span,
                         cable_length_m=length)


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
        effective = self.g / (2.0 * math.pi * f) ** 2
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
        return math.sqrt(self.g / total) / (2.0 * math.pi)
