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
Command streams of the shaper node: validation, liveness, timeout, joint layout.

No ROS here. :class:`CommandStream` wraps a :class:`StreamingShaper` with
what a drive expects of a command stream: the shaped output is published
while the input is live; a silent input's velocity channels go to zero
through the shaper (a shaped stop) while position channels hold their last
value; once the shaped output has settled after that, the stream goes quiet
until the next input. :class:`JointCommandStream` adds the JointState rules
(names, positions and/or velocities, header stamps).

The travel a retune would cost is given back by
:class:`~input_shaper_ros.travel.TravelKeeper`.
"""
import math

import numpy as np

from .streaming import StreamingShaper
from .travel import TravelKeeper

__all__ = ['InputFault', 'CommandStream', 'JointCommandStream', 'check_values', 'check_stamp',
           'MAX_COMMAND', 'MAX_STAMP_LEAD_S']

#: Largest |value| taken as a command. Far beyond any drive's range in SI
#: units, and far enough from overflow that the shaper's sums of amplitude
#: times change (and keep_travel's areas) stay finite and precise.
MAX_COMMAND = 1e9
#: A command stamp (joint_command, a stamped cmd_vel) this far ahead of the
#: node's clock is refused: taken, it would make every later, correctly
#: stamped command "out of order".
MAX_STAMP_LEAD_S = 1.0


class InputFault(ValueError):
    """An input refused before it reaches the shaper; one-line reason."""


def check_values(values, what):
    """`values` as a float array; :class:`InputFault` unless finite and within ±MAX_COMMAND."""
    # Checked as Python floats: a Twist's six values in microseconds, where
    # numpy's reductions cost tens (this runs on every input).
    try:
        u = [float(v) for v in values]
    except (TypeError, ValueError):
        raise InputFault(f'{what} is not a sequence of numbers') from None
    if not all(map(math.isfinite, u)):
        raise InputFault(f'{what} is not finite: {_show(np.array(u))}')
    if u and max(map(abs, u)) > MAX_COMMAND:
        raise InputFault(f'{what} exceeds |{MAX_COMMAND:g}|: {_show(np.array(u))}')
    return np.array(u)


def check_stamp(stamp, last_stamp, now, stale_after, what):
    """
    Refuse a header stamp (:class:`InputFault`) far ahead, out of order or stale.

    Parameters
    ----------
    stamp : float or None
        The stamp in node seconds; None if unset (0): not checked.
    last_stamp : float or None
        The stamp of the last input taken on this stream, if any.
    now : float
        The node's clock, same seconds.
    stale_after : float
        A stamp older than this is stale; 0 = never.
    what : str
        The input's name in the reason.

    """
    if stamp is None:
        return
    if stamp - now > MAX_STAMP_LEAD_S:
        raise InputFault(f'{what} stamp is {stamp - now:.3f} s ahead of the '
                         f'clock (more than {MAX_STAMP_LEAD_S:g} s)')
    if last_stamp is not None and stamp < last_stamp:
        raise InputFault(f'{what} stamp {stamp:.9f} is older than the last one '
                         f'{last_stamp:.9f} (out of order)')
    if stale_after > 0.0 and now - stamp > stale_after:
        raise InputFault(f'{what} stamp is {now - stamp:.3f} s old (stale)')


def _show(u, width=80):
    text = str(u.tolist())
    return text if len(text) <= width else text[:width - 3] + '...'


class CommandStream:
    """
    One multichannel shaped command with liveness and timeout.

    Parameters
    ----------
    shaper : Shaper
        The active shaper.
    channels : int
    initial : array_like, optional
        Level before the first input (zeros by default).
    velocity : array_like of bool, optional
        Channels that are velocities (zeroed on timeout); all by default.

    """

    def __init__(self, shaper, channels, initial=None, velocity=None):
        self.shaper = StreamingShaper(shaper, channels=channels, initial=initial)
        self.velocity = (np.ones(channels, bool) if velocity is None
                         else np.asarray(velocity, bool))
        self.last_input = -math.inf
        self.live = False          # an input arrived within the timeout
        self.active = False        # the output stream is being published
        self.travel = TravelKeeper(channels)
        self.last_output = self.shaper.held    # output level before any input
        self.timeouts = 0

    def input(self, t, values):  # noqa: A003 (a method, reached as obj.input: shadows nothing)
        """Take an input at `t`; return the output at `t` (first impulse applied)."""
        self._push(t, values)            # validates: ValueError, state unchanged
        self.last_input, self.live, self.active = t, True, True
        return self._out(t)

    def tick(self, t, timeout):
        """
        Return the output to publish at timer time `t`, or None when quiet.

        Returns
        -------
        (output or None, timed_out_now)

        """
        if not self.active:
            return None, False
        timed_out = False
        if self.live and timeout > 0.0 and t - self.last_input >= timeout:
            # Silence: velocities go to zero through the shaper, positions hold.
            held = self.shaper.held
            held[self.velocity] = 0.0
            self._push(t, held)
            self.live, timed_out = False, True
            self.timeouts += 1
        y = self._out(t)
        if not self.live and self.shaper.settled() and self.travel.settled():
            self.active = False     # this settled sample is the last until new input
        return y, timed_out

    def set_shaper(self, shaper, keep_travel=True):
        """Retune; with `keep_travel` velocity channels keep their travel (TravelKeeper)."""
        area = self.shaper.lag_change(shaper) * self.velocity
        self.travel.retuned(self.shaper.last_time, self.shaper.held * self.velocity,
                            float(self.shaper.times[-1]), float(shaper.times[-1]))
        self.shaper.set_shaper(shaper)
        if keep_travel:
            self.travel.owe(area)

    def _push(self, t, values):
        before = self.shaper.held
        self.shaper.push(t, values)
        self.travel.change(t, before, self.shaper.held, self.shaper.amplitudes, self.shaper.times)

    def _out(self, t):
        self.last_output = self.shaper.evaluate(t)
        if not self.travel.settled():
            self.last_output += self.travel.evaluate(t)
        if self.shaper.settled():
            # A dip starts from 0 at t: planned after this output, it changes nothing now.
            self.travel.plan(t, self.shaper.held, self.shaper.amplitudes, self.shaper.times)
        return self.last_output


class JointCommandStream:
    """
    JointState commands: positions and/or velocities of named joints.

    The channels are the positions (if given) then the velocities (if
    given). A change of the name list or of which fields are present starts
    a new stream: joints that were there before start from their current
    shaped output, so nothing jumps; a new joint's position starts where it
    is commanded (nothing to shape yet) and a new joint's velocity from 0.
    """

    def __init__(self, shaper):
        self._shaper = shaper
        self.layout = None          # (names, has_position, has_velocity)
        self.stream = None
        self.last_stamp = None
        self.resets = 0

    def set_shaper(self, shaper, keep_travel=True):
        self._shaper = shaper
        if self.stream is not None:
            self.stream.set_shaper(shaper, keep_travel)

    def check(self, names, position, velocity, stamp, now, stale_after):
        """
        Validate a JointState; raise :class:`InputFault` with the reason.

        `stamp` is the header stamp in node seconds, or None if unset (0).
        """
        names, n = list(names), len(names)
        if n == 0:
            raise InputFault('joint_command has no joint names')
        if not all(names):
            raise InputFault('joint_command has an empty joint name')
        if len(set(names)) != n:
            raise InputFault(f'joint_command has repeated names: {_show(np.array(names))}')
        if not position and not velocity:
            raise InputFault('joint_command has neither position nor velocity')
        for field, values in (('position', position), ('velocity', velocity)):
            if values and len(values) != n:
                raise InputFault(f'joint_command has {n} names but {len(values)} {field} values')
            check_values(values, f'joint_command {field}')
        check_stamp(stamp, self.last_stamp, now, stale_after, 'joint_command')

    def input(self, t, names, position, velocity, stamp=None):  # noqa: A003 (as above)
        """Shape a validated command; return (names, positions, velocities) at `t`."""
        names = list(names)
        layout = (tuple(names), bool(len(position)), bool(len(velocity)))
        values = np.concatenate([np.asarray(position, float), np.asarray(velocity, float)])
        if layout != self.layout:
            self._restart(layout, np.asarray(position, float))
        if stamp is not None:
            self.last_stamp = stamp
        return self._split(self.stream.input(t, values))

    def tick(self, t, timeout):
        if self.stream is None:
            return None, False
        y, timed_out = self.stream.tick(t, timeout)
        return (None if y is None else self._split(y)), timed_out

    def _restart(self, layout, position):
        names, has_p, has_v = layout
        initial = np.concatenate([position, np.zeros(len(names) if has_v else 0)])
        if self.stream is not None:
            old_names, old_p, old_v = self.layout
            old = self._split(self.stream.last_output)
            for k, name in enumerate(names):
                if name not in old_names:
                    continue
                j = old_names.index(name)
                if has_p and old_p:
                    initial[k] = old[1][j]
                if has_v and old_v:
                    initial[(len(names) if has_p else 0) + k] = old[2][j]
            self.resets += 1
        channels = len(names) * (has_p + has_v)
        velocity = [False] * (len(names) if has_p else 0) + [True] * (len(names) if has_v else 0)
        self.layout = layout
        self.stream = CommandStream(self._shaper, channels, initial, velocity)

    def _split(self, y):
        names, has_p, has_v = self.layout
        n = len(names)
        y = [float(v) for v in y]
        pos = y[:n] if has_p else []
        vel = y[n if has_p else 0:] if has_v else []
        return list(names), pos, vel
