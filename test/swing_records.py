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
Records of simulated moves as the tuner sees them, made offline (no ROS).

The real crane dynamics (:class:`crane_sim.dynamics.Crane`), the camera
renderer with its pixel noise and the OpenCV tracker, run in one process:
the frames the tracker locates and the axis positions and velocities the
crane reports, at the rates of the experiment rig (30 Hz each). With
``truth_noise_m`` the frames are the true payload offset plus Gaussian
noise instead, with no camera (and no OpenCV).
"""
from dataclasses import dataclass

from crane_sim.camera import PayloadRenderer, PinholeCamera
from crane_sim.dynamics import Crane, CraneParams
from input_shaper_ros.pendulum import natural_frequency_hz
import numpy as np

CAM = PinholeCamera()
RATE_HZ = 30.0
VELOCITY = 0.15      # the experiment's bridge move, m/s


@dataclass
class MoveRecord:
    frame_times: np.ndarray      # (N,) s
    displacement: np.ndarray     # (N, 2) tracked payload x, y relative to the trolley, m
    axis_times: np.ndarray       # (M,) s
    axis_positions: np.ndarray   # (M, 2) bridge, trolley, m
    axis_velocity: np.ndarray    # (M, 2) bridge, trolley, m/s
    cable_lengths: np.ndarray    # (M,) m
    true_frequency_hz: float
    move_start: float            # the step's time, s


class SimulatedCrane:
    """
    Crane, camera and tracker stepped sample by sample; commands are shaped steps.

    :meth:`step_velocity` queues a bridge velocity change as the shaper
    would emit it (``sum A_i dv`` at ``t + t_i``); :meth:`sample` advances
    to the next sample time and returns what the encoders and the tracker
    report there.
    """

    def __init__(self, length, damping_ratio=0.0, seed=1, noise_std=2.0, truth_noise_m=None):
        self.crane = Crane(CraneParams(length=length, swing_damping_ratio=damping_ratio,
                                       max_step=0.004))
        self.truth_noise_m = truth_noise_m
        if truth_noise_m is None:
            from crane_sim.tracker import PayloadTracker      # OpenCV
            self.renderer = PayloadRenderer(CAM, seed=seed, noise_std=noise_std)
            self.tracker = PayloadTracker(CAM)
        else:
            self.rng = np.random.default_rng(seed)
        self.events = []         # (time, bridge dv, hoist rate or None)
        self.k = 0               # samples taken
        self.level = 0.0         # bridge velocity after the queued changes

    @property
    def t(self):
        return self.crane.state.t

    def step_velocity(self, t, new_level, shaper=None, hoist_rate=None):
        """Bridge reference from the current level to `new_level` from time `t`, shaped."""
        amps, times = ((1.0,), (0.0,)) if shaper is None else (shaper.amplitudes, shaper.times)
        dv = new_level - self.level
        self.level = new_level
        for i, (a, ti) in enumerate(zip(amps, times)):
            self.events.append((t + ti, a * dv, hoist_rate if i == 0 else None))
        self.events.sort(key=lambda e: e[0])

    def set_hoist(self, t, rate):
        self.events.append((t, 0.0, rate))
        self.events.sort(key=lambda e: e[0])

    def sample(self, camera=True):
        """Advance to the next sample; ((t, x, y, L, vx, vy), frame (t, x, y) or None)."""
        ts = self.k / RATE_HZ
        self.k += 1
        while self.events and self.events[0][0] <= ts + 1e-12:
            te, dv, rate = self.events.pop(0)
            self.crane.advance_to(te)
            vx, vy, h = self.crane.command
            self.crane.set_command(vx + dv, vy, h if rate is None else rate)
        self.crane.advance_to(ts)
        s = self.crane.state
        axes = (ts, s.x, s.y, s.length, s.vx, s.vy)
        frame = None
        if camera and self.truth_noise_m is not None:
            x, y = self.crane.payload_offset()[:2] + self.rng.normal(0.0, self.truth_noise_m, 2)
            frame = (ts, x, y)
        elif camera:
            res = self.tracker.locate(self.renderer.render(self.crane.payload_offset()),
                                      range_m=s.length)
            if res is not None:
                frame = (ts, res.x, res.y)
        return axes, frame


def simulate_move(length, shaper=None, damping_ratio=0.0, periods=2.0, settle=0.4, seed=1,
                  start=3.0, hoist_rate=0.0, noise_std=2.0, velocity=VELOCITY, preroll=1.0,
                  truth_noise_m=None):
    """
    One bridge velocity step 0 -> `velocity`, shaped by `shaper` (None: unshaped).

    The camera runs from `preroll` s before `start` (the step) to the
    shaper's last impulse plus `settle` plus `periods` swing periods, as
    the tuner records a move (the lead-in pins the payload's initial state).
    With `truth_noise_m` (m) the frames are the true payload offset plus
    that noise (no camera, no OpenCV).
    """
    sim = SimulatedCrane(length, damping_ratio, seed, noise_std, truth_noise_m)
    f = natural_frequency_hz(length)
    duration = 0.0 if shaper is None else shaper.duration
    end = start + duration + settle + periods / f
    sim.step_velocity(start, velocity, shaper, hoist_rate=hoist_rate)
    ft, xy, axes = [], [], []
    while sim.k / RATE_HZ <= end + 1e-9:
        in_view = sim.k / RATE_HZ >= start - preroll - 1e-9
        a, frame = sim.sample(camera=in_view)
        if in_view:
            axes.append(a)
            if frame is not None:
                ft.append(frame[0])
                xy.append(frame[1:])
    axes = np.array(axes)
    return MoveRecord(np.array(ft), np.array(xy), axes[:, 0], axes[:, 1:3], axes[:, 4:6],
                      axes[:, 3], f, start)
