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

r"""
Travel keeping: give a retune its travel back without leaving the command's envelope.

No ROS here. Each input change du is shaped by the shaper active when it
arrives, and lags the unshaped travel by du x c for good, c = sum A_i t_i
the shaper's mean delay. A retune while a level v is held gives the changes
still to come (the stop) the new delay, so the move would end v (c_old -
c_new) off (:meth:`~input_shaper_ros.streaming.StreamingShaper.lag_change`):
the *debt*, per channel, signed (positive = travel to add in the +
direction). :class:`TravelKeeper` pays it back with a correction added to the
shaped output of the velocity channels (a JointState's positions are never
corrected), under three rules:

- **the envelope**: for an input that moves one way the output stays within
  [min(0, u), max(0, u)] over the input values in play (never reverses,
  never exceeds the commanded speed), as the shaped input does. All rests on
  eq. (6): every shaper's running sums S(x) = sum_{t_i <= x} A_i lie in
  [0, 1], so changes in flight that all point one way keep the output
  between the levels they join;
- **a stop is never late**: a change toward zero is never held back past the
  time the longest shaper that shaped this move (the one active before a
  retune, or the new one) would have brought it to its level;
- **never worse than nothing**: what a move cannot pay under these rules
  stays in the debt (reported by the node on ``/diagnostics``) and is paid
  by later moves, so the travel so far plus the debt is the unshaped travel,
  and no move's travel error exceeds the error it would have without
  correction.

Two ways of paying, both shaped by the active shaper:

*Delay* - the debt points along the motion (a stop from v pays it: a ramp
down delayed by d adds v d), or against a start from rest (starting d later
takes du d off). Delaying du by d adds the area -du d exactly; the
correction is du (S(t - tau - d) - S(t - tau)), and no change lands before
an earlier delayed one, so the order (and the one-way property) holds. A
stop's delay is capped so that it ends no later than the longest shaper of
the move would; a start's at :attr:`TravelKeeper.max_delay_s`.

*Dip* - the debt points against the held level v (a retune to a longer
delay while moving; paying at the stop would need an advance): once the
stream has settled at v, the input the shaper sees is lowered by a
flat-top q = -sign(v) h e(s) (raised-cosine edges of
:attr:`~TravelKeeper.edge_s`, flat part P >= D, the shaper's duration,
h <= :attr:`~TravelKeeper.headroom` |v|, area h (w + P) = |debt|), shaped:
sum_i A_i q(t - t_i). With P >= D the fall has passed every impulse before
the rise starts, so the output stays in [v - h, v] and excites nothing the
shaper removes. An input change while a dip is live is never delayed: the
correction's present value c0 becomes a held level (:class:`_Hold`: what
is in flight of the profile is dropped, which is safe because the input was
settled through it), and from then on the level follows the input toward
zero (|level| <= |u|, changed with the input and shaped like it, so the
input seen, u + level, moves one way) and ends by itself once it has paid
what is owed, no sooner than one shaper duration after the input's last
change (so its rise never meets a fall in flight); a change away from zero
ends it at once. What a dip does not pay stays in the debt.
"""
import heapq
import itertools
import math

import numpy as np

__all__ = ['TravelKeeper']


def _ramp_integral(amplitudes, times, x):
    """Return the integral of S over [0, x]: sum_i A_i max(x - t_i, 0)."""
    return float(amplitudes @ np.maximum(x - times, 0.0))


