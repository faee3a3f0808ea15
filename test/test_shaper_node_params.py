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
The shaper node's parameter services, through the real services of a real node.

Every request is answered (refusals with a one-line reason), nothing refused
changes the active shaper, and a plain ``set_parameters`` of several design
parameters (what ``ros2 param load`` sends) is designed and latched once.
"""

from input_shaper_ros.shapers import design_shaper
from node_harness import active, design_events, make_twist, private_ns, start_node
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, SetParameters
from rclpy.parameter import Parameter

pytestmark = pytest.mark.ros

NAN, INF = float('nan'), float('inf')


def msg(name, value=None, type_=None):
    """Return a Parameter message; `type_` forces the type (a raw request, as any client sends)."""
    if type_ is None:
        return Parameter(name, value=value).to_parameter_msg()
    return ParameterMsg(name=name, value=ParameterValue(type=type_))


def assert_refused(result, *words):
    assert not result.successful, result
    assert result.reason and '\n' not in result.reason, result.reason
    for w in words:
        assert w in result.reason, (w, result.reason)


# Wrong types for every parameter, NaN/Inf/huge, empty arrays, prefixed names.
BAD = [
    ('shaper.band', 2.5, 'shaper.band'),                  # the reported bug
    ('shaper.band', 'wide', 'shaper.band'),
    ('shaper.band', [0.5, 1.5, 2.0], 'shaper.band'),
    ('shaper.band', [NAN, 1.5], 'shaper.band'),
    ('shaper.band', [0.5, INF], 'shaper.band'),
    ('shaper.band', [True, False], 'shaper.band'),
    ('shaper.band', ['a', 'b'], 'shaper.band'),
    ('shaper.band', [1.2, 0.8], 'shaper.band'),
    ('shaper.method', 3, 'shaper.method'),
    ('shaper.method', 'nonsense', 'unknown method'),
    ('shaper.method', ['zv'], 'shaper.method'),
    ('shaper.method', '', 'unknown method'),
    ('shaper.frequency_hz', 'fast', 'shaper.frequency_hz'),
    ('shaper.frequency_hz', True, 'shaper.frequency_hz'),
    ('shaper.frequency_hz', NAN, 'finite'),
    ('shaper.frequency_hz', INF, 'finite'),
    ('shaper.frequency_hz', 1e308, 'shaper.frequency_hz'),
    ('shaper.frequency_hz', -1.0, 'shaper.frequency_hz'),
    ('shaper.frequency_hz', [0.74], 'shaper.frequency_hz'),
    ('shaper.damping_ratio', 1.0, '[0, 0.99]'),
    ('shaper.damping_ratio', -INF, 'finite'),
    ('shaper.vtol', 1.0, '[0.0001, 1)'),
    ('shaper.vtol', 0.0, '[0.0001, 1)'),
    ('shaper.vtol', 1, '[0.0001, 1)'),
    ('shaper.insensitivity', 2.0, '[0, 2)'),
    ('shaper.insensitivity', NAN, 'finite'),
    ('shaper.negative_amplitude', 1.5, '[0, 1]'),
    ('shaper.negative_amplitude', 'half', 'shaper.negative_amplitude'),
    ('shaper.amplitudes', [1.0], 'read-only'),
    ('shaper.times', [0.0], 'read-only'),
    ('shaper.times', 'x', 'read-only'),
    ('publish_rate_hz', 0.0, 'publish_rate_hz'),
    ('publish_rate_hz', NAN, 'finite'),
    ('publish_rate_hz', 'fast', 'publish_rate_hz'),
    ('input_timeout_s', -1.0, 'input_timeout_s'),
    ('input_timeout_s', INF, 'finite'),
    ('max_velocity', [], 'max_velocity'),
    ('max_velocity', [1.0, 2.0], 'max_velocity'),
    ('max_velocity', [NAN], 'max_velocity'),
    ('max_velocity', [-1.0], 'max_velocity'),
    ('max_velocity', 1.0, 'max_velocity'),
    ('max_velocity', ['a'], 'max_velocity'),
    ('max_joint_velocity', INF, 'finite'),
    ('max_joint_velocity', -0.5, 'max_joint_velocity'),
    ('keep_travel', 1, 'keep_travel'),
    ('keep_travel', 'yes', 'keep_travel'),
    ('design_timeout_s', 0.0, 'design_timeout_s'),
    ('use_sim_time', True, 'use_sim_time'),
    ('use_sim_time', 'no', 'use_sim_time'),
    ('~/shaper.vtol', 0.1, "use 'shaper.vtol'"),
    ('/input_shaper/shaper.method', 'zvd', "use 'shaper.method'"),
    ('shaper.vtl', 0.1, "did you mean 'shaper.vtol'"),
    ('no_such_parameter', 1.0, 'unknown parameter'),
    ('', 1.0, 'name'),
]


def test_every_bad_value_is_refused_with_a_reason_and_the_services_keep_answering(wall_node):
    client, proc, _ = wall_node
    before = active(client)
    n_active = len(client.active)
    msgs = [msg(name, value) for name, value, _ in BAD]
    # Raw messages no ros2 client would send: NOT_SET for a static and for the
    # dynamically typed parameter, and a type ROS does not define.
    raw = [(msg('shaper.vtol', type_=ParameterType.PARAMETER_NOT_SET), 'shaper.vtol'),
           (msg('shaper.method', type_=42), 'unknown parameter type 42'),
           (msg('shaper.band', type_=42), 'unknown parameter type 42'),
           (msg('no_such_parameter', type_=ParameterType.PARAMETER_NOT_SET), 'unknown')]
    for atomic in (False, True):
        for m, (name, value, word) in zip(msgs, BAD):
            (result,) = client.set_messages([m], atomic)
            assert_refused(result, word)
        for m, word in raw:
            (result,) = client.set_messages([m], atomic)
            assert_refused(result, word)
        # All at once: every one answered, each with its own reason.
        results = client.set_messages(msgs, atomic)
        if atomic:
            assert_refused(results[0])
        else:
            assert len(results) == len(BAD)
            for result, (_, _, word) in zip(results, BAD):
                assert_refused(result, word)
    # Nothing refused changed the shaper or the parameters.
    assert proc.poll() is None
    got = client.get_parameters(['shaper.times', 'shaper.band', 'shaper.vtol', 'shaper.method'])
    assert got['shaper.times'] == before[0] and got['shaper.band'] is None
    assert got['shaper.vtol'] == 0.05 and got['shaper.method'] == 'zv'
    # The services still answer, and a valid set retunes (an int taken as a float,
    # an empty array of any type as "no band").
    results = client.set_parameters(shaper__method='zvd', shaper__frequency_hz=1,
                                    shaper__band=[])
    assert all(r.successful for r in results), results
    client.spin_until(lambda: len(client.active) == n_active + 1, 'the ZVD shaper')
    times, amps = active(client)
    np.testing.assert_allclose(times, design_shaper('zvd', 1.0).times, atol=1e-12)
    assert client.get_parameters(['shaper.frequency_hz'])['shaper.frequency_hz'] == 1.0
    assert len(client.active) == n_active + 1
    # Other services too: an unknown name is answered (empty), never a dead thread.
    res = client.call(client.describe_client, DescribeParameters.Request(names=['nope']))
    assert list(res.descriptors) == []
    client.pub_twist.publish(make_twist([0.3, 0, 0, 0, 0, 0]))
    client.spin_until(lambda: client.twists, 'a shaped output')


def test_descriptors_match_what_the_node_accepts(wall_node):
    client, _, _ = wall_node
    names = ['shaper.damping_ratio', 'shaper.vtol', 'shaper.amplitudes', 'shaper.times',
             'shaper.band', 'publish_rate_hz']
    res = client.call(client.describe_client, DescribeParameters.Request(names=names))
    d = dict(zip(names, res.descriptors))
    assert d['shaper.amplitudes'].read_only and d['shaper.times'].read_only
    assert not d['shaper.vtol'].read_only and d['shaper.band'].dynamic_typing
    rng = d['shaper.damping_ratio'].floating_point_range[0]
    # the library's own ranges (DAMPING_RATIO_MAX, VTOL_RANGE), not wider ones
    assert (rng.from_value, rng.to_value) == (0.0, 0.99)
    assert '[0, 0.99]' in d['shaper.damping_ratio'].additional_constraints
    assert '[0.0001, 1)' in d['shaper.vtol'].additional_constraints
    # The inclusive ends the design takes are accepted, the open ones refused.
    (ok,) = client.set_parameters(shaper__damping_ratio=0.0)
    assert ok.successful
    for name, value in (('shaper__damping_ratio', 1.0), ('shaper__damping_ratio', 0.995),
                        ('shaper__vtol', 1.0), ('shaper__vtol', 0.0),
                        ('shaper__vtol', 5e-5)):
        (r,) = client.set_parameters(**{name: value})
        assert_refused(r, name.replace('__', '.'))
    (ok,) = client.set_parameters(shaper__vtol=0.999999)
    assert ok.successful
    # The read-only parameters show the active shaper (the node updates them).
    times, amps = active(client)
    got = client.get_parameters(['shaper.times', 'shaper.amplitudes'])
    assert got['shaper.times'] == times and got['shaper.amplitudes'] == amps
    # Diagnostics values are plain numbers (not np.float64(...)).
    client.spin_until(lambda: any(s.name == 'input_shaper: shaper' for d in client.diags
                                  for s in d.status), 'a diagnostics report')
    shaper = [s for d in client.diags for s in d.status if s.name == 'input_shaper: shaper'][-1]
    values = {kv.key: kv.value for kv in shaper.values}
    assert 'np.' not in ''.join(values.values()), values
    assert [float(v) for v in values['times'].strip('[]').split(',')] == times
    assert float(values['frequency_hz']) == 0.74


# --------------------------------------------------------------------------
def _flatten(tree, prefix=''):
    out = {}
    for k, v in tree.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f'{prefix}{k}.'))
        else:
            out[f'{prefix}{k}'] = v
    return out


def test_a_request_of_several_design_parameters_is_designed_and_latched_once(wall_node):
    import yaml
    from node_harness import ROOT
    client, _, log = wall_node
    n = len(client.active)
    # What `ros2 param load` sends for a parameter file: one plain set_parameters.
    values = _flatten(yaml.safe_load((ROOT / 'config' / 'ei.yaml').read_text())
                      ['input_shaper']['ros__parameters'])
    values['shaper.frequency_hz'] = 0.9
    results = client.set_messages([msg(k, v) for k, v in values.items()])
    assert all(r.successful for r in results), results
    client.spin_until(lambda: len(client.active) > n and design_events(client),
                      'the EI shaper and its event')
    times, amps = active(client)
    np.testing.assert_allclose(times, design_shaper('ei', 0.9).times, atol=1e-12)
    # One set: every parameter in one event, with the read-only ones showing the shaper.
    (event,) = design_events(client)
    shown = {p.name: list(p.value.double_array_value) for p in event.changed_parameters}
    assert set(shown) == set(values) | {'shaper.times', 'shaper.amplitudes'}
    assert (shown['shaper.times'], shown['shaper.amplitudes']) == (times, amps)
    # An invalid parameter among valid ones: refused with its reason, the valid
    # ones set together, one new shaper.
    client.events.clear()
    results = client.set_parameters(shaper__method='zvd', shaper__vtol=1.5,
                                    shaper__damping_ratio=0.2, input_timeout_s=2.0)
    assert [r.successful for r in results] == [True, False, True, True]
    assert_refused(results[1], 'shaper.vtol')
    client.spin_until(lambda: len(client.active) > n + 1 and design_events(client),
                      'the ZVD shaper and its event')
    np.testing.assert_allclose(active(client)[0], design_shaper('zvd', 0.9, 0.2).times,
                               atol=1e-12)
    (event,) = design_events(client)
    assert {p.name for p in event.changed_parameters} == {
        'shaper.method', 'shaper.damping_ratio', 'input_timeout_s', 'shaper.times',
        'shaper.amplitudes'}
    # Valid one by one, not together (EI cannot be met at damping 0.95 within 5 %):
    # the design parameters are refused with the design's reason, the rest set.
    results = client.set_parameters(shaper__method='ei', shaper__damping_ratio=0.95,
                                    shaper__vtol=0.01, input_timeout_s=3.0)
    assert [r.successful for r in results] == [False, False, False, True]
    for r in results[:3]:
        assert_refused(r, 'cannot design')
    got = client.get_parameters(['shaper.method', 'shaper.damping_ratio', 'input_timeout_s'])
    assert got == {'shaper.method': 'zvd', 'shaper.damping_ratio': 0.2, 'input_timeout_s': 3.0}
    # Atomic stays all or nothing.
    (result,) = client.set_messages([msg('shaper.method', 'zv'), msg('input_timeout_s', 4.0),
                                     msg('shaper.vtol', NAN)], atomic=True)
    assert_refused(result, 'shaper.vtol')
    assert client.get_parameters(['input_timeout_s'])['input_timeout_s'] == 3.0
    (result,) = client.set_messages([msg('shaper.method', 'zv'), msg('input_timeout_s', 4.0)],
                                    atomic=True)
    assert result.successful
    client.spin_until(lambda: len(client.active) > n + 2, 'the ZV shaper')
    # Every retune one shaper, nothing in between; one log line per request.
    assert len(client.active) == n + 3
    text = log.read_text()
    assert text.count('active shaper:') == 4, text        # start + three retunes


def test_a_handler_that_raises_is_answered_and_the_services_serve_on():
    """ParameterHost, below any node's rules: an exception is a refusal, not a dead thread."""
    import rclpy
    from rclpy.node import Node
    from input_shaper_ros.ros_main import ParameterHost
    from node_harness import Client

    ns, _ = private_ns()
    context = rclpy.Context()
    rclpy.init(context=context)
    calls = []

    async def broken(request, response):
        calls.append(1)
        raise RuntimeError('boom\nsecond line')

    node = Node('input_shaper', namespace=ns, context=context, start_parameter_services=False)
    node.declare_parameter('x', 1.0)
    host = ParameterHost(node, broken, broken)
    client = Client(ns)
    try:
        # Nothing is served until the host is started (the node is whole by then).
        client.spin_until(client.set_client.service_is_ready, 'the set_parameters server')
        early = client.set_client.call_async(SetParameters.Request())
        with pytest.raises(AssertionError, match='timed out'):
            client.spin_until(early.done, 'an answer before start', timeout=0.5)
        host.start()
        client.spin_until(early.done, 'the answer once started')
        assert calls == [1]
        for _ in range(3):
            (r,) = client.set_messages([msg('x', 2.0)])
            assert_refused(r, 'internal error: RuntimeError: boom')
            (r,) = client.set_messages([msg('x', 2.0), msg('y', 1.0)], atomic=True)
            assert_refused(r, 'boom')
            results = client.set_messages([msg('x', 2.0), msg('x', 3.0)])
            assert len(results) == 2 and not any(r.successful for r in results)
        assert len(calls) == 10
        assert client.get_parameter('x') == 1.0              # rclpy's own handlers serve on
    finally:
        client.close()
        host.close()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize('wall_node', [('-p', 'input_queue_depth:=500')], indirect=True)
def test_input_queue_depth_is_set_at_start_and_read_only_after(wall_node):
    client, _, _ = wall_node
    assert client.get_parameters(['input_queue_depth'])['input_queue_depth'] == 500
    res = client.call(client.describe_client,
                      DescribeParameters.Request(names=['input_queue_depth']))
    (d,) = res.descriptors
    assert d.read_only and d.type == ParameterType.PARAMETER_INTEGER
    assert (d.integer_range[0].from_value, d.integer_range[0].to_value) == (1, 100000)
    (r,) = client.set_parameters(input_queue_depth=1000)
    assert_refused(r, 'input_queue_depth', 'fixed while the node runs')
    assert client.get_parameters(['input_queue_depth'])['input_queue_depth'] == 500


@pytest.mark.parametrize('value, words', [('0', 'in [1, 100000]'), ('2.5', 'an integer')])
def test_a_bad_input_queue_depth_stops_the_start_with_one_line(tmp_path, value, words):
    log = tmp_path / 'node.log'
    proc = start_node('-p', f'input_queue_depth:={value}', log=log)
    assert proc.wait(30) != 0
    text = log.read_text()
    assert f'input_queue_depth must be {words}' in text and 'Traceback' not in text, text
