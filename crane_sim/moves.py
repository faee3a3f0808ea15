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

__all__ = ['checked_move', 'is_planned']


def is_planned(shaper, planned):
    """Whether `shaper` (times, amplitudes) is `planned` (None: nothing planned, any shaper)."""
    if shaper is None or planned is None:
        return shaper is not None and planned is None
    return all(len(a) == len(b) and np.allclose(a, b, rtol=0.0, atol=1e-9)
               for a, b in zip(shaper, planned))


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
    try:
        return _move_once(rig, length, periods, whole)
    except MoveRefused as exc:
        rig.log(f'crane-experiment: move at L = {length:g} m refused, once more: {exc}')
        rig.refused_moves += 1
    rig.reset_crane()
    try:
        return _move_once(rig, length, periods, whole)
    except MoveRefused as exc:
        raise ExperimentError(f'a move at L = {length:g} m was refused twice: {exc}') \
            from None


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
    # Let the shaper see the last tick before the next input (it stamps it so).
    rig.run_to_end(answer=True)
    why = rig.why_not_as_planned(planned, events, t0)
    if why:
        raise MoveRefused(why)
    return amp, fit, len(data)


def _measure_modes(rig, data, modes, start, end):
    """Both modes' residuals from the frames where the camera saw hook and payload."""
    hook = {round(t, 6): (x, y) for t, x, y in rig.hook_samples}
    rows = [(t, x, y) + hook[round(t, 6)] for t, x, y in data if round(t, 6) in hook]
    if len(rows) < 0.8 * len(data):
        raise ExperimentError(f'the tracker saw the hook in {len(rows)} of {len(data)} '
                              f'frames; the double pendulum needs both')
    both = np.array(rows)
    return measure_modes(both[:, 0], both[:, 1:].T, modes, start, end)
