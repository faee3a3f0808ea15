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

"""Trajectory shaping against a brute-force evaluation (no ROS)."""
import math

from hypothesis import given, HealthCheck, settings, strategies as st
from input_shaper_ros.shapers import design_shaper
from input_shaper_ros.trajectory_shaping import (check_trajectory, JointLimits,
                                                 MAX_OUTPUT_POINTS, parse_joint_limits, sample,
                                                 TrajectoryError, TrajectoryShaper)
import numpy as np
import pytest
from suite_size import size

NS = 1_000_000_000
PROFILE = settings(max_examples=size(200, 40), deadline=None, derandomize=True,
                   suppress_health_check=[HealthCheck.too_slow])
SHAPERS = [design_shaper('zv', 0.74), design_shaper('um_zv', 0.74),
           design_shaper('zvd', 1.3, damping_ratio=0.1),
           design_shaper('um_si', 0.74, insensitivity=0.5)]


# ---------------------------------------------------------------------------
# Brute force: each segment's polynomial solved from its boundary conditions
# (positions; velocities; accelerations at both ends), one time at a time.
# ---------------------------------------------------------------------------
def _segment_poly(t0, t1, ends):
    """Coefficients (in t - t0) of the lowest-degree polynomial meeting `ends` at t0 and t1."""
    h = t1 - t0
    degree = 2 * len(ends[0]) - 1
    rows, rhs = [], []
    # Solved in s = (t - t0) / h (well conditioned), the derivatives scaled by h^order.
    for s, conds in ((0.0, ends[0]), (1.0, ends[1])):
        for order, value in enumerate(conds):
            rows.append([math.factorial(k) / math.factorial(k - order) * s ** (k - order)
                         if k >= order else 0.0 for k in range(degree + 1)])
            rhs.append(value * h ** order)
    d = np.linalg.solve(np.array(rows), np.array(rhs))
    return d / h ** np.arange(degree + 1)


def brute_reference(traj, t, joint):
    """(q, dq, ddq) of one joint of `traj` at time `t` as JTC interpolates it."""
    times = traj.times
    if t < times[0]:
        return traj.positions[0, joint], 0.0, 0.0
    if t >= times[-1]:
        return traj.positions[-1, joint], 0.0, 0.0
    k = int(np.searchsorted(times, t, side='right')) - 1
    fields = [f[:, joint] for f in (traj.positions, traj.velocities, traj.accelerations)
              if f is not None]
    c = _segment_poly(times[k], times[k + 1], ([f[k] for f in fields], [f[k + 1] for f in fields]))
    x = t - times[k]
    q = sum(ck * x ** i for i, ck in enumerate(c))
    dq = sum(i * ck * x ** (i - 1) for i, ck in enumerate(c) if i >= 1)
    ddq = sum(i * (i - 1) * ck * x ** (i - 2) for i, ck in enumerate(c) if i >= 2)
    return q, dq, ddq


def brute_shaped(reference, shaper, t):
    """sum_i A_i reference(t - t_i): `reference(t) -> (q, dq, ddq)` arrays."""
    return sum(a * np.array(reference(t - ti)) for a, ti in zip(shaper.amplitudes, shaper.times))


def ref_of(traj, start_s=0.0):
    """Return the reference of `traj` started at `start_s`, all joints: t -> (3, J) array."""
    return lambda t: np.array([brute_reference(traj, t - start_s, j)
                               for j in range(len(traj.names))]).T


# ---------------------------------------------------------------------------
# Strategies
# ---------------------------------------------------------------------------
@st.composite
def trajectories(draw, joints=None, fields=None, min_points=1):
    n_joints = joints or draw(st.integers(1, 3))
    n_points = draw(st.integers(min_points, 6))
    kind = fields or draw(st.sampled_from(['p', 'pv', 'pva']))
    gaps = draw(st.lists(st.floats(0.05, 1.5), min_size=n_points, max_size=n_points))
    first = draw(st.sampled_from([0.0, gaps[0]]))
    times = np.cumsum([first] + gaps[1:]).tolist()
    value = st.floats(-3.0, 3.0)

    def rows():
        return [draw(st.lists(value, min_size=n_joints, max_size=n_joints))
                for _ in range(n_points)]
    return check_trajectory([f'j{k}' for k in range(n_joints)], times, rows(),
                            rows() if 'v' in kind else None, rows() if 'a' in kind else None)