class TravelKeeper:
    """
    The correction that keeps a multichannel stream's travel across retunes.

    The stream tells it each input change (:meth:`change`), each retune
    (:meth:`retuned`, :meth:`owe`) and when it has settled (:meth:`plan`),
    and adds :meth:`evaluate` to its shaped output. See the module notes for
    the rules and the guarantee.
    """

    max_delay_s = 1.0     # the longest delay of a start
    headroom = 0.5        # a dip uses at most this fraction of |held|
    edge_s = 0.25         # a dip's raised-cosine edges

    def __init__(self, channels):
        self.channels = channels
        self.debt = np.zeros(channels)
        # The longest shaper duration of the move under way, per channel:
        # a stop may land no later than that shaper would bring it.
        self.longest = np.zeros(channels)
        self.delayed = _Delayed(channels)      # (tau, du, d, amplitudes, times)
        # When the last delayed change lands, per channel: [0] those down, [1] up.
        self.lands = np.full((2, channels), -math.inf)
        self.latest_landing = -math.inf             # max(lands)
        self.dips = {}                         # channel -> _Dip or _Hold

    def idle(self, t):
        """Return True if nothing is owed or in flight at `t`."""
        return not self.dips and not self.debt.any() and self.latest_landing <= t

    def retuned(self, t, held, active_duration, new_duration):
        """Note a retune at `t`: the moving channels' moves now involve both shapers."""
        moving = np.asarray(held, float) != 0.0
        if self.idle(t):
            # Idle, every change of the move so far was shaped by the active shaper.
            self.longest = np.where(moving, active_duration, 0.0)
        self.longest = np.where(moving, np.maximum(self.longest, new_duration), self.longest)

    def owe(self, area):
        """Add `area` (per channel) to the travel still to give back."""
        self.debt += np.asarray(area, float)

    def change(self, t, before, after, amplitudes, times):
        """Take an input change from `before` to `after` at `t`, shaped by (amplitudes, times)."""
        if self.idle(t):
            return      # nothing owed, nothing in flight: no change is delayed (every input)
        du = np.asarray(after, float) - np.asarray(before, float)
        duration = float(times[-1])
        d = np.zeros(self.channels)
        for k in np.flatnonzero(du):
            if before[k] == 0.0:
                self.longest[k] = duration        # a move starts
            piece = self.dips.get(k)
            if piece is not None and piece.passed <= t:
                del self.dips[k]                   # over, not yet forgotten
                piece = None
            toward_zero = du[k] * before[k] < 0.0
            if piece is not None:
                self.debt[k] += self._follow(k, piece, t, after[k], du[k], toward_zero,
                                             amplitudes, times)
                continue
            # Changes in flight that point one way keep the envelope in any
            # order; one the other way may not land before them. A change
            # toward zero does not wait: what is delayed the other way lands now.
            ahead = self.lands[int(du[k] < 0.0), k]      # delayed the other way
            floor = 0.0
            if ahead > t:
                if toward_zero:
                    self.debt[k] += self.delayed.land_now(t, k, -du[k])
                    self.lands[int(du[k] < 0.0), k] = t
                else:
                    floor = ahead - t
            if -du[k] * self.debt[k] > 0.0:
                if toward_zero and before[k] * self.debt[k] > 0.0:
                    # Debt along the motion: stopping from v later by d pays v d,
                    # no later than the move's longest shaper would stop.
                    cap = max(self.longest[k] - duration, 0.0)
                    floor = max(floor, min(self.debt[k] / before[k], cap))
                elif not toward_zero:
                    # Debt against the motion: starting later by d pays du d.
                    floor = max(floor, min(self.debt[k] / -du[k], self.max_delay_s))
            d[k] = floor
            if floor > 0.0:
                side = int(du[k] > 0.0)
                self.lands[side, k] = max(self.lands[side, k], t + floor)
                self.latest_landing = max(self.latest_landing, t + floor)
        if np.any(d > 0.0):
            self.debt += du * d                # the area -du d, exactly
            self.delayed.append((t, np.where(d > 0.0, du, 0.0), d,
                                 np.asarray(amplitudes, float), np.asarray(times, float)))

    def _follow(self, k, piece, t, u, du, toward_zero, amplitudes, times):
        # An input change at `t` while channel k's dip or held level is live:
        # return the area that goes back to the debt.
        back = 0.0
        if isinstance(piece, _Dip):
            back = piece.booked
            if piece.rising(t):
                # Its rise is in flight, against a change toward zero: the
                # input was settled through it, so its present value is kept.
                back -= piece.area_until(t)
                prior = _Settled(t, piece.value(t))
            else:
                prior = _Frozen(piece, t)        # falling or flat: q holds from here
            piece = self.dips[k] = _Hold(prior, piece.sign)
        elif piece.ending(t):
            back = piece.booked - piece.area_until(t)
            piece = self.dips[k] = _Hold(_Settled(t, piece.value(t)), piece.sign)
        # Toward zero, |level| <= |u|, and the input seen (u + level) may not
        # turn: the level rises by at most what the input fell.
        most = min(abs(piece.level), max(0.0, -piece.sign * u)) if toward_zero else 0.0
        least = min(max(abs(piece.level) - abs(du), 0.0), most)
        return back + piece.hold(t, most, least, self.debt[k] + back, amplitudes, times)

    def plan(self, t, held, amplitudes, times):
        """Start a dip for each debt that only a dip can pay (the stream is settled at `held`)."""
        if self.delayed or not self.debt.any():
            return
        for k in np.flatnonzero(self.debt * held < 0.0):
            if k in self.dips:
                continue
            self.dips[k] = dip = _Dip(t, self.debt[k], self.headroom * abs(held[k]),
                                      self.edge_s, amplitudes, times)
            self.debt[k] -= dip.booked

    def evaluate(self, t):
        """Return the correction at `t` and forget the parts that have passed by then."""
        out = self.value(t)
        self.delayed.forget(t)
        for k, piece in list(self.dips.items()):
            if t >= piece.passed:
                del self.dips[k]
        return out

    def value(self, t):
        """
        Return the correction at `t`, changing nothing.

        What :meth:`evaluate` forgets decides how later changes are taken
        (a live dip is followed, not delayed), so a look between the
        stream's own evaluations must not forget it.
        """
        out = self.delayed.value(t)
        for k, piece in self.dips.items():
            out[k] += piece.value(t)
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
        self._late = {}               # (row, channel) -> the numbers of its landing steps
        self._ends = []               # heap: (when the row has passed every impulse, row)
        self._steps = []              # heap: (due time, step number, channel, step)
        self._dropped = set()         # numbers of steps taken back (landed earlier)
        self._numbers = itertools.count()
        self._sum = np.zeros(channels)
        self._now = -math.inf         # the steps due by here are in the sum

    def append(self, change):
        """Take a delayed change (tau, du, d, amplitudes, times)."""
        tau, du, d, amps, times = change
        row, self.made = self.made, self.made + 1
        self._rows[row] = (tau, du, d.copy(), amps, times)
        heapq.heappush(self._ends, (tau + float(d.max()) + float(times[-1]), row))
        for k in np.flatnonzero(du):
            for a, ti in zip(amps, times):
                heapq.heappush(self._steps, (tau + ti, next(self._numbers), k, -du[k] * a))
            self._late[row, k] = self._land(tau + d[k], k, du[k], amps, times)

    def _land(self, when, k, du, amps, times):
        numbers = []
        for a, ti in zip(amps, times):
            numbers.append(next(self._numbers))
            heapq.heappush(self._steps, (when + ti, numbers[-1], k, du * a))
        return numbers

    def land_now(self, t, k, direction):
        """
        Land now every change of channel k pointing along `direction` still delayed at `t`.

        Returns the area that goes back to the debt: a change du whose delay
        shrinks from d to d' adds -du d' instead of -du d.
        """
        back = 0.0
        for row, (tau, du, d, amps, times) in self._rows.items():
            if du[k] * direction > 0.0 and tau + d[k] > t:
                self._dropped.update(self._late[row, k])
                self._late[row, k] = self._land(t, k, du[k], amps, times)
                back += du[k] * (t - tau - d[k])
                d[k] = t - tau
        return back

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
            _, n, k, step = heapq.heappop(steps)
            if n in self._dropped:
                self._dropped.discard(n)
            else:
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
            row = heapq.heappop(self._ends)[1]
            tau, du, _, _, _ = self._rows.pop(row)
            for k in np.flatnonzero(du):
                del self._late[row, k]


