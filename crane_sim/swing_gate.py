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
Gating of measured swing angles against the pendulum's prediction (no ROS).

A detection that lands far from where the swing must be (a distractor, a
marker of the floor) is refused. The prediction is the free pendulum
through the last two accepted measurements; the trolley's acceleration,
not modelled, moves the swing by about ``a dt^2 / (2 L)`` between frames
(5 mrad at 10 m/s^2, 1 m, 30 fps), so the gate must be wider than that.
"""
import math

from input_shaper_ros.pendulum import GRAVITY

__all__ = ['gate_for', 'SwingGate']


def gate_for(frame_rate_hz, length_m, acceleration, noise_rad=1e-3, frames_lost=1):
    """
    Return the narrowest gate (rad) that the true swing always passes.

    The prediction is made ``h = frames_lost + 1`` frame periods ``dt``
    past the newer of its two samples (a frame lost in between). A trolley
    acceleration `acceleration` (m/s^2) that starts just after it, which the
    free pendulum does not model, moves the swing ``a (h dt)^2 / (2 L)`` off
    the prediction by then; the samples' noise `noise_rad` (per axis)
    reaches it amplified by the two-point fit, ``sqrt(h^2 + (h + 1)^2)``
    (the weights -h and h + 1 of a short extrapolation), beside the new
    measurement's own.

    Parameters
    ----------
    frame_rate_hz : float
        Camera frames per second.
    length_m : float
        The shortest pendulum the gate must pass (the swing moves fastest).
    acceleration : float
        The largest trolley acceleration, m/s^2.
    noise_rad : float
        The tracker's swing-angle noise per axis, rad.
    frames_lost : int
        Frames the gate must bridge.

    """
    dt = (frames_lost + 1) / float(frame_rate_hz)
    h = frames_lost + 1
    fit = math.sqrt(h * h + (h + 1) ** 2 + 1.0)
    return acceleration * dt * dt / (2.0 * length_m) + fit * noise_rad


class SwingGate:
    """
    Accept or refuse each measured swing (swing_x, swing_y) by its distance from the prediction.

    Parameters
    ----------
    gate_rad : float
        Largest accepted distance from the prediction, per axis, rad.
    max_age_s : float
        A prediction from measurements older than this is not made: the
        next measurement is accepted as a new start.
    max_refused : int
        After this many refusals in a row the gate starts again from the
        next measurement (the swing itself may have jumped: a re-grab).

    """

    def __init__(self, gate_rad, max_age_s=0.25, max_refused=5):
        self.gate_rad = float(gate_rad)
        self.max_age_s = float(max_age_s)
        self.max_refused = int(max_refused)
        self._history = []          # up to two (t, swing_x, swing_y) accepted
        self._refused = 0

    def predict(self, t, length):
        """Return the predicted (swing_x, swing_y) at `t`, or None without two fresh samples."""
        if len(self._history) < 2 or t - self._history[-1][0] > self.max_age_s:
            return None
        (t0, x0, y0), (t1, x1, y1) = self._history
        w = math.sqrt(GRAVITY / max(length, 1e-3))
        span = math.sin(w * (t1 - t0))
        if t1 <= t0 or span <= 1e-9:
            return None
        # The linear pendulum through both samples: x(t) = A cos wt + B sin wt.
        a, b = math.sin(w * (t1 - t)) / span, math.sin(w * (t - t0)) / span
        return a * x0 + b * x1, a * y0 + b * y1

    def accept(self, t, length, swing_x, swing_y):
        """Return True (and keep it) if the measurement at `t` is within the gate; else False."""
        guess = self.predict(t, length)
        restart = self._refused >= self.max_refused
        if guess is not None and not restart and \
                max(abs(swing_x - guess[0]), abs(swing_y - guess[1])) > self.gate_rad:
            self._refused += 1
            return False
        if restart or (self._history and (t <= self._history[-1][0]
                                          or t - self._history[-1][0] > self.max_age_s)):
            self._history.clear()
        self._refused = 0
        self._history = (self._history + [(t, swing_x, swing_y)])[-2:]
        return True
