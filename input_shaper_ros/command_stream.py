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

Why over ~400 lines: the travel keeper's correction (a delayed change or a
shaped dip) is one piece of state whose envelope guarantee is argued in its
docstring; splitting it from the streams it corrects would spread one
invariant over two modules.
"""
import bisect
import heapq
import itertools
import math

import numpy as np

from .streaming import StreamingShaper

__all__ = ['InputFault', 'CommandStream', 'JointCommandStream', 'TravelKeeper',
           'check_values', 'check_stamp', 'MAX_COMMAND', 'MAX_STAMP_LEAD_S']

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


class TravelKeeper:
    r"""
    Give a retune its travel back without leaving the command's envelope.

    Each input change du lags the unshaped travel by du x c, c = sum A_i t_i
    the mean delay of the shaper it got. A retune while a level v is held
    gives the changes still to come (the stop) the new delay, so the move
    would end v (c_old - c_new) short (:meth:`StreamingShaper.lag_change`):
    the *debt*, per channel, signed (positive = travel to add in the +
    direction). Both ways of paying it rest on eq. (6): the running sums
    S(x) = sum_{t_i <= x} A_i of every shaper lie in [0, 1], so a shaper
    turns an input that moves one way into an output within that input's
    range (y = u_0 + sum_k du_k S(t - tau_k)).

    *Delay* - the debt points along the motion (a stop from v pays it), or
    against it from rest (a start pays it): the change reaches the shaper d
    later, d = debt / v for a stop (a ramp down to 0 pays v d in all),
    debt / -du for a start, at most :attr:`max_delay_s`. Delaying du by d
    adds the area -du d exactly; the correction is
    du (S(t - tau - d) - S(t - tau)), the output is the shaped output of
    a delayed input, and no change lands before an earlier delayed one (the
    order, hence the one-way property, holds).

    *Dip* - the debt points against the held level v (a retune to a longer
    delay on a plateau; paying it at the stop would need an advance): once
    the stream has settled at v, the input the shaper sees is lowered by a
    flat-top q = -sign(v) h e(s) (raised-cosine edges of :attr:`edge_s`,
    flat part P >= D the shaper's duration, h <= :attr:`headroom` |v|,
    area h (w + P) = |debt|), shaped: sum_i A_i q(t - t_i). With P >= D the
    fall has passed every impulse before the rise starts, so the output
    stays in [v - h, v]; it starts from 0 with zero slope, nothing jumps,
    and it excites no vibration the shaper removes. An input change toward
    zero while q falls or is flat *freezes* it: q becomes a held level with
    |q| <= |u|, so the input seen, u + q, keeps its sign and only goes
    down (the output stays in [0, v]); the level ends by itself once it
    has taken off what is owed, no sooner than D after the last change (so
    its rise meets no fall in flight); a change away from zero ends it at
    once. A change toward zero while q rises, or while a rise or an end is
    in flight, lands once that has passed every impulse, and so does one
    shaped by a shaper retuned after the dip started. What a delay of this
    kind adds stays in the debt, for the next change or dip that can pay it.

    Guarantee, per channel: the output stays within [min(0, u), max(0, u)]
    over the input values in play (for a one-signed input: never reverses,
    never exceeds the commanded speed) whenever the shaped input without
    the correction does, i.e. for inputs whose changes of direction are at
    least the longest shaper in play apart. An input that changes direction
    faster is shaped as it would be without the correction (a negative
    shaper can leave [0, v] on its own then). The travel is kept exactly:
    in the move itself when it holds long enough (a dip needs 2 w + P + D
    of still input, a delay of a stop d), else the rest in the next moves
    (a delayed start, then dips); the travel so far plus the debt is the
    unshaped travel at all times.
    """

    max_delay_s = 1.0
    headroom = 0.5        # a dip uses at most this fraction of |held|
    edge_s = 0.25         # a dip's raised-cosine edges

    def __init__(self, channels):
        self.channels = channels
        self.debt = np.zeros(channels)
        self.delayed = _Delayed(channels)      # (tau, du, d, amplitudes, times)
        self.lands = np.full(channels, -math.inf)   # when the last delayed change lands
        self.latest_landing = -math.inf             # max(lands)
        self.dips = {}                         # channel -> _Dip

    def owe(self, area):
        """Add `area` (per channel) to the travel still to give back."""
        self.debt += np.asarray(area, float)

    def change(self, t, before, after, amplitudes, times):
        """Take an input change from `before` to `after` at `t`, shaped by (amplitudes, times)."""
        if not self.dips and not self.debt.any() and self.latest_landing <= t:
            return      # nothing owed, nothing in flight: no change is delayed (every input)
        du = np.asarray(after, float) - np.asarray(before, float)
        d = np.zeros(self.channels)
        for k in np.flatnonzero(du):
            dip = self.dips.get(k)
            toward_zero = du[k] * before[k] < 0.0
            # A change may not land before the last delayed one: the order holds.
            floor = max(self.lands[k] - t, 0.0)
            if dip is not None:
                same = dip.shaped_like(amplitudes, times)
                live = not dip.ended(t)
                if live and not same:
                    # A retune came since: the dip runs out on its own (a held
                    # level ends as soon as it may) and a change toward zero
                    # lands after it, so the two shapers never overlap.
                    if dip.levels:
                        self.debt[k] += dip.end(t)
                    if toward_zero:
                        floor = max(floor, dip.passed - t)
                elif live and (dip.levels or (toward_zero and dip.falling_or_flat(t))):
                    self.debt[k] += dip.follow(t, after[k], toward_zero, self.debt[k])
                elif toward_zero:
                    # Rising, or its rise or end still in flight: the change
                    # lands once that has passed every impulse.
                    floor = max(floor, dip.passed - t)
            elif dip is None and -du[k] * self.debt[k] > 0.0:
                if toward_zero and before[k] * self.debt[k] > 0.0:
                    # Debt along the motion: stopping from v later by d pays v d.
                    floor = max(floor, min(self.debt[k] / before[k], self.max_delay_s))
                elif not toward_zero:
                    # Debt against the motion: starting later by d pays du d.
                    floor = max(floor, min(self.debt[k] / -du[k], self.max_delay_s))
            d[k] = floor
            if floor > 0.0:
                self.lands[k] = t + floor
                self.latest_landing = max(self.latest_landing, t + floor)
        if np.any(d > 0.0):
            self.debt += du * d                # the area -du d, exactly
            self.delayed.append((t, np.where(d > 0.0, du, 0.0), d,
                                 np.asarray(amplitudes, float), np.asarray(times, float)))

    def plan(self, t, held, amplitudes, times):
        """Start a dip for each debt that only a dip can pay (the stream is settled at `held`)."""
        if self.delayed or not self.debt.any():
            return
        for k in np.flatnonzero(self.debt * held < 0.0):
            if k in self.dips:
                continue
            self.dips[k] = dip = _Dip(t, self.debt[k], self.headroom * abs(held[k]),
                                      self.edge_s, amplitudes, times)
            self.debt[k] -= dip.area

    def evaluate(self, t):
        """Return the correction at `t` and forget the parts that have passed by then."""
        out = self.value(t)
        self.delayed.forget(t)
        for k, dip in list(self.dips.items()):
            if t >= dip.passed and (not dip.levels or dip.ended(t)):
                del self.dips[k]
        return out

    def value(self, t):
        """
        Return the correction at `t`, changing nothing.

        What :meth:`evaluate` forgets decides how later changes are taken
        (a dip still held blocks a delay), so a look between the stream's
        own evaluations must not forget it.
        """
        out = self.delayed.value(t)
        for k, dip in self.dips.items():
            out[k] += dip.evaluate(t)
        return out

    def settled(self):
        return not self.delayed and not self.dips


class _Delayed:
    """
    The delayed changes in flight, their correction kept as a running sum.

    Change du at tau, delayed by d (per channel) and shaped by (A, T), adds
    du (S(t - tau - d) - S(t - tau)), S(s) = sum_{T_i <= s} A_i: a step
    -du A_i at tau + T_i and +du A_i at tau + d + T_i. A stop delayed over a
    ramp delays every change of the ramp (about a thousand in flight at
    1 kHz), so the steps wait in a heap by due time and each is added to the
    sum once, when it falls due: the cost per evaluation does not grow with
    what is in flight. Evaluations go forward in time, as a stream's do.
    """

    def __init__(self, channels):
        self.channels = channels
        self.made = 0                 # changes taken so far (row numbers)
        self._rows = {}               # row number -> (tau, du, d, amplitudes, times)
        self._ends = []               # heap: (when the row has passed every impulse, row)
        self._steps = []              # heap: (due time, step number, channel, step)
        self._numbers = itertools.count()
        self._sum = np.zeros(channels)
        self._now = -math.inf         # the steps due by here are in the sum

    def append(self, change):
        """Take a delayed change (tau, du, d, amplitudes, times)."""
        tau, du, d, amps, times = change
        row, self.made = self.made, self.made + 1
        self._rows[row] = change
        heapq.heappush(self._ends, (tau + float(d.max()) + float(times[-1]), row))
        self._schedule(tau, du, d, amps, times)

    def _schedule(self, tau, du, d, amps, times):
        for k in np.flatnonzero(du):
            for a, ti in zip(amps, times):
                heapq.heappush(self._steps, (tau + ti, next(self._numbers), k, -du[k] * a))
                heapq.heappush(self._steps, (tau + d[k] + ti, next(self._numbers), k, du[k] * a))

    def __len__(self):
        return len(self._rows)

    def since(self, made):
        """Return the rows taken after the first `made` that are still in flight."""
        return [self._rows[r] for r in range(made, self.made) if r in self._rows]

    def value(self, t):
        """Return the sum of the rows' corrections at `t` (per channel)."""
        if t < self._now:             # a look back (never from a stream): from the rows
            return self._from_rows(t)
        steps = self._steps
        while steps and steps[0][0] <= t:
            _, _, k, step = heapq.heappop(steps)
            self._sum[k] += step
        self._now = t
        if not steps:
            self._sum[:] = 0.0        # every row has passed: exactly nothing, no rounding left
        return self._sum.copy()

    def _from_rows(self, t):
        out = np.zeros(self.channels)
        for tau, du, d, amps, times in self._rows.values():
            now = (tau + times <= t).astype(float) @ amps
            late = (tau + d[:, None] + times[None, :] <= t).astype(float) @ amps
            out += du * (late - now)
        return out

    def forget(self, t):
        """Drop the rows that have passed every impulse by `t`."""
        while self._ends and self._ends[0][0] <= t:
            del self._rows[heapq.heappop(self._ends)[1]]