class _Dip:
    """
    One channel's flat-top correction q, shaped: sum_i A_i q(t - t_i).

    q = sign h e(s - start): e rises 0 -> 1 over the edge w, holds for the
    flat part P, falls back over w (raised cosine, C1). :attr:`booked` is
    the area it takes off the debt if it runs whole.
    """

    def __init__(self, start, debt, height, edge, amplitudes, times):
        self.amps, self.times = np.asarray(amplitudes, float), np.asarray(times, float)
        self.duration = float(self.times[-1])
        self.start, self.sign, self.width = start, math.copysign(1.0, debt), edge
        # The flat part outlasts the shaper, so the fall has passed every
        # impulse before the rise begins: the shaped dip stays in [-h, 0].
        self.height = min(height, abs(debt) / (edge + self.duration))
        self.flat = abs(debt) / self.height - edge
        self.passed = start + 2.0 * edge + self.flat + self.duration
        self.booked = self.sign * self.height * (self.width + self.flat)

    def edges(self):
        """Return the input times at which q may kink (start, flat part, fall, end)."""
        return self.start + np.array([0.0, 1.0, 1.0, 2.0]) * self.width + np.array(
            [0.0, 0.0, self.flat, self.flat])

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

    def recent_kinks(self):
        """Its kinks are all known when it starts (:meth:`edges`)."""
        return []

    def rising(self, t):
        """Return True once q has begun to rise back (at `t`)."""
        return t - self.start >= self.width + self.flat

    def value(self, t):
        return self.sign * self.height * float(
            self.amps @ self.profile(t - self.times - self.start))

    def area_until(self, t):
        """Return the shaped dip's area from its start to `t`."""
        return self.sign * self.height * sum(
            a * self.integral(t - ti - self.start) for a, ti in zip(self.amps, self.times))


