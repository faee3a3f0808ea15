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

"""Parameter rules, command streams and the design worker, without ROS."""
import math
import os
import time

from input_shaper_ros.command_stream import (check_stamp, check_values, CommandStream, InputFault,
                                             JointCommandStream, MAX_COMMAND)
from input_shaper_ros.design_requests import is_cheap, ShaperRequest
from input_shaper_ros.design_worker import design_product, DesignWorker
from input_shaper_ros.shaper_diagnostics import format_value
from input_shaper_ros.shaper_params import (check_parameter, check_setting, DESIGN_KEYS,
                                            PARAMETERS, plan_request, request_from_values,
                                            shaper_request, UnreadableValue, velocity_limits)
from input_shaper_ros.shaper_registry import is_closed_form
from input_shaper_ros.shapers import design_shaper, DesignRequest, ShaperDesignError
import numpy as np
import pytest

ZV = design_shaper('zv', 0.74)


def test_every_design_parameter_is_declared_with_a_description_and_default():
    names = {p.name for p in PARAMETERS}
    for key in ('method', 'frequency_hz', 'damping_ratio', 'vtol', 'insensitivity', 'band',
                'negative_amplitude', 'amplitudes', 'times'):
        assert f'shaper.{key}' in names
    assert {'publish_rate_hz', 'input_timeout_s', 'max_velocity'} <= names
    assert all(p.description for p in PARAMETERS)
    defaults = request_from_values({p.name: p.default for p in PARAMETERS})
    assert defaults == DesignRequest()           # the library's defaults
    assert 'shaper.amplitudes' not in DESIGN_KEYS


@pytest.mark.parametrize('values, expected', [
    ({'shaper.insensitivity': 0.0}, {'insensitivity': None}),
    ({'shaper.insensitivity': 0.4}, {'insensitivity': 0.4}),
    ({'shaper.band': []}, {'band': None}),
    ({'shaper.band': None}, {'band': None}),
    ({'shaper.band': [0.7, 1.4]}, {'band': (0.7, 1.4)}),
    ({'shaper.method': 'UM-ZV'}, {'method': 'um_zv'}),
])
def test_request_mapping(values, expected):
    req = request_from_values(values)
    for k, v in expected.items():
        assert getattr(req, k) == v


@pytest.mark.parametrize('values, reason', [
    ({'shaper.method': 'bogus'}, 'unknown method'),
    ({'shaper.band': [0.7]}, 'band'),
    ({'shaper.band': ['a', 'b']}, 'band'),
    ({'shaper.band': [1.2, 0.8]}, 'band'),
    ({'shaper.vtol': 0.0}, 'vtol'),
    ({'shaper.damping_ratio': 1.0}, 'damping_ratio'),
])
def test_bad_requests_have_a_one_line_reason(values, reason):
    with pytest.raises(ShaperDesignError, match=reason) as info:
        request_from_values(values)
    assert '\n' not in str(info.value)


def test_settings_checks():
    assert 'read-only' in check_setting('shaper.times', [0.0])
    assert check_setting('max_velocity', [1.0, 2.0])
    assert check_setting('max_velocity', [-1.0])
    assert check_setting('max_velocity', [0.0] * 6) is None
    assert velocity_limits([2.0]) == [2.0] * 6
    assert velocity_limits([0.0, 1, 0, 0, 0, 3]) == [math.inf, 1, math.inf, math.inf,
                                                     math.inf, 3]
    assert is_closed_form(DesignRequest('zvd')) and is_closed_form(DesignRequest('ei'))
    assert is_closed_form(DesignRequest('um_zv'))
    assert not is_closed_form(DesignRequest('ei', damping_ratio=0.1))
    assert not is_closed_form(DesignRequest('um_zv', damping_ratio=0.1))
    assert not is_closed_form(DesignRequest('um_si'))


CURRENT = {p.name: p.default for p in PARAMETERS if p.name in DESIGN_KEYS}
CURRENT['use_sim_time'] = False
CURRENT['enable_stamped_cmd_vel'] = False
CURRENT['command_joints'] = []
CURRENT['command_interface'] = 'velocity'


