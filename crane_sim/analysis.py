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
The crane experiment's pure analysis: no ROS, testable on its own.

Shaper specs as given on the command line and their designs, the timeline of
a move, the theoretical vibration (the paper's eq. (1) at the pendulum's
frequency), the residual swing measured from the tracked payload, the shaped
command a move must run (and the check of the crane's report against it), and
the JSON rows with their aggregation. The rig that runs the moves is
:mod:`crane_sim.rig`, the command line :mod:`crane_sim.experiment`.
"""
from dataclasses import dataclass
import math

from input_shaper_ros.pendulum import GRAVITY, natural_frequency_hz
from input_shaper_ros.shapers import DEFAULT_FREQUENCY_HZ
from input_shaper_ros.spec import MODE2_PREFIX, planned_shaper, ShaperSpec, SpecError
from input_shaper_ros.spec import parse_spec as _parse_spec
from input_shaper_ros.vibration import residual_vibration
import numpy as np

from .modes import residual_amplitude
from .simclock import COMMAND_TOLERANCE, NOW_TOLERANCE_S

__all__ = ['DESIGN_FREQUENCY_HZ', 'PAPER_SHAPERS', 'PAPER_LENGTHS', 'MOVE_VELOCITY',
           'UNSHAPED_PARAMETERS', 'LENGTH_RANGE_M', 'ExperimentError', 'MoveRefused',
           'check_length', 'ShaperSpec',
           'parse_spec', 'MovePlan', 'plan_move', 'theoretical_vibration',
           'MODE2_PREFIX', 'planned_shaper',
           'measure_residual', 'planned_commands', 'check_executed', 'result_row',
           'aggregate', 'max_deviation']

#: The paper's design point: 0.74 Hz, zero damping (L ~ 0.454 m).
DESIGN_FREQUENCY_HZ = DEFAULT_FREQUENCY_HZ

#: The eight shapers of the paper's figures 12-17 (SI family at I(5 %) = 0.5).
PAPER_SHAPERS = ('um_zv', 'um_zvd', 'um_ei', 'um_2hump_ei', 'um_si',
                 'sna_si:negative_amplitude=0.25,insensitivity=0.5',
                 'sna_si:negative_amplitude=0.5,insensitivity=0.5',
                 'sna_si:negative_amplitude=0.75,insensitivity=0.5')

#: Ten cable lengths over the paper's 0.38-1.57 m.
PAPER_LENGTHS = tuple(float(x) for x in np.round(np.linspace(0.38, 1.57, 10), 3))

#: Bridge velocity of every move, m/s: a 3-5 deg unshaped swing, linear range.
MOVE_VELOCITY = 0.15


# Near-identity design for the unshaped references: a ZV shaper at 50 Hz has
# its two half impulses 10 ms apart, which changes a 0.4-0.8 Hz swing by
# under 0.04 % (cos(pi f 0.01)), while keeping the same shaper node in the loop.
UNSHAPED_PARAMETERS = {'shaper.method': 'zv', 'shaper.frequency_hz': 50.0,
                       'shaper.damping_ratio': 0.0}


class ExperimentError(ValueError):
    """A bad request or a failed run; the message is one line."""


class MoveRefused(ExperimentError):
    """A move that did not run as planned (the crane's report differs); one line."""


#: Cable lengths the experiment and the demo accept, m.
LENGTH_RANGE_M = (0.2, 2.0)


def check_length(length):
    """`length` as a float, or :class:`ExperimentError` if outside :data:`LENGTH_RANGE_M`."""
    low, high = LENGTH_RANGE_M
    if not (math.isfinite(length) and low <= length <= high):
        raise ExperimentError(f'cable length {length:g} m is outside {low:g}-{high:g} m')
    return float(length)


def check_rigging(rigging_length, hook_mass, payload_mass):
    """Raise ExperimentError unless the rigging (m, 0 = none) and the masses (kg) are in range."""
    if not (math.isfinite(rigging_length) and 0.0 <= rigging_length <= 1.0):
        raise ExperimentError(f'rigging length {rigging_length:g} m is outside 0-1 m')
    for name, mass in (('hook', hook_mass), ('payload', payload_mass)):
        if not (math.isfinite(mass) and 0.01 <= mass <= 1000.0):
            raise ExperimentError(f'{name} mass {mass:g} kg is outside 0.01-1000 kg')


def parse_spec(text):
    """:func:`input_shaper_ros.spec.parse_spec`, its errors as :class:`ExperimentError`."""
    try:
        return _parse_spec(text)
    except SpecError as exc:
        raise ExperimentError(str(exc)) from None


@dataclass(frozen=True)
class MovePlan:
    """Timeline of one move, seconds from the step's arrival at the shaper."""

    duration: float          # last impulse
    settle: float            # servo settling after the last impulse
    window: float            # residual-swing fit window

    @property
    def measure_start(self):
        return self.duration + self.settle

    @property
    def measure_end(self):
        return self.measure_start + self.window


def plan_move(shaper_duration, length, periods=1.5, settle=0.4, g=GRAVITY, frequency_hz=None):
    """
    Return the move's timeline: shaped command, servo settling, `periods` swing periods.

    The period is the pendulum's of `length`, or 1 / `frequency_hz` (a double
    pendulum's first mode).
    """
    period = 1.0 / (natural_frequency_hz(length, g) if frequency_hz is None else frequency_hz)
    return MovePlan(float(shaper_duration), float(settle), float(periods * period))


def theoretical_vibration(shaper, length, design_frequency_hz=DESIGN_FREQUENCY_HZ, g=GRAVITY,
                          frequency_hz=None):
    """
    Return (normalized frequency, V in percent) of `shaper` on a pendulum of `length`.

    At `frequency_hz` instead if given (a double pendulum's mode): eq. (1).
    """
    f = natural_frequency_hz(length, g) if frequency_hz is None else float(frequency_hz)
    # The simulated crane is undamped, as the paper's design assumes.
    v = residual_vibration(shaper.amplitudes, shaper.times, 2.0 * math.pi * f, 0.0)
    return f / design_frequency_hz, 100.0 * float(v)


def measure_residual(times, x, y, start, end):
    """
    Residual swing amplitude (m) from tracker samples in [start, end].

    A sinusoid (frequency fitted too: camera data only) with an offset, per
    axis, by :func:`crane_sim.tracker.residual_amplitude`; returns the peak
    displacement (the fitted ellipse's semi-major axis).
    """
    fit = residual_amplitude(times, x, y, start_time=start, end_time=end,
                             f_range_hz=(0.2, 2.0))
    return fit.amplitude, fit


def planned_commands(t0, amplitudes, times, old, new):
    """
    Return the shaped command of a step `old` -> `new` at `t0`: [(time s, level)] per change.

    The shaper's output after impulse i is ``old + (A_0 + ... + A_i) (new - old)``
    from ``t0 + t_i`` on (eq. (1)'s impulse train applied to a step); an
    impulse that leaves the level unchanged (within the crane's
    ``COMMAND_TOLERANCE``) is no change.
    """
    out, level = [], float(old)
    for t, a_sum in zip(times, np.cumsum(amplitudes)):
        value = float(old + a_sum * (new - old))
        if abs(value - level) > COMMAND_TOLERANCE:
            out.append((float(t0 + t), value))
            level = value
    return out


def check_executed(planned, applied, events, ticked, late=(), time_tol=NOW_TOLERANCE_S,
                   value_tol=COMMAND_TOLERANCE):
    """
    '' if the crane ran the move as planned, else a one-line reason.

    Parameters
    ----------
    planned : list of (float, float)
        :func:`planned_commands`: (sim time, bridge command) of each change.
    applied : list of (float, float, float, float)
        The crane's report: (sim time, bridge, trolley, hoist command) of each
        change it applied over the move, in order.
    events, ticked : list of float
        Event ticks planned (those after the move's start) and those the crane ticked.
    late : list of float
        Event ticks at which the crane's wait for a new command timed out.
    time_tol, value_tol : float
        How far an applied change's sim time (s) and command may be from the plan.

    """
    def show(rows):
        return '[' + ', '.join(f'({r[0]:.6f}, {r[1]:.6g})' for r in rows[:12]) + \
            (', ...' if len(rows) > 12 else '') + ']'
    why = ''
    if len(applied) != len(planned):
        why = f'the crane applied {len(applied)} command changes, the plan has {len(planned)}'
    else:
        for (tp, vp), row in zip(planned, applied):
            t, vx, vy, vz = row
            if abs(t - tp) > time_tol or abs(vx - vp) > value_tol or abs(vy) > value_tol \
                    or abs(vz) > value_tol:
                why = (f'the crane applied {vx:.6g} m/s at t = {t:.6f} s, the plan '
                       f'{vp:.6g} m/s at {tp:.6f} s')
                break
    if not why and (len(ticked) != len(events) or any(
            abs(a - b) > time_tol for a, b in zip(ticked, events))):
        why = f'the crane ticked events {[round(e, 6) for e in ticked]}, the plan ' \
              f'{[round(e, 6) for e in events]}'
    if why:
        why += f' (applied {show(applied)}, planned {show(planned)}'
        why += f', late events {[round(e, 6) for e in late]})' if late else ')'
    return why


def result_row(spec, length, trial, amplitude, reference, frequencies_hz=None,
               second=None):
    """
    Return the JSON row of one shaped move: measured next to theoretical vibration.

    Parameters
    ----------
    spec : ShaperSpec
        The shaper of the move.
    length : float
        Cable length, m.
    trial : int
        1-based trial number.
    amplitude, reference : float
        Residual swing (first mode) of this move and mean of the unshaped
        moves at `length`, m.
    frequencies_hz : tuple of float, optional
        The crane's mode frequencies (:func:`mode_frequencies_hz`); default
        the simple pendulum's of `length`.
    second : (float, float), optional
        A double pendulum's second-mode residual of this move and of the
        unshaped moves, m: adds ``second_mode_frequency_hz``,
        ``measured_second_mode_vibration`` and ``theoretical_second_mode_vibration``.

    """
    f1 = frequencies_hz[0] if frequencies_hz else None
    nf, v_theory = theoretical_vibration(spec.shaper, length, frequency_hz=f1)
    row = {'shaper': spec.text, 'method': spec.method,
           'length_m': float(length), 'trial': int(trial),
           'normalized_frequency': float(nf),
           'measured_vibration': 100.0 * amplitude / reference,
           'theoretical_vibration': float(v_theory),
           'residual_swing_mm': 1000.0 * amplitude,
           'unshaped_swing_mm': 1000.0 * reference}
    if second is not None:
        f2 = frequencies_hz[1]
        row.update({'second_mode_frequency_hz': float(f2),
                    'measured_second_mode_vibration': 100.0 * second[0] / second[1],
                    'theoretical_second_mode_vibration': float(
                        theoretical_vibration(spec.shaper, length, frequency_hz=f2)[1]),
                    'second_mode_residual_mm': 1000.0 * second[0],
                    'second_mode_unshaped_mm': 1000.0 * second[1]})
    return row


def aggregate(rows):
    """
    Group rows by (shaper, length): mean, min, max of measured vibration.

    Rows of a double pendulum also give ``second_mean``, ``second_min``,
    ``second_max``, ``second_mode_frequency_hz`` and ``theoretical_second_mode_vibration``.
    """
    groups = {}
    for r in rows:
        groups.setdefault((r['shaper'], r['length_m']), []).append(r)
    out = []
    for (shaper, length), rs in groups.items():
        m = np.array([r['measured_vibration'] for r in rs])
        out.append({'shaper': shaper, 'method': rs[0]['method'], 'length_m': length,
                    'normalized_frequency': rs[0]['normalized_frequency'],
                    'theoretical_vibration': rs[0]['theoretical_vibration'],
                    'mean': float(m.mean()), 'min': float(m.min()), 'max': float(m.max()),
                    'trials': len(rs)})
        if 'measured_second_mode_vibration' in rs[0]:
            m2 = np.array([r['measured_second_mode_vibration'] for r in rs])
            out[-1].update({k: rs[0][k] for k in ('second_mode_frequency_hz',
                                                  'theoretical_second_mode_vibration')})
            out[-1].update({'second_mean': float(m2.mean()), 'second_min': float(m2.min()),
                            'second_max': float(m2.max())})
    return out


def max_deviation(rows):
    """{shaper: max |measured - theoretical|} in percentage points."""
    dev = {}
    for r in rows:
        d = abs(r['measured_vibration'] - r['theoretical_vibration'])
        dev[r['shaper']] = max(dev.get(r['shaper'], 0.0), d)
    return dev
