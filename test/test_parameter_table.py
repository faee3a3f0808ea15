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

"""The parameter table and its checker, without ROS; every node's table checked alike."""
import importlib
import math

from input_shaper_ros.parameter_table import Param, ParameterTable, UnreadableValue
import numpy as np
import pytest

TABLE = ParameterTable((
    Param('rate_hz', 100.0, 'Rate, Hz', 1.0, 5000.0),
    Param('vtol', 0.05, 'Tolerance', 1e-4, 1.0, high_open=True),
    Param('limit', 0.0, 'Limit; 0 = none', 0.0, math.inf, high_open=True),
    Param('depth', 100, 'Queue depth', 1, 100000, kind='int', start_only=True),
    Param('seed', -1, 'Seed', -1, 2 ** 32 - 1, kind='int', ros_range=False),
    Param('flag', True, 'A flag', kind='bool'),
    Param('stamped', False, 'At start only', kind='bool', start_only=True),
    Param('name', 'a', 'A name', kind='string'),
    Param('mode', 'both', 'A mode', kind='any', choices=('off', 'on', 'both'),
          aliases=((False, 'off'),)),
    Param('limits', [0.0], 'Numbers', kind='double_array'),
    Param('joints', [], 'Names', kind='string_array'),
    Param('shown', [1.0], 'State', kind='double_array', read_only=True,
          read_only_note='it shows the state'),
), ints_as_doubles=True)

#: Every node's table: (module, name).
NODE_TABLES = [('input_shaper_ros.shaper_params', 'PARAMETERS'),
               ('input_shaper_ros.tuning', 'TUNER_PARAMETERS'),
               ('crane_sim.crane_node', 'CRANE_PARAMETERS'),
               ('crane_sim.camera_node', 'CAMERA_PARAMETERS'),
               ('crane_sim.tracker_node', 'TRACKER_PARAMETERS')]


@pytest.mark.parametrize('name, value, expected', [
    ('rate_hz', 200, 200.0),                # an int for a double: the float
    ('rate_hz', 1.0, 1.0),                  # closed ends are in
    ('rate_hz', 5000.0, 5000.0),
    ('vtol', 0.9999, 0.9999),
    ('limit', 1e300, 1e300),
    ('depth', 7, 7),
    ('seed', 2 ** 32 - 1, 2 ** 32 - 1),
    ('flag', False, False),
    ('name', '', ''),
    ('mode', 'on', 'on'),
    ('mode', False, 'off'),                 # an alias: YAML's bare off
    ('limits', [1, 2.5], [1.0, 2.5]),
    ('limits', [], []),
    ('joints', ['a', 'b'], ['a', 'b']),
    ('joints', (), []),                     # any empty array: none
    ('use_sim_time', True, True),           # rclpy's own: not the table's to refuse
])
def test_a_valid_value_is_taken_in_its_type(name, value, expected):
    got, reason = TABLE.check(name, value)
    assert reason is None and got == expected and type(got) is type(expected)


@pytest.mark.parametrize('name, value, reason', [
    ('rate_hz', 0.5, 'rate_hz must be in [1, 5000], got 0.5'),
    ('rate_hz', True, 'rate_hz must be a number, got True'),
    ('rate_hz', '100', "rate_hz must be a number, got '100'"),
    ('rate_hz', None, 'rate_hz must be a number, got None'),
    ('rate_hz', math.nan, 'rate_hz must be finite, got nan'),
    ('rate_hz', 10 ** 400, 'rate_hz must be finite, got inf'),
    ('vtol', 1.0, 'vtol must be in [0.0001, 1), got 1'),
    ('limit', math.inf, 'limit must be finite, got inf'),
    ('limit', -1.0, 'limit must be in [0, inf), got -1'),
    ('joints', 'a', "joints must be a list of strings, got 'a'"),
    ('joints', ['a', 1.0], "joints must be a list of strings, got ['a', 1.0]"),
    ('depth', 0, 'depth must be in [1, 100000], got 0'),
    ('depth', 2.0, 'depth must be an integer, got 2.0'),
    ('depth', False, 'depth must be an integer, got False'),
    ('seed', 2 ** 32, 'seed must be in [-1, 4294967295], got 4294967296'),
    ('flag', 1, 'flag must be true or false, got 1'),
    ('name', 3, 'name must be a string, got 3'),
    ('mode', 'sometimes', "mode must be one of off, on, both, got 'sometimes'"),
    ('mode', 0, 'mode must be one of off, on, both, got 0'),      # 0 is no alias of False
    ('limits', ['a'], "limits must be a list of numbers, got ['a']"),
    ('limits', [True], 'limits must be a list of numbers, got [True]'),
    ('limits', 'ab', "limits must be a list of numbers, got 'ab'"),
    ('shown', [2.0], 'shown is read-only: it shows the state'),
    ('nothing', 1.0, "unknown parameter 'nothing'"),
])
def test_a_bad_value_is_refused_with_a_one_line_reason(name, value, reason):
    assert TABLE.check(name, value) == (None, reason)


