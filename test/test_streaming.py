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

"""Streaming shaper against a brute-force convolution (no ROS)."""
import math

from hypothesis import given, HealthCheck, settings, strategies as st
from input_shaper_ros.shapers import design_shaper
from input_shaper_ros.streaming import StreamingShaper
import numpy as np
import pytest
from suite_size import size


# ---------------------------------------------------------------------------
# Reference: every input change, shaped by the shaper active when it arrived,
# summed over all impulses. O(changes x impulses) per sample, no state.
# ---------------------------------------------------------------------------
class Reference:
    def __init__(self, amplitudes, times, channels, initial=None):
        self.shaper = (np.asarray(amplitudes, float), np.asarray(times, float))
        self.initial = np.zeros(channels) if initial is None else np.asarray(initial, float)
        self.held = self.initial.copy()
        self.changes = []                       # (tau, dU, amplitudes, times)

    def set_shaper(self, amplitudes, times):
        self.shaper = (np.asarray(amplitudes, float), np.asarray(times, float))

    def push(self, t, u):
        u = np.asarray(u, float)
        self.changes.append((t, u - self.held) + self.shaper)
        self.held = u

    def evaluate(self, t):
        y = self.initial.copy()
        for tau, du, a, ti in self.changes:
            for ai, off in zip(a, ti):
                if tau + off <= t:
                    y = y + ai * du
        return y

    def breakpoints(self):
        return sorted({tau + off for tau, _, _, ti in self.changes for off in ti})


def integral(f, breakpoints, t_end):
    """Exact integral over [0, t_end] of a right-continuous step function."""
    pts = [0.0] + [b for b in breakpoints if 0.0 < b < t_end] + [t_end]
    return sum(f(a) * (b - a) for a, b in zip(pts[:-1], pts[1:]))


ZV = design_shaper('zv', 0.74)
ZVD = design_shaper('zvd', 0.74)
EI = design_shaper('ei', 0.74)


def centroid(shaper):
    return float(np.dot(shaper.amplitudes, shaper.times))


# ------------------------------------------------------------------ units
def test_step_is_the_shaper_staircase_and_first_impulse_is_immediate():
    s = StreamingShaper(ZVD, channels=1)
    s.push(1.0, [2.0])
    assert s.evaluate(1.0) == pytest.approx([2.0 * ZVD.amplitudes[0]], abs=1e-15)
    t1 = 1.0 + ZVD.times[1]
    assert s.evaluate(math.nextafter(t1, 0.0))[0] == pytest.approx(2.0 * ZVD.amplitudes[0])
    assert s.evaluate(t1)[0] == pytest.approx(2.0 * ZVD.amplitudes[:2].sum(), abs=1e-15)
    assert s.evaluate(1.0 + ZVD.duration)[0] == pytest.approx(2.0, abs=1e-15)
    assert s.settled()


def test_output_before_any_input_is_the_initial_level():
    s = StreamingShaper(ZV, channels=3, initial=[1.0, -2.0, 0.5])
    np.testing.assert_array_equal(s.evaluate(5.0), [1.0, -2.0, 0.5])
    assert s.settled() and s.history_len == 1


@pytest.mark.parametrize('bad, reason', [
    ([float('nan'), 0.0], 'not finite'),
    ([float('inf'), 0.0], 'not finite'),
    ([1.0], 'shape'),
    ([1.0, 2.0, 3.0], 'shape'),
])
def test_bad_input_is_refused_and_changes_nothing(bad, reason):
    s = StreamingShaper(ZV, channels=2)
    s.push(0.0, [1.0, 1.0])
    before = s.evaluate(0.1)
    with pytest.raises(ValueError, match=reason):
        s.push(0.2, bad)
    np.testing.assert_array_equal(s.held, [1.0, 1.0])
    assert s.history_len == 2
    np.testing.assert_array_equal(s.evaluate(0.2), before)


