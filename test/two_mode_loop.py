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
A shaped move of the double-pendulum crane seen by the camera, without ROS.

The crane model, the renderer and the tracker of the rig, in one process:
the shaped command is applied at the impulse times exactly (as the rig's
event ticks do), frames are rendered at the camera rate over the fit
window and tracked with the hook; the true hook and payload positions of
the same instants come along, so tests can check the camera's measurement.
"""
from crane_sim.analysis import MOVE_VELOCITY, plan_move
from crane_sim.camera import PayloadRenderer, PinholeCamera
from crane_sim.dynamics import Crane, CraneParams
from crane_sim.modes import measure_modes, mode_frequencies_hz
from crane_sim.tracker import PayloadTracker
import numpy as np


def two_mode_move(shaper, length, rigging, hook_mass=0.5, payload_mass=1.0, seed=1,
                  rate_hz=30.0, periods=1.5):
    """
    (camera ModalFit, true ModalFit, camera samples, true samples) of one move from rest.

    Samples are rows (t, hook x, hook y, payload x, payload y) in the camera
    frame, metres.
    """
    params = CraneParams(length=length, rigging_length=rigging, hook_mass=hook_mass,
                         payload_mass=payload_mass)
    crane = Crane(params)
    modes = mode_frequencies_hz(length, rigging, hook_mass, payload_mass)
    plan = plan_move(shaper.times[-1], length, periods, frequency_hz=modes[0])
    cam = PinholeCamera()
    renderer, tracker = PayloadRenderer(cam, seed=seed), PayloadTracker(cam)
    for t, level in zip(shaper.times, np.cumsum(shaper.amplitudes)):
        crane.advance_to(t)
        crane.set_command(MOVE_VELOCITY * level, 0.0)
    seen, true = [], []
    for t in np.arange(np.ceil(plan.measure_start * rate_hz), plan.measure_end * rate_hz) \
            / rate_hz:
        crane.advance_to(t)
        hook, payload = crane.hook_offset(), crane.payload_offset()
        found, hook_found = tracker.locate_with_hook(renderer.render(payload, hook),
                                                     range_m=length + rigging,
                                                     hook_range_m=length)
        true.append((t, hook[0], hook[1], payload[0], payload[1]))
        seen.append((t, hook_found.x, hook_found.y, found.x, found.y))
    seen, true = np.array(seen), np.array(true)
    fits = [measure_modes(s[:, 0], s[:, 1:].T, modes, plan.measure_start, plan.measure_end)
            for s in (seen, true)]
    return fits[0], fits[1], seen, true
