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
Retuning mid-move keeps the travel and the envelope: CommandStream's TravelKeeper.

The output is integrated exactly (``exact_travel``): between the times where
it may jump or kink, which the recording keeper collects as they are made,
it is smooth, so Gauss-Legendre nodes integrate it to rounding.
"""
import math

from exact_travel import gauss, node_events, Pieces, recording_stream, replay
from hypothesis import given, settings, strategies as st
from input_shaper_ros.command_stream import CommandStream, JointCommandStream
from input_shaper_ros.shapers import design_shaper
import numpy as np
import pytest
from suite_size import size

F = 0.74
ZERO_VIBRATION = ['zv', 'zvd', 'um_zv', 'um_zvd', 'sna_zv']
SHAPERS = ZERO_VIBRATION + ['ei', 'um_ei', 'um_2hump_ei', 'sna_si', 'um_si']
LONGEST = max(design_shaper(m, F).times[-1] for m in SHAPERS)
STEP = 0.05              # the piece length a settling stream is followed by
MOVE_S = 10.5            # the soak's moves (test/benchmarks/bench_soak.py)


def mean_delay(shaper):
    return float(shaper.amplitudes @ shaper.times)


def ramp(start, v_from, v_to, steps=10, length=0.5):
    """Return a ramp as `steps` input steps over `length` seconds."""
    return [(start + length * k / steps, v_from + (v_to - v_from) * (k + 1) / steps)
            for k in range(steps)]


def two_moves(v, stop_at, second_at, first_at=0.1, second_hold=2.0 * LONGEST + 1.0):
    """Ramp up to v, hold, ramp down at stop_at; the same again from second_at."""
    return (ramp(first_at, 0.0, v) + ramp(stop_at, v, 0.0)
            + ramp(second_at, 0.0, v) + ramp(second_at + second_hold, v, 0.0))


class Run:
    """Drive a one-channel CommandStream through inputs and retunes, integrating exactly."""

    def __init__(self, first, inputs, retunes, keep_travel=True):
        self.stream, self.marks = recording_stream(design_shaper(first, F), 1)
        self.pieces = Pieces(self.marks)
        self.samples, self.at, self.jumps = [], [], []
        self.travel = 0.0
        self.phasor = 0.0j          # integral of y(t) exp(i w t): the residual vibration
        self.travel_at = {}
        # Inputs before retunes at the same time, retunes in the order given.
        events = sorted([(t, 0, k, ('in', v)) for k, (t, v) in enumerate(inputs)]
                        + [(t, 1, k, ('retune', m)) for k, (t, m) in enumerate(retunes)])
        self.out(0.0)
        for t, _, _, (kind, arg) in events:
            self.integrate_to(t)
            if kind == 'in':
                self.samples.append(self.stream.input(t, [arg])[0])
                self.at.append(t)
            else:
                before = self.out(t)
                self.stream.set_shaper(design_shaper(arg, F), keep_travel)
                self.jumps.append(abs(self.out(t) - before))
        while self.marks or not (self.stream.shaper.settled() and self.stream.travel.settled()):
            now = self.pieces.now
            self.integrate_to(max(self.marks[0] if self.marks else now, now) + STEP)
        self.integrate_to(self.pieces.now + STEP)

    def out(self, t):
        y = float(self.stream._out(t)[0])
        self.samples.append(y)
        self.at.append(t)
        return y

    def integrate_to(self, end):
        for a, b in self.pieces.to(end):
            for x, wgt in zip(*gauss(a, b)):
                y = self.out(x)
                self.travel += wgt * y
                self.phasor += wgt * y * np.exp(2j * np.pi * F * x)
            self.out(b)         # at each mark itself: the keeper plans there
            self.travel_at[b] = self.travel

    @property
    def debt(self):
        return float(self.stream.travel.debt[0])


def soak_level(t):
    """Return the soak's input at `t`: 1 s up to 0.4 m/s, 2.5 s there, 1 s down, 6 s at rest."""
    move, s = divmod(t, MOVE_S)
    return (-1.0) ** move * 0.4 * float(np.clip(min(s, 4.5 - s), 0.0, 1.0))


