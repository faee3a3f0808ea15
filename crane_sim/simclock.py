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
How the simulated crane steps time: tick planning for the sim clock (no ROS).

Why event ticks
---------------
Under ``use_sim_time`` a node's time is the last ``/clock`` it received, so
a shaper can only change its output at a clock tick. On a uniform clock of
period ``h`` every impulse time is therefore rounded up to the grid: an
error of up to ``h`` *per impulse*. At 0.74 Hz, ``h = 10 ms`` is 2.7 deg of
phase, and a unity-magnitude shaper (impulses of +-1) then leaves up to
``sum |A_i| w h / 2`` ~ 10 percentage points of extra residual vibration;
keeping it under 1 point with a uniform clock needs ``h`` ~ 1 ms, i.e.
thousands of round trips per simulated second.

The crane instead ticks the clock on a coarse uniform grid (for liveness)
*plus* at exact event times, the moments ``t0 + t_i`` where the shaper's
output is due to change (a client such as :mod:`crane_sim.experiment` sends
them with the run-until time in a ``sim/schedule`` message). At an event
tick the crane stops and waits (wall-time bounded) until the new command
arrives, so it is applied at exactly the sim time the shaper computed it
for. Between events the shaper's output is constant, so the uniform ticks
need no waiting and the crane integrates as fast as it can. The result is
exact impulse timing (to 1 us) at a cost of one round trip per impulse.

Free-running mode (no schedule) is what a user gets by default: the clock
advances on the uniform grid at ``real_time_factor`` times real time.
"""
import math

__all__ = ['plan_ticks', 'tick_ns', 'EVENT_MARGIN_NS', 'MIN_TICK_GAP_S', 'NOW_TOLERANCE_S',
           'COMMAND_TOLERANCE', 'report_sections']

#: Event ticks are published this late (1 us) so that the shaper's
#: floating-point test ``tau + t_i <= now`` surely holds at the tick.
EVENT_MARGIN_NS = 1000

#: An event within this of the current time is the present, not a tick ahead.
NOW_TOLERANCE_S = 1e-6

#: A command within this (m/s) of the held one is the held one. The shaper
#: re-sums its running output now and then (every 1024 evaluations), which
#: changes the last bits of an unchanged level at some uniform tick; the
#: crane does not wait at uniform ticks, so that reply comes late, and taken
#: for a change it passed for the next event tick's command, which then
#: landed a tick late (a wrong impulse time, up to 100 % of the unshaped swing).
COMMAND_TOLERANCE = 1e-9

#: Uniform ticks less than this before an event tick are dropped: a periodic
#: timer (publish period <= this) must be due again at the event tick.
MIN_TICK_GAP_S = 0.002


def report_sections(dims, data):
    """
    Return the crane's ``sim/executed`` report as {label: values}; ``applied`` as rows of 4.

    `dims` are the message's ``layout.dim`` (label and size of each section,
    in order), `data` its values.
    """
    out, k = {}, 0
    for dim in dims:
        out[dim.label] = [float(v) for v in data[k:k + dim.size]]
        k += dim.size
    applied = out.get('applied', [])
    out['applied'] = [tuple(applied[i:i + 4]) for i in range(0, len(applied), 4)]
    out['run_until'] = out.get('run_until', [math.nan])[0]
    return out


def tick_ns(t, event=False):
    """Integer nanoseconds of sim time `t` for a Clock message (events rounded up)."""
    ns = math.ceil(t * 1e9 - 1e-3) if event else round(t * 1e9)
    return int(ns) + (EVENT_MARGIN_NS if event else 0)


def plan_ticks(t_now, run_until, grid_period, events=(), min_gap=MIN_TICK_GAP_S):
    """
    Clock ticks from `t_now` (exclusive) to `run_until` (inclusive).

    Parameters
    ----------
    t_now : float
        Current sim time, s.
    run_until : float
        Last tick, s (always included when > t_now).
    grid_period : float
        Period of the uniform ticks (on multiples of it), s; <= 0 for none.
    events : iterable of float
        Event times, s; those in (t_now, run_until] are included and flagged
        (one within 1 us of `t_now` is the present, not a tick).
    min_gap : float
        Uniform ticks less than this before an event tick are dropped.

    Returns
    -------
    list of (float, bool)
        Ascending ``(time, is_event)`` pairs.

    """
    if run_until <= t_now:
        return []
    ev = sorted({float(e) for e in events if t_now + NOW_TOLERANCE_S < e <= run_until})
    ticks = [(e, True) for e in ev]
    if grid_period > 0:
        k = math.floor(t_now / grid_period + 1e-9) + 1
        while k * grid_period < run_until - 1e-12:
            g = k * grid_period
            # Only a tick shortly *before* an event can stop its timer being due.
            if not any(0.0 <= e - g < min_gap for e in ev):
                ticks.append((g, False))
            k += 1
    if not ev or abs(run_until - ev[-1]) > 1e-12:
        ticks.append((float(run_until), False))
    ticks.sort()
    return ticks
