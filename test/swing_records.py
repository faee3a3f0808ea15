"""Records of simulated moves as the tuner sees them, made offline (no ROS).

The real crane dynamics (:class:`crane_sim.dynamics.Crane`), the camera
renderer with its pixel noise and the OpenCV tracker, run in one process:
the frames the tracker locates and the axis velocities the crane reports,
at the rates of the experiment rig (30 Hz each).
"""
from dataclasses import dataclass

import numpy as np

from crane_sim.camera import PayloadRenderer, PinholeCamera
from crane_sim.dynamics import Crane, CraneParams, natural_frequency_hz
from crane_sim.tracker import PayloadTracker

CAM = PinholeCamera()
RATE_HZ = 30.0
VELOCITY = 0.15      # the experiment's bridge move, m/s


@dataclass
class MoveRecord:
    frame_times: np.ndarray      # (N,) s
    displacement: np.ndarray     # (N, 2) tracked payload x, y relative to the trolley, m
    axis_times: np.ndarray       # (M,) s
    axis_positions: np.ndarray   # (M, 2) bridge, trolley, m
    cable_lengths: np.ndarray    # (M,) m
    true_frequency_hz: float
    move_start: float            # the step's time, s


def simulate_move(length, shaper=None, damping_ratio=0.0, periods=2.0, settle=0.4, seed=1,
                  start=3.0, hoist_rate=0.0, noise_std=2.0, velocity=VELOCITY, preroll=1.0):
    """One bridge velocity step 0 -> `velocity`, shaped by `shaper` (None: unshaped).

    The camera runs from `preroll` s before `start` (the step) to the
    shaper's last impulse plus `settle` plus `periods` swing periods, as
    the tuner records a move (the lead-in pins the payload's initial state).
    """
    amps, times = ((1.0,), (0.0,)) if shaper is None else (shaper.amplitudes, shaper.times)
    crane = Crane(CraneParams(length=length, swing_damping_ratio=damping_ratio,
                              max_step=0.004))
    f = natural_frequency_hz(length)
    end = start + times[-1] + settle + periods / f
    renderer = PayloadRenderer(CAM, seed=seed, noise_std=noise_std)
    tracker = PayloadTracker(CAM)
    events = [start + t for t in times]
    levels = velocity * np.cumsum(amps)
    samples = np.arange(0.0, end + 1e-9, 1.0 / RATE_HZ)
    ft, xy, at, vel, lengths = [], [], [], [], []
    k = 0
    for ts in samples:
        while k < len(events) and events[k] <= ts + 1e-12:
            crane.advance_to(events[k])
            crane.set_command(levels[k], 0.0, hoist_rate if k == 0 else
                              crane.command[2])
            k += 1
        crane.advance_to(ts)
        s = crane.state
        at.append(ts)
        vel.append((s.x, s.y))
        lengths.append(s.length)
        if ts >= start - preroll - 1e-9:
            res = tracker.locate(renderer.render(crane.payload_offset()), range_m=s.length)
            if res is not None:
                ft.append(ts)
                xy.append((res.x, res.y))
    at, ft = np.array(at), np.array(ft)
    keep = at >= start - preroll - 1e-9
    return MoveRecord(ft, np.array(xy), at[keep], np.array(vel)[keep],
                      np.array(lengths)[keep], f, start)
