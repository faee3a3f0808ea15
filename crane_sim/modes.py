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
Swing modes of the crane: linearised frequencies and residual amplitudes per mode.

A double pendulum (cable to the hook, rigging to the payload) has two swing
modes; the tracked motion of hook and payload holds both. These are the
model's frequencies and the fit that separates the modes' residual
amplitudes from camera data at those frequencies; :func:`residual_amplitude`
fits one sinusoid of unknown frequency (a simple pendulum's swing). No ROS here.
"""
from dataclasses import dataclass
import math

from input_shaper_ros.pendulum import GRAVITY, natural_frequency_hz
import numpy as np
from scipy.optimize import minimize, minimize_scalar

from .dynamics import CraneParams, double_pendulum_frequencies_hz

__all__ = ['mode_frequencies_hz', 'ModalFit', 'measure_modes', 'ResidualFit',
           'residual_amplitude']


def mode_frequencies_hz(length, rigging_length=0.0, hook_mass=CraneParams.hook_mass,
                        payload_mass=CraneParams.payload_mass, g=GRAVITY):
    """
    Swing mode frequencies (Hz, ascending) of the linearised crane: one, or two with rigging.

    The double pendulum's come from :func:`crane_sim.dynamics.double_pendulum_frequencies_hz`
    (cable `length` to the hook of `hook_mass`, `rigging_length` to the payload).
    """
    if rigging_length > 0.0:
        return tuple(float(f) for f in double_pendulum_frequencies_hz(
            length, rigging_length, hook_mass, payload_mass, g))
    return (natural_frequency_hz(length, g),)


@dataclass(frozen=True)
class ModalFit:
    """
    Residual amplitudes of the swing modes, fitted at known frequencies (:func:`measure_modes`).

    Attributes
    ----------
    amplitudes : tuple of float
        Per mode, the semi-major axis of its fitted ellipse over all
        channels (m for positions).
    frequencies_hz : tuple of float
    rms_residual : float
        RMS of what the fit leaves (noise plus unmodelled motion).
    n_samples : int

    """

    amplitudes: tuple
    frequencies_hz: tuple
    rms_residual: float
    n_samples: int

    @property
    def amplitude(self):
        """Return the first mode's amplitude."""
        return self.amplitudes[0]


def measure_modes(times, channels, frequencies_hz, start, end):
    """
    Each mode's residual amplitude from tracked positions in [start, end].

    Linear least squares of every channel (e.g. the hook's and the payload's
    camera x, y) on an undamped sinusoid at each of the model's mode
    frequencies, plus an offset::

        p_c(t) = sum_k (a_ck cos w_k t + b_ck sin w_k t) + d_c

    In a linear system every channel's mode-k phasor scales alike with the
    shaper (by its transform at w_k, eq. (1)), so the semi-major axis of
    mode k's coefficients over the channels, in percent of the unshaped
    move's, is the mode's measured vibration.

    Parameters
    ----------
    times : array_like, shape (N,)
        Sample times, s.
    channels : array_like, shape (C, N)
        Positions; samples where a channel is not finite are dropped.
    frequencies_hz : sequence of float
        The mode frequencies to fit, Hz.
    start, end : float
        Window, s (`times` units).

    """
    t = np.asarray(times, dtype=float)
    ys = np.atleast_2d(np.asarray(channels, dtype=float))
    sel = np.isfinite(t) & np.all(np.isfinite(ys), axis=0) & (t >= start) & (t <= end)
    n = int(sel.sum())
    if n < 4 * len(frequencies_hz) + 2:
        raise ValueError(f'need at least {4 * len(frequencies_hz) + 2} samples in the window, '
                         f'got {n}')
    tt = t[sel] - float(start)
    omegas = 2.0 * math.pi * np.asarray(frequencies_hz, dtype=float)
    basis = [f(w * tt) for w in omegas for f in (np.cos, np.sin)] + [np.ones_like(tt)]
    a = np.stack(basis, axis=1)
    coef, *_ = np.linalg.lstsq(a, ys[:, sel].T, rcond=None)     # (2K + 1, C)
    res = ys[:, sel].T - a @ coef
    amps = tuple(float(np.linalg.svd(coef[2 * k:2 * k + 2].T, compute_uv=False)[0])
                 for k in range(len(omegas)))
    return ModalFit(amps, tuple(float(f) for f in frequencies_hz),
                    float(np.sqrt(np.mean(res * res))), n)


@dataclass
class ResidualFit:
    """
    Sinusoid fitted to a swing time series (see `residual_amplitude`).

    Attributes
    ----------
    amplitude : float
        Semi-major axis of the fitted swing ellipse, at `start_time`, in the
        units of the input (metres): the peak swing displacement.
    amplitude_x, amplitude_y : float
        Per-axis amplitudes at `start_time`.
    frequency_hz : float
        Fitted (or given) swing frequency.
    decay_rate : float
        Fitted exponential decay rate, 1/s (0 unless ``damped=True``).
    offset_x, offset_y : float
        Fitted constant offsets.
    rms_residual : float
        RMS of the fit residual over both axes (noise plus unmodelled motion).
    n_samples : int
        Samples used.

    """

    amplitude: float
    amplitude_x: float
    amplitude_y: float
    frequency_hz: float
    decay_rate: float
    offset_x: float
    offset_y: float
    rms_residual: float
    n_samples: int


def _linear_fit(t, ys, omega, decay):
    """Least squares of ys (k, N) on [e cos, e sin, 1]; returns coef (k, 3), SSE."""
    e = np.exp(-decay * t)
    a = np.stack([e * np.cos(omega * t), e * np.sin(omega * t), np.ones_like(t)], axis=1)
    coef, *_ = np.linalg.lstsq(a, ys.T, rcond=None)
    res = ys.T - a @ coef
    return coef.T, float(np.sum(res * res))


def _initial_frequency(t, ys, f_lo, f_hi, step):
    """Grid search of the projected sinusoid fit (works on uneven sampling)."""
    freqs = np.arange(f_lo, f_hi, step)
    w = 2.0 * np.pi * freqs[:, None] * t[None, :]
    c, s = np.cos(w), np.sin(w)
    one = np.ones_like(t)
    # Normal equations of [cos, sin, 1] for every grid frequency at once.
    g = np.empty((len(freqs), 3, 3))
    g[:, 0, 0] = np.sum(c * c, 1)
    g[:, 1, 1] = np.sum(s * s, 1)
    g[:, 0, 1] = g[:, 1, 0] = np.sum(c * s, 1)
    g[:, 0, 2] = g[:, 2, 0] = c.sum(1)
    g[:, 1, 2] = g[:, 2, 1] = s.sum(1)
    g[:, 2, 2] = len(t)
    explained = np.zeros(len(freqs))
    for y in ys:
        rhs = np.stack([c @ y, s @ y, np.full(len(freqs), one @ y)], axis=1)
        sol = np.linalg.solve(g, rhs[..., None])[..., 0]
        explained += np.sum(sol * rhs, axis=1)
    return float(freqs[int(np.argmax(explained))])


def residual_amplitude(times, x, y=None, start_time=None, end_time=None,
                       frequency_hz=None, damped=False, f_range_hz=(0.1, 5.0)):
    """
    Fit a sinusoid to tracked positions and return the residual swing amplitude.

    Model, per axis, with t measured from `start_time`::

        p(t) = exp(-k t) (a cos(w t) + b sin(w t)) + c

    with w (and k) shared by both axes, by separable least squares: the
    linear coefficients are solved exactly for each w, and w is found by a
    grid search refined by Brent's method. Samples with non-finite values
    (frames where the payload was not found) are dropped.

    Parameters
    ----------
    times : array_like, shape (N,)
        Sample times, s (uneven spacing is fine).
    x, y : array_like, shape (N,)
        Payload positions (e.g. camera-frame x, y in metres); `y` optional.
    start_time, end_time : float, optional
        Window to fit; default all samples. The amplitude is given at
        `start_time` (which matters only when ``damped=True``).
    frequency_hz : float, optional
        Known swing frequency; estimated when None (the window should then
        hold at least about 1.5 periods).
    damped : bool
        Also fit the decay rate k (otherwise k = 0).
    f_range_hz : (float, float)
        Range searched for the frequency.

    Returns
    -------
    ResidualFit

    """
    t = np.asarray(times, dtype=float)
    series = [np.asarray(x, dtype=float)] + ([] if y is None else [np.asarray(y, dtype=float)])
    sel = np.isfinite(t)
    for s in series:
        sel &= np.isfinite(s)
    t0 = float(np.min(t[sel])) if start_time is None else float(start_time)
    sel &= t >= t0
    if end_time is not None:
        sel &= t <= float(end_time)
    n = int(sel.sum())
    if n < 8:
        raise ValueError(f'need at least 8 finite samples in the window, got {n}')
    tt = t[sel] - t0
    ys = np.stack([s[sel] for s in series])
    span = float(tt.max() - tt.min())
    if span <= 0:
        raise ValueError('the window has no time span')

    def sse(omega, decay=0.0):
        return _linear_fit(tt, ys, omega, decay)[1]

    if frequency_hz is not None:
        omega = 2.0 * np.pi * float(frequency_hz)
        decay = 0.0
        if damped:
            decay = float(minimize_scalar(lambda k: sse(omega, k),
                                          bounds=(-2.0 / span, 10.0 / span),
                                          method='bounded').x)
    else:
        dt = np.median(np.diff(np.sort(tt)))
        f_hi = min(f_range_hz[1], 0.45 / dt) if dt > 0 else f_range_hz[1]
        step = 1.0 / (8.0 * span)
        f0 = _initial_frequency(tt, ys, f_range_hz[0], f_hi, step)
        res = minimize_scalar(lambda f: sse(2.0 * np.pi * f),
                              bounds=(max(f0 - step, 1e-6), f0 + step), method='bounded',
                              options={'xatol': 1e-9})
        omega, decay = 2.0 * np.pi * float(res.x), 0.0
        if damped:
            opt = minimize(lambda q: sse(q[0], q[1]), x0=[omega, 0.0], method='Nelder-Mead',
                           options={'xatol': 1e-10, 'fatol': 1e-16, 'maxiter': 2000})
            omega, decay = float(opt.x[0]), float(opt.x[1])
    coef, err = _linear_fit(tt, ys, omega, decay)
    m = coef[:, :2]  # rows: axes; columns: cos, sin amplitudes at t0
    semi_major = float(np.linalg.svd(m, compute_uv=False)[0])
    amps = np.hypot(m[:, 0], m[:, 1])
    return ResidualFit(
        amplitude=semi_major,
        amplitude_x=float(amps[0]),
        amplitude_y=float(amps[1]) if len(amps) > 1 else 0.0,
        frequency_hz=omega / (2.0 * np.pi),
        decay_rate=decay,
        offset_x=float(coef[0, 2]),
        offset_y=float(coef[1, 2]) if len(coef) > 1 else 0.0,
        rms_residual=float(np.sqrt(err / ys.size)),
        n_samples=n,
    )