def test_time_going_backwards_is_refused_and_changes_nothing():
    s = StreamingShaper(ZV, channels=1)
    s.push(1.0, [1.0])
    s.evaluate(1.5)
    for bad in (1.2, float('nan'), float('inf'), 'soon'):
        with pytest.raises(ValueError):
            s.push(bad, [3.0])
    with pytest.raises(ValueError, match='earlier'):
        s.evaluate(1.4)
    np.testing.assert_array_equal(s.held, [1.0])
    assert s.evaluate(1.5) == pytest.approx([ZV.amplitudes[0]])
    s.push(1.5, [3.0])                    # equal time is fine
    assert s.evaluate(1.5)[0] == pytest.approx(ZV.amplitudes[0] + 2.0 * ZV.amplitudes[0])


def test_bad_shapers_are_refused():
    s = StreamingShaper(ZV, channels=1)
    for a, t in [([0.5, 0.4], [0.0, 1.0]), ([1.0], [0.1]), ([0.5, 0.5], [0.0, -1.0]),
                 ([], []), ([0.5, float('nan')], [0.0, 1.0]), ([1.0], [0.0, 1.0])]:
        with pytest.raises(ValueError):
            s.set_shaper(a, t)
    np.testing.assert_array_equal(s.times, ZV.times)


def test_reset_forgets_history_and_allows_time_to_restart():
    s = StreamingShaper(ZV, channels=2)
    s.push(10.0, [1.0, 2.0])
    s.evaluate(10.1)
    s.reset([0.5, 0.5])
    np.testing.assert_array_equal(s.evaluate(0.0), [0.5, 0.5])
    s.push(0.0, [1.5, 0.5])
    np.testing.assert_allclose(s.evaluate(0.0), [0.5 + ZV.amplitudes[0], 0.5])


def test_repeated_values_store_nothing():
    s = StreamingShaper(EI, channels=6)
    u = np.arange(6.0)
    for k in range(10000):                # a steady 1 kHz stream for 10 s
        s.push(k * 1e-3, u)
        s.evaluate(k * 1e-3)
    assert s.history_len <= 2
    np.testing.assert_allclose(s.evaluate(10.0), u, atol=1e-12)


def test_memory_is_bounded_by_the_longest_shaper_in_use():
    rng = np.random.default_rng(1)
    s = StreamingShaper(ZVD, channels=2)
    dt = 1e-3
    for k in range(20000):                # a changing 1 kHz input for 20 s
        t = k * dt
        s.push(t, rng.normal(size=2))
        s.evaluate(t)
        if k == 5000:
            s.set_shaper(EI)
        if k == 15000:
            s.set_shaper(ZV)
        # Only samples younger than the longest shaper in use (plus one held
        # row per generation) may be kept.
        longest = ZVD.duration if k < 5000 + ZVD.duration / dt + 2 else EI.duration
        assert s.history_len <= longest / dt + 2 * s.generations + 1
    assert s.generations == 1
    assert s.history_len <= ZV.duration / dt + 3


def test_running_sum_does_not_drift_and_idle_generations_cost_nothing():
    rng = np.random.default_rng(7)
    slow = design_shaper('zvd', 0.001)             # impulses 500 s apart
    s = StreamingShaper(slow, channels=3)
    ref = Reference(slow.amplitudes, slow.times, 3)
    for k in range(3000):
        t = k * 1e-3
        u = rng.normal(size=3) * 1e3
        s.push(t, u)
        ref.push(t, u)
        s.evaluate(t)
        if k % 100 == 0:
            s.set_shaper(slow if k % 200 else ZVD)
            ref.set_shaper(*((slow.amplitudes, slow.times) if k % 200 else
                             (ZVD.amplitudes, ZVD.times)))
    assert s.generations > 20                      # many shapers still finishing
    g = s._gens[0]
    assert not g.advance(g.next_due - 1e-6)        # nothing due: no work
    for t in (3.0, 250.0, 1000.0, 2000.0):
        np.testing.assert_allclose(s.evaluate(t), ref.evaluate(t), rtol=0, atol=1e-9)
    assert s.generations == 1


def test_switch_without_changes_does_not_pile_up_generations():
    s = StreamingShaper(ZV, channels=1)
    s.push(0.0, [1.0])
    s.evaluate(0.0)
    for k in range(100):
        s.set_shaper(ZVD if k % 2 else EI)
    assert s.generations == 2