class _Settled:
    """A correction taken as settled at `value` from `origin` on (what was in flight dropped)."""

    def __init__(self, origin, value):
        self.origin, self.level, self._value = origin, value, value
        self.kept = 0.0           # its area, booked with the hold's changes (see _Hold)
        self.passed = origin

    def value(self, t):
        return self._value

    def area_until(self, t):
        return self._value * (t - self.origin)


class _Frozen:
    """A dip's shaped profile with its input q held from `origin` on: the fall keeps going."""

    def __init__(self, dip, origin):
        self.dip, self.origin = dip, origin
        self.passed = origin + dip.duration
        self.level = dip.sign * dip.height * float(dip.profile(origin - dip.start))
        # Its area from the dip's start, when the hold's changes bring q to 0:
        # the profile's up to origin, less level x c (its own shaper's delay).
        self.kept = (dip.sign * dip.height * dip.integral(origin - dip.start)
                     - self.level * float(dip.amps @ dip.times))

    def _read(self, t):
        return np.minimum(t - self.dip.times, self.origin) - self.dip.start

    def value(self, t):
        dip = self.dip
        return dip.sign * dip.height * float(dip.amps @ dip.profile(self._read(t)))

    def area_until(self, t):
        dip = self.dip
        held = np.maximum(t - dip.times - self.origin, 0.0)
        return dip.sign * dip.height * sum(
            a * dip.integral(x) for a, x in zip(dip.amps, self._read(t))) + self.level * float(
            dip.amps @ held)


