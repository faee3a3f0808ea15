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
The shaper node's ``/diagnostics`` report as keys and values (no ROS).

:func:`diagnostics` turns a :class:`Snapshot` (what the node reads under
its stream lock) into the two statuses the node publishes, ``shaper`` and
``inputs`` (and ``trajectory``), each a level, a message and ``(key, text)`` pairs; the node only
wraps them into messages.
"""
from dataclasses import dataclass

from .stamps import split_ns

__all__ = ['Snapshot', 'Status', 'diagnostics', 'describe', 'stream_state', 'travel_debt',
           'format_value', 'stamp_text']


@dataclass(frozen=True)
class Snapshot:
    """What one report shows, read together (the shaper, its count and its start agree)."""

    shaper: object              # the active Shaper
    request: object             # its ShaperRequest
    active_since_ns: int
    stats: dict                 # designs_accepted, designs_refused, *_rejected, clamped
    states: tuple               # (cmd_vel, joint_command): idle, live or stopping
    debts: tuple                # (cmd_vel, joint_command): travel owed per channel, m
    fault: str                  # the last refused input since the last report
    design_error: str
    designing: str
    worker_pid: object
    worker_restarts: int
    input_timeout_s: float
    publish_rate_hz: float
    enabled: bool = True
    trajectory: list = None     # [(key, value)] of the trajectory channel; None: none


@dataclass(frozen=True)
class Status:
    """One status: ``name`` (shaper, inputs, trajectory), WARN or not, message, values."""

    name: str
    warn: bool
    message: str
    values: list                # [(key, text)]


def format_value(value):
    """Plain text of a diagnostics value: floats as Python prints them (never np.float64(...))."""
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        value = value.tolist() if hasattr(value, 'tolist') else list(value)
        if isinstance(value, list):
            return '[' + ', '.join(format_value(v) for v in value) + ']'
    if isinstance(value, float) or type(value).__name__.startswith('float'):
        return repr(float(value))
    return str(value)


def stamp_text(ns):
    """`ns` as ``sec.nanosec`` (nine digits), exact."""
    sec, nanosec = split_ns(ns)
    return f'{sec}.{nanosec:09d}'


def describe(shaper):
    """One line on `shaper`: method, frequency, damping, impulses and duration."""
    return (f'{shaper.method} at {shaper.frequency_hz:g} Hz, damping {shaper.damping_ratio:g}: '
            f'{len(shaper.times)} impulses over {shaper.duration:.4f} s')


def stream_state(stream):
    """``idle``, ``live`` or ``stopping`` of a CommandStream (None: idle)."""
    if stream is None or not stream.active:
        return 'idle'
    return 'live' if stream.live else 'stopping'


def travel_debt(stream):
    """Return the travel `stream` still owes, per channel (m); [] for no stream."""
    return [] if stream is None else [float(v) for v in stream.travel.debt]


def diagnostics(snap):
    """Return ``[Status('shaper', ...), Status('inputs', ...)]`` of a :class:`Snapshot`."""
    s, req, second, stats = snap.shaper, snap.request.first, snap.request.second, snap.stats
    kv = [('method', req.method), ('frequency_hz', req.frequency_hz),
          ('damping_ratio', req.damping_ratio), ('vtol', req.vtol),
          ('insensitivity', req.insensitivity), ('band', req.band),
          ('negative_amplitude', req.negative_amplitude),
          ('mode2_method', second.method if second else 'none')]
    if second:
        kv += [('mode2_frequency_hz', second.frequency_hz),
               ('mode2_damping_ratio', second.damping_ratio), ('mode2_vtol', second.vtol),
               ('mode2_insensitivity', second.insensitivity), ('mode2_band', second.band),
               ('mode2_negative_amplitude', second.negative_amplitude)]
    kv += [('impulses', len(s.times)),
           ('duration_s', s.duration), ('amplitudes', list(s.amplitudes)),
           ('times', list(s.times)), ('designs_accepted', stats['designs_accepted']),
           ('active_since', stamp_text(snap.active_since_ns)),
           ('designs_refused', stats['designs_refused']),
           ('last_design_error', snap.design_error), ('designing', snap.designing),
           ('design_worker_pid', snap.worker_pid),
           ('design_worker_restarts', snap.worker_restarts)]
    kv.append(('enabled', snap.enabled))
    message = snap.design_error or describe(s)
    if not snap.enabled and not snap.design_error:
        message = 'bypass: the identity shaper (enabled false)'
    shaper = Status('shaper', bool(snap.design_error), message,
                    [(k, format_value(v)) for k, v in kv])
    kv = [('cmd_vel', snap.states[0]), ('joint_command', snap.states[1]),
          ('cmd_vel_rejected', stats['cmd_vel_rejected']),
          ('joint_command_rejected', stats['joint_command_rejected']),
          ('velocity_clamped', stats['clamped']), ('last_fault', snap.fault),
          ('input_timeout_s', snap.input_timeout_s), ('publish_rate_hz', snap.publish_rate_hz),
          ('travel_debt_cmd_vel', snap.debts[0]),
          ('travel_debt_joint_command', snap.debts[1]),
          ('joint_trajectory_rejected', stats.get('joint_trajectory_rejected', 0)),
          ('commands_rejected', stats.get('commands_rejected', 0))]
    inputs = Status('inputs', bool(snap.fault), snap.fault or 'ok',
                    [(k, format_value(v)) for k, v in kv])
    if snap.trajectory is None:
        return [shaper, inputs]
    return [shaper, inputs, Status('trajectory', False, 'ok',
                                   [(k, format_value(v)) for k, v in snap.trajectory])]