@pytest.mark.parametrize('name, value, expected', [
    ('shaper.frequency_hz', 2, 2.0),                  # ros2 param set sends "2" as an int
    ('shaper.damping_ratio', 0.0, 0.0),
    ('shaper.vtol', 0.999, 0.999),
    ('shaper.band', None, []),                        # NOT_SET: none
    ('shaper.band', [], []),
    ('shaper.band', [b'x'][:0], []),                  # an empty array of any type
    ('shaper.band', [1, 2.5], None),                  # 1 is not < 1: refused
    ('shaper.band', [0.5, 2], [0.5, 2.0]),
    ('max_velocity', [1, 2, 0, 0, 0, 3], [1.0, 2.0, 0.0, 0.0, 0.0, 3.0]),
    ('keep_travel', False, False),
    ('use_sim_time', False, False),                   # what it is: a no-op
    ('use_sim_time', True, None),                     # fixed while running
    ('enable_stamped_cmd_vel', False, False),         # start-only: what it is
    ('enable_stamped_cmd_vel', True, None),
    ('enable_stamped_cmd_vel', 1, None),
    ('shaper.method', 'UM-ZV', 'UM-ZV'),
    ('enabled', False, False),
    ('trajectory_sample_s', 1, 1.0),
    ('trajectory_sample_s', 0.0005, None),
    ('joint_limits', ['bridge -1 4.5', 'hoist 0.2 inf'], ['bridge -1 4.5', 'hoist 0.2 inf']),
    ('joint_limits', [b'x'][:0], []),                # an empty array of any type: none
    ('joint_limits', ['bridge 4 1'], None),          # lower > upper
    ('joint_limits', ['bridge 0 1', 'bridge 0 2'], None),
    ('joint_limits', [1.0, 2.0], None),
    ('command_joints', [], []),                      # start-only: what it is
    ('command_joints', ['bridge'], None),
    ('command_interface', 'velocity', 'velocity'),
    ('command_interface', 'position', None),         # start-only
    ('command_interface', 'effort', None),
])
def test_check_parameter_normalizes_or_refuses(name, value, expected):
    got, reason = check_parameter(name, value, CURRENT)
    if expected is None:
        assert got is None and reason and '\n' not in reason
    else:
        assert reason is None and got == expected and type(got) is type(expected)


@pytest.mark.parametrize('value', ['x', -1, [0.5, 1.5, 2.0], [math.nan, 1.5], [0.5, math.inf],
                                   ['a', 'b'], [True, False], UnreadableValue(42), 10 ** 400])
def test_values_wrong_for_every_parameter_are_refused_by_every_parameter(value):
    for p in PARAMETERS:
        got, reason = check_parameter(p.name, value, CURRENT)
        assert got is None and reason and '\n' not in reason, (p.name, value, got)
        assert len(reason) < 200 and p.name in reason, reason


def test_a_plain_request_is_one_change_with_a_result_per_parameter():
    items = [('shaper.method', 'ei'), ('shaper.vtol', 2.0), ('publish_rate_hz', 50),
             ('shaper.damping_ratio', 0.1), ('shaper.method', 'zvd')]
    plan = plan_request(CURRENT, items)
    assert [r is None for r in plan.reasons] == [True, False, True, True, True]
    assert 'shaper.vtol' in plan.reasons[1]
    assert plan.changes == {'shaper.method': 'zvd', 'publish_rate_hz': 50.0,
                            'shaper.damping_ratio': 0.1}        # the last of a repeated name
    assert plan.request == ShaperRequest(DesignRequest('zvd', damping_ratio=0.1))   # one mode
    # The design fails: its parameters are refused, the others still set.
    plan.refuse_design('cannot design: no solution')
    assert plan.changes == {'publish_rate_hz': 50.0} and plan.request is None
    assert plan.reasons[0] == plan.reasons[3] == 'cannot design: no solution'
    # A combination that cannot be a request: every design parameter refused together.
    plan = plan_request(CURRENT, [('shaper.method', 'si'), ('shaper.band', [0.5, 1.5]),
                                  ('input_timeout_s', 1.0)])
    assert plan.request.first.band == (0.5, 1.5)
    plan = plan_request(dict(CURRENT, **{'shaper.damping_ratio': 0.5}), [('keep_travel', False)])
    assert plan.request is None and plan.changes == {'keep_travel': False}


