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
The exact integral of a CommandStream's output, and a replay of a node's stream.

Between the times where the output may jump or kink (every impulse of every
input change, of every delayed change, of every dip edge, held level and
end, which :class:`RecordingKeeper` collects as they are made) it is
smooth, so Gauss-Legendre nodes integrate it to rounding; where no dip is
in play it is constant there, and one value per piece does.

:func:`replay` runs a shaper node's recorded event sequence (inputs, timer
outputs, retunes) through the library's :class:`CommandStream` and gives
its output at every event and its exact travel, for ``test/test_travel.py``
and the soak (``test/benchmarks/bench_soak.py``).
"""
import heapq
import math
from types import SimpleNamespace

from input_shaper_ros.command_stream import CommandStream
from input_shaper_ros.travel import TravelKeeper
import numpy as np

NODES, WEIGHTS = np.polynomial.legendre.leggauss(6)
STEP = 0.05              # no integration piece longer than this


class RecordingKeeper(TravelKeeper):
    """The real TravelKeeper; it also notes where its output may jump or kink."""

    def __init__(self, channels, marks):
        super().__init__(channels)
        self.marks = marks

    def _mark(self, times):
        for x in np.ravel(times):
            heapq.heappush(self.marks, float(x))

    def change(self, t, before, after, amplitudes, times):
        n = self.delayed.made
        super().change(t, before, after, amplitudes, times)
        if np.array_equal(before, after):
            return                                         # nothing changed: no mark
        self._mark(t + np.asarray(times))                  # the change itself
        for tau, _, d, _, ts in self.delayed.since(n):
            self._mark(tau + d[:, None] + ts[None, :])
        for piece in self.dips.values():
            # A change adds at most two level changes (a held level, its planned end), last.
            for kinks in piece.recent_kinks():
                self._mark(kinks)

    def plan(self, t, held, amplitudes, times):
        known = set(self.dips)
        super().plan(t, held, amplitudes, times)
        for k in set(self.dips) - known:
            dip = self.dips[k]
            self._mark(dip.edges()[:, None] + dip.times[None, :])


class Pieces:
    """Cut time, from `start`, into pieces holding no mark inside (none longer than STEP)."""

    def __init__(self, marks, start=0.0):
        self.marks, self.now = marks, start

    def to(self, end):
        """Yield the pieces (a, b) from the last end to `end`."""
        marks = self.marks
        while self.now < end:
            while marks and marks[0] <= self.now:
                heapq.heappop(marks)
            b = min(end, self.now + STEP, marks[0] if marks else math.inf)
            a, self.now = self.now, b
            yield a, b


def gauss(a, b):
    """Gauss-Legendre nodes and weights on [a, b]."""
    half = 0.5 * (b - a)
    return a + half * (NODES + 1.0), half * WEIGHTS


def recording_stream(shaper, channels):
    """Return a CommandStream whose keeper records its marks, and the marks."""
    marks = []
    stream = CommandStream(shaper, channels)
    stream.travel = RecordingKeeper(channels, marks)
    return stream, marks


def impulses(amplitudes, times):
    """Return a shaper as the streams take it (``.amplitudes``, ``.times``)."""
    return SimpleNamespace(amplitudes=np.asarray(amplitudes, float),
                           times=np.asarray(times, float))


def output_kinds(frames):
    """'input' for each output whose frame differs from the one before (an answer), else 'tick'."""
    kinds, last = [], object()
    for frame in frames:
        kinds.append('tick' if frame == last else 'input')
        last = frame
    return kinds


def node_events(stamps, frames, value, retunes):
    """
    Rebuild a shaper node's event sequence from its stamped outputs and its retunes.

    Parameters
    ----------
    stamps : sequence of int
        Each output's header stamp (ns; the node time it was evaluated at),
        in publication order.
    frames : sequence
        Each output's ``frame_id``: the last input's, which numbers its
        inputs, so the first output carrying a frame is that input's answer
        and a repeat is a timer output.
    value : callable
        An input's value from its frame.
    retunes : sequence of (int, shaper-like)
        Each retune's activation time (ns, the node's clock read under its
        stream lock) and shaper, in order.

    Returns
    -------
    events : list
        For :func:`replay`, times in seconds from the first output.
    kinds : list of str
        'input' or 'tick' per output.
    ties : int
        Retunes stamped like an output (their order with it unknown).

    """
    stamps = np.asarray(stamps, dtype=np.int64)
    kinds = output_kinds(frames)
    # A retune acts after the outputs stamped before it, before those after.
    since = np.array([ns for ns, _ in retunes], dtype=np.int64)
    at = np.searchsorted(stamps, since, side='right')
    ties = int(np.isin(since, stamps).sum())
    t = (stamps - stamps[0]) * 1e-9 if stamps.size else stamps
    events, r = [], 0
    for i, kind in enumerate(kinds):
        while r < len(retunes) and at[r] <= i:
            events.append(('retune', None, retunes[r][1]))
            r += 1
        events.append((kind, float(t[i]), value(frames[i]) if kind == 'input' else None))
    events += [('retune', None, shaper) for _, shaper in retunes[r:]]
    return events, kinds, ties


def replay(shaper, events, timeout=0.0, keep_travel=True, boundaries=()):
    """
    Run a node's events through a one-channel CommandStream, integrating exactly.

    Parameters
    ----------
    shaper : shaper-like
        The shaper active before the first event.
    events : iterable of (kind, t, arg)
        In the node's order: ``('input', t, value)`` (an input taken at node
        time t), ``('tick', t, None)`` (a timer output), ``('retune', None,
        shaper)`` (a shaper latched between the events around it).
    timeout : float
        The node's input_timeout_s.
    keep_travel : bool
        The node's keep_travel.
    boundaries : sequence of float
        Increasing times at which to report the travel; each is reported
        just before the first event at or after it (at an event's own time:
        before that event is taken).

    Returns
    -------
    outputs : ndarray
        The output at each input and tick, in order (NaN for a tick the
        stream did not publish).
    at_boundaries : list of (travel out, debt)
        The output's integral from the first event, and the keeper's debt.

    """
    stream, marks = recording_stream(shaper, 1)
    pieces = Pieces(marks)
    outputs, travel, at = [], 0.0, []
    bounds = list(boundaries)[::-1]
    started = False

    def integrate_to(end):
        total = 0.0
        smooth = bool(stream.travel.dips)   # dips start only at events: fixed till the next
        for a, b in pieces.to(end):
            if smooth:
                xs, ws = gauss(a, b)
                total += sum(w * look(x) for x, w in zip(xs, ws))
            else:                            # constant between marks
                total += (b - a) * look(0.5 * (a + b))
        return total

    def look(x):
        # The output at x without the stream's bookkeeping (its evaluate
        # forgets passed corrections, which decides how later inputs go).
        y = float(stream.shaper.evaluate(x)[0])
        keeper = stream.travel
        return y + float(keeper.value(x)[0]) if keeper.delayed or keeper.dips else y

    for kind, t, arg in events:
        if kind == 'retune':
            stream.set_shaper(arg, keep_travel)
            continue
        if not started:
            pieces.now, started = t, True
        while bounds and bounds[-1] <= t:
            travel += integrate_to(bounds.pop())
            at.append((travel, float(stream.travel.debt[0])))
        travel += integrate_to(t)
        if kind == 'input':
            outputs.append(float(stream.input(t, [arg])[0]))
        else:
            y, _ = stream.tick(t, timeout)
            outputs.append(math.nan if y is None else float(y[0]))
    return np.array(outputs), at