def test_start_only_values_are_taken_at_start_and_then_only_set_to_what_they_are():
    current = {'depth': 100, 'stamped': False}
    assert TABLE.check('depth', 500, at_start=True) == (500, None)
    assert TABLE.check('depth', 100, current) == (100, None)
    assert TABLE.check('depth', 500, current) == (
        None, 'depth is fixed while the node runs; restart it with -p depth:=500')
    assert TABLE.check('stamped', True, current) == (
        None, 'stamped is fixed while the node runs; restart it with -p stamped:=true')
    assert TABLE.check('depth', 0, current, at_start=True)[1] == \
        'depth must be in [1, 100000], got 0'      # the range still holds at start
    # A read-only row is refused even at start (its start value is ignored).
    assert TABLE.check('shown', [2.0], at_start=True)[1].startswith('shown is read-only')


def test_the_descriptor_fields_say_the_same_as_the_checker():
    f = TABLE['vtol'].descriptor_fields()
    assert f['floating_point_range'] == (1e-4, 1.0) and f['integer_range'] is None
    assert f['additional_constraints'] == 'vtol in [0.0001, 1)'     # the open end, in words
    assert not f['read_only'] and not f['dynamic_typing']
    assert TABLE['vtol'].descriptor_fields(ints_as_doubles=True)['dynamic_typing']
    f = TABLE['depth'].descriptor_fields()
    assert f['integer_range'] == (1, 100000) and f['read_only']      # start-only: read-only
    f = TABLE['seed'].descriptor_fields()
    assert f['integer_range'] is None and f['additional_constraints'] == ''    # ros_range off
    assert TABLE['mode'].descriptor_fields()['dynamic_typing']
    assert TABLE['mode'].descriptor_fields()['additional_constraints'] == \
        'mode one of off, on, both'
    assert TABLE['shown'].descriptor_fields()['read_only']
    assert TABLE['flag'].descriptor_fields()['floating_point_range'] is None


def test_a_table_refuses_a_name_twice_and_an_unknown_kind():
    with pytest.raises(ValueError, match='twice'):
        ParameterTable([Param('a', 1.0, 'x'), Param('a', 2.0, 'y')])
    with pytest.raises(ValueError, match='unknown kind'):
        Param('a', 1.0, 'x', kind='float')
    assert ParameterTable([], others=()).check('use_sim_time', True)[1] == \
        "unknown parameter 'use_sim_time'"


@pytest.mark.parametrize('module, name', NODE_TABLES)
def test_every_node_table_takes_its_defaults_and_refuses_random_values_in_one_line(module, name):
    """Fuzz: random types and values never raise, refusals are one line naming the row."""
    table = getattr(importlib.import_module(module), name)
    assert isinstance(table, ParameterTable) and len(table)
    current = table.defaults()
    for p in table:
        assert p.description
        if not p.read_only and p.check is None:
            value, reason = table.check(p.name, p.default, current, at_start=True)
            assert reason is None, (p.name, reason)
    rng = np.random.default_rng(20)
    pool = [None, True, False, 0, -1, 3, 2 ** 70, -0.0, 0.5, -1e308, math.nan, math.inf,
            '', 'x', 'both', 'zv', 'none', 'sensor_data', [], [1.0], [0.5, 1.5], ['a'],
            [1, 'b'], b'xy', UnreadableValue(42), (1.0, 2.0)]
    for _ in range(2000):
        p = table.rows[rng.integers(len(table))]
        value = pool[rng.integers(len(pool))]
        got, reason = table.check(p.name, value, current, at_start=bool(rng.integers(2)))
        if reason is not None:
            assert got is None and '\n' not in reason and p.name in reason, (p.name, reason)
            assert len(reason) < 300
        assert table.defaults() == current     # nothing changed by a check


@pytest.mark.parametrize('module, name', NODE_TABLES)
def test_every_timer_period_and_rate_is_bounded(module, name):
    """A period or rate makes a timer: rclpy fails on an absurd one, so each row bounds it."""
    table = getattr(importlib.import_module(module), name)
    timers = [p for p in table if p.name.endswith(('_period_s', '_rate_hz')) and not p.read_only]
    for p in timers:
        assert p.low is not None and p.high is not None and math.isfinite(p.high), p.name
        for absurd in (1e300, 1e-300):
            assert table.check(p.name, absurd, table.defaults(), at_start=True)[1] is not None
