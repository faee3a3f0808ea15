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

"""ros_main.declare_table and refuse_invalid_sets on an in-process node."""
import math

from input_shaper_ros.parameter_table import Param, ParameterTable
import numpy as np
import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter

TABLE = ParameterTable((
    Param('rate_hz', 100.0, 'Rate, Hz', 1.0, 5000.0),
    Param('vtol', 0.05, 'Tolerance', 1e-4, 1.0, high_open=True),
    Param('depth', 100, 'Queue depth', 1, 1000, kind='int', start_only=True),
    Param('seed', -1, 'Seed', -1, 2 ** 32 - 1, kind='int', ros_range=False),
    Param('flag', True, 'A flag', kind='bool'),
    Param('mode', 'both', 'A mode', kind='any', choices=('off', 'on', 'both'),
          aliases=((False, 'off'),)),
    Param('limits', [0.0], 'Numbers', kind='double_array'),
    Param('shown', [1.0], 'State', kind='double_array', read_only=True),
), ints_as_doubles=True)


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def make_node(context, *overrides, applied=None):
    from input_shaper_ros.ros_main import declare_table, refuse_invalid_sets
    node = Node('table_node', context=context, parameter_overrides=list(overrides))
    values = declare_table(node, TABLE)
    refuse_invalid_sets(node, TABLE, None if applied is None else applied.append)
    return node, values


def test_every_row_is_declared_with_its_default_and_descriptor(context):
    node, values = make_node(context)
    try:
        assert values == TABLE.defaults()
        d = node.describe_parameter('vtol')
        assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) \
            == (1e-4, 1.0)
        assert d.additional_constraints == 'vtol in [0.0001, 1)' and d.dynamic_typing
        assert d.description == 'Tolerance' and not d.read_only
        d = node.describe_parameter('depth')
        assert (d.integer_range[0].from_value, d.integer_range[0].to_value) == (1, 1000)
        assert d.read_only
        assert not node.describe_parameter('seed').integer_range
        assert node.describe_parameter('shown').read_only
    finally:
        node.destroy_node()


@pytest.mark.parametrize('override, expected', [
    (Parameter('rate_hz', value=200), ('rate_hz', 200.0)),       # an int for a double
    (Parameter('depth', value=500), ('depth', 500)),             # start-only: taken at start
    (Parameter('mode', value=False), ('mode', 'off')),           # YAML's bare off
    (Parameter('shown', Parameter.Type.DOUBLE_ARRAY, [5.0]), ('shown', [1.0])),   # ignored
])
def test_start_values_are_checked_and_taken_in_their_type(context, override, expected):
    node, values = make_node(context, override)
    try:
        name, value = expected
        assert values[name] == value and type(values[name]) is type(value)
        assert list(node.get_parameter(name).value) == value if isinstance(value, list) \
            else node.get_parameter(name).value == value
    finally:
        node.destroy_node()


@pytest.mark.parametrize('override, reason', [
    (Parameter('rate_hz', value='fast'), "rate_hz must be a number, got 'fast'"),
    (Parameter('vtol', value=1.0), 'vtol must be in [0.0001, 1), got 1'),
    (Parameter('depth', value=0), 'depth must be in [1, 1000], got 0'),
    (Parameter('seed', value=-5), 'seed must be in [-1, 4294967295], got -5'),
    (Parameter('mode', value='sometimes'), "mode must be one of off, on, both, got 'sometimes'"),
])
def test_a_bad_start_value_stops_the_start_with_the_checkers_reason(context, override, reason):
    with pytest.raises(ValueError) as info:
        make_node(context, override)
    assert str(info.value) == reason


def test_random_sets_never_raise_and_a_refused_set_changes_nothing(context):
    applied = []
    node, _ = make_node(context, applied=applied)
    try:
        rng = np.random.default_rng(7)
        pool = [True, False, 0, -1, 3, 2 ** 40, 0.0, 0.5, 2.0, 1e9, math.nan, math.inf, '',
                'on', 'x', [1.0], [0.5, 2.5], [], ['a']]
        refused = 0
        for _ in range(400):
            name = TABLE.rows[rng.integers(len(TABLE))].name
            value = pool[rng.integers(len(pool))]
            before = {p.name: node.get_parameter(p.name).value for p in TABLE}
            param = (Parameter(name, Parameter.Type.DOUBLE_ARRAY, value)
                     if isinstance(value, list) and all(isinstance(v, float) for v in value)
                     else Parameter(name, value=value))
            n_applied = len(applied)
            result = node.set_parameters([param])[0]      # never raises
            after = {p.name: node.get_parameter(p.name).value for p in TABLE}
            if result.successful:
                assert TABLE.check(name, value, before)[1] is None, (name, value)
                assert applied[-1] == {name: TABLE.check(name, value)[0]}
            else:
                refused += 1
                assert result.reason and '\n' not in result.reason, (name, value)
                assert len(applied) == n_applied
                assert {k: list(v) if hasattr(v, '__len__') and not isinstance(v, str) else v
                        for k, v in after.items()} == \
                    {k: list(v) if hasattr(v, '__len__') and not isinstance(v, str) else v
                     for k, v in before.items()}, (name, value)
        assert 50 < refused < 390          # both paths taken
    finally:
        node.destroy_node()


def test_a_shutdown_is_waited_for_within_the_grace_and_no_longer():
    """spin_node's check after an exception: a signal's shutdown lands on another thread."""
    import threading
    import time
    from input_shaper_ros.ros_main import shut_down_within
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    started = time.monotonic()
    assert not shut_down_within(0.2, ctx)           # up: an exception then is a real one
    assert time.monotonic() - started >= 0.2
    threading.Timer(0.1, ctx.shutdown).start()      # as rclpy's signal thread does
    assert shut_down_within(30.0, ctx)
    assert shut_down_within(0.0, ctx)