def test_retune_travel_follows_the_centroid_law():
    """
    Travel changes by H (c_new - c_old) for a level H held at the switch.

    Each change keeps its own shaper's delay (its centroid sum A_i t_i), so
    the travel is kept exactly when the centroids agree (ZVD and EI at one
    frequency are both symmetric: centroid = duration / 2) and otherwise
    moves by this amount; the final value is always kept.
    """
    for new, expect_same in ((EI, True), (ZV, False)):
        s, ref = StreamingShaper(ZVD, channels=1), Reference(ZVD.amplitudes, ZVD.times, 1)
        for obj in (s, ref):
            obj.push(0.0, [1.0])
        s.evaluate(0.5)
        s.set_shaper(new)
        ref.set_shaper(new.amplitudes, new.times)
        for obj in (s, ref):
            obj.push(3.0, [0.0])
        t_end = 6.0
        vals = {}

        def f(t):
            return vals.setdefault(t, ref.evaluate(t)[0])
        travel = integral(f, ref.breakpoints(), t_end)
        assert s.evaluate(t_end)[0] == 0.0
        if expect_same:
            assert centroid(new) == pytest.approx(centroid(ZVD), abs=1e-12)
            assert travel == pytest.approx(3.0, abs=1e-9)
        else:
            assert travel == pytest.approx(3.0 + 1.0 * (centroid(new) - centroid(ZVD)), abs=1e-9)
            assert abs(travel - 3.0) > 0.1


# ------------------------------------------------------------- properties
@st.composite
def shapers(draw):
    n = draw(st.integers(1, 5))
    gaps = draw(st.lists(st.floats(0.0, 0.7), min_size=n - 1, max_size=n - 1))
    times = np.concatenate([[0.0], np.cumsum(gaps)]) if n > 1 else np.array([0.0])
    raw = draw(st.lists(st.floats(-1.0, 1.5), min_size=n - 1, max_size=n - 1))
    amps = np.array(raw + [1.0 - sum(raw)])
    return amps, times


@st.composite
def scenarios(draw):
    channels = draw(st.integers(1, 3))
    levels = st.lists(st.sampled_from([-1.0, 0.0, 0.25, 1.0, 2.5]),
                      min_size=channels, max_size=channels)
    ops = draw(st.lists(st.one_of(
        st.tuples(st.just('push'), st.floats(0.0, 0.4), levels),
        st.tuples(st.just('eval'), st.floats(0.0, 0.4), st.none()),
        st.tuples(st.just('shaper'), st.floats(0.0, 0.4), shapers()),
    ), min_size=1, max_size=60))
    return channels, draw(shapers()), ops


