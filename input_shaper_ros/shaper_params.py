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
The shaper node's parameters as data, and the rules of a parameter request.

No ROS here: :func:`input_shaper_ros.ros_main.declare_table` declares
:data:`PARAMETERS`, and the node hands every ``set_parameters`` /
``set_parameters_atomically`` request to :func:`plan_request`, which checks
each parameter (:func:`check_parameter`) and merges the valid ones into at
most one design request (:class:`~input_shaper_ros.design_requests.ShaperRequest`).
"""
from dataclasses import dataclass, replace
import difflib
import math

from .design_requests import MODE2, ShaperRequest
from .parameter_table import numbers, Param, ParameterTable, show, UnreadableValue
from .shapers import (canonical_method, DAMPING_RATIO_MAX, DEFAULT_DAMPING_RATIO,
                      DEFAULT_FREQUENCY_HZ, DEFAULT_METHOD, DEFAULT_NEGATIVE_AMPLITUDE,
                      DEFAULT_VTOL, DesignRequest, FREQUENCY_RANGE_HZ, METHODS, ShaperDesignError,
                      VTOL_RANGE)
from .trajectory_shaping import parse_joint_limits

__all__ = ['Param', 'PARAMETERS', 'DESIGN_KEYS', 'READ_ONLY', 'START_ONLY', 'AXES', 'RequestPlan',
           'request_from_values', 'shaper_request', 'MODE2', 'NO_MODE2', 'is_mode2_off',
           'check_parameter', 'check_setting', 'check_request', 'wants_design', 'plan_request',
           'velocity_limits', 'NodeSettings', 'node_settings', 'UnreadableValue',
           'USE_SIM_TIME']

#: Twist axes, in the order the node shapes them.
AXES = ('linear.x', 'linear.y', 'linear.z', 'angular.x', 'angular.y', 'angular.z')
#: ``shaper.mode2.method`` when there is no second factor.
NO_MODE2 = 'none'
#: Declared by rclpy itself; fixed once the node runs (it picks the executor).
USE_SIM_TIME = 'use_sim_time'


def is_mode2_off(method):
    """Return True if `method` (a ``shaper.mode2.method`` value) is ``none``, in any case."""
    return isinstance(method, str) and method.strip().lower() == NO_MODE2


def _band(value, name='shaper.band'):
    """(band as [low, high] or [] for none, reason or None); `name` for the reason."""
    if value is None:
        return [], None
    band = numbers(value)
    if band is None:
        if hasattr(value, '__len__') and not isinstance(value, (str, bytes)) and not len(value):
            return [], None         # an empty array of any type: none
        return None, f'{name} must be numbers [low, high] or [] (none), got {show(value)}'
    if not band:
        return [], None
    if len(band) != 2 or not all(map(math.isfinite, band)) or not 0.0 < band[0] < 1.0 < band[1]:
        return None, (f'{name} must be [low, high] normalized frequencies with '
                      f'0 < low < 1 < high, or [] (none), got {show(band)}')
    return band, None


def _check_band(name, value):
    return _band(value, name)


def _check_method(name, value):
    if name == MODE2 + 'method' and is_mode2_off(value):
        return value, None
    try:
        canonical_method(value)
    except ShaperDesignError as exc:        # (the name as typed may hold a newline)
        return None, f'{name}: ' + str(exc).replace('\n', '\\n').replace('\r', '\\r')
    return value, None


def _check_limits(name, value):
    try:
        velocity_limits(value)
    except ValueError as exc:
        return None, str(exc)
    return value, None


def velocity_limits(value):
    """Per-axis limits (6 floats, inf = none) from the ``max_velocity`` value."""
    limits = [float(v) for v in value]
    if len(limits) == 1:
        limits = limits * 6
    if len(limits) != 6:
        raise ValueError(f'max_velocity needs 1 or 6 values ({", ".join(AXES)}), '
                         f'got {len(limits)}')
    if not all(math.isfinite(v) and v >= 0.0 for v in limits):
        raise ValueError(f'max_velocity values must be finite and >= 0 (0 = no limit), '
                         f'got {show(limits)}')
    return [math.inf if v == 0.0 else v for v in limits]


def _check_joint_limits(name, value):
    try:
        parse_joint_limits(value)
    except ValueError as exc:
        return None, str(exc)
    return value, None


def _check_joint_names(name, value):
    if not all(value):
        return None, f'{name} has an empty joint name'
    repeated = sorted({n for n in value if value.count(n) > 1})
    if repeated:
        return None, f'{name} names {", ".join(repeated)} more than once'
    return value, None


_SHOWS_SHAPER = 'it shows the active shaper; set shaper.method and the design parameters instead'

_FIRST_MODE = (
    Param('shaper.method', DEFAULT_METHOD, 'Shaper method: ' + ', '.join(METHODS)
          + " (case-insensitive, '-' = '_')", kind='string', check=_check_method),
    Param('shaper.frequency_hz', DEFAULT_FREQUENCY_HZ, 'Modeled natural frequency, Hz',
          *FREQUENCY_RANGE_HZ),
    Param('shaper.damping_ratio', DEFAULT_DAMPING_RATIO,
          f'Modeled damping ratio, 0 <= z <= {DAMPING_RATIO_MAX:g}', 0.0, DAMPING_RATIO_MAX),
    Param('shaper.vtol', DEFAULT_VTOL,
          f'Tolerable vibration, fraction (0.05 = 5 %), {VTOL_RANGE[0]:g} <= vtol < 1',
          *VTOL_RANGE, high_open=True),
    Param('shaper.insensitivity', 0.0,
          'I(vtol) for SI methods, band width / modeled frequency, < 2; 0 = method default',
          0.0, 2.0, high_open=True),
    Param('shaper.band', None,
          '[low, high] normalized band overriding insensitivity (unsymmetric SI), '
          '0 < low < 1 < high; [] or unset = none', kind='band', check=_check_band),
    Param('shaper.negative_amplitude', DEFAULT_NEGATIVE_AMPLITUDE,
          'A_max of the SNA methods, 0..1', 0.0, 1.0),
)
# The second mode: the same design parameters and defaults under shaper.mode2.,
# off ('none') by default; its shaper is convolved with the first's.
_SECOND_MODE = tuple(
    replace(p, name=MODE2 + p.name[len('shaper.'):],
            default=NO_MODE2 if p.name == 'shaper.method' else p.default,
            description=('Second-mode factor (convolved with the first): '
                         + (f'{NO_MODE2} (off) or a method as shaper.method'
                            if p.name == 'shaper.method' else p.description)))
    for p in _FIRST_MODE)

PARAMETERS = ParameterTable(_FIRST_MODE + _SECOND_MODE + (
    Param('shaper.amplitudes', [1.0],
          'Read-only: amplitudes of the active shaper (the product of both modes)',
          kind='double_array', read_only=True, read_only_note=_SHOWS_SHAPER),
    Param('shaper.times', [0.0],
          'Read-only: impulse times of the active shaper (the product of both modes), s',
          kind='double_array', read_only=True, read_only_note=_SHOWS_SHAPER),
    Param('publish_rate_hz', 100.0, 'Rate of the shaped output stream, Hz', 1.0, 5000.0),
    Param('input_timeout_s', 0.5,
          'Silence after which a velocity input is taken as zero (shaped stop); 0 = never',
          0.0, 3600.0),
    Param('max_velocity', [0.0] * 6,
          'Limits |cmd_vel_shaped| per axis (linear xyz, angular xyz), or one value for all; '
          '0 = no limit', kind='double_array', check=_check_limits),
    Param('max_joint_velocity', 0.0,
          'Limits |velocity| of joint_command_shaped, every joint; 0 = no limit', 0.0, math.inf,
          high_open=True),
    Param('keep_travel', True,
          'On a retune while moving, add back the travel the change of mean delay would '
          'cost, as a smooth shaped pulse; false: each change keeps its own shaper only',
          kind='bool'),
    Param('enable_stamped_cmd_vel', False,
          'cmd_vel in and cmd_vel_shaped out as TwistStamped (as Nav2 with the same '
          'parameter), else Twist; set at start only', kind='bool', start_only=True),
    Param('design_timeout_s', 30.0, 'A design taking longer than this is refused, s',
          0.1, 3600.0),
    Param('enabled', True,
          'Shape the outputs; false: the bypass (the identity shaper, switched like a '
          'retune); also the ~/enable service', kind='bool'),
    Param('trajectory_sample_s', 0.01,
          'Point spacing of joint_trajectory_shaped, s', 0.001, 1.0),
    Param('joint_limits', [],
          "Position limits a shaped trajectory must keep, entries 'joint lower upper' "
          '(inf = open); a trajectory leaving them is refused; [] = none',
          kind='string_array', check=_check_joint_limits),
    Param('command_joints', [],
          'Joints of commands / commands_shaped (Float64MultiArray), in order, as '
          "forward_command_controller's joints; [] = no commands topics; set at start only",
          kind='string_array', check=_check_joint_names, start_only=True),
    Param('command_interface', 'velocity',
          'Field of a joint_command the commands carry: position or velocity; set at start '
          'only', kind='string', choices=('position', 'velocity'), start_only=True),
    Param('input_queue_depth', 100,
          'Read-only, set at start: inputs (cmd_vel, joint_command) kept while the node '
          'is descheduled; none is dropped unless this many wait', 1, 100000, kind='int',
          start_only=True),
))

DESIGN_KEYS = tuple(p.name for p in PARAMETERS
                    if p.name.startswith('shaper.') and not p.read_only)
READ_ONLY = tuple(p.name for p in PARAMETERS if p.read_only)
START_ONLY = tuple(p.name for p in PARAMETERS if p.start_only)


def request_from_values(values, prefix='shaper.'):
    """
    Return a :class:`DesignRequest` from node parameter values, of one factor.

    Parameters
    ----------
    values : dict
        ``{'shaper.method': ..., 'shaper.frequency_hz': ..., ...}``; missing
        keys take their defaults.
    prefix : str
        ``'shaper.'`` (the first mode) or :data:`MODE2`.

    Raises
    ------
    ShaperDesignError
        One-line reason for a malformed request.

    """
    def get(key):
        p = PARAMETERS[prefix + key]
        v = values.get(p.name, p.default)
        return p.default if v is None and p.kind != 'band' else v

    insensitivity = get('insensitivity')
    band, reason = _band(get('band'), prefix + 'band')
    if reason:
        raise ShaperDesignError(reason)
    return DesignRequest(
        method=get('method'),
        frequency_hz=get('frequency_hz'),
        damping_ratio=get('damping_ratio'),
        vtol=get('vtol'),
        insensitivity=None if insensitivity in (0, 0.0) else insensitivity,
        band=tuple(band) if band else None,
        negative_amplitude=get('negative_amplitude'),
    )


def shaper_request(values):
    """
    Return the :class:`ShaperRequest` of node parameter values (both modes).

    Raises
    ------
    ShaperDesignError
        One-line reason naming the factor, e.g. ``shaper.mode2.*: ...``.

    """
    factors = []
    for prefix in ('shaper.', MODE2):
        if prefix == MODE2 and is_mode2_off(values.get(MODE2 + 'method', NO_MODE2)):
            break
        try:
            factors.append(request_from_values(values, prefix))
        except ShaperDesignError as exc:
            raise ShaperDesignError(f'{prefix}*: {exc}') from None
    return ShaperRequest(*factors)


def check_parameter(name, value, current=None, at_start=False):
    """
    Check one parameter of a set request (or, `at_start`, of the node's start).

    Parameters
    ----------
    name : str
        The parameter's name.
    value : object
        As rclpy gives it (None for NOT_SET, bool, int, float, str, or a
        sequence).
    current : dict, optional
        The node's values now (for ``use_sim_time`` and the start-only
        parameters, which may only be "set" to what they are).
    at_start : bool
        A ``-p`` / ``--params-file`` value: start-only parameters are taken.

    Returns
    -------
    (value, reason)
        The value to set (ints made floats, band normalized) and None, or
        None and a one-line refusal reason.

    """
    if name not in PARAMETERS:
        reason = _unknown(name, value, current or {})
        return (None, reason) if reason else (value, None)
    return PARAMETERS.check(name, value, current, at_start)


def _unknown(name, value, current):
    if name == USE_SIM_TIME:
        if isinstance(value, bool) and value == current.get(USE_SIM_TIME, value):
            return None
        return (f'{USE_SIM_TIME} is fixed while the node runs (it chooses the executor); '
                f'restart it with -p {USE_SIM_TIME}:=true or false')
    if not isinstance(name, str) or not name:
        return 'a parameter needs a name'
    bare = name.rsplit('/', 1)[-1]
    if bare != name and bare in PARAMETERS:
        return (f"unknown parameter '{name}': parameter names take no node or '~/' prefix; "
                f"use '{bare}'")
    close = difflib.get_close_matches(name, list(PARAMETERS.names), n=1) if len(name) < 64 else []
    hint = f"; did you mean '{close[0]}'?" if close else ''
    return f'unknown parameter {show(name, 40)}{hint}'


def check_setting(name, value):
    """Validate a parameter; return a refusal reason or None."""
    return check_parameter(name, value)[1]


@dataclass
class RequestPlan:
    """
    What one set request does: a result per parameter, and at most one design.

    ``reasons[k]`` is None if parameter ``k`` of the request is to be set,
    else its refusal; ``changes`` maps the names to set to their values
    (the last of a repeated name); ``request`` is the one
    :class:`ShaperRequest` (both modes) the changes need (None: no design
    parameter set).
    """

    names: list
    reasons: list
    changes: dict
    request: ShaperRequest = None
    atomic: bool = False

    def refuse_design(self, reason):
        """Handle a design that cannot be done: refuse its parameters (atomic: all)."""
        self.request = None
        for k, name in enumerate(self.names):
            if self.reasons[k] is None and (self.atomic or name in DESIGN_KEYS):
                self.reasons[k] = reason
        self.changes = {} if self.atomic else {
            k: v for k, v in self.changes.items() if k not in DESIGN_KEYS}

    def refuse_all(self, reason):
        """Nothing can be set (e.g. the set itself failed)."""
        self.request, self.changes = None, {}
        self.reasons = [r or reason for r in self.reasons]

    @property
    def refusals(self):
        """``[(name, reason)]`` of the refused parameters."""
        return [(n, r) for n, r in zip(self.names, self.reasons) if r is not None]


def check_request(current, items):
    """
    Return ``[(value, reason)]``: :func:`check_parameter` of each ``(name, value)`` of `items`.

    Nothing here depends on other sets: only the start-only parameters and
    ``use_sim_time`` are compared with `current`, and they do not change.
    """
    return [check_parameter(n, v, current) for n, v in items]


def wants_design(items, checked, atomic=False):
    """Return True if the checked request would set a design parameter (so take a turn)."""
    if atomic and any(r for _, r in checked):
        return False
    return any(r is None and n in DESIGN_KEYS for (n, _), (_, r) in zip(items, checked))


def plan_request(current, items, atomic=False, checked=None):
    """
    Check a set request and merge its valid parameters into one change.

    Parameters
    ----------
    current : dict
        The node's parameter values now (the design keys at least).
    items : list of (name, value)
        The request's parameters, in order.
    atomic : bool
        ``set_parameters_atomically``: all or nothing. Otherwise (plain
        ``set_parameters``, what ``ros2 param set`` and ``ros2 param load``
        send) each invalid parameter is refused with its reason and the
        valid ones are set together, with one design if any is a design
        parameter.
    checked : list, optional
        :func:`check_request` of `items`, if done already.

    Returns
    -------
    RequestPlan

    """
    names = [n for n, _ in items]
    checked = check_request(current, items) if checked is None else checked
    reasons = [r for _, r in checked]
    plan = RequestPlan(names, list(reasons), {}, atomic=atomic)
    if atomic and any(reasons):
        first = next(r for r in reasons if r)
        plan.reasons = [r or f'not set: {first}' for r in reasons]
        return plan
    # A start-only parameter "set" to what it is changes nothing (and rclpy
    # refuses any set of a parameter its descriptor makes read-only).
    plan.changes = {n: v for (n, _), (v, r) in zip(items, checked)
                    if r is None and n not in START_ONLY}
    if any(k in plan.changes for k in DESIGN_KEYS):
        values = {k: current.get(k) for k in DESIGN_KEYS}
        values.update({k: v for k, v in plan.changes.items() if k in DESIGN_KEYS})
        try:
            plan.request = shaper_request(values)
        except ShaperDesignError as exc:
            plan.refuse_design(f'cannot design: {exc}')
    return plan


@dataclass(frozen=True)
class NodeSettings:
    """What the node's streams and services run by, from its parameter values."""

    publish_rate_hz: float
    input_timeout_s: float
    velocity_limits: tuple          # per axis (AXES), inf = none
    joint_velocity_limit: float     # inf = none
    design_timeout_s: float
    keep_travel: bool
    enabled: bool
    trajectory_sample_s: float
    joint_limits: object            # trajectory_shaping.JointLimits


def node_settings(values, base=None):
    """
    Return `base` (or, None, the settings of a full set of values) with `values` applied.

    `values` are checked parameter values, ``{name: value}``; names that are
    no setting are ignored.
    """
    changes = {k: values[k] for k in ('publish_rate_hz', 'input_timeout_s', 'design_timeout_s',
                                      'keep_travel', 'enabled', 'trajectory_sample_s')
               if k in values}
    if 'joint_limits' in values:
        changes['joint_limits'] = parse_joint_limits(values['joint_limits'])
    if 'max_velocity' in values:
        changes['velocity_limits'] = tuple(velocity_limits(values['max_velocity']))
    if 'max_joint_velocity' in values:
        limit = values['max_joint_velocity']
        changes['joint_velocity_limit'] = math.inf if limit == 0.0 else limit
    return NodeSettings(**changes) if base is None else replace(base, **changes)
