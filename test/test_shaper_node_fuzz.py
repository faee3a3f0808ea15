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
Seeded, bounded fuzz of the shaper node, through its real services and topics.

(a) 1,000 random parameter requests through ``set_parameters`` and
``set_parameters_atomically``: every one answered, each refusal with a
one-line reason, nothing refused changes a parameter or the active shaper,
and the active shaper is always the design of the parameters the node shows.
(b) 10,000 malformed ``cmd_vel`` / ``joint_command`` messages among valid ones:
none reaches the output, every output sample is finite and inside the
envelope of the valid inputs, every refusal is counted on /diagnostics.
"""
import math

from input_shaper_ros.design_worker import design_product
from input_shaper_ros.shaper_params import DESIGN_KEYS, PARAMETERS, shaper_request
from node_harness import diag_counter, make_twist, PERIOD_NS, to_time, twist_values
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType as T, ParameterValue
from sensor_msgs.msg import JointState

pytestmark = [pytest.mark.ros, pytest.mark.slow]

NAN, INF = float('nan'), float('inf')
# 'enabled' swaps the active shaper for the identity: fuzzed with the bypass
# (test_shaper_node_ros2_control), where the active shaper is checked for it.
KNOWN = [p.name for p in PARAMETERS if p.name != 'enabled'] + ['use_sim_time']
UNKNOWN = ['~/shaper.vtol', '/input_shaper/shaper.method', 'shaper', 'shaper.', 'foo', '',
           'shaper.method.x', 'SHAPER.METHOD', 'qos_overrides./parameter_events.publisher.depth']
# Closed forms only: a fuzz of 1,000 requests cannot wait for optimisations
# (the worker's path has its own tests).
METHODS = ['zv', 'zvd', 'zvdd', 'ZVD', ' zvdd ', 'Zv', '', 'nonsense', 'zv\n', 'um_zv_', 'é']
DOUBLES = [0.0, 0.5, 0.74, 1.0, 2.0, -1.0, 1e-3, 1e3, 0.05, 0.2, 0.9, 100.0, 3600.0, NAN, INF,
           -INF, 1e308, -1e308, 5e-324]
ARRAYS = [[], [0.5, 1.5], [0.7, 1.4], [1.2, 0.8], [NAN, 1.5], [0.5, INF], [0.0] * 6, [1.0],
          [1.0] * 6, [0.5, 1.5, 2.0], [-1.0], [1e308] * 6]


def random_parameter(rng):
    """(message, python value or None if unreadable) for a random name, type and value."""
    r = rng.random()
    name = str(rng.choice(KNOWN)) if r < 0.85 else str(rng.choice(UNKNOWN))
    kind = int(rng.choice([T.PARAMETER_NOT_SET, T.PARAMETER_BOOL, T.PARAMETER_INTEGER,
                           T.PARAMETER_DOUBLE, T.PARAMETER_DOUBLE, T.PARAMETER_DOUBLE,
                           T.PARAMETER_STRING, T.PARAMETER_STRING, T.PARAMETER_BYTE_ARRAY,
                           T.PARAMETER_BOOL_ARRAY, T.PARAMETER_INTEGER_ARRAY,
                           T.PARAMETER_DOUBLE_ARRAY, T.PARAMETER_DOUBLE_ARRAY,
                           T.PARAMETER_STRING_ARRAY, 42]))
    v = ParameterValue(type=kind)
    value = None
    if kind == T.PARAMETER_BOOL:
        v.bool_value = value = bool(rng.random() < 0.5)
    elif kind == T.PARAMETER_INTEGER:
        v.integer_value = value = int(rng.choice([0, 1, 2, -1, 5000, 2 ** 63 - 1, -2 ** 63]))
    elif kind == T.PARAMETER_DOUBLE:
        value = float(rng.choice(DOUBLES)) if rng.random() < 0.8 else float(rng.uniform(-1, 3))
        v.double_value = value
    elif kind == T.PARAMETER_STRING:
        v.string_value = value = str(rng.choice(METHODS))
    elif kind == T.PARAMETER_BYTE_ARRAY:
        v.byte_array_value = value = [b'\x01'] if rng.random() < 0.5 else []
    elif kind == T.PARAMETER_BOOL_ARRAY:
        v.bool_array_value = value = [True] if rng.random() < 0.5 else []
    elif kind == T.PARAMETER_INTEGER_ARRAY:
        v.integer_array_value = value = [[1, 2], [0] * 6, [], [3]][int(rng.integers(4))]
    elif kind == T.PARAMETER_DOUBLE_ARRAY:
        value = ARRAYS[int(rng.integers(len(ARRAYS)))]
        if rng.random() < 0.3:
            value = sorted(float(x) for x in rng.uniform(0.2, 2.5, 2))
        v.double_array_value = value
    elif kind == T.PARAMETER_STRING_ARRAY:
        v.string_array_value = value = ['zv'] if rng.random() < 0.5 else []
    return ParameterMsg(name=name, value=v), value


def _nonfinite(value):
    vals = value if isinstance(value, list) else [value]
    return any(isinstance(x, float) and not math.isfinite(x) for x in vals)


def _snapshot(client):
    names = list(DESIGN_KEYS) + ['shaper.times', 'shaper.amplitudes', 'publish_rate_hz',
                                 'input_timeout_s', 'max_velocity', 'max_joint_velocity',
                                 'keep_travel', 'design_timeout_s', 'use_sim_time',
                                 'trajectory_sample_s', 'joint_limits', 'command_joints',
                                 'command_interface']
    got = client.get_parameters(names)
    return {k: (list(v) if isinstance(v, (list, tuple)) or hasattr(v, 'tolist') else v)
            for k, v in got.items()}


def test_fuzz_parameter_services_1000_requests(shaper_nodes):
    rng = np.random.default_rng(20261215)
    node = shaper_nodes.start('-p', 'shaper.method:=zvd', '-p', 'input_timeout_s:=0.0')
    client, proc = node.client, node.proc
    state = _snapshot(client)
    latches, answered, refused = 0, 0, 0
    for k in range(1000):
        atomic = rng.random() < 0.3
        items = [random_parameter(rng) for _ in range(int(rng.integers(0, 5)))]
        results = client.set_messages([m for m, _ in items], atomic)
        answered += 1
        assert len(results) == (1 if atomic else len(items)), (k, results)
        for r in results:
            assert r.successful or (r.reason and '\n' not in r.reason), (k, r)
            refused += not r.successful
        ok = [results[0].successful] * len(items) if atomic else [r.successful
                                                                  for r in results]
        for (m, value), good in zip(items, ok):
            # Rules that hold whatever the implementation: no NaN/Inf, no
            # unknown name, nothing read-only, no undefined type is ever set.
            if good:
                assert not _nonfinite(value), (k, m)
                assert m.name in KNOWN and m.name not in ('shaper.times',
                                                          'shaper.amplitudes'), (k, m)
                assert m.value.type != 42, (k, m)
        new = _snapshot(client)
        set_names = {m.name for (m, _), good in zip(items, ok) if good}
        # Nothing refused changed anything: every parameter not set is as it was.
        for name in new:
            if name not in set_names and name not in ('shaper.times', 'shaper.amplitudes'):
                assert new[name] == state[name], (k, name, items, results)
        if set_names & set(DESIGN_KEYS):
            latches += 1
        else:
            assert (new['shaper.times'], new['shaper.amplitudes']) == (
                state['shaper.times'], state['shaper.amplitudes']), (k, items)
        # The active shaper is the design of the parameters the node shows
        # (both modes when shaper.mode2.method is set).
        shaper = design_product(shaper_request(new))
        np.testing.assert_allclose(new['shaper.times'], shaper.times, atol=1e-12)
        np.testing.assert_allclose(new['shaper.amplitudes'], shaper.amplitudes, atol=1e-12)
        state = new
    assert proc.poll() is None
    print(f'{answered} requests answered, {refused} refusals, {latches} retunes')
    assert 0.2 * answered < refused and latches > 50, (refused, latches)
    # The node still retunes and streams.
    results = client.set_parameters(publish_rate_hz=100.0, max_velocity=[0.0],
                                    max_joint_velocity=0.0, input_timeout_s=0.0,
                                    shaper__method='zv', shaper__frequency_hz=0.74,
                                    shaper__damping_ratio=0.0, shaper__mode2__method='none')
    assert all(r.successful for r in results), results
    latches += 1
    client.spin_until(lambda: len(client.active) == 1 + latches, 'the last shaper')
    m = client.active[-1]
    n = m.layout.dim[1].size
    np.testing.assert_allclose(m.data[:n], design_product(shaper_request(
        {'shaper.method': 'zv'})).times, atol=1e-12)
    assert len(client.active) == 1 + latches            # one latch per design request
    client.pub_twist.publish(make_twist([0.5, 0, 0, 0, 0, 0]))
    client.spin_until(lambda: len(client.twists) > 20, 'the stream')
    assert client.twists[0].linear.x == 0.25


# --------------------------------------------------------------------------
BAD_VALUES = [NAN, INF, -INF, 1e308, -1e308, 2e9, -1e10]
#: History depth of the node's cmd_vel / joint_command subscriptions (keep
#: last): an 11th unread message pushes out the oldest.
INPUT_DEPTH = 10
NAMES = ['a', 'b']


def _joint(names, pos, vel, stamp_ns):
    m = JointState(name=list(names), position=[float(x) for x in pos],
                   velocity=[float(x) for x in vel])
    m.header.stamp = to_time(stamp_ns) if stamp_ns else m.header.stamp
    return m


def _bad_joint(rng, now_ns, last_stamp_ns):
    pos, vel = list(rng.uniform(-1, 1, 2)), list(rng.uniform(-1, 1, 2))
    kind = int(rng.integers(10))
    names, stamp = list(NAMES), (now_ns if rng.random() < 0.5 else 0)
    if kind == 0:
        (pos if rng.random() < 0.5 else vel)[int(rng.integers(2))] = float(rng.choice(BAD_VALUES))
    elif kind == 1:
        pos = list(rng.uniform(-1, 1, int(rng.choice([1, 3]))))
    elif kind == 2:
        vel = list(rng.uniform(-1, 1, int(rng.choice([1, 3]))))
    elif kind == 3:
        names = ['a', 'a']
    elif kind == 4:
        names = []
        pos, vel = (pos, vel) if rng.random() < 0.5 else ([], [])
    elif kind == 5:
        names = ['a', '']
    elif kind == 6:
        pos, vel = [], []
    elif kind == 7:                      # out of order
        stamp = last_stamp_ns - int(rng.integers(1000, 500_000_000))
    elif kind == 8:                      # far future
        stamp = now_ns + int(rng.uniform(1.5, 1e5) * 1e9)
    else:                                # stale (input_timeout_s is 50 s)
        stamp = now_ns - int(rng.uniform(60, 90) * 1e9)
    return _joint(names, pos, vel, stamp)


def _node_report(client, log):
    """Report the node's refusal counts, last fault and log: a failed wait explains itself."""
    # Diagnostics go out on the node's clock: move it for a fresh report.
    n = len(client.diags)
    client.set_clock(client.now_ns + 20 * PERIOD_NS)
    try:
        client.spin_until(lambda: len(client.diags) > n, 'a fresh diagnostics report', 5.0)
    except AssertionError:
        pass                                # report what there is
    faults = [kv.value for d in client.diags for s in d.status for kv in s.values
              if kv.key == 'last_fault' and kv.value]
    counts = {k: diag_counter(client, k) for k in ('cmd_vel_rejected', 'joint_command_rejected')}
    tail = log.read_text()[-1500:] if log.exists() else ''
    return (f'node counters {counts}, last fault {faults[-1] if faults else None!r}, '
            f'{len(client.diags)} diagnostics received; node log tail:\n{tail}')