def test_two_mode_requests_name_the_factor_and_the_product_is_the_convolution():
    one = shaper_request({})
    assert one == ShaperRequest(DesignRequest()) and one.method == 'zv' and is_cheap(one)
    two = shaper_request({'shaper.method': 'zvd', 'shaper.mode2.method': 'EI',
                          'shaper.mode2.frequency_hz': 2.1, 'shaper.mode2.band': []})
    assert two.second == DesignRequest('ei', 2.1) and two.method == 'zvd*ei' and is_cheap(two)
    product = design_product(two)
    expected = design_shaper('zvd').convolve(design_shaper('ei', 2.1))
    np.testing.assert_array_equal(product.times, expected.times)
    np.testing.assert_array_equal(product.amplitudes, expected.amplitudes)
    assert not is_cheap(shaper_request({'shaper.mode2.method': 'um_si'}))
    with pytest.raises(ShaperDesignError, match=r'^shaper.mode2.\*: shaper.mode2.band must'):
        shaper_request({'shaper.mode2.method': 'zv', 'shaper.mode2.band': [0.3]})
    with pytest.raises(ShaperDesignError, match=r'^shaper.mode2.\*: 3-hump EI equations'):
        design_product(shaper_request({'shaper.mode2.method': '3hump_ei',
                                       'shaper.mode2.damping_ratio': 0.9}))
    with pytest.raises(ShaperDesignError, match=r'^shaper.\*: 3-hump EI equations'):
        design_product(shaper_request({'shaper.method': '3hump_ei',
                                       'shaper.damping_ratio': 0.9,
                                       'shaper.mode2.method': 'zv'}))
    # 'none' (any case) turns the second mode off; any other name is checked as a method.
    assert check_parameter('shaper.mode2.method', ' None ') == (' None ', None)
    assert 'unknown method' in check_parameter('shaper.mode2.method', 'nope')[1]
    assert check_parameter('shaper.method', 'none')[1]
    plan = plan_request(CURRENT, [('shaper.mode2.method', 'zv'), ('shaper.frequency_hz', 0.9)])
    assert plan.request == ShaperRequest(DesignRequest(frequency_hz=0.9), DesignRequest())


def test_a_start_only_parameter_set_to_what_it_is_changes_nothing():
    plan = plan_request(CURRENT, [('enable_stamped_cmd_vel', False), ('keep_travel', False)])
    assert plan.reasons == [None, None] and plan.changes == {'keep_travel': False}
    plan = plan_request(CURRENT, [('enable_stamped_cmd_vel', True)])
    assert 'fixed while the node runs' in plan.reasons[0] and not plan.changes
    # At start (no current values) it is only type-checked.
    assert check_parameter('enable_stamped_cmd_vel', True) == (True, None)


def test_stamp_rules_name_the_input():
    check_stamp(None, 5.0, 1.0, 0.5, 'cmd_vel')               # unset: not checked
    check_stamp(10.9, 10.0, 10.0, 0.5, 'cmd_vel')
    for args, reason in [((11.5, None, 10.0, 0.5), 'cmd_vel stamp is 1.500 s ahead'),
                         ((9.99, 10.0, 10.0, 0.5), 'cmd_vel stamp 9.99.* older than the last one'),
                         ((9.0, None, 10.0, 0.5), 'cmd_vel stamp is 1.000 s old')]:
        with pytest.raises(InputFault, match=reason):
            check_stamp(*args, 'cmd_vel')
    check_stamp(1.0, None, 100.0, 0.0, 'cmd_vel')            # stale_after 0: never stale


def test_an_atomic_request_is_all_or_nothing():
    items = [('shaper.method', 'zvd'), ('shaper.vtol', math.nan)]
    plan = plan_request(CURRENT, items, atomic=True)
    assert plan.changes == {} and plan.request is None
    assert all(r and 'shaper.vtol' in r for r in plan.reasons)
    plan = plan_request(CURRENT, items[:1] + [('input_timeout_s', 2.0)], atomic=True)
    plan.refuse_design('cannot design: x')
    assert plan.changes == {} and all(plan.reasons)
    assert plan_request(CURRENT, [], atomic=True).refusals == []


