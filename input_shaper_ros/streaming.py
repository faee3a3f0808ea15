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
Streaming multichannel input shaping with exact impulse times.

The output of a shaper with amplitudes ``A_i`` and times ``t_i`` for an input
``u`` held between samples is::

    y(t) = sum_i A_i u(t - t_i)

with ``t_i`` exact, whatever the rate at which ``y`` is evaluated. Impulse
``i`` of an input sample pushed at ``tau`` is *due* once ``tau + t_i <= t``
(computed in floating point exactly as written), so the first impulse
(``t_1 = 0``) passes a sample through the moment it arrives.

Bumpless retuning
-----------------
Write the held input as its first value plus its changes. Each change is
shaped by the shaper that was active when the change arrived; changes that
arrived earlier finish under the shaper they started with. A retune therefore
never makes the output jump, and since every shaper's amplitudes sum to one
the final value is the unshaped input's. The integral (the travel, for a
velocity) of each change lags by its shaper's mean delay; :meth:`lag_change`
gives what a retune would cost (held level x change of mean delay), for the
caller to add back
(:class:`~input_shaper_ros.command_stream.CommandStream` does, smoothly).

This is kept as a list of *generations*, one per shaper. Generation ``g``
starts at the input level ``r_g`` held when its shaper became active and
stores ``u - r_g`` for the samples pushed while it was active, so that::

    y(t) = r_oldest + sum_g sum_i A_i^g V_g(t - t_i^g)

where ``V_g`` is that generation's held (relative) signal, frozen at
``r_{g+1} - r_g`` once a newer generation starts. Storing levels rather than
increments means no rounding accumulates however long the stream runs.

Each generation keeps one cursor per impulse (the newest sample that impulse
has reached) and the time its next cursor moves; an evaluation costs
O(channels x impulses) amortised for the generations with an impulse due,
and the superseded ones are only visited when the earliest of them is due.
Samples every impulse has passed are dropped, and a superseded generation
whose last impulse has passed its last sample is folded into the base, so
memory holds only the samples younger than the longest shaper still in use.

