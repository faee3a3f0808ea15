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
The shaper node's ``joint_trajectory`` -> ``joint_trajectory_shaped`` channel.

No ROS imports: messages are read by their fields, and the output is
serialized by :mod:`input_shaper_ros.trajectory_cdr` (rclpy publishes the
bytes). The shaping is
:class:`~input_shaper_ros.trajectory_shaping.TrajectoryShaper`.
"""
import math

from .stamps import stamp_ns
from .trajectory_cdr import encode_trajectory
from .trajectory_shaping import check_trajectory, TrajectoryError, TrajectoryShaper

__all__ = ['TrajectoryChannel', 'trajectory_of']


def trajectory_of(msg):
    """Return the validated Trajectory of a JointTrajectory message (TrajectoryError)."""
    points = msg.points
    return check_trajectory(
        msg.joint_names, [stamp_ns(p.time_from_start) * 1e-9 for p in points],
        [p.positions for p in points], [p.velocities for p in points],
        [p.accelerations for p in points])


class TrajectoryChannel:
    """Shapes each JointTrajectory on arrival; keeps the counts and the last figures."""

    def __init__(self):
        self.shaper = TrajectoryShaper()
        self.shaped = 0
        self.last = None            # the last ShapedTrajectory published

    def take(self, msg, now_ns, shaper, sample_s, limits=None):
        """
        Shape `msg` (arrived at node time `now_ns`) with `shaper`; return what to publish.

        A zero ``header.stamp`` starts on arrival (and is passed on as zero,
        as joint_trajectory_controller reads it). The output is the shaped
        trajectory serialized, or the input message itself when every
        shaper involved is the identity (the bypass); and the
        ShapedTrajectory. Raises TrajectoryError (nothing changes) for a trajectory
        that is malformed, stamped so early that it would be over on arrival,
        or whose shaped form leaves `limits`.
        """
        traj = trajectory_of(msg)
        start_ns = stamp_ns(msg.header.stamp) or now_ns
        lasts_s = traj.duration + float(shaper.times[-1])
        if start_ns + math.ceil(lasts_s * 1e9) < now_ns:
            raise TrajectoryError(
                f'stamped {(now_ns - start_ns) * 1e-9:.3f} s before it arrived: shaped, it '
                f'lasts {lasts_s:.3f} s and would be over')
        shaped = self.shaper.shape(traj, start_ns, shaper.amplitudes, shaper.times, sample_s,
                                   limits)
        self.shaped += 1
        self.last = shaped
        return (msg if shaped.passthrough else self._message(msg, shaped)), shaped

    @staticmethod
    def _message(msg, shaped):
        stamp = msg.header.stamp
        return encode_trajectory((stamp.sec, stamp.nanosec), msg.header.frame_id, shaped.names,
                                 shaped.times_ns, (shaped.positions, shaped.velocities,
                                                   shaped.accelerations, None))

    def figures(self):
        """``[(key, value)]`` of the last shaped trajectory for /diagnostics; None before one."""
        s = self.last
        if s is None:
            return None
        return [('trajectories_shaped', self.shaped), ('trajectory_joints', list(s.names)),
                ('trajectory_points', len(s.times_ns)),
                ('trajectory_duration_s', s.times_ns[-1] * 1e-9),
                ('trajectory_added_duration_s', s.added_duration_s),
                ('trajectory_max_deviation', [float(d) for d in s.deviation]),
                ('trajectory_replaced', s.replaced)]