def test_diagnostics_values_are_plain_text():
    assert format_value(np.float64(0.74)) == '0.74'
    assert format_value(np.array([0.5, 0.25])) == '[0.5, 0.25]'
    assert format_value([np.float64(1.0), -0.5]) == '[1.0, -0.5]'
    assert format_value((0.5, 1.5)) == '[0.5, 1.5]'
    assert format_value(None) == 'None' and format_value(3) == '3' and format_value('zv') == 'zv'


def test_command_stream_times_out_to_a_shaped_stop_and_goes_quiet():
    s = CommandStream(ZV, 2, velocity=[True, False])       # a velocity and a position
    assert s.tick(0.0, 0.5) == (None, False)                # quiet before any input
    y = s.input(1.0, [2.0, 3.0])
    np.testing.assert_allclose(y, [1.0, 1.5])
    y, stopped = s.tick(1.4, 0.5)
    assert not stopped and s.live
    y, stopped = s.tick(1.5, 0.5)
    assert stopped and not s.live and s.timeouts == 1
    np.testing.assert_allclose(y, [0.0, 1.5])               # velocity stop begins, position holds
    y, _ = s.tick(1.5 + ZV.duration, 0.5)
    np.testing.assert_allclose(y, [0.0, 3.0])
    assert not s.active and s.tick(3.0, 0.5) == (None, False)


def test_command_stream_without_timeout_keeps_publishing():
    s = CommandStream(ZV, 1)
    s.input(0.0, [1.0])
    for t in np.arange(0.01, 100.0, 7.0):
        y, stopped = s.tick(t, 0.0)
        assert y is not None and not stopped


def test_joint_checks():
    j = JointCommandStream(ZV)
    ok = {'names': ['a', 'b'], 'position': [1.0, 2.0], 'velocity': [], 'stamp': 10.0, 'now': 10.0,
          'stale_after': 0.5}
    j.check(**ok)
    for change, reason in [({'names': []}, 'no joint names'), ({'names': ['a', 'a']}, 'repeated'),
                           ({'position': [1.0]}, '2 names but 1 position'),
                           ({'velocity': [1.0, 2.0, 3.0]}, 'velocity'),
                           ({'position': [], 'velocity': []}, 'neither'),
                           ({'position': [math.nan, 1.0]}, 'not finite'),
                           ({'position': [1e308, 1.0]}, 'exceeds'),
                           ({'velocity': [0.0, -2e9]}, 'exceeds'),
                           ({'names': ['a', '']}, 'empty joint name'),
                           ({'stamp': 11.5}, 'ahead of the clock'),
                           ({'stamp': 9.0}, 'stale')]:
        with pytest.raises(InputFault, match=reason):
            j.check(**dict(ok, **change))
    j.input(10.0, ['a', 'b'], [1.0, 2.0], [], stamp=10.0)
    with pytest.raises(InputFault, match='out of order'):
        j.check(**dict(ok, stamp=9.99, now=10.0))
    j.check(**dict(ok, stamp=None))                          # unstamped: no stamp checks
    j.check(**dict(ok, stamp=10.9, position=[1e9, -1e9]))    # the largest command, 0.9 s ahead


def test_check_values_refuses_what_is_not_finite_numbers_in_one_line_and_passes_the_rest():
    for bad, reason in (([0.0, None], 'not a sequence of numbers'), (['x'], 'not a sequence'),
                        ([[1.0]], 'not a sequence'), (3.0, 'not a sequence'),
                        ([math.nan, 1.0], 'not finite'), ([-math.inf], 'not finite')):
        with pytest.raises(InputFault, match=reason) as err:
            check_values(bad, 'cmd_vel')
        assert '\n' not in str(err.value) and str(err.value).startswith('cmd_vel ')
    u = check_values((1, -2.5, 0.0, MAX_COMMAND, -MAX_COMMAND, 1e-300), 'cmd_vel')
    assert u.dtype == float and u.tolist() == [1.0, -2.5, 0.0, MAX_COMMAND, -MAX_COMMAND, 1e-300]
    assert check_values([], 'joint_command position').shape == (0,)