@settings(max_examples=size(300, 50), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_matches_brute_force_convolution_with_bumpless_retunes(scenario):
    channels, (a0, t0), ops = scenario
    s = StreamingShaper(a0, t0, channels=channels)
    ref = Reference(a0, t0, channels)
    t = 0.0
    longest = t0[-1]
    evaluated, t_eval = 0, -math.inf
    for kind, dt, arg in ops:
        t += dt
        if kind == 'push':
            s.push(t, arg)
            ref.push(t, arg)
        elif kind == 'eval':
            np.testing.assert_allclose(s.evaluate(t), ref.evaluate(t), rtol=0, atol=1e-9)
        else:
            before = s.evaluate(t)
            s.set_shaper(*arg)
            ref.set_shaper(*arg)
            longest = max(longest, arg[1][-1])
            # Bumpless: a retune alone never moves the output.
            np.testing.assert_allclose(s.evaluate(t), before, rtol=0, atol=1e-12)
        # Memory: only changes that some impulse has not yet passed, plus one
        # held row per generation.
        # (Samples pushed since the last evaluation count as pending.)
        if kind != 'push':
            evaluated, t_eval = len(ref.changes), t
        pending = sum(1 for k, (tau, du, _, ti) in enumerate(ref.changes)
                      if (tau + ti[-1] > t_eval or k >= evaluated) and np.any(du != 0))
        assert s.history_len <= pending + 2 * s.generations
    # After the longest shaper has run out: final value is the input's.
    t_end = t + longest + 1.0
    np.testing.assert_allclose(s.evaluate(t_end), ref.held, rtol=0, atol=1e-9)
    assert s.settled() and s.generations == 1 and s.history_len == 1


@settings(max_examples=size(100, 25), deadline=None)
@given(st.lists(st.tuples(st.floats(0.01, 0.5), st.sampled_from([-1.0, 0.0, 0.5, 1.0])),
                min_size=1, max_size=12),
       st.lists(st.floats(0.0, 4.0), max_size=3),
       st.lists(st.sampled_from(['zvd', 'ei']), min_size=3, max_size=3))
def test_velocity_moves_keep_final_value_and_travel_across_retunes(steps, switch_at, methods):
    """A move ending at rest, retuned at random times among equal-centroid shapers."""
    shapers_ = {'zvd': ZVD, 'ei': EI}
    s, ref = StreamingShaper(ZVD, channels=1), Reference(ZVD.amplitudes, ZVD.times, 1)
    events = [(sum(d for d, _ in steps[:k + 1]), 'push', v) for k, (_, v) in enumerate(steps)]
    events.append((events[-1][0] + 0.3, 'push', 0.0))
    events += [(w, 'shaper', m) for w, m in zip(switch_at, methods)]
    events.sort(key=lambda e: (e[0], e[1] == 'push'))
    for t, kind, arg in events:             # the reference needs no time order
        if kind == 'push':
            ref.push(t, [arg])
        else:
            ref.set_shaper(shapers_[arg].amplitudes, shapers_[arg].times)
    t_end = events[-1][0] + 2.0 * EI.duration + 1.0
    bps = ref.breakpoints()
    # Replay into the streamer in time order, evaluating at every breakpoint.
    timeline = sorted([(t, 0, kind, arg) for t, kind, arg in events]
                      + [(b, 1, 'eval', None) for b in bps], key=lambda e: e[:2])
    for t, _, kind, arg in timeline:
        if kind == 'push':
            s.push(t, [arg])
        elif kind == 'shaper':
            y = s.evaluate(t)
            s.set_shaper(shapers_[arg])
            assert s.evaluate(t) == pytest.approx(y, abs=1e-12)     # bumpless
        else:
            assert s.evaluate(t)[0] == pytest.approx(ref.evaluate(t)[0], abs=1e-9)
    pushes = [(e[0], e[2]) for e in events if e[1] == 'push']

    def unshaped(tt):
        return next((v for tau, v in reversed(pushes) if tau <= tt), 0.0)
    shaped = integral(lambda tt: ref.evaluate(tt)[0], bps, t_end)
    assert shaped == pytest.approx(integral(unshaped, bps, t_end), abs=1e-9)
    assert abs(s.evaluate(t_end)[0]) < 1e-12 and s.settled()


def test_lag_change_is_the_held_level_times_the_change_of_mean_delay():
    """Repeated retunes each cost their own change of delay, none counts an earlier one."""
    zv, um, zvd = (design_shaper(m, 0.74) for m in ('zv', 'um_zv', 'zvd'))
    c_zv, c_um, c_zvd = (float(s.amplitudes @ s.times) for s in (zv, um, zvd))
    s = StreamingShaper(zv, channels=2)
    s.push(0.0, [0.0, 0.0])
    s.push(0.1, [0.4, -0.2])
    s.evaluate(0.2)                      # ZV's second impulse still to come
    np.testing.assert_allclose(s.lag_change(um), np.array([0.4, -0.2]) * (c_zv - c_um))
    s.set_shaper(um)
    s.push(0.3, [0.5, -0.2])
    # Only UM -> ZVD: what ZV -> UM cost was that retune's.
    np.testing.assert_allclose(s.lag_change(zvd), np.array([0.5, -0.2]) * (c_um - c_zvd))
    s.set_shaper(zvd)
    np.testing.assert_allclose(s.lag_change(zv), np.array([0.5, -0.2]) * (c_zvd - c_zv))