No ROS here: :mod:`input_shaper_ros.shaper_node` is the adapter.
"""
import math

import numpy as np

from .design_types import check_impulses

__all__ = ['StreamingShaper']


def _as_shaper(amplitudes, times):
    """Return validated float arrays (amplitudes, times) of one impulse sequence (ValueError)."""
    if times is None:
        # A Shaper-like object (input_shaper_ros.shapers.Shaper).
        amplitudes, times = amplitudes.amplitudes, amplitudes.times
    return check_impulses(amplitudes, times, error=ValueError, unit_sum=True)


class _Generation:
    """The samples pushed while one shaper was active, relative to ``ref``."""

    __slots__ = ('amps', 'offsets', 'ref', 'times', 'buf', 'lo', 'hi', 'cursors', 'frozen',
                 'next_due', 'cache')

    def __init__(self, amps, offsets, ref, capacity=16):
        self.amps = amps
        self.offsets = offsets.tolist()          # python floats: fast scalar compares
        self.ref = ref.copy()
        # Row 0 is a sentinel: V = 0 before the first sample of this generation.
        self.times = [-math.inf]                 # times of rows lo..hi-1
        self.buf = np.zeros((capacity, ref.size))
        self.lo, self.hi = 0, 1                  # live rows are buf[lo:hi]
        self.cursors = [0] * len(self.offsets)   # newest row each impulse has reached
        self.frozen = False
        self.next_due = math.inf                 # when a cursor next moves
        self.cache = np.zeros(ref.size)          # contribution at the cursors

    def append(self, t, rel):
        if self.hi == self.buf.shape[0]:
            live = self.hi - self.lo
            if self.lo >= live:                  # mostly dead rows: compact in place
                self.buf[:live] = self.buf[self.lo:self.hi]
            else:                                # mostly live: grow
                grown = np.empty((2 * self.buf.shape[0], self.buf.shape[1]))
                grown[:live] = self.buf[self.lo:self.hi]
                self.buf = grown
            self.cursors = [c - self.lo for c in self.cursors]
            self.lo, self.hi = 0, live
        self.buf[self.hi] = rel
        self.times.append(t)
        self.hi += 1
        self.next_due = min(self.next_due, t + self.offsets[0])

    def advance(self, t):
        """
        Move every impulse's cursor to the newest sample due at ``t``.

        Returns True if the contribution changed (then ``cache`` is updated).
        """
        if t < self.next_due:
            return False                         # nothing due: O(1)
        times, hi, cursors = self.times, self.hi, self.cursors
        base = self.lo
        nxt = math.inf
        for i, off in enumerate(self.offsets):
            c = cursors[i]
            while c + 1 < hi and times[c + 1 - base] + off <= t:
                c += 1
            cursors[i] = c
            if c + 1 < hi:
                nxt = min(nxt, times[c + 1 - base] + off)
        self.next_due = nxt
        # Impulse times increase, so the last impulse lags furthest behind:
        # rows before its cursor can never be read again.
        self.lo = cursors[-1]
        del times[:self.lo - base]
        self.cache = self.amps @ self.buf[cursors]
        return True

    def done(self):
        """Every impulse has reached the newest sample."""
        return self.cursors[-1] == self.hi - 1


class StreamingShaper:
    """
    Shape a multichannel held input with exact impulse times.

    Parameters
    ----------
    amplitudes : array_like or Shaper
        Impulse amplitudes (summing to 1), or a ``Shaper`` with
        ``.amplitudes`` and ``.times`` (then leave `times` out).
    times : array_like, optional
        Impulse times in seconds, first 0, not decreasing.
    channels : int
        Number of channels shaped together.
    initial : array_like, optional
        Input (and output) level before the first sample; zeros by default.

    Notes
    -----
    Time must not go backwards: :meth:`push` needs ``t`` no earlier than the
    last push or evaluation, :meth:`evaluate` no earlier than the last
    evaluation. A refused call raises ``ValueError`` with a one-line reason
    and leaves the state unchanged. Use :meth:`reset` after a clock jump.

    """

    def __init__(self, amplitudes, times=None, channels=1, initial=None):
        self.channels = int(channels)
        if self.channels < 1:
            raise ValueError('channels must be >= 1')
        self._amps, self._offsets = _as_shaper(amplitudes, times)
        self.reset(initial)

    # ----------------------------------------------------------------- state
    def reset(self, initial=None):
        """Forget all history; the output and the held input become `initial`."""
        level = np.zeros(self.channels) if initial is None else self._vector(initial, 'initial')
        self._held = level.copy()
        self._origin = level.copy()      # what lag_change's travel returns to
        self._gens = [_Generation(self._amps, self._offsets, level)]
        self._total = level.copy()       # the output at the last evaluation
        self._frozen_due = math.inf      # earliest next impulse of a superseded shaper
        self._evals = 0
        self._last_push = -math.inf
        self._last_eval = -math.inf

    @property
    def amplitudes(self):
        """Amplitudes of the active shaper (the one new changes get)."""
        return self._amps.copy()

    @property
    def times(self):
        """Impulse times of the active shaper, seconds."""
        return self._offsets.copy()

    @property
    def held(self):
        """Return the input level held now (the last sample pushed)."""
        return self._held.copy()

    @property
    def last_time(self):
        """Time of the last push or evaluation (-inf before any)."""
        return max(self._last_push, self._last_eval)

    @property
    def generations(self):
        """Return the number of shapers still in use (active plus those finishing)."""
        return len(self._gens)

    @property
    def history_len(self):
        """Return the number of input samples stored, over all generations."""
        return sum(g.hi - g.lo for g in self._gens)

    def settled(self):
        """Return True if, as of the last evaluation, no impulse is still pending."""
        return len(self._gens) == 1 and self._gens[0].done()

    def lag_change(self, amplitudes, times=None):
        """
        Travel the held input would lose if `amplitudes, times` became active.

        A change shaped by a shaper of mean delay c = sum A_i t_i lags the
        unshaped input's integral by (change) x c, for good. The changes
        still to come, which bring the held level back to the level of the
        last reset, would get the new delay instead of the active one, so
        the integral ends short by (held - reset level) x (c_active - c_new):
        the area a caller adds back to keep the travel (per channel). Only
        the active shaper matters: what earlier retunes cost was theirs.
        """
        amps, offsets = _as_shaper(amplitudes, times)
        return (self._held - self._origin) * (float(self._amps @ self._offsets)
                                              - float(amps @ offsets))

    # ------------------------------------------------------------ operations
    def set_shaper(self, amplitudes, times=None):
        """
        Make a new shaper active for the input changes pushed from now on.

        Changes pushed earlier finish under the shaper they started with, so
        the output does not jump.
        """
        amps, offsets = _as_shaper(amplitudes, times)
        active = self._gens[-1]
        if active.hi == 1:
            # Nothing was pushed under the active shaper: just swap it.
            active.amps, active.offsets = amps, offsets.tolist()
            active.cursors = [0] * len(active.offsets)
            active.next_due = math.inf
        else:
            active.frozen = True
            self._frozen_due = min(self._frozen_due, active.next_due)
            self._gens.append(_Generation(amps, offsets, self._held))
        self._amps, self._offsets = amps, offsets
        self._retire()

    def push(self, t, values):
        """Feed the input sample `values` arriving at time `t` (seconds)."""
        t = self._time(t)
        if t < self.last_time:
            raise ValueError(f'input time {t!r} is earlier than the last one '
                             f'{self.last_time!r}')
        u = self._vector(values, 'input')
        self._last_push = t
        if (u == self._held).all():
            return                     # a repeated value changes nothing: store nothing
        active = self._gens[-1]
        active.append(t, u - active.ref)
        self._held = u

    def evaluate(self, t):
        """Return the shaped output at time `t` (seconds), a new array."""
        t = self._time(t)
        if t < self._last_eval:
            raise ValueError(f'output time {t!r} is earlier than the last one {self._last_eval!r}')
        self._last_eval = t
        # Only generations with an impulse due do any work, and the finishing
        # ones are visited only when the earliest of them is due: many retunes
        # in flight cost nothing between their impulses.
        active = self._gens[-1]
        old = active.cache
        if active.advance(t):
            self._total += active.cache - old
        if t >= self._frozen_due:
            nxt = math.inf
            for g in self._gens[:-1]:
                old = g.cache
                if g.advance(t):
                    self._total += g.cache - old
                nxt = min(nxt, g.next_due)
            self._frozen_due = nxt
        self._evals += 1
        if not self._retire() and self._evals % 1024 == 0:
            self._resum()               # bound the rounding of the running sum
        return self._total.copy()

    # --------------------------------------------------------------- helpers
    def _retire(self):
        # A superseded generation whose every impulse has passed its last
        # sample now contributes a constant: the next generation's reference.
        retired = False
        while len(self._gens) > 1 and self._gens[0].frozen and self._gens[0].done():
            self._gens.pop(0)
            retired = True
        if retired:
            self._resum()
        return retired

    def _resum(self):
        # The output afresh from the generations, so no rounding accumulates.
        self._total = self._gens[0].ref + sum(g.cache for g in self._gens)

    def _vector(self, values, what):
        u = np.asarray(values, dtype=float)
        if u.shape == ():
            u = u.reshape(1)
        if u.shape != (self.channels,):
            raise ValueError(f'{what} has shape {u.shape}, expected ({self.channels},)')
        if not np.isfinite(u).all():
            raise ValueError(f'{what} is not finite: {u.tolist()}')
        return u.copy()

    @staticmethod
    def _time(t):
        try:
            t = float(t)
        except (TypeError, ValueError):
            raise ValueError(f'time must be a number, got {t!r}') from None
        if not math.isfinite(t):
            raise ValueError(f'time must be finite, got {t}')
        return t