def test_fuzz_10000_malformed_inputs_never_reach_the_output(shaper_nodes):
    rng = np.random.default_rng(7)
    node = shaper_nodes.start('-p', 'shaper.method:=zvd', '-p', 'input_timeout_s:=50.0',
                              sim_time=True)
    client, proc, log = node.client, node.proc, node.log
    bad = {'cmd_vel': 0, 'joint_command': 0}
    expect = {'cmd_vel': 0, 'joint_command': 0}         # outputs due on each topic
    got = {'cmd_vel': client.twists, 'joint_command': client.joints}
    active = set()
    last_stamp = client.now_ns
    batches = 0

    def wait_outputs():
        for topic, n in expect.items():
            try:
                client.spin_until(lambda: len(got[topic]) >= n, f'{topic} output {n}')
            except AssertionError as exc:
                raise AssertionError(f'{exc} (batch {batches}, refused so far {bad}); '
                                     f'{_node_report(client, log)}') from None
            assert len(got[topic]) == n, (topic, len(got[topic]), n)

    # A stamped command first: "out of order" needs one before it. Its
    # output is awaited like every batch's: the node keeps the last
    # INPUT_DEPTH messages of a topic, so no more than that may be in flight.
    client.pub_joint.publish(_joint(NAMES, [0.0, 0.0], [0.0, 0.0], last_stamp))
    expect['joint_command'] += 1
    active.add('joint_command')
    wait_outputs()
    while bad['cmd_vel'] + bad['joint_command'] < 10_000:
        # k bad ones and a valid one: at most INPUT_DEPTH (10) in flight.
        k = min(int(rng.integers(1, INPUT_DEPTH)),
                10_000 - bad['cmd_vel'] - bad['joint_command'])
        if rng.random() < 0.5:
            for _ in range(k):
                u = list(rng.uniform(-1, 1, 6))
                for j in rng.choice(6, int(rng.integers(1, 4)), replace=False):
                    u[j] = float(rng.choice(BAD_VALUES))
                client.pub_twist.publish(make_twist(u))
            client.pub_twist.publish(make_twist(rng.uniform(-1, 1, 6)))
            topic = 'cmd_vel'
        else:
            for _ in range(k):
                client.pub_joint.publish(_bad_joint(rng, client.now_ns, last_stamp))
            stamp = client.now_ns if rng.random() < 0.7 else 0
            client.pub_joint.publish(_joint(NAMES, rng.uniform(-1, 1, 2),
                                            rng.uniform(-1, 1, 2), stamp))
            last_stamp = stamp or last_stamp
            topic = 'joint_command'
        bad[topic] += k
        expect[topic] += 1                       # the valid one's immediate output
        active.add(topic)
        wait_outputs()                           # in order: the bad ones were taken
        batches += 1
        if batches % 25 == 0:                    # the clock moves: timer outputs too
            client.set_clock(client.now_ns + PERIOD_NS)
            for topic in active:
                expect[topic] += 1
            wait_outputs()
    # Every output finite and inside the valid inputs' envelope [-1, 1]
    # (ZVD's amplitudes are positive: its output is a mean of inputs).
    assert all(len(m.position) == len(m.velocity) == 2 for m in client.joints)
    flat = np.array([twist_values(m) for m in client.twists]).ravel().tolist()
    flat = np.array(flat + [v for m in client.joints for v in (*m.position, *m.velocity)])
    assert np.all(np.isfinite(flat)) and np.max(np.abs(flat)) <= 1.0, np.max(np.abs(flat))
    assert all(list(m.name) == NAMES for m in client.joints)
    # Every refusal counted (diagnostics go out on the node's clock).
    for _ in range(15):
        client.set_clock(client.now_ns + PERIOD_NS)
        for topic in active:
            expect[topic] += 1
        wait_outputs()

    def counted():
        return (diag_counter(client, 'cmd_vel_rejected') == bad['cmd_vel']
                and diag_counter(client, 'joint_command_rejected') == bad['joint_command'])
    client.spin_until(counted, f'the rejection counts {bad}')
    assert proc.poll() is None
