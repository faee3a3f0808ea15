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
The grey-box swing model that :mod:`input_shaper_ros.identification` fits.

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

Per axis the model has four linear parameters: the gain b, two for the
initial swing state (a damped cosine and sine: whatever the payload did
before the record) and a constant camera offset. :class:`SwingRecord` gives
their design matrices at a given (f, z) and solves them exactly (the
projected residual the fit minimises over (f, z)).

No ROS here.
"""
import math

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import lfilter

__all__ = ['discrete_response', 'pendulum_velocity_response', 'linear_least_squares',
           'SwingRecord']


def discrete_response(omega, zeta, h):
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
    b, a = _filter if _filter is not None else discrete_response(
        2.0 * math.pi * frequency_hz, damping_ratio, h)
    return lfilter(b, a, v - v[..., :1], axis=-1)


def linear_least_squares(a, y):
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


class SwingRecord:
    """A record on a uniform grid (axis velocity from a spline), and the projected residual."""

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
            coefs.append(linear_least_squares(a, y))
            res.append(y - a @ coefs[-1])
        return coefs, np.concatenate(res)

    @property
    def n_linear(self):
        return sum(4 if e else 3 for e in self.forced_axes)