def unshaped(inputs, until=math.inf):
    ts = [t for t, _ in inputs] + [until]
    return sum(v * (min(b, until) - a) for (a, v), b in zip(inputs, ts[1:]) if a < until and v)


def check_envelope(run, inputs):
    values = [0.0] + [v for _, v in inputs]
    lo, hi = min(values), max(values)
    ys = np.array(run.samples)
    assert ys.min() >= lo - 1e-12 and ys.max() <= hi + 1e-12, (ys.min(), ys.max(), lo, hi)


CASES = [('zv', 'um_zv'),        # positive -> UM, shorter mean delay
         ('um_zv', 'um_zvd'),    # UM -> UM, longer (the reported reversal)
         ('um_zvd', 'um_zv'),    # UM -> UM, shorter
         ('um_zv', 'zvd'),       # UM -> positive, longer
         ('um_ei', 'zv'),        # UM -> positive, shorter
         ('zv', 'zvd')]          # positive -> positive, longer


@pytest.mark.parametrize('first, second', CASES)
@pytest.mark.parametrize('phase', ['accelerating', 'plateau', 'stopping'])
def test_a_retune_keeps_the_travel_inside_the_envelope(first, second, phase):
    v, stop, second_move = 0.4, 7.0, 14.0
    at = {'accelerating': 0.33, 'plateau': 3.0, 'stopping': stop + 0.27}[phase]
    inputs = two_moves(v, stop, second_move)
    run = Run(first, inputs, [(at, second)])
    lag = v * abs(mean_delay(design_shaper(first, F)) - mean_delay(design_shaper(second, F)))
    assert lag > 0.01                                   # a real correction to make
    check_envelope(run, inputs)
    assert max(run.jumps) < 1e-12                       # bumpless
    assert abs(run.samples[-1]) < 1e-12                 # the final setpoint
    assert abs(run.debt) < 1e-12 and run.stream.travel.settled()
    total = unshaped(inputs)
    assert abs(run.travel - total) < 1e-9 * total
    move = max(t for t in run.travel_at if t < second_move)
    first_travel = run.travel_at[move]
    if phase != 'stopping':
        # The plateau is long enough: the first move keeps its own travel.
        assert abs(first_travel - unshaped(inputs, second_move)) < 1e-9
    if second in ZERO_VIBRATION and first in ZERO_VIBRATION:
        # Delays and dips are shaped by the new shaper: no residual vibration.
        assert abs(run.phasor) * 2 * np.pi * F < 1e-7 * v


PAIRS = [('zv', 'zvd'), ('um_zv', 'um_zvd'), ('um_si', 'zv'), ('zv', 'um_si')]


@pytest.mark.parametrize('first, second', PAIRS)
@pytest.mark.parametrize('retune_after', [0.3, 1.5])
@pytest.mark.parametrize('stop_after', [0.2, 1.0, 2.0, 5.0])
def test_a_stop_after_a_retune_is_never_late_nor_worse_than_no_correction(
        first, second, retune_after, stop_after):
    """
    Start at 0.4 m/s, retune, stop: the move's travel, its stop and its envelope.

    The move's travel error is at most the uncorrected one (or 1e-3 of the
    move); the output is zero from the time the later of the two shapers
    would have stopped it on; it leaves [0, v] no further than the
    uncorrected output does; what the move did not pay is owed.
    """
    v, start = 0.4, 0.1
    at = start + retune_after
    stop = at + stop_after
    inputs = [(start, v), (stop, 0.0)]
    run = Run(first, inputs, [(at, second)])
    plain = Run(first, inputs, [(at, second)], keep_travel=False)
    commanded = unshaped(inputs)
    error, uncorrected = abs(run.travel - commanded), abs(plain.travel - commanded)
    assert uncorrected > 0.01                           # a real correction to make
    assert error <= max(1e-3 * commanded, uncorrected), (error, uncorrected)
    latest = stop + max(design_shaper(m, F).times[-1] for m in (first, second))
    moving_until = max(x for x, y in zip(run.at, run.samples) if abs(y) > 1e-12)
    assert moving_until < latest, (moving_until, latest)
    # The envelope: the uncorrected output's (a negative shaper may leave
    # [0, v] on its own when the stop comes within its duration of the start).
    ys, plain_ys = np.array(run.samples), np.array(plain.samples)
    assert ys.min() >= min(0.0, plain_ys.min()) - 1e-12
    assert ys.max() <= max(v, plain_ys.max()) + 1e-12
    assert max(run.jumps) < 1e-12
    assert abs(run.travel + run.debt - commanded) < 1e-9


