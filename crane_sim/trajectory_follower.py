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
The simulated crane's joint_trajectory_controller: trajectories on velocity-servoed axes.

No ROS here. The crane's joints are ``bridge`` and ``trolley`` (m) and
``hoist`` (the cable length, m), each driven by a velocity reference. As
joint_trajectory_controller does with a velocity command interface, each
axis gets the reference's velocity plus a proportional correction of its
position error::

    v_cmd = dq_ref(t) + FOLLOW_GAIN (q_ref(t) - q(t))

updated every 1 / FOLLOW_RATE_HZ of sim time. The reference q_ref is the
trajectory as the controller interpolates it
(:func:`input_shaper_ros.trajectory_shaping.sample`); before its first point
it is led in from the axes' state (a first point at 0 is taken as it is),
and after the last point it holds that point. A trajectory arriving while
another runs replaces it from its own start, led in from the old reference
there. Joints a trajectory does not name keep their command.
"""
from input_shaper_ros.trajectory_shaping import sample, TrajectoryError
import numpy as np

__all__ = ['AXES', 'FOLLOW_GAIN', 'FOLLOW_RATE_HZ', 'TrajectoryFollower']

#: The crane's joints, in the order of its velocity command (bridge, trolley, hoist rate).
AXES = ('bridge', 'trolley', 'hoist')
#: Position-error gain, 1/s: under a third of the 2 Hz servo's bandwidth (63 deg margin).
FOLLOW_GAIN = 3.0
#: Rate at which the velocity reference is updated, Hz of sim time.
FOLLOW_RATE_HZ = 500.0


class TrajectoryFollower:
    """The reference being followed, as (start time s, Trajectory) pieces; see the module."""

    def __init__(self, gain=FOLLOW_GAIN):
        self.gain = float(gain)
        self.pieces = []

    @property
    def active(self):
        """Whether a trajectory is being followed (or held at its end)."""
        return bool(self.pieces)

    def stop(self):
        """Follow nothing (a velocity command took over)."""
        self.pieces = []

    def take(self, traj, start_s, positions, velocities):
        """
        Follow `traj` from sim time `start_s`; `positions`, `velocities`: the axes' state now.

        Raises TrajectoryError (nothing changes) if it names a joint the crane does not have.
        """
        unknown = [n for n in traj.names if n not in AXES]
        if unknown:
            raise TrajectoryError(f'the crane has no joint {", ".join(unknown)} '
                                  f'(its joints: {", ".join(AXES)})')
        axes = [AXES.index(n) for n in traj.names]
        if self.pieces and start_s > self.pieces[0][0]:
            q, dq, ddq = self.reference(start_s)
            state = (q[axes], dq[axes], ddq[axes])
            self.pieces = [p for p in self.pieces if p[0] < start_s]
        else:
            state = (np.asarray(positions, float)[axes], np.asarray(velocities, float)[axes],
                     np.zeros(len(axes)))
            self.pieces = []
        self.pieces.append((float(start_s), traj.led_in(state), axes))

    def reference(self, t):
        """
        Return (q, dq, ddq) of the reference at sim time `t` on all AXES (NaN: not named).

        Before the first piece's start, the first piece's led-in start is held.
        """
        k = max([i for i, p in enumerate(self.pieces) if p[0] <= t] or [0])
        start, traj, axes = self.pieces[k]
        out = [np.full(len(AXES), np.nan) for _ in range(3)]
        for o, part in zip(out, sample(traj, [t - start])):
            o[axes] = part[0]
        return out

    def command(self, t, positions, held):
        """
        Return the velocity reference of the bridge, trolley and hoist at sim time `t`.

        `positions`: the axes' positions now; `held`: the command held now,
        kept on the joints the reference does not name.
        """
        q, dq, _ = self.reference(t)
        cmd = dq + self.gain * (q - np.asarray(positions, float))
        return tuple(float(c) if np.isfinite(c) else float(h) for c, h in zip(cmd, held))
