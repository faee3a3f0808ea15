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
The self-tuner's logic: move detection, records, retune decisions, scheduling (no ROS).

:mod:`input_shaper_ros.tuner_node` is the adapter; it feeds samples in and
carries the decisions out (a ``set_parameters_atomically`` call on the
shaper node). Everything is timed by the samples' stamps, so the logic runs
the same on the wall clock, on simulated time and in a test.

What it does
------------
* **Moves.** An axis acceleration (from the reported velocities of the
  bridge and trolley) above ``accel_threshold`` starts a *record*, which
  begins ``lead_in_s`` earlier (the settled payload pins the initial swing)
  and ends once the axes have been steady for ``settle_s`` plus
  ``tail_periods`` swing periods (of the shaper's frequency). Motion that
  resumes before then extends the record: the grey-box model takes any
  axis motion. A record longer than ``max_record_s`` is closed at once.
* **Identification** (:func:`input_shaper_ros.identification.identify_swing`)
  of every record; a refusal (its one-line reason) never retunes.
* **Retune from the estimate** (mode ``identify`` or ``both``): when it
  differs from the shaper's frequency by more than ``retune_threshold``
  (relative) and by more than three standard deviations, or its damping
  ratio by more than ``damping_threshold``. A damping ratio is applied only
  when it is at least ``damping_threshold`` and three standard deviations.
* **Schedule** (mode ``schedule`` or ``both``): every accepted estimate
  refines the length model (:class:`~input_shaper_ros.identification.LengthModel`);
  when the cable length changes (a hoist, or a new length) so that the
  model's frequency changes by more than ``schedule_threshold`` since the
  last retune, the shaper is retuned to the model's frequency.
* At most ``max_retune_rate_hz`` retunes per second, one in flight at a time.
"""
from collections import deque
from dataclasses import dataclass
import math

import numpy as np

from .identification import IdentificationError, IdentificationLimits, identify_swing, LengthModel
from .parameter_table import Param, ParameterTable, show

__all__ = ['MODES', 'TUNER_PARAMETERS', 'TunerSettings', 'settings_from_values',
           'RecordOutcome', 'RetuneRequest', 'SelfTuner']

#: ``mode`` values.
MODES = ('off', 'identify', 'schedule', 'both')


def _check_band(name, value):
    if len(value) != 2 or not all(map(math.isfinite, value)) or not 0.0 < value[0] < value[1]:
        return None, f'{name} must be [low, high] with 0 < low < high, got {show(value)}'
    return value, None


TUNER_PARAMETERS = ParameterTable((
    # Dynamically typed: YAML reads a bare ``off`` (``-p mode:=off``) as false.
    Param('mode', 'both', "off: nothing; identify: retune from each move's estimate; "
          'schedule: retune from the cable-length model; both', kind='any', choices=MODES,
          aliases=((False, 'off'),)),
    Param('target_node', '/input_shaper', 'Shaper node to retune (a relative name is in this '
          "node's namespace)", kind='string', start_only=True),
    Param('retune_threshold', 0.02, 'Relative frequency change that makes an estimate retune',
          0.0, 1.0),
    Param('schedule_threshold', 0.005, "Relative change of the length model's frequency that "
          'makes a scheduled retune', 0.0, 1.0),
    Param('max_retune_rate_hz', 2.0, "Most retunes per second (of the stamps' clock)",
          0.01, 100.0),
    Param('damping_threshold', 0.01, 'Least damping ratio applied to the shaper (below: 0); '
          'also the change of damping that retunes', 0.0, 0.5),
    Param('length_offset_m', 0.0, 'Length-model offset l0 before any estimate, m '
          '(hook, rigging, payload centre below the cable length)', -1.0, 5.0),
    Param('lead_in_s', 1.0, 'Record kept from before a move starts, s', 0.0, 10.0),
    Param('settle_s', 0.4, "Steady axes before the record's tail starts, s", 0.0, 10.0),
    Param('tail_periods', 2.0, 'Record after the axes settle, swing periods', 0.5, 20.0),
    Param('max_record_s', 30.0, 'Longest record, s', 2.0, 600.0),
    Param('accel_threshold', 0.02, 'Axis acceleration that marks a move, m/s^2', 1e-4, 10.0),
    Param('frequency_range_hz', [0.2, 2.0], 'Frequencies searched, [low, high] Hz',
          kind='double_array', check=_check_band),
    Param('max_frequency_std', 0.005, 'Largest relative standard deviation of an accepted '
          'estimate', 1e-4, 0.1),
    Param('bridge_joint', 'bridge', 'joint_states name of the bridge axis (camera x)',
          kind='string', start_only=True),
    Param('trolley_joint', 'trolley', 'joint_states name of the trolley axis (camera y)',
          kind='string', start_only=True),
    Param('hoist_joint', 'hoist', 'joint_states name of the hoist (cable length, m)',
          kind='string', start_only=True),
    Param('diagnostics_period_s', 1.0, 'Period of /diagnostics, s (steady clock)', 0.05, 60.0,
          start_only=True),
), ints_as_doubles=True)

_DEFAULT = TUNER_PARAMETERS.defaults()


@dataclass(frozen=True)
class TunerSettings:
    """The tuner's settings: the rows of :data:`TUNER_PARAMETERS` that change while it runs."""

    mode: str = _DEFAULT['mode']
    retune_threshold: float = _DEFAULT['retune_threshold']
    schedule_threshold: float = _DEFAULT['schedule_threshold']
    max_retune_rate_hz: float = _DEFAULT['max_retune_rate_hz']
    damping_threshold: float = _DEFAULT['damping_threshold']
    length_offset_m: float = _DEFAULT['length_offset_m']
    lead_in_s: float = _DEFAULT['lead_in_s']
    settle_s: float = _DEFAULT['settle_s']
    tail_periods: float = _DEFAULT['tail_periods']
    max_record_s: float = _DEFAULT['max_record_s']
    accel_threshold: float = _DEFAULT['accel_threshold']
    frequency_range_hz: tuple = tuple(_DEFAULT['frequency_range_hz'])
    max_frequency_std: float = _DEFAULT['max_frequency_std']

    @property
    def identifies(self):
        return self.mode in ('identify', 'both')

    @property
    def schedules(self):
        return self.mode in ('schedule', 'both')

    def limits(self):
        return IdentificationLimits(f_range_hz=tuple(self.frequency_range_hz),
                                    max_frequency_std=self.max_frequency_std)


def settings_from_values(values, base=TunerSettings()):
    """
    Return `base` with `values` ({parameter name: value}) applied; ValueError with a reason.

    Each value is checked by :data:`TUNER_PARAMETERS` (so the rules hold
    without ROS descriptors); names that are not settings (the start-only
    ones, ``use_sim_time``) are ignored.
    """
    changes = {}
    for name, value in values.items():
        if name not in TunerSettings.__dataclass_fields__:
            continue
        value, reason = TUNER_PARAMETERS.check(name, value)
        if reason:
            raise ValueError(reason)
        changes[name] = tuple(value) if isinstance(value, list) else value
    return TunerSettings(**{**base.__dict__, **changes})


@dataclass(frozen=True)
class RecordOutcome:
    """One closed record: its window, and the estimate or the refusal."""

    start: float
    end: float
    estimate: object            # SwingEstimate or None
    reason: str                 # '' when identified


@dataclass(frozen=True)
class RetuneRequest:
    """Set the shaper to this frequency (and damping ratio, unless None)."""

    frequency_hz: float
    damping_ratio: object
    why: str

    def parameters(self):
        """``{name: value}`` for the shaper node's ``set_parameters_atomically``."""
        p = {'shaper.frequency_hz': float(self.frequency_hz)}
        if self.damping_ratio is not None:
            p['shaper.damping_ratio'] = float(self.damping_ratio)
        return p


class SelfTuner:
    """
    Samples in, decisions out. See the module docstring.

    Feed it with :meth:`add_frame` (camera: payload displacement from the
    trolley), :meth:`add_axes` (bridge and trolley positions and velocities,
    cable length) and :meth:`set_shaper` (the shaper's parameters as they
    change); collect :meth:`step`'s outcomes; report each retune's end with
    :meth:`retune_done`.
    """

    _KEEP_S = 10.0      # samples kept beyond the longest record, s

    def __init__(self, settings=TunerSettings()):
        self.settings = settings
        self.model = LengthModel(prior_offset_m=settings.length_offset_m)
        self.frames = deque()            # (t, x, y)
        self.axes = deque()              # (t, bridge, trolley, length)
        self.shaper = None               # (frequency_hz, damping_ratio) of the target
        self.now = -math.inf             # newest axis stamp
        self._prev = None                # (t, v_bridge, v_trolley) of the last finite sample
        self.move_start = None           # record open since this stamp (the move's start)
        self.last_change = None
        self.pending = None              # RetuneRequest in flight
        self.last_retune_t = -math.inf
        self.reference_length = None     # cable length at the last retune
        self.waiting = None              # identified RetuneRequest held by the rate limit
        self.stats = dict.fromkeys(('records', 'identified', 'refused', 'retunes_requested',
                                    'retunes_done', 'retunes_failed'), 0)
        self.last_estimate = None
        self.last_refusal = ''
        self.last_retune_error = ''

    # ------------------------------------------------------------ inputs
    def update_settings(self, values):
        """Apply parameter values; ValueError (reason) and nothing changed if bad."""
        new = settings_from_values(values, self.settings)
        if new.length_offset_m != self.settings.length_offset_m:
            self.model.prior_offset_m = new.length_offset_m
        self.settings = new

    def set_shaper(self, frequency_hz=None, damping_ratio=None):
        """Set the target shaper's frequency and/or damping ratio as it now is."""
        f, z = self.shaper if self.shaper is not None else (None, 0.0)
        if frequency_hz is not None:
            f = float(frequency_hz)
        if damping_ratio is not None:
            z = float(damping_ratio)
        self.shaper = None if f is None else (f, z)

    def add_frame(self, t, x, y):
        """Take a tracked camera frame (stamp s, payload x, y from the trolley, m); NaN is kept."""
        self.frames.append((float(t), float(x), float(y)))

    def add_axes(self, t, bridge, trolley, length, v_bridge=math.nan, v_trolley=math.nan):
        """Axis positions (m), cable length (m) and velocities (m/s; NaN: from positions)."""
        t = float(t)
        if not math.isfinite(t) or t <= self.now:
            return          # out of order: ignored (the record keeps its order)
        sample = (t, float(bridge), float(trolley), float(length))
        if not (math.isfinite(v_bridge) and math.isfinite(v_trolley)) and self.axes:
            t0, b0, tr0, _ = self.axes[-1]
            v_bridge, v_trolley = (sample[1] - b0) / (t - t0), (sample[2] - tr0) / (t - t0)
        self.axes.append(sample)
        self.now = t
        v = (float(v_bridge), float(v_trolley))
        if all(math.isfinite(c) for c in sample + v):
            if self._prev is not None:
                dt = t - self._prev[0]
                accel = max(abs(v[0] - self._prev[1]), abs(v[1] - self._prev[2])) / dt
                if accel > self.settings.accel_threshold and self.settings.mode != 'off':
                    if self.move_start is None:
                        self.move_start = self._prev[0]
                    self.last_change = t
            self._prev = (t, v[0], v[1])

    def retune_done(self, ok, reason=''):
        """Mark the retune in flight as ended (accepted, or refused with `reason`)."""
        req, self.pending = self.pending, None
        if req is None:
            return
        if ok:
            self.stats['retunes_done'] += 1
            f, z = req.frequency_hz, req.damping_ratio
            self.set_shaper(f, z)
        else:
            self.stats['retunes_failed'] += 1
            self.last_retune_error = reason

    # ----------------------------------------------------------- decisions
    def _tail_s(self):
        # Periods of the slower of the shaper's frequency and the length
        # model's: the crane may swing well below what the shaper assumes.
        guesses = [] if self.shaper is None else [self.shaper[0]]
        length = self._length_now()
        if length is not None:
            try:
                guesses.append(self.model.frequency_hz(length))
            except ValueError:
                pass
        f = max(min(guesses) if guesses else self.settings.frequency_range_hz[0],
                self.settings.frequency_range_hz[0])
        return self.settings.settle_s + self.settings.tail_periods / f

    def _record_end(self):
        """Stamp where the open record ends, once the axes are past it (else None)."""
        if self.move_start is None:
            return None
        # A fixed stamp either way, so that lagging frames can catch up with it.
        end = min(self.last_change + self._tail_s(),
                  self.move_start + self.settings.max_record_s)
        return end if self.now >= end else None

    def step(self):
        """Decisions due now: a list of RecordOutcome and RetuneRequest."""
        out = []
        end = self._record_end()
        if end is not None and self._frames_in(end):
            outcome = self._close(end)
            out.append(outcome)
            if outcome.estimate is not None and self.settings.identifies:
                self.waiting = self._decide(outcome.estimate)
        self._prune()
        if self.pending is None and self.now - self.last_retune_t >= \
                1.0 / self.settings.max_retune_rate_hz and self.settings.mode != 'off':
            req, self.waiting = (self.waiting, None) if self.waiting else (self._schedule(), None)
            if req is not None:
                self.pending = req
                self.last_retune_t = self.now
                self.reference_length = self._length_now()
                self.stats['retunes_requested'] += 1
                out.append(req)
        return out

    def _frames_in(self, end):
        # The tracker lags the encoders: wait for the frames up to `end`,
        # but not for ever (lost frames are the identification's to refuse).
        return (self.frames and self.frames[-1][0] >= end - 1e-6) or self.now >= end + 1.0

    def _close(self, end):
        start = self.move_start - self.settings.lead_in_s
        self.move_start = self.last_change = None
        self.stats['records'] += 1
        frames = np.array([f for f in self.frames if start <= f[0] <= end]).reshape(-1, 3)
        axes = np.array([a for a in self.axes if start - 0.5 <= a[0] <= end + 0.5]).reshape(-1, 4)
        inside = (axes[:, 0] >= start) & (axes[:, 0] <= end)
        limits = self.settings.limits()
        try:
            # A record the camera saw only in part is missing frames too.
            if len(frames) and (frames[0][0] - start > limits.max_gap_s
                                or end - frames[-1][0] > limits.max_gap_s):
                raise IdentificationError(
                    f'camera frames cover only {frames[0][0]:.2f}-{frames[-1][0]:.2f} s of the '
                    f'record {start:.2f}-{end:.2f} s')
            guess = None
            lengths = axes[inside, 3]
            if lengths.size and np.all(np.isfinite(lengths)) and lengths.mean() > 0:
                try:
                    guess = self.model.frequency_hz(float(lengths.mean()))
                except ValueError:
                    guess = None
            est = identify_swing(frames[:, 0], frames[:, 1:], axes[:, 0], axes[:, 1:3],
                                 lengths, limits=limits, frequency_guess_hz=guess)
        except IdentificationError as exc:
            self.stats['refused'] += 1
            self.last_refusal = str(exc)
            return RecordOutcome(start, end, None, str(exc))
        self.stats['identified'] += 1
        self.last_estimate = est
        self.model.add(est.cable_length_m, est.frequency_hz, est.frequency_std_hz)
        return RecordOutcome(start, end, est, '')

    def _decide(self, est):
        """Return a RetuneRequest for an accepted estimate, None if the shaper is close enough."""
        s = self.settings
        zeta = est.damping_ratio if (est.damping_ratio >= s.damping_threshold
                                     and est.damping_ratio > 3.0 * est.damping_std) else 0.0
        if self.shaper is not None:
            f_now, z_now = self.shaper
            df = abs(est.frequency_hz - f_now)
            if not ((df > s.retune_threshold * f_now and df > 3.0 * est.frequency_std_hz)
                    or abs(zeta - z_now) > s.damping_threshold):
                return None
        return RetuneRequest(est.frequency_hz, zeta,
                             f'identified {est.frequency_hz:.4f} +- {est.frequency_std_hz:.4f} '
                             f'Hz, damping {est.damping_ratio:.3f}')

    def _length_now(self):
        for t, *_, length in reversed(self.axes):
            if math.isfinite(length) and length > 0:
                return length
        return None

    def _schedule(self):
        """Return a RetuneRequest from the length model if the cable length has moved it enough."""
        s = self.settings
        length = self._length_now()
        if not s.schedules or length is None or self.shaper is None:
            return None
        ref = self.reference_length if self.reference_length is not None else length
        if self.reference_length is None:
            self.reference_length = length
        try:
            f_ref, f_new = self.model.frequency_hz(ref), self.model.frequency_hz(length)
        except ValueError:
            return None
        if abs(f_new - f_ref) <= s.schedule_threshold * f_ref \
                or abs(f_new - self.shaper[0]) <= s.schedule_threshold * self.shaper[0]:
            return None
        return RetuneRequest(f_new, None, f'scheduled for a {length:.3f} m cable')

    def _prune(self):
        horizon = self.now - self.settings.max_record_s - self.settings.lead_in_s - self._KEEP_S
        if self.move_start is not None:
            horizon = min(horizon, self.move_start - self.settings.lead_in_s - 1.0)
        for buf in (self.frames, self.axes):
            while buf and buf[0][0] < horizon:
                buf.popleft()

    def status(self):
        """Key facts for diagnostics: {name: str}."""
        est = self.last_estimate
        l0, l0_std = self.model.offset()
        return {
            'mode': self.settings.mode,
            'state': 'recording' if self.move_start is not None else 'idle',
            'shaper_frequency_hz': '' if self.shaper is None else f'{self.shaper[0]:.6f}',
            'shaper_damping_ratio': '' if self.shaper is None else f'{self.shaper[1]:.6f}',
            'last_estimate_hz': '' if est is None else f'{est.frequency_hz:.6f}',
            'last_estimate_std_hz': '' if est is None else f'{est.frequency_std_hz:.6f}',
            'last_damping_ratio': '' if est is None else f'{est.damping_ratio:.6f}',
            'last_refusal': self.last_refusal,
            'last_retune_error': self.last_retune_error,
            'retune_pending': str(self.pending is not None).lower(),
            'length_offset_m': f'{l0:.6f}',
            'length_offset_std_m': f'{l0_std:.6f}',
            'length_model_points': str(len(self.model)),
            **{k: str(v) for k, v in self.stats.items()},
        }