def test_what_a_move_could_not_pay_the_next_moves_pay_exactly():
    """
    A retune to a longer shaper and a quick stop leave a debt; later moves pay it.

    ZV -> ZVD 0.3 s into a 0.4 m/s move, stop 0.2 s later: the stop may not
    wait, so the move travels more than commanded (less than without the
    correction). A move back and a long move forward pay the rest; the
    total travel is the commanded total.
    """
    inputs = [(0.1, 0.4), (0.6, 0.0), (4.0, -0.4), (6.0, 0.0), (9.0, 0.4), (16.0, 0.0)]
    run = Run('zv', inputs, [(0.4, 'zvd')])
    first_move = run.travel_at[max(x for x in run.travel_at if x <= 4.0)]
    assert first_move > unshaped(inputs, 4.0) + 0.01      # the stop was not held back
    check_envelope(run, inputs)
    assert abs(run.debt) < 1e-12 and run.stream.travel.settled()
    assert abs(run.travel - unshaped(inputs)) < 1e-9


def test_without_keep_travel_the_retune_costs_the_lag():
    v, inputs = 0.4, two_moves(0.4, 7.0, 14.0)
    zv, um = design_shaper('zv', F), design_shaper('um_zv', F)
    run = Run('zv', inputs, [(3.0, 'um_zv')], keep_travel=False)
    lost = v * (mean_delay(zv) - mean_delay(um))
    assert abs(run.travel - (unshaped(inputs) - lost)) < 1e-9
    check_envelope(run, inputs)


@pytest.mark.parametrize('stop', [2.5, 3.3, 6.0])
def test_the_reported_case_no_longer_reverses(stop):
    """
    Retune UM-ZV -> UM-ZVD on a plateau, then stop: the envelope and travel hold.

    UM-ZV -> UM-ZVD at 0.4 m/s on a plateau, then a stop: the raised-cosine
    pulse this replaced drove the output to -0.068 m/s for a stop during it.
    A stop during the dip (2.5 s: flat, 3.3 s: rising) keeps the envelope; what
    it leaves unpaid is owed; a late stop keeps the travel in the move.
    """
    inputs = [(0.1, 0.4), (stop, 0.0)]
    run = Run('um_zv', inputs, [(2.0, 'um_zvd')])
    check_envelope(run, inputs)
    assert abs(run.travel + run.debt - unshaped(inputs)) < 1e-9
    if stop == 6.0:
        assert abs(run.debt) < 1e-12


def test_a_slow_down_during_a_dip_holds_the_new_speed_and_keeps_the_travel():
    """
    Follow the input down with the dip, which ends once what is owed is paid.

    The dip follows the input down to 0.2 m/s, ends once it has taken off
    what is owed, and the output holds 0.2 m/s exactly again.
    """
    inputs = [(0.1, 0.4), (2.5, 0.2), (9.0, 0.0)]
    run = Run('um_zv', inputs, [(2.0, 'um_zvd')])
    check_envelope(run, inputs)
    assert abs(run.travel - unshaped(inputs)) < 1e-9 and abs(run.debt) < 1e-12
    probe = CommandStream(design_shaper('um_zv', F), 1)
    probe.input(0.1, [0.4])
    probe.set_shaper(design_shaper('um_zvd', F))
    probe._out(2.0)                            # settled: the dip starts here
    assert probe.travel.dips
    probe.input(2.5, [0.2])
    assert [probe._out(t)[0] for t in (7.0, 8.9)] == [0.2, 0.2]


