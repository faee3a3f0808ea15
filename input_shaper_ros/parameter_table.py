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
A node's parameters as data, and the one checker of their values (no ROS).

Every node of the package lists its parameters as :class:`Param` rows in a
:class:`ParameterTable`; :func:`input_shaper_ros.ros_main.declare_table`
declares them (descriptors from :meth:`Param.descriptor_fields`), checks
the start values and every later set with :meth:`ParameterTable.check`.
Each default is written once, in its row.
"""
from dataclasses import dataclass
import math

__all__ = ['Param', 'ParameterTable', 'UnreadableValue', 'show', 'number', 'numbers']

#: Kinds of value a row takes.
KINDS = ('double', 'int', 'string', 'bool', 'double_array', 'string_array', 'band', 'any')


class UnreadableValue:
    """A parameter value of a type ROS does not define: every rule refuses it."""

    def __init__(self, type_id):
        self.type_id = type_id

    def __repr__(self):
        return f'a value of unknown parameter type {self.type_id}'


def show(value, width=60):
    """`value` as short one-line text for a refusal."""
    if isinstance(value, (list, tuple)) or type(value).__name__ == 'array':
        value = list(value)
    text = repr(value)
    return text if len(text) <= width else text[:width - 3] + '...'


def number(value):
    """Return `value` as a float; None for what is not a number, bools included."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        return float(value)
    except OverflowError:          # an int beyond any double
        return math.inf


def numbers(value):
    """Return a list of floats from a sequence of numbers, or None."""
    if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
        return None
    out = [number(v) for v in value]
    return None if any(v is None for v in out) else out


def _text(bound):
    return str(bound) if isinstance(bound, int) else f'{bound:g}'


@dataclass(frozen=True)
class Param:
    """
    One node parameter.

    ``read_only`` parameters show state (start values ignored); ``start_only``
    ones are taken at start and may then only be "set" to what they are
    (ROS sees both as read-only). ``low`` / ``high`` bound a ``double`` or an
    ``int``; ``low_open`` / ``high_open`` make an end exclusive (a ROS range
    is always inclusive: the descriptor has the closed range, the checker
    refuses the open end). ``choices`` lists the accepted values of a
    ``string`` or ``any`` row, ``aliases`` maps other values onto them (YAML
    reads a bare ``off`` as false). ``check(name, value) -> (value, reason)``
    is a row's own rule, run after the type's. ``ros_range`` False keeps the
    range out of the descriptor, so a refusal is the checker's reason.
    """

    name: str
    default: object
    description: str
    low: float = None
    high: float = None
    kind: str = 'double'
    read_only: bool = False
    start_only: bool = False
    low_open: bool = False
    high_open: bool = False
    choices: tuple = None
    aliases: tuple = ()         # ((value, choice), ...)
    check: object = None
    read_only_note: str = ''    # why it is read-only, in the refusal
    ros_range: bool = True

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f'{self.name}: unknown kind {self.kind!r}')

    @property
    def interval(self):
        """Return the accepted range as text, e.g. ``[0, 1)``; '' if unbounded."""
        if self.low is None:
            return ''
        return (f"{'(' if self.low_open else '['}{_text(self.low)}, "
                f"{_text(self.high)}{')' if self.high_open else ']'}")

    def descriptor_fields(self, ints_as_doubles=False):
        """
        Return the ROS ParameterDescriptor's fields of this row, as plain values.

        ``floating_point_range`` / ``integer_range`` are ``(from, to)`` or None.
        `ints_as_doubles`: a ``double`` row also takes an integer as it is
        (dynamic typing), for nodes that do not convert values themselves.
        """
        ranged = self.low is not None and self.ros_range
        constraints = f'{self.name} in {self.interval}' if ranged else ''
        if self.choices and self.ros_range:
            constraints = f"{self.name} one of {', '.join(map(str, self.choices))}"
        return {
            'name': self.name, 'description': self.description,
            'read_only': self.read_only or self.start_only,
            # A string array may be empty, which rclpy cannot type: dynamic.
            'dynamic_typing': (self.kind in ('band', 'any', 'string_array')
                               or (ints_as_doubles and self.kind == 'double')),
            'floating_point_range': ((float(self.low), float(self.high))
                                     if ranged and self.kind == 'double' else None),
            'integer_range': (self.low, self.high) if ranged and self.kind == 'int' else None,
            'additional_constraints': constraints,
        }


