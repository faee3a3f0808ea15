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

"""Gating measured swings against the pendulum: what a crane's swing does passes, jumps do not."""
import math

from crane_sim.swing_gate import SwingGate
from input_shaper_ros.pendulum import GRAVITY
import numpy as np
import pytest


def crane_swing(length=1.0, fps=30.0, duration=6.0):
    """(t, swing_x, swing_y) of the simulated crane through a full-speed move and its stop."""
    from crane_sim.dynamics import Crane
    crane = Crane()
    crane.reset(length=length)
    out = []
    for t in np.arange(0.0, duration, 1.0 / fps):
        crane.set_command(0.5 if t < 2.0 else 0.0, 0.3 if 0.5 < t < 1.5 else 0.0)
        crane.advance_to(t)
        _, sx, sy = crane.payload_swing()
        out.append((t, sx, sy))
    return np.array(out)


def test_the_free_pendulum_is_predicted_exactly():
    gate = SwingGate(1e-6)
    w = np.sqrt(GRAVITY / 0.8)
    for t in np.arange(0.0, 3.0, 1 / 30):
        assert gate.accept(t, 0.8, 0.1 * np.cos(w * t), 0.05 * np.sin(w * t + 0.3))


def test_a_crane_move_passes_a_10_mrad_gate_and_jumps_do_not():
    swing = crane_swing()
    assert np.abs(swing[:, 1]).max() > 0.05         # a real swing, not a still payload
    gate = SwingGate(0.010)
    jumps = set(range(7, len(swing), 11))
    refused = []
    for k, (t, sx, sy) in enumerate(swing):
        jump = 0.03 if k in jumps else 0.0      # a distractor 30 mm aside at 1 m
        if not gate.accept(t, 1.0, sx + jump, sy):
            refused.append(k)
    assert set(refused) == jumps


def test_the_gate_starts_again_after_a_real_jump_or_a_gap():
    gate = SwingGate(0.01, max_refused=3)
    for k in range(4):
        assert gate.accept(k / 30, 1.0, 0.0, 0.0)
    # The swing really is elsewhere now: three refusals, then it is taken.
    assert [gate.accept((4 + k) / 30, 1.0, 0.2, 0.0) for k in range(5)] == \
        [False, False, False, True, True]
    # After a gap of frames there is no prediction to gate with.
    assert gate.accept(2.0, 1.0, -0.3, 0.1)


@pytest.mark.parametrize('length', [0.2, 0.38, 1.57])
def test_the_gate_for_a_rig_passes_every_true_swing_of_its_moves(length):
    """
    The crane's own swing at 30 fps over an unshaped move, a frame lost now and then.

    The gate the formula gives passes all of it, the frame after the stop
    lost too (no true point is refused), and refuses one off by twice it.
    """
    from crane_sim.dynamics import Crane, CraneParams
    from crane_sim.swing_gate import gate_for
    params = CraneParams(length=length)
    velocity = 0.15
    gate = gate_for(30.0, 0.2, min(params.kp * velocity, params.accel_limit))
    crane = Crane(params)
    crane.reset(length)
    period = 2 * math.pi * math.sqrt(length / 9.81)
    kept = SwingGate(gate)
    stop = math.ceil(1.5 * period * 30.0)
    for k in range(int(8 * 30)):
        t = k / 30.0
        crane.set_command(velocity if k < stop else 0.0, 0.0)
        crane.advance_to(t)
        if k % 7 == 3 or k == stop + 1:
            continue                    # a lost frame
        _, sx, sy = crane.payload_swing()
        assert kept.accept(t, length, sx, sy), t
    t += 1.0 / 30.0
    crane.advance_to(t)
    _, sx, sy = crane.payload_swing()
    assert not kept.accept(t, length, sx, sy + 2.0 * gate)