def test_position_channels_are_never_corrected():
    """Shape JointState positions alike with and without keep_travel."""
    outputs = {}
    for keep in (True, False):
        joints = JointCommandStream(design_shaper('zv', F))
        ys = [joints.input(0.0, ['a'], [0.0], [0.0])]
        ys.append(joints.input(0.1, ['a'], [1.0], [0.5]))
        joints.set_shaper(design_shaper('um_zv', F), keep_travel=keep)
        ys.append(joints.input(2.0, ['a'], [2.0], [0.0]))
        ys += [joints.tick(t, 0.0)[0] for t in np.arange(2.0, 5.0, 0.01)]
        outputs[keep] = ys
    pos = {keep: [y[1][0] for y in ys] for keep, ys in outputs.items()}
    vel = {keep: [y[2][0] for y in ys] for keep, ys in outputs.items()}
    assert pos[True] == pos[False]
    assert vel[True] != vel[False]          # the velocity's stop was delayed


@settings(max_examples=size(30, 10), deadline=None, derandomize=True)
@given(shapers=st.lists(st.sampled_from(SHAPERS), min_size=2, max_size=4),
       times=st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3),
       plateau=st.floats(LONGEST, 4.0), v=st.sampled_from([0.4, -0.25, 1.0]),
       slow=st.one_of(st.none(), st.floats(0.05, 3.0)))
def test_repeated_retunes_at_random_times_keep_envelope_and_travel(
        shapers, times, plateau, v, slow):
    stop = 0.6 + plateau
    second_move = stop + 0.5 + 2.0 * LONGEST + 2.5   # the stop's delay and dip have passed
    if slow is not None:
        # The first move slows to half speed, holds `slow` seconds, then stops.
        second_move += slow + 0.5
    # The second move holds long enough for what the first can leave (at
    # most |v| x (three changes of mean delay + a delayed stop + a dip's
    # edge and shaper), under 6 |v| s): a delayed start of at most
    # max_delay_s, then a dip at |v|/2: 2 edges + P (< 12 s) + 2 D.
    inputs = two_moves(v, stop, second_move, second_hold=30.0)
    if slow is not None:
        inputs = (ramp(0.1, 0.0, v) + ramp(stop, v, v / 2) + ramp(stop + 0.5 + slow, v / 2, 0.0)
                  + inputs[20:])
    # Retunes anywhere in the first move: accelerating, holding or stopping.
    at = sorted(0.1 + x * (stop + 0.5) for x in times)[:len(shapers) - 1]
    run = Run(shapers[0], inputs, list(zip(at, shapers[1:])))
    check_envelope(run, inputs)
    assert max(run.jumps) < 1e-12
    assert abs(run.samples[-1]) < 1e-12
    # What is not paid yet is owed, exactly; the first move's debt is paid
    # by the end of the second.
    assert abs(run.travel + run.debt - unshaped(inputs)) < 1e-9 * abs(unshaped(inputs))
    assert abs(run.debt) < 1e-12
    assert abs(run.travel - unshaped(inputs)) < 1e-9 * abs(unshaped(inputs))