class _Dip:
    """
    One channel's flat-top correction q, shaped: sum_i A_i q(t - t_i).

    q = sign h e(s - start) until an input change freezes it; from then on
    q is a held level (at most the input's magnitude, so u + q never
    changes sign), lowered toward 0 with the input and ended by a change
    away from zero.
    """

    def __init__(self, start, debt, height, edge, amplitudes, times):
        self.amps, self.times = np.asarray(amplitudes, float), np.asarray(times, float)
        self.duration = float(self.times[-1])
        self.start, self.sign, self.width = start, math.copysign(1.0, debt), edge
        # The flat part outlasts the shaper, so the fall has passed every
        # impulse before the rise begins: the shaped dip stays in [-h, 0].
        self.height = min(height, abs(debt) / (edge + self.duration))
        self.flat = abs(debt) / self.height - edge
        self.frozen_at = math.inf
        self.levels = []                       # (from time, level) once frozen
        self.passed = start + 2.0 * edge + self.flat + self.duration

    @property
    def area(self):
        return self.sign * self.height * (self.width + self.flat)

    def shaped_like(self, amplitudes, times):
        return np.array_equal(self.amps, amplitudes) and np.array_equal(self.times, times)

    def falling_or_flat(self, t):
        return t - self.start < self.width + self.flat

    def profile(self, s):
        """e(s): 0 -> 1 over w, 1 for P, 1 -> 0 over w; C1, zero outside."""
        w, p = self.width, self.flat
        rise = 0.5 * (1.0 - np.cos(np.pi * np.clip(s, 0.0, w) / w))
        fall = 0.5 * (1.0 + np.cos(np.pi * np.clip(s - w - p, 0.0, w) / w))
        return np.where((s <= 0.0) | (s >= 2.0 * w + p), 0.0, np.minimum(rise, fall))

    def integral(self, s):
        """Return the integral of e over [0, s], in closed form."""
        w, p = self.width, self.flat
        r = min(max(s, 0.0), w)
        f = min(max(s - w - p, 0.0), w)
        return (0.5 * r - w / (2.0 * np.pi) * math.sin(np.pi * r / w)
                + min(max(s - w, 0.0), p)
                + 0.5 * f + w / (2.0 * np.pi) * math.sin(np.pi * f / w))

    def follow(self, t, u, toward_zero, owed):
        """
        Follow the input changed to `u` at `t`: freeze or lower q; return the area change (signed).

        Toward zero, |q| <= the input's magnitude against the dip; away from
        zero (or across it) q ends. A held level ends by itself once it has
        taken off what is `owed` (the channel's debt), no sooner than one
        shaper duration after this change (so its end, a rise, never meets
        a fall in flight). The returned area goes back to the debt: the
        unrun part of the profile or of the level's planned run, less the
        new level's planned run.
        """
        room = max(0.0, -self.sign * u) if toward_zero else 0.0
        if not self.levels:
            self.frozen_at = t
            current = self.sign * self.height * float(self.profile(t - self.start))
            back = self.sign * self.height * (self.width + self.flat
                                              - self.integral(t - self.start))
        else:
            back = self._unplan(t)
            current = self.levels[-1][1]
        level = self.sign * min(abs(current), room)
        self.levels.append((t, level))
        back += self._plan_end(t, level, owed + back)
        return back

    def end(self, t):
        """End the held level as soon as it may: at `t`, or one duration after it began."""
        when, _ = self.levels.pop()           # its planned end (a held level has one)
        since, level = self.levels[-1]
        back = level * (when - since)          # its planned run, booked when it was planned
        return back + self._plan_end(since, level, level * (t - since))

    def _unplan(self, t):
        # Drop the planned end of the held level: its run from `t` is not taken off.
        when, _ = self.levels[-1]
        if self.levels[-1][1] == 0.0 and len(self.levels) > 1:
            self.levels.pop()
            return self.levels[-1][1] * max(when - max(t, self.levels[-1][0]), 0.0)
        return 0.0

    def _plan_end(self, since, level, owed):
        # Plan the end of `level` held from `since` and take its run off now.
        if level == 0.0:
            self.passed = since + self.duration
            return 0.0
        run = max(owed / level, 0.0)
        when = since + max(run, self.duration)
        self.levels.append((when, 0.0))
        self.passed = when + self.duration
        return -level * (when - since)

    def ended(self, t):
        return bool(self.levels) and self.levels[-1][1] == 0.0 and self.levels[-1][0] <= t

    def evaluate(self, t):
        # Impulse i reads q at t - t_i; a level is due as the input's own
        # changes are (since + t_i <= t, the same rounding), so both land
        # together. The levels are in time order (a stop toward zero adds one
        # per input: ~1000 at 1 kHz), so the one due is found by bisection.
        q = self.sign * self.height * self.profile(t - self.times - self.start)
        for i, ti in enumerate(self.times):
            due = bisect.bisect_right(self.levels, t, key=lambda level: level[0] + ti)
            if due:
                q[i] = self.levels[due - 1][1]
        return float(self.amps @ q)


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