class ParameterTable:
    """
    The rows of one node, by name, and the checker of their values.

    `ints_as_doubles`: see :meth:`Param.descriptor_fields`. `others`: names
    not in the table that a set may carry (rclpy's own ``use_sim_time``).
    """

    def __init__(self, rows, ints_as_doubles=False, others=('use_sim_time',)):
        self.rows = tuple(rows)
        self.by_name = {p.name: p for p in self.rows}
        if len(self.by_name) != len(self.rows):
            raise ValueError('a parameter name is listed twice')
        self.ints_as_doubles = ints_as_doubles
        self.others = tuple(others)

    def __iter__(self):
        return iter(self.rows)

    def __len__(self):
        return len(self.rows)

    def __contains__(self, name):
        return name in self.by_name

    def __getitem__(self, name):
        return self.by_name[name]

    @property
    def names(self):
        """Return the parameter names, in table order."""
        return tuple(self.by_name)

    def defaults(self):
        """Return ``{name: default}`` of every row."""
        return {p.name: p.default for p in self.rows}

    def check(self, name, value, current=None, at_start=False):
        """
        Check one value of a set (or, `at_start`, of the node's start).

        Parameters
        ----------
        name : str
            The parameter's name.
        value : object
            As rclpy gives it (None for NOT_SET, bool, int, float, str, a
            sequence, or an :class:`UnreadableValue`).
        current : dict, optional
            The node's values now: a start-only parameter may only be "set"
            to what it is.
        at_start : bool
            A ``-p`` / ``--params-file`` value: start-only parameters are taken.

        Returns
        -------
        (value, reason)
            The value to set (ints of a double made floats, aliases resolved)
            and None, or None and a one-line refusal reason.

        """
        p = self.by_name.get(name)
        if p is None:
            return (value, None) if name in self.others else (None, f'unknown parameter {name!r}')
        if p.read_only:
            note = f': {p.read_only_note}' if p.read_only_note else ''
            return None, f'{name} is read-only{note}'
        value, reason = _check_kind(p, value)
        if reason is None and p.check is not None:
            value, reason = p.check(name, value)
        if reason is None and p.start_only and not at_start and name in (current or {}) \
                and value != current[name]:
            shown = str(value).lower() if isinstance(value, bool) else value
            reason = f'{name} is fixed while the node runs; restart it with -p {name}:={shown}'
        return (None, reason) if reason else (value, None)


def _check_kind(p, value):
    """(value, None) or (None, reason) by the rules of `p`'s kind, range and choices."""
    name = p.name
    if p.kind == 'int':
        if isinstance(value, bool) or not isinstance(value, int):
            return None, f'{name} must be an integer, got {show(value)}'
        # Compared as ints: a huge one has no float.
        if p.low is not None and not p.low <= value <= p.high:
            return None, f'{name} must be in {p.interval}, got {show(value)}'
        return value, None
    if p.kind == 'bool':
        if not isinstance(value, bool):
            return None, f'{name} must be true or false, got {show(value)}'
        return value, None
    if p.kind in ('string', 'any'):
        value = next((choice for alias, choice in p.aliases
                      if type(alias) is type(value) and alias == value), value)
        if p.kind == 'string' and not isinstance(value, str):
            return None, f'{name} must be a string, got {show(value)}'
        if p.choices is not None and not (isinstance(value, str) and value in p.choices):
            return None, f"{name} must be one of {', '.join(p.choices)}, got {show(value)}"
        return value, None
    if p.kind == 'double_array':
        values = numbers(value)
        if values is None:
            return None, f'{name} must be a list of numbers, got {show(value)}'
        return values, None
    if p.kind == 'string_array':
        if isinstance(value, (str, bytes)) or not hasattr(value, '__len__') \
                or not all(isinstance(v, str) for v in value):
            return None, f'{name} must be a list of strings, got {show(value)}'
        return list(value), None
    if p.kind == 'band':
        return value, None          # its own rule (`check`) decides
    v = number(value)
    if v is None:
        return None, f'{name} must be a number, got {show(value)}'
    if not math.isfinite(v):
        return None, f'{name} must be finite, got {v}'
    if p.low is not None:
        above = v > p.low if p.low_open else v >= p.low
        below = v < p.high if p.high_open else v <= p.high
        if not (above and below):
            return None, f'{name} must be in {p.interval}, got {v:g}'
    return v, None
