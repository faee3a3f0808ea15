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

"""The simulated crane's trajectory follower, on the crane's dynamics (no ROS)."""
from crane_sim.dynamics import Crane
from crane_sim.trajectory_follower import FOLLOW_RATE_HZ, TrajectoryFollower
from input_shaper_ros.trajectory_shaping import check_trajectory, sample, TrajectoryError
import numpy as np
import pytest


def trapezoid(distance, speed, accel, start=0.0):
    """Return a planner's bridge move: a trapezoid's four corners, positions and velocities."""
    ta = speed / accel
    tc = distance / speed - ta
    times = [0.0, ta, ta + tc, 2 * ta + tc]
    x = [0.0, 0.5 * accel * ta ** 2, distance - 0.5 * accel * ta ** 2, distance]
    return check_trajectory(['bridge'], times, [[start + v] for v in x],
                            [[0.0], [speed], [speed], [0.0]])


def follow(crane, follower, until):
    """Run the crane under the follower to sim time `until`; (t, x, x_ref) every update."""
    rows = []
    while crane.state.t < until - 1e-12:
        s = crane.state
        crane.set_command(*follower.command(s.t, (s.x, s.y, s.length), crane.command))
        rows.append((s.t, s.x, follower.reference(s.t)[0][0]))
        crane.advance_to(s.t + 1.0 / FOLLOW_RATE_HZ)
    return np.array(rows)


def test_a_planned_move_ends_on_its_last_point_and_follows_the_reference_closely():
    crane, follower = Crane(), TrajectoryFollower()
    traj = trapezoid(0.3, 0.15, 1.0)
    follower.take(traj, 0.5, (0.0, 0.0, crane.state.length), (0.0, 0.0, 0.0))
    rows = follow(crane, follower, 0.5 + traj.duration + 2.5)
    s = crane.state
    assert s.x == pytest.approx(0.3, abs=1e-4) and abs(s.vx) < 1e-3
    assert s.y == 0.0 and s.length == pytest.approx(crane.params.length)
    before = rows[:, 0] < 0.5
    assert np.all(np.abs(rows[before, 1]) < 1e-9)       # held until its start
    # A servo with a 2 Hz bandwidth lags a 1 m/s^2 ramp by a few mm, never more.
    assert np.abs(rows[:, 1] - rows[:, 2]).max() < 0.01


def test_a_trajectory_arriving_during_another_takes_over_from_its_start_without_a_jump():
    follower = TrajectoryFollower()
    first = trapezoid(0.3, 0.15, 1.0)
    follower.take(first, 0.0, (0.0, 0.0, 0.45), (0.0, 0.0, 0.0))
    before = follower.reference(1.0)
    # Back to 0, at rest, 1 s after: led in by a cubic from the old reference's state.
    back = check_trajectory(['bridge'], [1.0], [[0.0]], [[0.0]])
    follower.take(back, 1.0, (9.0, 9.0, 9.0), (9.0, 9.0, 9.0))  # the state is not used
    after = follower.reference(1.0)
    assert after[0][0] == pytest.approx(before[0][0]) and after[1][0] == pytest.approx(
        before[1][0])
    assert follower.reference(0.5)[0][0] == pytest.approx(sample(first, [0.5])[0][0, 0])
    assert follower.reference(2.0)[0][0] == 0.0
    assert np.isnan(after[0][1]) and np.isnan(after[0][2])   # trolley, hoist: not named


def test_joints_the_trajectory_does_not_name_keep_their_command_and_unknown_ones_are_refused():
    follower = TrajectoryFollower()
    follower.take(check_trajectory(['hoist'], [1.0], [[0.6]]), 0.0, (0.0, 0.0, 0.5),
                  (0.0, 0.0, 0.0))
    vx, vy, rate = follower.command(0.0, (0.0, 0.0, 0.5), (0.1, -0.2, 0.0))
    assert (vx, vy) == (0.1, -0.2) and rate == pytest.approx(0.1)   # the lead-in line
    assert follower.command(0.5, (0.0, 0.0, 0.5), (0.1, -0.2, 0.0))[2] > 0.0
    with pytest.raises(TrajectoryError, match='no joint boom'):
        follower.take(check_trajectory(['bridge', 'boom'], [1.0], [[0.0, 0.0]]), 0.0,
                      (0.0, 0.0, 0.5), (0.0, 0.0, 0.0))
    assert follower.pieces[0][2] == [2]          # the hoist trajectory kept