def test_inputs_beyond_max_command_are_refused_and_the_largest_keep_the_output_finite():
    um = design_shaper('um_zv', 0.74)
    with pytest.raises(InputFault, match='exceeds'):
        check_values([0.0, 1e308], 'cmd_vel')
    # 1e308 then -1e308 through UM-ZV (1, -1, 1) would sum to -inf.
    assert -1e308 - 1e308 == -math.inf
    s = CommandStream(um, 1)
    t = 0.0
    for k in range(300):
        t += 0.0137
        if k % 60 == 30:
            s.set_shaper(design_shaper('zvd' if k % 120 == 30 else 'um_zv', 0.74))
        y = s.input(t, check_values([MAX_COMMAND * (-1) ** k], 'cmd_vel'))
        assert np.all(np.isfinite(y)) and np.all(np.abs(y) < 1e3 * MAX_COMMAND)
        y, _ = s.tick(t + 0.005, 0.0)
        assert np.all(np.isfinite(y))


def test_joint_layout_change_continues_from_the_current_output():
    j = JointCommandStream(ZV)
    names, pos, vel = j.input(0.0, ['a'], [1.0], [0.5])
    assert pos == [1.0] and vel == [0.5 * ZV.amplitudes[0]]
    names, pos, vel = j.input(0.1, ['b', 'a'], [7.0, 1.0], [1.0, 0.5])
    assert names == ['b', 'a'] and j.resets == 1
    assert pos == [7.0, 1.0]
    assert vel == pytest.approx([1.0 * ZV.amplitudes[0], 0.25 + 0.25 * ZV.amplitudes[0]])


def test_design_worker_designs_off_process_and_reports_reasons():
    w = DesignWorker()
    try:
        cheap = w.design(DesignRequest('zvd'))
        assert w._proc is None                               # closed forms stay inline
        np.testing.assert_allclose(cheap.amplitudes, [0.25, 0.5, 0.25])
        robust = w.design(DesignRequest('um_zvd'), timeout=60.0)
        assert w._proc is not None and w._proc.pid != os.getpid()
        np.testing.assert_allclose(robust.amplitudes, design_shaper('um_zvd').amplitudes,
                                   atol=1e-9)
        with pytest.raises(ShaperDesignError, match='no solution'):   # infeasible
            w.design(DesignRequest('ei', damping_ratio=0.95, vtol=0.5), timeout=60.0)
        assert w._proc.is_alive()                            # a failed design: worker lives on
    finally:
        w.close()
    assert w._proc is None


def test_a_waiting_design_is_superseded_by_a_newer_one():
    w = DesignWorker()
    try:
        first = w.submit(DesignRequest('um_zvd'), timeout=60.0)     # starts the worker
        while not (first.running() or first.done()):
            time.sleep(0.001)
        waiting = w.submit(DesignRequest('um_ei'), timeout=60.0)
        newest = w.submit(DesignRequest('um_zv', damping_ratio=0.05), timeout=60.0)  # solved
        assert len(first.result(60).times) > 1
        with pytest.raises(ShaperDesignError, match='superseded'):
            waiting.result(60)
        np.testing.assert_allclose(newest.result(60).amplitudes, [1.0, -1.0, 1.0], atol=1e-9)
    finally:
        w.close()


def test_input_queue_depth_is_taken_at_start_only():
    assert check_parameter('input_queue_depth', 500, at_start=True) == (500, None)
    for value in (0, 100001, 2.5, True, '100'):
        value_, reason = check_parameter('input_queue_depth', value, at_start=True)
        assert value_ is None and 'input_queue_depth' in reason and '\n' not in reason
    _, reason = check_parameter('input_queue_depth', 500, current={'input_queue_depth': 100})
    assert 'fixed while the node runs' in reason and '-p input_queue_depth:=500' in reason
    assert check_parameter('input_queue_depth', 100, current={'input_queue_depth': 100}) == \
        (100, None)
    # The read-only parameters that show the shaper are not taken at start either.
    assert 'read-only' in check_parameter('shaper.times', [0.0], at_start=True)[1]