class _Hold:
    """
    One channel's held correction level, changed with the input and shaped like it.

    From `prior.origin` on the correction is ``prior + sum_j dL_j S_j(t - s_j)``:
    what it was (a dip whose q holds from there, or a value taken as
    settled), then level changes dL_j at s_j, each shaped by the shaper
    active then (S_j its running sum), as the input change made at s_j is.
    Its planned end (the level back to 0) is the last change; a later change
    re-plans it. :attr:`booked` is the area it takes off the debt as planned.
    """

    def __init__(self, prior, sign):
        self.prior, self.origin, self.sign = prior, prior.origin, sign
        self.level = prior.level          # the input-side level after the last change
        self.changes = []                 # (s, dL, amplitudes, times, step numbers)
        self.end = None                   # the planned end's change, if any
        self.booked = 0.0
        self.kept = prior.kept            # the area of all but the end
        self.kept_passed = prior.passed   # when all but the end have passed every impulse
        self.passed = prior.passed
        self._steps = []                  # heap: (due time, number, step)
        self._dropped = set()
        self._numbers = itertools.count()
        self._sum = 0.0
        self._now = -math.inf

    def ending(self, t):
        """Return True if the level's end has been reached by `t` (its rise in flight)."""
        return self.end is not None and self.end[0] <= t

    def hold(self, t, most, least, owed, amplitudes, times):
        """
        Change the level at `t` and plan its end; return the area back to the debt.

        The level's magnitude is `most`, or less (down to `least`) where the
        hold would otherwise pay more than `owed` (the channel's debt with
        this hold's booking given back): its end comes once it has paid
        `owed`, and no sooner than one duration of the shaper after `t`. A
        zero level needs no end.
        """
        amps, times = np.asarray(amplitudes, float), np.asarray(times, float)
        duration, mean_delay = float(times[-1]), float(amps @ times)
        back = self.booked
        if self.end is not None:              # re-planned below
            self._drop_end()
        target = owed + back
        # Held from t for the shortest run D, a level L pays kept + L_now
        # (t - origin + c) + L D, the change at t taken into account.
        at_least = (target - self.kept - self.level * (t - self.origin + mean_delay)) / duration
        level = self.sign * min(most, max(least, self.sign * at_least))
        if level != self.level:
            change = self._add(t, level - self.level, amps, times)
            self.kept += self._area(change)
            self.kept_passed = max(self.kept_passed, t + duration)
            self.level = level
        if level == 0.0:
            self.booked = self.kept
            self.passed = self.kept_passed
        else:
            # The end at `when` adds level (when - origin + c) to the kept area.
            when = self.origin - mean_delay + (target - self.kept) / level
            when = max(when, t + duration)
            self.end = self._add(when, -level, amps, times)
            self.booked = self.kept + self._area(self.end)
            self.passed = max(self.kept_passed, when + duration)
        return back - self.booked

    def _add(self, s, step, amps, times):
        numbers = []
        for a, ti in zip(amps, times):
            n = next(self._numbers)
            heapq.heappush(self._steps, (s + ti, n, step * a))
            numbers.append(n)
        change = (s, step, amps, times, numbers)
        self.changes.append(change)
        return change

    def _drop_end(self):
        # The planned end is always the last change made.
        self._dropped.update(self.changes.pop()[4])
        self.end = None

    def _area(self, change):
        # The area, from origin to the end, of a change dL at s: -dL (s - origin + c).
        s, step, amps, times, _ = change
        return -step * (s - self.origin + float(amps @ times))

    def value(self, t):
        if t < self._now:             # a look back (never from a stream): from the changes
            return self.prior.value(t) + sum(step * float(amps[times <= t - s].sum())
                                             for s, step, amps, times, _ in self.changes)
        steps = self._steps
        while steps and steps[0][0] <= t:
            _, n, step = heapq.heappop(steps)
            if n in self._dropped:
                self._dropped.discard(n)
            else:
                self._sum += step
        self._now = t
        if not steps and self.level == 0.0 and t >= self.passed:
            return 0.0                # ended and passed: exactly nothing, no rounding left
        return self.prior.value(t) + self._sum

    def area_until(self, t):
        """Return the correction's area up to `t` (from where `booked` counts)."""
        return self.prior.area_until(t) + sum(
            step * _ramp_integral(amps, times, t - s)
            for s, step, amps, times, _ in self.changes if s < t)

    def recent_kinks(self):
        """Return the times at which the last two changes may make the correction jump."""
        return [s + times for s, _, _, times, _ in self.changes[-2:]]