samples = st.sampled_from([0.01, 0.02, 0.037])


def assert_points(shaped, expected_at):
    """Every output point against `expected_at(t) -> (3, J)`, within float rounding."""
    for k, ns in enumerate(shaped.times_ns):
        want = expected_at(ns / NS)
        got = [shaped.positions[k]]
        got += [a[k] if a is not None else want[i + 1]
                for i, a in enumerate((shaped.velocities, shaped.accelerations))]
        np.testing.assert_allclose(np.array(got), want, rtol=1e-9, atol=1e-9,
                                   err_msg=f'point {k} at {ns / NS} s')


# ---------------------------------------------------------------------------
# The reference: JTC's interpolation
# ---------------------------------------------------------------------------
@PROFILE
@given(trajectories(), st.lists(st.floats(-1.0, 10.0), min_size=1, max_size=20))
def test_the_reference_is_jtc_interpolation(traj, times):
    q, dq, ddq = sample(traj, times)
    for k, t in enumerate(times):
        for j in range(len(traj.names)):
            np.testing.assert_allclose([q[k, j], dq[k, j], ddq[k, j]],
                                       brute_reference(traj, t, j), rtol=1e-9, atol=1e-9)


def test_the_reference_meets_each_point_and_holds_outside():
    traj = check_trajectory(['a'], [1.0, 2.0, 4.0], [[0.0], [1.0], [3.0]], [[0.5], [2.0], [0.0]],
                            [[0.0], [1.0], [-1.0]])
    q, dq, ddq = sample(traj, [0.0, 0.999, 1.0, 2.0, 3.999, 4.0, 9.0])
    assert q[:, 0].tolist()[:2] == [0.0, 0.0] and dq[0, 0] == 0.0 and ddq[1, 0] == 0.0
    np.testing.assert_allclose([q[2, 0], dq[2, 0], ddq[2, 0]], [0.0, 0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose([q[3, 0], dq[3, 0], ddq[3, 0]], [1.0, 2.0, 1.0], atol=1e-12)
    assert [q[5, 0], dq[5, 0], ddq[5, 0]] == [3.0, 0.0, 0.0]        # the last point held
    assert [q[6, 0], dq[6, 0], ddq[6, 0]] == [3.0, 0.0, 0.0]
    linear = check_trajectory(['a'], [0.0, 2.0], [[0.0], [1.0]])
    q, dq, ddq = sample(linear, [0.5])
    assert (q[0, 0], dq[0, 0], ddq[0, 0]) == (0.25, 0.5, 0.0)


# ---------------------------------------------------------------------------
# One trajectory
# ---------------------------------------------------------------------------
@PROFILE
@given(trajectories(), st.sampled_from(SHAPERS), samples, st.integers(0, 10 * NS))
def test_the_output_is_the_shaped_reference_exactly(traj, shaper, sample_s, start_ns):
    shaped = TrajectoryShaper().shape(traj, start_ns, shaper.amplitudes, shaper.times, sample_s)
    assert_points(shaped, lambda t: brute_shaped(ref_of(traj), shaper, t))
    steps = np.diff(shaped.times_ns)
    assert shaped.times_ns[0] == 0 and steps.min() > 0
    assert np.all(steps[:-1] == round(sample_s * NS)) and steps[-1] <= 1.1 * sample_s * NS
    # Input's duration plus the shaper's, to the nanosecond rounding up.
    assert abs(shaped.times_ns[-1] - (traj.duration + shaper.duration) * NS) <= 2
    assert abs(shaped.added_duration_s - shaper.duration) < 3e-9
    assert shaped.names == traj.names and not shaped.replaced and not shaped.passthrough
    assert (shaped.velocities is None) == (traj.velocities is None)
    assert (shaped.accelerations is None) == (traj.accelerations is None)


@PROFILE
@given(trajectories(), samples)
def test_the_output_ends_exactly_on_the_last_point(traj, sample_s):
    a = np.random.default_rng(len(traj.times)).uniform(-1.0, 2.0, 4)
    a[-1] = 1.0 - a[:-1].sum()                          # any unity-sum shaper
    shaped = TrajectoryShaper().shape(traj, 0, a, [0.0, 0.3, 0.5, 1.1], sample_s)
    assert shaped.positions[-1].tolist() == traj.positions[-1].tolist()
    for field in (shaped.velocities, shaped.accelerations):
        assert field is None or field[-1].tolist() == [0.0] * len(traj.names)


@PROFILE
@given(trajectories(), samples)
def test_with_the_identity_shaper_the_output_is_the_reference(traj, sample_s):
    shaped = TrajectoryShaper().shape(traj, 5, [1.0], [0.0], sample_s)
    assert_points(shaped, ref_of(traj))
    assert shaped.passthrough and abs(shaped.added_duration_s) < 2e-9
    assert shaped.deviation.tolist() == [0.0] * len(traj.names)


@PROFILE
@given(st.lists(st.floats(-5.0, 5.0), min_size=1, max_size=3), st.integers(1, 5),
       st.sampled_from(SHAPERS), samples)
def test_shaping_a_constant_gives_the_constant(level, points, shaper, sample_s):
    n = len(level)
    traj = check_trajectory([f'j{k}' for k in range(n)], np.arange(points) * 0.4 + 0.1,
                            [level] * points, [[0.0] * n] * points, [[0.0] * n] * points)
    shaped = TrajectoryShaper().shape(traj, 0, shaper.amplitudes, shaper.times, sample_s)
    np.testing.assert_allclose(shaped.positions, np.tile(level, (len(shaped.times_ns), 1)),
                               rtol=0, atol=1e-12)
    assert np.abs(shaped.velocities).max() < 1e-12 and np.abs(shaped.deviation).max() < 1e-12


def test_the_deviation_is_the_largest_gap_to_the_unshaped_path():
    traj = check_trajectory(['bridge', 'trolley'], [0.0, 2.0], [[0.0, 0.0], [1.0, -0.5]])
    zv = SHAPERS[0]
    shaped = TrajectoryShaper().shape(traj, 0, zv.amplitudes, zv.times, 0.01)
    # A ramp at 0.5 m/s (0.25 m/s) through ZV: half of it lags by half a period.
    lag = 0.5 * zv.times[1]
    np.testing.assert_allclose(shaped.deviation, [0.5 * lag, 0.25 * lag], rtol=1e-9)
    assert 'bridge 0.1689, trolley 0.08446' in shaped.summary()
    assert '0.676 s added' in shaped.summary()


# ---------------------------------------------------------------------------
# Replacement while a shaped one runs
# ---------------------------------------------------------------------------
def commanded(old, new, switch_s):
    """
    Return the brute-force reference as commanded, in the new trajectory's time.

    `old` (started `switch_s` before) until 0, then `new`, led in.
    """
    old_ref = ref_of(old)

    def ref(x):
        if x < 0.0:
            return old_ref(x + switch_s)
        if new.times[0] > 0.0 and x < new.times[0]:
            # JTC from the state before the trajectory (old's at the switch) to its first point.
            state = old_ref(switch_s)
            fields = [f for f in (new.positions, new.velocities, new.accelerations)
                      if f is not None]
            out = np.zeros((3, len(new.names)))
            for j in range(len(new.names)):
                c = _segment_poly(0.0, new.times[0], ([state[i][j] for i in range(len(fields))],
                                                      [f[0, j] for f in fields]))
                out[:, j] = [sum(ck * x ** i for i, ck in enumerate(c)),
                             sum(i * ck * x ** (i - 1) for i, ck in enumerate(c) if i),
                             sum(i * (i - 1) * ck * x ** (i - 2) for i, ck in enumerate(c)
                                 if i > 1)]
            return out
        return ref_of(new)(x)
    return ref


@settings(PROFILE, max_examples=size(200, 12))
@given(st.data(), st.sampled_from(['p', 'pv', 'pva']), st.sampled_from(SHAPERS),
       st.sampled_from(SHAPERS))
def test_a_replacement_is_continuous_and_exact(data, fields, first, second):
    old = data.draw(trajectories(joints=2, fields=fields, min_points=2))
    new = data.draw(trajectories(joints=2, fields=fields))
    sample_s = 0.01
    shaper = TrajectoryShaper()
    start_ns = 3 * NS
    before = shaper.shape(old, start_ns, first.amplitudes, first.times, sample_s)
    k = data.draw(st.integers(1, len(before.times_ns) - 2))     # a point of the old output
    switch_ns = int(before.times_ns[k])
    after = shaper.shape(new, start_ns + switch_ns, second.amplitudes, second.times, sample_s)
    assert after.replaced
    switch = switch_ns / NS
    ref = commanded(old, new, switch)
    old_ref = ref_of(old)

    def shifted(x):             # the old reference in the new one's time
        return old_ref(x + switch)
    if first is second:         # the shaper applied to the reference as commanded
        assert_points(after, lambda t: brute_shaped(ref, first, t))
    else:                       # a retune between: each change by its own shaper
        assert_points(after, lambda t: brute_shaped(shifted, first, t)
                      + brute_shaped(ref, second, t) - brute_shaped(shifted, second, t))
    if new.times[0] > 0.0:
        # Led in (JTC): the new output starts where the old one was at that instant.
        np.testing.assert_allclose(after.positions[0], before.positions[k], rtol=1e-9,
                                   atol=1e-9)
        if fields != 'p':
            np.testing.assert_allclose(after.velocities[0], before.velocities[k], atol=1e-9)
    assert after.positions[-1].tolist() == new.positions[-1].tolist()


def test_a_trajectory_after_the_output_ended_starts_fresh():
    zv = SHAPERS[0]
    a = check_trajectory(['x'], [0.0, 1.0], [[0.0], [1.0]])
    b = check_trajectory(['x'], [0.5, 1.0], [[2.0], [3.0]])
    shaper = TrajectoryShaper()
    first = shaper.shape(a, 0, zv.amplitudes, zv.times, 0.01)
    end = int(first.times_ns[-1])
    assert shaper.running(end - 1) and not shaper.running(end)
    fresh = shaper.shape(b, end, zv.amplitudes, zv.times, 0.01)
    assert not fresh.replaced and fresh.positions[0].tolist() == [2.0]   # q0 held before


def test_a_replacement_in_another_joint_order_is_matched_by_name():
    zv = SHAPERS[0]
    old = check_trajectory(['x', 'y'], [0.0, 2.0], [[0.0, 0.0], [1.0, -1.0]])
    new = check_trajectory(['y', 'x'], [0.5, 2.0], [[-2.0, 2.0], [-3.0, 3.0]])
    shaper = TrajectoryShaper()
    before = shaper.shape(old, 0, zv.amplitudes, zv.times, 0.01)
    after = shaper.shape(new, int(before.times_ns[100]), zv.amplitudes, zv.times, 0.01)
    assert after.replaced and after.names == ('y', 'x')
    np.testing.assert_allclose(after.positions[0], before.positions[100][::-1], atol=1e-12)
    # Another set of joints replaces without a splice.
    other = check_trajectory(['z'], [0.0], [[1.0]])
    assert not shaper.shape(other, int(before.times_ns[120]), [1.0], [0.0], 0.01).replaced


def test_many_replacements_keep_only_what_the_output_reaches():
    zv, um = SHAPERS[0], SHAPERS[1]
    shaper = TrajectoryShaper()
    for k in range(60):     # a planner replanning every 0.2 s, retuned every other time
        s = (zv, um)[k % 2]
        traj = check_trajectory(['x'], [0.1, 1.0], [[k * 0.01 + 0.01], [k * 0.01 + 0.5]])
        out = shaper.shape(traj, k * NS // 5, s.amplitudes, s.times, 0.01)
        assert out.replaced == (k > 0)
    # A term lives while its change still moves (~1.7 s here), a piece while reachable.
    assert len(shaper._terms) <= 10
    assert all(len(c) <= 6 for t in shaper._terms for c in (t.after, t.before or ()))
    assert out.positions[-1].tolist() == [59 * 0.01 + 0.5]


# ---------------------------------------------------------------------------
# Refusals
# ---------------------------------------------------------------------------
@pytest.mark.parametrize('args, reason', [
    (([], [0.0], [[]]), 'no joint names'),
    ((['a'], [], []), 'no points'),
    ((['a', 'a'], [0.0], [[1.0, 2.0]]), 'not unique: a repeated'),
    ((['a', ''], [0.0], [[1.0, 2.0]]), 'empty joint name'),
    ((['a'], [0.0, 1.0], [[1.0], [1.0, 2.0]]), 'point 1 has 2 positions for 1 joints'),
    ((['a'], [0.0, 1.0], [[], []]), 'no positions'),
    ((['a'], [0.0, 1.0], [[1.0], [2.0]], [[0.0], []]), 'point 1 has no velocities'),
    ((['a'], [0.0, 1.0], [[1.0], [2.0]], None, [[0.0], [0.0]]), 'accelerations need velocities'),
    ((['a'], [0.0, 1.0, 1.0], [[0.0], [1.0], [2.0]]), 'point 2 time_from_start 1 s repeats'),
    ((['a'], [0.0, 2.0, 1.0], [[0.0], [1.0], [2.0]]), 'point 2 time_from_start 1 s is before'),
    ((['a'], [-1.0], [[0.0]]), 'negative time_from_start'),
    ((['a'], [0.0, math.nan], [[0.0], [1.0]]), 'point 1 has a time that is not finite'),
    ((['a'], [0.0, 1.0], [[0.0], [math.inf]]), 'point 1 has a position that is not finite'),
    ((['a'], [0.0], [[0.0]], [[math.nan]]), 'point 0 has a velocity that is not finite'),
    ((['a'], [0.0], [[2e9]]), 'beyond |1e+09|'),
])
def test_malformed_trajectories_are_refused_with_a_reason(args, reason):
    with pytest.raises(TrajectoryError) as err:
        check_trajectory(*args)
    assert reason in str(err.value) and '\n' not in str(err.value)


def test_a_negative_shaper_leaving_the_limits_is_refused_with_joint_and_amount():
    um, zv = SHAPERS[1], SHAPERS[0]
    # A bump shorter than UM-ZV's second impulse comes back mirrored, below zero.
    bump = check_trajectory(['bridge', 'trolley'], [0.0, 0.1, 0.2],
                            [[0.0, 0.0], [0.3, 0.1], [0.0, 0.0]])
    limits = parse_joint_limits(['bridge 0 1', 'trolley -inf inf'])
    unlimited = TrajectoryShaper().shape(bump, 0, um.amplitudes, um.times, 0.01)
    low = unlimited.positions[:, 0].min()
    assert low < -0.25                              # about the bump, mirrored
    shaper = TrajectoryShaper()
    with pytest.raises(TrajectoryError) as err:
        shaper.shape(bump, 0, um.amplitudes, um.times, 0.01, limits)
    text = str(err.value)
    assert f'bridge reaches {low:.6g} at' in text and f'{-low:.6g} below lower limit 0' in text
    assert not shaper.running(0)                    # nothing changed
    ok = shaper.shape(bump, 0, zv.amplitudes, zv.times, 0.01, limits)   # positive: within
    assert ok.positions[:, 0].min() >= 0.0


def test_joint_limits_entries():
    limits = parse_joint_limits(['a -1 2', 'b 0 inf']).limits
    assert limits == {'a': (-1.0, 2.0), 'b': (0.0, math.inf)}
    assert not parse_joint_limits([]) and JointLimits() == parse_joint_limits([])
    for bad, reason in ((['a 1'], "'joint lower upper'"), (['a x 1'], "'joint lower upper'"),
                        (['a 2 1'], 'lower <= upper'), (['a 0 1', 'a 0 2'], 'names a twice')):
        with pytest.raises(ValueError, match=reason):
            parse_joint_limits(bad)


def test_a_trajectory_needing_too_many_points_is_refused():
    traj = check_trajectory(['a'], [0.0, 1e4], [[0.0], [1.0]])
    with pytest.raises(TrajectoryError, match=f'more than {MAX_OUTPUT_POINTS}'):
        TrajectoryShaper().shape(traj, 0, [1.0], [0.0], 0.01)
