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
Closed loop on topics: shaper node -> crane_sim (+camera) -> payload_tracker, sim time.

One rig (three node processes) serves the module; every measurement comes
from the tracker's ``payload/position`` except where ground truth is the point.
"""
import math

from crane_sim.analysis import parse_spec, UNSHAPED_PARAMETERS
from crane_sim.dynamics import DESIGN_LENGTH
from crane_sim.rig import Rig
import numpy as np
import pytest


@pytest.fixture(scope='module')
def rig():
    with Rig(record_truth=True, log=lambda msg: None) as r:
        yield r


def test_shaped_move_at_design_length_leaves_under_5_percent_of_unshaped(rig):
    rig.configure(UNSHAPED_PARAMETERS, DESIGN_LENGTH, seed=11)
    unshaped, _, n_ref = rig.move(DESIGN_LENGTH)
    rig.configure(parse_spec('um_zv').node_parameters(), DESIGN_LENGTH, seed=12)
    shaped, _, n = rig.move(DESIGN_LENGTH)
    assert n_ref >= 50 and n >= 50                      # 1.5 periods at 30 fps
    assert unshaped > 0.02                              # ~30 mm of swing to remove
    assert shaped / unshaped < 0.05


def _truth_at(rig, stamps):
    """Ground-truth payload (x, y) and swing angles at the tracker's stamps."""
    truth = {round(t, 6): (length, sx, sy) for t, length, sx, sy in rig.truth}
    rows = []
    for t in stamps:
        length, sx, sy = truth[round(t, 6)]
        rows.append((length * math.sin(sx) * math.cos(sy), length * math.sin(sy), sx, sy))
    return np.array(rows)


def test_tracker_agrees_with_ground_truth_in_mm_and_degrees(rig):
    rig.configure(UNSHAPED_PARAMETERS, 1.2, seed=13)
    rig.truth.clear()
    rig.swings.clear()
    rig.move(1.2)                                       # a swinging payload, 1.2 m down
    samples = np.array(rig.samples)
    swings = np.array(rig.swings)
    swings = swings[np.isin(np.round(swings[:, 0], 6), np.round(samples[:, 0], 6))]
    truth = _truth_at(rig, samples[:, 0])
    err_mm = 1000.0 * np.hypot(samples[:, 1] - truth[:, 0], samples[:, 2] - truth[:, 1])
    truth_sw = _truth_at(rig, swings[:, 0])
    err_deg = np.degrees(np.hypot(swings[:, 1] - truth_sw[:, 2], swings[:, 2] - truth_sw[:, 3]))
    swing_mm = 1000.0 * np.max(np.abs(truth[:, 0]))
    print(f'tracker vs truth over {len(samples)} frames at 1.2 m, swing {swing_mm:.0f} mm: '
          f'position error rms {np.sqrt(np.mean(err_mm ** 2)):.2f} mm, max {err_mm.max():.2f} mm;'
          f' angle error rms {np.sqrt(np.mean(err_deg ** 2)):.3f} deg,'
          f' max {err_deg.max():.3f} deg')
    assert len(samples) >= 50 and swing_mm > 20.0
    # One pixel is ~16 mm at 1.2 m: the centroid is good to a small fraction of it.
    assert err_mm.max() < 2.0
    assert err_deg.max() < 0.1


def test_a_hoist_during_a_move_is_survived_and_tracked(rig):
    rig.configure(parse_spec('zv').node_parameters(), 0.6, seed=14)
    rig.truth.clear()
    rig.samples.clear()
    rig.swings.clear()
    rig.drive(vx=rig.level or 0.15, hoist_rate=0.2, duration=3.0)   # hoist down 0.6 m
    lengths = np.array([t[1] for t in rig.truth])
    t_truth = np.array([t[0] for t in rig.truth])
    assert lengths[0] == pytest.approx(0.6, abs=0.01)
    # ZV-shaped rate: half of it starts half a period late; the hoist lags 0.05 s.
    zv = parse_spec('zv').shaper
    hoisted = 0.2 * ((t_truth[-1] - t_truth[0]) - 0.5 * zv.duration - 0.05)
    assert lengths[-1] - lengths[0] == pytest.approx(hoisted, abs=0.01)
    assert lengths[-1] > 1.05
    samples = np.array(rig.samples)
    assert len(samples) >= 0.95 * 3.0 * rig.camera_rate_hz     # no frame lost while hoisting
    truth = _truth_at(rig, samples[:, 0])
    err_mm = 1000.0 * np.hypot(samples[:, 1] - truth[:, 0], samples[:, 2] - truth[:, 1])
    assert err_mm.max() < 3.0
    # The tracker's range follows the hoist (it reads the hoist length).
    dist = np.array([s[3] for s in rig.swings])
    assert dist[-1] - dist[0] == pytest.approx(lengths[-1] - lengths[0], abs=0.01)
    rig.drive(vx=rig.level, hoist_rate=0.0, duration=0.2)       # and it keeps running
    assert rig.t_clock > samples[-1, 0]


def test_a_move_that_ran_off_plan_is_refused_run_once_more_then_a_one_line_error(rig):
    # A stray command on the crane's input (a second publisher on
    # cmd_vel_shaped) just before the move: the crane applies it, reports
    # it, and the move differs from the plan.
    from geometry_msgs.msg import Twist
    from crane_sim.analysis import ExperimentError
    stray = rig.node.create_publisher(Twist, 'cmd_vel_shaped', 10)
    rig.wait(lambda: stray.get_subscription_count() >= 2, 'the crane on cmd_vel_shaped')
    spec = parse_spec('um_zv')
    rig.configure(spec.node_parameters(), DESIGN_LENGTH, seed=15)
    ref, _, _ = rig.move(DESIGN_LENGTH)             # nothing stray: kept the first time
    refused, logs, log = rig.refused_moves, [], rig.log

    def send_stray(vx=0.05):
        msg = Twist()
        msg.linear.x = vx
        stray.publish(msg)
    try:
        rig.configure(None, DESIGN_LENGTH)
        rig.log = logs.append
        send_stray()
        amp, _, _ = rig.move(DESIGN_LENGTH)         # refused, run once more, kept
        assert rig.refused_moves == refused + 1 and len(logs) == 1
        assert 'refused, once more: the crane applied' in logs[0] and '\n' not in logs[0]
        assert amp == pytest.approx(ref, rel=0.2, abs=5e-4)     # the clean rerun's swing
        # Stray again before the rerun (on the first refusal): a one-line error.
        rig.log = lambda msg: (logs.append(msg), send_stray())
        rig.configure(None, DESIGN_LENGTH)
        send_stray()
        with pytest.raises(ExperimentError) as err:
            rig.move(DESIGN_LENGTH)
        assert 'refused twice' in str(err.value) and '\n' not in str(err.value)
    finally:
        rig.log = log
        rig.node.destroy_publisher(stray)