def test_a_replayed_node_stream_is_found_exact_and_a_misplaced_retune_is_not():
    """
    exact_travel's replay, as the soak runs it, on a stream made by the library.

    A six-channel CommandStream (the node's) takes 250 Hz inputs with jitter,
    1 Hz timer outputs and a retune every 0.5 s (stamps in ns, frames
    numbering the inputs); replayed on one channel from its outputs'
    stamps and frames, every output comes back to rounding and the travel
    plus the debt is the input's at both move ends. A retune placed one
    output late is found.
    """
    rng = np.random.default_rng(7)
    node = CommandStream(design_shaper('um_zv', F), 6)
    shapers = [design_shaper(m, F) for m in SHAPERS]
    stamps, frames, published, retunes, inputs = [], [], [], [], []
    epoch, tick, retune = 10**18, 1.0, 0.3

    t, k = 0.0, 0
    while t < 21.0:
        t += 0.004 * (1.0 + 0.5 * rng.random())
        while retune < t:
            node.set_shaper(shapers[len(retunes) % len(shapers)])
            retunes.append((epoch + int(retune * 1e9), shapers[len(retunes) % len(shapers)]))
            retune += 0.5
        due = [(tick, k - 1, None)] if tick < t else []
        for when, frame, value in due + [(t, k, soak_level(t))]:
            ns = epoch + int(round(when * 1e9))
            x = (ns - epoch) * 1e-9
            y = node.tick(x, 0.0)[0] if value is None else node.input(x, [value] + [0.0] * 5)
            if value is None:
                tick += 1.0
            else:
                inputs.append((x, value))
                k += 1
            stamps.append(ns)
            frames.append(frame)
            published.append(float(y[0]))
    second = next(i for i, (x, _) in enumerate(inputs) if x >= 10.5)
    bounds = [inputs[second][0], inputs[-1][0]]
    events, kinds, ties = node_events(stamps, frames, lambda f: inputs[f][1], retunes)
    assert ties == 0 and kinds.count('tick') == tick - 1 and kinds.count('input') == len(inputs)
    # The replay's clock starts at the first output: times differ from the node's by rounding.
    ys, at = replay(design_shaper('um_zv', F), events,
                    boundaries=[b - inputs[0][0] for b in bounds])
    assert np.max(np.abs(ys - published)) < 1e-12 * 0.4
    for b, (travel, debt) in zip(bounds, at):
        travel_in = unshaped(inputs, b)
        assert abs(travel + debt - travel_in) < 1e-9 * abs(travel_in), (b, travel, debt)
    # The retune during the first ramp (at 0.3 s), taken one output late: found.
    late = list(retunes)
    late[0] = (stamps[int(np.searchsorted(stamps, late[0][0]))] + 1, late[0][1])
    events, _, _ = node_events(stamps, frames, lambda f: inputs[f][1], late)
    ys, _ = replay(design_shaper('um_zv', F), events)
    assert np.max(np.abs(ys - published)) > 1e-6


@pytest.mark.slow          # the soak's timeline, replayed
@pytest.mark.parametrize('seed', [0, 3])
def test_the_soaks_debt_is_paid_within_its_settle_tail(seed):
    """
    The soak's moves at 250 Hz, six with a retune every ~0.5 s, then four without.

    As bench_soak.py runs them (the families in turn, the retunes stopped
    2 s before the tail, which starts owing what the retuned moves could
    not pay): by the tail's end the debt is zero and the travel out is the
    travel in.
    """
    rng = np.random.default_rng(seed)
    shapers = [design_shaper(m, F) for m in SHAPERS]
    retuned, tail = 6, 4
    end = (retuned + tail) * MOVE_S
    events, inputs, retune, t, n = [], [], 0.5 * rng.random(), 0.0, 0
    while True:
        t += 0.004 * (1.0 + 0.5 * rng.random())
        if t >= end:
            break
        while retune < min(t, retuned * MOVE_S - 2.0):
            events.append(('retune', None, shapers[n % len(shapers)]))
            retune += 0.5 + 0.05 * rng.random()
            n += 1
        inputs.append((t, soak_level(t)))
        events.append(('input', t, inputs[-1][1]))
    events.append(('tick', end + 1.0, None))
    _, at = replay(design_shaper('um_zv', F), events,
                   boundaries=[retuned * MOVE_S, end + 1.0])
    (_, owed), (travel, debt) = at
    assert abs(owed) > 1e-3, owed          # the tail has a debt to pay
    assert abs(debt) < 1e-12, debt
    travel_in = unshaped(inputs, end + 1.0)
    assert abs(travel - travel_in) < 1e-9 * 1.4, (travel, travel_in)
