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
The crane experiment's move: one bridge velocity step with the planned shaper, checked.

On the rig's trajectory interface the move is a planner's point-to-point
trajectory instead (:func:`checked_trajectory_move`), shaped whole by the
node and followed by the crane.

Every move is checked against its plan: the crane reports on
``sim/executed`` each command change it applied (with its sim time) and the
event ticks it ticked, and the move is kept only if these are exactly the
planned shaper's command (:func:`crane_sim.analysis.planned_commands`): each
level at its impulse time, nothing else. A move that did not run as planned
is refused (:class:`~crane_sim.analysis.MoveRefused`), run once more after a
reset, and a second refusal stops the experiment with a one-line error.

Runs on a started :class:`crane_sim.rig.Rig`, through its public API.
"""
import numpy as np

from .analysis import (ExperimentError, measure_residual, MoveRefused, plan_move,
                       planned_commands)
from .modes import measure_modes, mode_frequencies_hz

__all__ = ['checked_move', 'checked_trajectory_move', 'is_planned', 'planned_trajectory',
           'TRAJECTORY_ACCELERATION', 'TRAJECTORY_SETTLE_S']

#: A planned move's acceleration, m/s^2 (0.15 s to the experiment's 0.15 m/s).
TRAJECTORY_ACCELERATION = 1.0
#: Settling after a shaped trajectory before the swing is measured, s: the
#: crane's position loop (3 1/s) and servo bring the bridge onto its last point.
TRAJECTORY_SETTLE_S = 1.0


def is_planned(shaper, planned):
    """Whether `shaper` (times, amplitudes) is `planned` (None: nothing planned, any shaper)."""
    if shaper is None or planned is None:
        return shaper is not None and planned is None
    return all(len(a) == len(b) and np.allclose(a, b, rtol=0.0, atol=1e-9)
               for a, b in zip(shaper, planned))


def _retried(move, rig, length, *args):
    """Run `move`; once more after a reset if the crane did not run it as planned."""
    try:
        return move(rig, length, *args)
    except MoveRefused as exc:
        rig.log(f'crane-experiment: move at L = {length:g} m refused, once more: {exc}')
        rig.refused_moves += 1
    rig.reset_crane()
    try:
        return move(rig, length, *args)
    except MoveRefused as exc:
        raise ExperimentError(f'a move at L = {length:g} m was refused twice: {exc}') \
            from None


def checked_move(rig, length, periods=1.5, whole=False):
    """
    One checked move with the planned shaper; returns (residual swing m, fit, samples).

    The camera runs over the fit window only, or from the step on if `whole`.

    Moves alternate between starting (0 -> v) and stopping (v -> 0) the
    bridge: after a reset the payload is at rest relative to the coasting
    trolley, so a stop is a start mirrored (the servo is linear) and no
    unobserved return move is needed.

    A move the crane reports it did not run as planned
    (:meth:`~crane_sim.rig.Rig.why_not_as_planned`) is refused: the crane is
    reset and the move made once more; a second refusal raises
    :class:`ExperimentError`.
    """
    return _retried(_move_once, rig, length, periods, whole)


def _move_once(rig, length, periods, whole):
    if not is_planned(rig.active, rig.planned):
        raise MoveRefused("the shaper node's ~/active_shaper is not the planned shaper")
    times, amps = rig.active
    t0 = rig.t_clock
    modes = mode_frequencies_hz(length, rig.rigging_length, rig.hook_mass,
                                rig.payload_mass)
    plan = plan_move(times[-1], length, periods, frequency_hz=modes[0])
    old, new = rig.level, (0.0 if rig.level else rig.velocity)
    del rig.reports[:]             # every report since the last move's end was seen
    planned = planned_commands(t0, amps, times, old, new)
    rig.command(new, old + amps[0] * (new - old))
    rig.level = new
    # t0 itself is a barrier: the crane starts only once it holds the pass-through;
    # it waits at each later impulse that changes the command.
    events = [t for t, _ in planned]
    rig.samples, rig.hook_samples = [], []
    start, end = t0 + plan.measure_start, t0 + plan.measure_end
    rig.run_observed(t0, end, camera_from=t0 if whole else start, events=events)
    measured = _residual(rig, plan, modes, start, end)
    # Let the shaper see the last tick before the next input (it stamps it so).
    rig.run_to_end(answer=True)
    why = rig.why_not_as_planned(planned, events, t0)
    if why:
        raise MoveRefused(why)
    return measured


def _residual(rig, plan, modes, start, end):
    """(residual swing m, fit, frames) from the frames tracked between `start` and `end`."""
    data = np.array(rig.samples) if rig.samples else np.zeros((0, 3))
    expected = int(plan.window * rig.camera_rate_hz)
    if len(data) < 0.8 * expected:
        rig.check_nodes()         # a dead tracker or crane, named
        raise ExperimentError(f'the tracker gave {len(data)} of ~{expected} frames')
    if len(modes) == 1:
        amp, fit = measure_residual(data[:, 0], data[:, 1], data[:, 2], start, end)
    else:
        fit = _measure_modes(rig, data, modes, start, end)
        amp = fit.amplitude
    return amp, fit, len(data)


def planned_trajectory(x0, distance, speed, acceleration):
    """
    Return a planner's point-to-point move: its corners' (times s, positions m, velocities m/s).

    A trapezoidal velocity: `acceleration` up to `speed`, a cruise, the same
    deceleration, from `x0` over `distance` (at least the ramps' length).
    With positions and velocities at the corners, joint_trajectory_controller's
    cubic between them is the trapezoid exactly (a parabola is a cubic).
    """
    ramp_s = speed / acceleration
    cruise_s = distance / speed - ramp_s
    if cruise_s < 0.0:
        raise ExperimentError(f'a {distance:g} m move is shorter than its ramps at '
                              f'{speed:g} m/s and {acceleration:g} m/s^2')
    ramp_m = 0.5 * speed * ramp_s
    times = [0.0, ramp_s, ramp_s + cruise_s, 2.0 * ramp_s + cruise_s]
    positions = [x0, x0 + ramp_m, x0 + distance - ramp_m, x0 + distance]
    return times, positions, [0.0, speed, speed, 0.0]


def checked_trajectory_move(rig, length, periods=1.5, whole=False):
    """
    One planned point-to-point bridge move, shaped whole; returns (residual m, fit, samples).

    The move (:func:`planned_trajectory`, at the rig's speed and
    :data:`TRAJECTORY_ACCELERATION`) decelerates 1.5 first-mode periods after
    it starts accelerating, so the two ramps' swings add. The shaper node
    shapes it whole; the crane follows the shaped trajectory; the camera
    measures the swing from :data:`TRAJECTORY_SETTLE_S` after its end. A
    move is refused (and run once more, as :func:`checked_move`) if the
    shaper is not the planned one, or the crane did not end on the last
    point.
    """
    return _retried(_trajectory_move_once, rig, length, periods, whole)


def _trajectory_move_once(rig, length, periods, whole):
    if not is_planned(rig.active, rig.planned):
        raise MoveRefused("the shaper node's ~/active_shaper is not the planned shaper")
    times, _ = rig.active
    modes = mode_frequencies_hz(length, rig.rigging_length, rig.hook_mass, rig.payload_mass)
    x0, speed = rig.bridge[0], rig.velocity
    distance = speed * (1.5 / modes[0])
    traj = planned_trajectory(x0, distance, speed, TRAJECTORY_ACCELERATION)
    t0 = rig.t_clock
    del rig.reports[:]
    shaped_s = rig.send_trajectory(t0, *traj)
    if abs(shaped_s - (traj[0][-1] + times[-1])) > 1e-6:
        raise MoveRefused(f'the shaped trajectory lasts {shaped_s:.6f} s, not the move '
                          f'and the shaper: {traj[0][-1] + times[-1]:.6f} s')
    plan = plan_move(shaped_s, length, periods, settle=TRAJECTORY_SETTLE_S,
                     frequency_hz=modes[0])
    rig.samples, rig.hook_samples = [], []
    start, end = t0 + plan.measure_start, t0 + plan.measure_end
    # t0 is a barrier: the crane starts once it holds the shaped trajectory.
    rig.run_observed(t0, end, camera_from=t0 if whole else start, events=[t0])
    measured = _residual(rig, plan, modes, start, end)
    rig.run_to_end()
    if abs(rig.bridge[0] - traj[1][-1]) > 1e-4:
        raise MoveRefused(f'the crane ended at {rig.bridge[0]:.6f} m, not on the last point '
                          f'{traj[1][-1]:.6f} m')
    return measured


def _measure_modes(rig, data, modes, start, end):
    """Both modes' residuals from the frames where the camera saw hook and payload."""
    hook = {round(t, 6): (x, y) for t, x, y in rig.hook_samples}
    rows = [(t, x, y) + hook[round(t, 6)] for t, x, y in data if round(t, 6) in hook]
    if len(rows) < 0.8 * len(data):
        raise ExperimentError(f'the tracker saw the hook in {len(rows)} of {len(data)} '
                              f'frames; the double pendulum needs both')
    both = np.array(rows)
    return measure_modes(both[:, 0], both[:, 1:].T, modes, start, end)
