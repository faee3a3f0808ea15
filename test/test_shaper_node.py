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
Topic-level tests of the shaper node: a real node in a subprocess, on sim time.

The test owns /clock, so every output's time is known and the node's output
is checked against the convolution, sum_i A_i u(t - t_i), to 1e-9 at every
published sample.
"""
import json
import math
import time

from exact_travel import impulses, node_events, replay
from geometry_msgs.msg import Twist, TwistStamped
from input_shaper_ros.shapers import design_shaper
from input_shaper_ros.stamps import stamp_ns
from node_harness import (active, design_events, diag_counter, make_twist, PERIOD_NS,
                          reference, T0_NS, to_time, TwistRig)
import numpy as np
import pytest
from sensor_msgs.msg import JointState

pytestmark = pytest.mark.ros

MS = 1_000_000
ZVD = design_shaper('zvd', 0.74)
EI = design_shaper('ei', 0.74)


def check_exact(rig, shaper, initial=None):
    worst = 0.0
    for ns, y in rig.outputs:
        ref = reference(rig.log, shaper, ns, initial)
        worst = max(worst, max(abs(a - b) for a, b in zip(y, ref)))
    assert worst <= 1e-9, f'largest deviation from the convolution {worst:g}'
    return worst


def run(rig, events):
    """events: (time_ns, kind, payload) in time order; ticks every period between."""
    for ns, kind, payload in events:
        # Every period boundary up to `ns` is a timer tick.
        nxt = (rig.c.now_ns // rig.period + 1) * rig.period
        while nxt < ns:
            rig.advance_to(nxt)
            nxt += rig.period
        if ns > rig.c.now_ns:
            rig.advance_to(ns)
        if kind == 'in':
            rig.send(payload)
        elif kind == 'retune':
            results = rig.retune(**payload)
            assert all(r.successful for r in results), results


# --------------------------------------------------------------------------
@pytest.mark.parametrize('sim_node', [('-p', 'shaper.method:=zvd', '-p',
                                       'input_timeout_s:=1000.0')], indirect=True)
def test_step_and_trapezoid_come_out_as_the_exact_convolution(sim_node):
    client, _ = sim_node
    rig = TwistRig(client)
    t = T0_NS + 23 * MS + 417                      # inputs off the timer grid
    step = [1.0, 0.0, 0.0, 0.0, 0.0, -0.5]
    events = [(t, 'in', step)]
    # Probe 1 us either side of each impulse of the step (a repeated value
    # changes nothing): an impulse time rounded to the output period shows.
    for off in ZVD.times[1:]:
        due = t + off * 1e9
        events += [(math.floor(due) - 1000, 'in', step), (math.ceil(due) + 1000, 'in', step)]
    # Trapezoid on linear.y: 10 increments up at 20 Hz, hold, 10 down.
    t += 1700 * MS
    for k in range(1, 11):
        events.append((t + k * 50 * MS, 'in', [1.0, 0.08 * k, 0, 0, 0, -0.5]))
    t += 550 * MS + 500 * MS
    for k in range(9, -1, -1):
        t += 50 * MS + 3
        events.append((t, 'in', [1.0, 0.08 * k, 0, 0, 0, -0.5]))
    events.append((t + 1500 * MS, 'in', [0.0] * 6))
    events.append((t + 3000 * MS, 'end', None))
    run(rig, events)
    # The first impulse is passed on at once: the step's immediate output.
    first = rig.outputs[0]
    probes = [y for ns, y in rig.outputs if ns in {e[0] for e in events[1:5]}]
    assert [p[0] for p in probes] == pytest.approx([0.25, 0.75, 0.75, 1.0], abs=1e-12)
    assert first[0] == events[0][0]
    np.testing.assert_allclose(first[1], np.array(step) * ZVD.amplitudes[0], rtol=0, atol=1e-15)
    assert len(rig.outputs) > 500
    check_exact(rig, ZVD)
    assert rig.outputs[-1][1] == pytest.approx([0.0] * 6, abs=1e-12)


# --------------------------------------------------------------------------
def joint_msg(names, position=(), velocity=(), stamp_ns=None):
    m = JointState()
    m.name = list(names)
    m.position = [float(v) for v in position]
    m.velocity = [float(v) for v in velocity]
    if stamp_ns is not None:
        m.header.stamp = to_time(stamp_ns)
    return m


class JointRig(TwistRig):
    """As TwistRig, for joint_command; outputs are (stamp_ns, names, pos, vel)."""

    def _expect(self, n, what):
        c = self.c
        target = len(self.outputs) + n
        c.spin_until(lambda: len(c.joints) >= target, what)
        assert len(c.joints) == target, f'extra output while waiting for {what}'
        for m in c.joints[len(self.outputs):]:
            ns = stamp_ns(m.header.stamp)
            assert ns == c.now_ns            # the output is stamped with the node's clock
            self.outputs.append((ns, list(m.name), list(m.position), list(m.velocity)))

    def send_joint(self, msg, values, expect=1):
        self.ensure_clock()
        self.c.pub_joint.publish(msg)
        if expect:
            self.log.append((self.c.now_ns, 'in', values))
            self.active = True
            self._expect(1, f'the joint output at {self.c.now_ns}')


@pytest.mark.parametrize('sim_node', [('-p', 'shaper.method:=ei', '-p',
                                       'input_timeout_s:=1000.0')], indirect=True)
def test_joint_command_is_shaped_exactly_and_a_new_name_set_restarts_smoothly(sim_node):
    client, _ = sim_node
    rig = JointRig(client)
    names = ['hoist', 'trolley']
    start = T0_NS + 5 * MS + 11
    rig.advance_to(start)
    # First message: positions start where commanded, velocities from 0.
    rig.send_joint(joint_msg(names, [0.3, -1.0], [0.0, 0.2], start), [0.3, -1.0, 0.0, 0.2])
    initial = [0.3, -1.0, 0.0, 0.0]
    t = start
    moves = [([0.5, -1.0], [0.0, 0.2]), ([0.5, 0.4], [-0.1, 0.2]), ([0.5, 0.4], [0.0, 0.0])]
    for pos, vel in moves:
        t += 400 * MS + 7
        while (rig.c.now_ns // PERIOD_NS + 1) * PERIOD_NS < t:
            rig.advance_to((rig.c.now_ns // PERIOD_NS + 1) * PERIOD_NS)
        rig.advance_to(t)
        rig.send_joint(joint_msg(names, pos, vel, t), pos + vel)
    for _ in range(150):
        rig.advance_to((rig.c.now_ns // PERIOD_NS + 1) * PERIOD_NS)
    worst = 0.0
    for ns, got_names, pos, vel in rig.outputs:
        assert got_names == names
        ref = reference(rig.log, EI, ns, initial)
        worst = max(worst, max(abs(a - b) for a, b in zip(pos + vel, ref)))
    assert worst <= 1e-9
    assert rig.outputs[0][2] == [0.3, -1.0]
    assert rig.outputs[0][3] == pytest.approx([0.0, 0.2 * EI.amplitudes[0]], abs=1e-15)
    # Mid-move, a third joint appears: old joints continue from their current
    # output (shaped from there), the new joint starts where it is commanded.
    rig.send_joint(joint_msg(names, [1.5, 0.4], [0.0, 0.0], rig.c.now_ns), [1.5, 0.4, 0, 0])
    rig.advance_to(rig.c.now_ns + 200 * MS + 5)
    last = rig.outputs[-1]
    ns = rig.c.now_ns
    rig.send_joint(joint_msg(names + ['slew'], [1.5, 0.4, 2.0], [], ns), [1.5, 0.4, 2.0])
    _, got_names, pos, vel = rig.outputs[-1]
    assert got_names == names + ['slew'] and vel == []
    a1 = EI.amplitudes[0]
    assert pos[0] == pytest.approx(last[2][0] + a1 * (1.5 - last[2][0]), abs=1e-12)
    assert pos[1] == pytest.approx(0.4, abs=1e-12)
    assert pos[2] == 2.0
    for _ in range(160):
        rig.advance_to((rig.c.now_ns // PERIOD_NS + 1) * PERIOD_NS)
    assert rig.outputs[-1][2] == pytest.approx([1.5, 0.4, 2.0], abs=1e-12)


# --------------------------------------------------------------------------
@pytest.mark.parametrize('sim_node', [('-p', 'shaper.method:=zvd', '-p',
                                       'input_timeout_s:=1000.0')], indirect=True)
def test_retune_mid_move_is_bumpless_and_keeps_final_velocity_and_travel(sim_node):
    """
    ZVD -> EI through set_parameters while the ZVD impulses of a step are pending.

    Both are symmetric about half their duration, so each change keeps the
    same mean delay and the travel is the unshaped command's exactly.
    """
    client, _ = sim_node
    rig = TwistRig(client)
    up = T0_NS + 31 * MS + 5
    switch = up + 400 * MS + 9                       # ZVD impulses 2, 3 still to come
    down = up + 2000 * MS + 13
    v = [0.8, 0.0, 0.0, 0.0, 0.0, 0.3]
    breakpoints = sorted([up + off * 1e9 for off in ZVD.times]
                         + [down + off * 1e9 for off in EI.times])
    events = [(up, 'in', v), (switch, 'retune', {'shaper__method': 'ei'})]
    # Probe just after every breakpoint with a repeated value: the output is
    # constant between breakpoints, so the probes integrate it exactly.
    for b in breakpoints:
        held = v if b < down else [0.0] * 6
        if b != down:
            events.append((math.ceil(b) + 1000, 'in', held))
    events.append((down, 'in', [0.0] * 6))
    events.sort(key=lambda e: e[0])
    first = [e for e in events if e[0] <= switch]
    run(rig, first + [(switch, 'in', v)])            # probe just after the switch too
    before = [y for ns, y in rig.outputs if ns == switch]
    assert len(before) == 1
    assert rig.log[-2][1] == 'shaper'
    np.testing.assert_allclose(rig.log[-2][2][1], EI.times, rtol=0, atol=1e-12)
    run(rig, events[len(first):] + [(down + 2000 * MS, 'end', None)])
    check_exact(rig, ZVD)
    # No jump at the switch: the output just after the retune is the one before it.
    just_after = [y for ns, y in rig.outputs if ns == switch][-1]
    last_tick_before = [y for ns, y in rig.outputs if ns < switch][-1]
    np.testing.assert_allclose(just_after, last_tick_before, rtol=0, atol=1e-12)
    # Final velocity and travel: integrate the node's own outputs at the probes.
    probes = dict(rig.outputs)
    pts = [up] + [down if b == down else math.ceil(b) + 1000 for b in breakpoints if b != up]
    knots = [up * 1e-9] + [b * 1e-9 for b in breakpoints if b != up]
    travel = np.zeros(6)
    for k in range(len(knots) - 1):
        travel += np.array(probes[pts[k]]) * (knots[k + 1] - knots[k])
    unshaped = np.array(v) * (down - up) * 1e-9
    np.testing.assert_allclose(travel, unshaped, rtol=0, atol=1e-9)
    assert rig.outputs[-1][1] == pytest.approx([0.0] * 6, abs=1e-12)


@pytest.mark.slow          # every tick at 500 Hz awaited on the test's clock
@pytest.mark.parametrize('sim_node', [
    ('-p', 'shaper.method:=zv', '-p', 'input_timeout_s:=1000.0', '-p', 'publish_rate_hz:=500.0',
     '-p', f'keep_travel:={keep}') for keep in ('true', 'false')], indirect=True,
    ids=['keep_travel', 'no_keep_travel'])
def test_retune_to_a_shorter_mean_delay_keeps_the_travel_only_with_keep_travel(sim_node):
    """
    Retune ZV -> UM-ZV mid-move, then stop: keep_travel decides the travel.

    ZV (mean delay T/4) -> UM-ZV (T/6) mid-move, then a stop: the stop comes
    out T/12 earlier, a travel deficit of v T/12 unless keep_travel adds it back.
    """
    client, _ = sim_node
    keep = client.get_parameter('keep_travel')
    period = 2 * MS
    rig = TwistRig(client, period_ns=period)
    v = [0.8, 0.0, 0.0, 0.0, 0.0, 0.0]
    up = T0_NS + 3 * MS + 1
    switch = up + 300 * MS + 7                  # ZV's second impulse still to come
    down = up + 1500 * MS + 3
    end = down + 3000 * MS
    run(rig, [(up, 'in', v), (switch, 'retune', {'shaper__method': 'um_zv'}),
              (switch, 'in', v), (down, 'in', [0.0] * 6), (end, 'in', [0.0] * 6)])
    just_after = [y for ns, y in rig.outputs if ns == switch][-1]
    last_tick_before = [y for ns, y in rig.outputs if ns < switch][-1]
    # No jump (one would be ~0.1 or more): keep_travel's pulse starts from zero
    # with zero slope at the last sample, so 2 ms on it has risen by ~1e-6.
    np.testing.assert_allclose(just_after, last_tick_before, rtol=0, atol=1e-4)
    assert rig.outputs[-1][1] == pytest.approx([0.0] * 6, abs=1e-12)
    # Each output holds until the next: the travel of the sampled stream.
    ts = np.array([ns for ns, _ in rig.outputs]) * 1e-9
    xs = np.array([y[0] for _, y in rig.outputs])
    travel = float(np.sum(xs[:-1] * np.diff(ts)))
    unshaped = v[0] * (down - up) * 1e-9
    deficit = v[0] * (1.0 / 0.74) / 12.0        # 0.090
    # Sampling the exact-time jumps on a 2 ms grid errs by < 2 ms x 0.8 per jump.
    expected = unshaped if keep else unshaped - deficit
    assert abs(travel - expected) < 0.2 * deficit, (travel, expected, unshaped)


# A design of seconds, on purpose: its worker runs at nice 5, which beside a
# loaded CI (a busy core, two test workers) took it past the default 30 s
# design timeout once; what is tested is the stream meanwhile, not the timeout.
@pytest.mark.slow
@pytest.mark.parametrize('sim_node', [('-p', 'shaper.method:=zv', '-p', 'input_timeout_s:=1000.0',
                                       '-p', 'design_timeout_s:=300.0')], indirect=True)
def test_refused_sets_leave_the_active_shaper_and_designing_never_stalls_the_stream(sim_node):
    client, _ = sim_node
    rig = TwistRig(client)
    rig.send([0.5, 0, 0, 0, 0, 0])
    (ok,) = rig.retune(shaper__damping_ratio=0.95)                # a damped ZV: accepted
    assert ok.successful
    n_active = len(client.active)
    zv_times = list(client.active[-1].data)
    assert zv_times[:2] == pytest.approx(design_shaper('zv', 0.74, 0.95).times)
    cases = [
        ({'shaper__method': 'nonsense'}, 'unknown method'),
        ({'shaper__vtol': 1.0}, 'vtol'),                          # in range, not designable
        ({'shaper__method': 'ei'}, 'no solution'),                # infeasible at damping 0.95
        ({'shaper__frequency_hz': -1.0}, ''),                     # out of the descriptor range
        ({'shaper__band': [1.2, 0.8]}, 'band'),
        ({'shaper__amplitudes': [1.0]}, 'read-only'),
        ({'max_velocity': [1.0, 2.0]}, 'max_velocity'),
        ({'publish_rate_hz': 0.0}, ''),
        ({'shaper__damping_ratio': 1.0}, 'damping_ratio'),
    ]
    for values, reason in cases:
        (result,) = client.set_parameters(**values)
        assert not result.successful, values
        assert reason in result.reason and result.reason, (values, result.reason)
    # A refused design is reported on /diagnostics.
    rig.advance_to(rig.c.now_ns + 150 * MS)
    client.spin_until(lambda: any(s.name == 'input_shaper: shaper' and s.level == s.WARN
                                  and 'damping_ratio' in s.message
                                  for d in client.diags for s in d.status), 'a design error')
    # A slow design (a numerical optimisation, in the worker process) while
    # the clock runs: every timer tick still gets its output at once.
    # The refused sets published no shaper.
    assert len(client.active) == n_active and zv_times == list(client.active[-1].data)
    (ok,) = rig.retune(shaper__damping_ratio=0.0)
    assert ok.successful
    # Vtol 1 % over I = 0.7 is beyond the library's warm-start table: its
    # generic multistart takes seconds (2.6 s of CPU here; I = 0.8 takes
    # 6.6 s, which at the worker's nice 5 beside a loaded CI ran past the
    # 30 s design timeout).
    for values in ({'shaper__vtol': 0.01}, {'shaper__insensitivity': 0.7}):
        (ok,) = rig.retune(**values)
        assert ok.successful
    n_active = len(client.active)
    future = client.set_client.call_async(_request(shaper__method='um_si'))
    ticks_during_design = 0
    while not future.done():
        rig.advance_to((rig.c.now_ns // PERIOD_NS + 1) * PERIOD_NS)
        ticks_during_design += not future.done()
    assert future.result().results[0].successful
    # (the design takes a second or more here; a tick round trip a few ms.)
    assert ticks_during_design >= 3, ticks_during_design
    client.spin_until(lambda: len(client.active) > n_active, 'the um_si shaper')
    expected = design_shaper('um_si', 0.74, vtol=0.01, insensitivity=0.7)
    k = len(expected.times)
    np.testing.assert_allclose(client.active[-1].data[:k], expected.times, atol=1e-9)
    assert len(client.active) == n_active + 1


def _request(**values):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    req = SetParameters.Request()
    req.parameters = [Parameter(k.replace('__', '.'), value=v).to_parameter_msg()
                      for k, v in values.items()]
    return req


# --------------------------------------------------------------------------
@pytest.mark.parametrize('sim_node', [('-p', 'shaper.method:=zv', '-p',
                                       'input_timeout_s:=0.5')], indirect=True)
def test_bad_inputs_never_reach_the_output_and_are_reported(sim_node):
    client, _ = sim_node
    rig = TwistRig(client)
    jrig = JointRig(client)
    nan, inf = float('nan'), float('inf')
    good = [0.2, 0, 0, 0, 0, 0]
    rig.send(good)
    for bad in ([nan, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, inf], [0, -inf, 0, 0, 0, 0]):
        client.pub_twist.publish(make_twist(bad))
    rig.send(good)                                # the only output after the bad ones
    assert all(math.isfinite(v) for _, y in rig.outputs for v in y)
    assert rig.outputs[-1][1][0] == pytest.approx(0.2 * design_shaper('zv').amplitudes[0])
    now = rig.c.now_ns
    names = ['a', 'b']
    jrig.send_joint(joint_msg(names, [1.0, 2.0], [], now), [1.0, 2.0])
    bad_joints = [
        joint_msg(names, [1.0], [], now),                          # mismatched arrays
        joint_msg(names, [1.0, 2.0], [0.1], now),
        joint_msg(names, [nan, 2.0], [], now),
        joint_msg(names, [1.0, inf], [], now),
        joint_msg(names, [5.0, 2.0], [], now - 1),                 # out of order
        joint_msg(names, [5.0, 2.0], [], now - 600 * MS),          # stale (> 0.5 s)
        joint_msg(['a', 'a'], [1.0, 2.0], [], now),
        joint_msg(names, [], [], now),
        joint_msg([], [], [], now),
    ]
    for m in bad_joints:
        jrig.send_joint(m, None, expect=0)
    jrig.send_joint(joint_msg(names, [1.5, 2.0], [], now), [1.5, 2.0])
    assert len(jrig.outputs) == 2
    assert jrig.outputs[-1][2][0] == pytest.approx(1.0 + 0.5 * design_shaper('zv').amplitudes[0])
    for _ in range(12):                           # let a diagnostics report go out
        jrig.advance_to((rig.c.now_ns // PERIOD_NS + 1) * PERIOD_NS)
        rig.outputs.append(None)                  # (twist timer outputs: not checked here)
    client.spin_until(lambda: diag_counter(client, 'joint_command_rejected') == len(bad_joints)
                      and diag_counter(client, 'cmd_vel_rejected') == 3, 'the rejection counts')


# --------------------------------------------------------------------------
def _stamped_timeline():
    """Return a step, a two-axis ramp and a stop, off the timer grid, over before ZVD settles."""
    t = T0_NS + 23 * MS + 417
    events = [(t, 'in', [1.0, 0.0, 0.0, 0.0, 0.0, -0.5])]
    for k in range(1, 5):
        t += 70 * MS + 3 * k
        events.append((t, 'in', [1.0, 0.1 * k, 0.0, 0.0, 0.0, -0.5 + 0.2 * k]))
    t += 250 * MS + 1
    events.append((t, 'in', [0.0] * 6))
    return events + [(t + 1300 * MS, 'end', None)]


STAMPED_ARGS = ('-p', 'shaper.method:=zvd', '-p', 'input_timeout_s:=0.3')


@pytest.mark.parametrize('sim_node', [STAMPED_ARGS + ('-p', 'enable_stamped_cmd_vel:=true')],
                         indirect=True)
def test_a_stamped_cmd_vel_is_shaped_like_a_plain_one_and_bad_stamps_are_refused(
        sim_node, shaper_nodes):
    client, _ = sim_node
    rig = TwistRig(client)
    run(rig, _stamped_timeline())
    check_exact(rig, ZVD)
    assert set(rig.frames) == {'base_link'}      # the input's frame, on every output
    # The same timeline through a plain Twist node: the same values at the same times.
    plain = TwistRig(shaper_nodes.start(*STAMPED_ARGS, sim_time=True, log='plain.log').client)
    run(plain, _stamped_timeline())
    assert [ns for ns, _ in plain.outputs] == [ns for ns, _ in rig.outputs]
    for (_, y), (_, z) in zip(rig.outputs, plain.outputs):
        np.testing.assert_allclose(y, z, rtol=0, atol=1e-12)
    # Bad stamps, by the joint_command rules, never reach the output: after
    # each batch one good command gives exactly one output (rig.send checks).
    good = [0.3, 0, 0, 0, 0, 0]
    rig.send(good, frame_id='odom')
    last = rig.c.now_ns
    assert rig.frames[-1] == 'odom'
    client.pub_twist.publish(make_twist(good, last - 1))              # out of order
    client.pub_twist.publish(make_twist(good, last + 1500 * MS))      # > 1 s ahead
    rig.send(good)
    stale = rig.c.now_ns + 10 * MS                                    # newer than the last ...
    for _ in range(35):                                               # ... then 0.34 s old
        rig.advance_to((rig.c.now_ns // PERIOD_NS + 1) * PERIOD_NS)
    client.pub_twist.publish(make_twist(good, stale))
    rig.send([0.0] * 6)
    client.pub_twist.publish(make_twist([float('nan')] + good[1:], rig.c.now_ns))
    rig.send([0.0] * 6)
    assert rig.log[-1][0] == rig.c.now_ns
    for _ in range(12):                           # let a diagnostics report go out
        rig.advance_to((rig.c.now_ns // PERIOD_NS + 1) * PERIOD_NS)
    client.spin_until(lambda: diag_counter(client, 'cmd_vel_rejected') == 4,
                      'the rejection count')


# --------------------------------------------------------------------------
@pytest.mark.parametrize('sim_node', [('-r', '__node:=crane_2_shaper')], indirect=True)
def test_a_remapped_node_reports_diagnostics_under_its_own_name(sim_node):
    client, _ = sim_node
    assert client.fqn.endswith('/crane_2_shaper')      # its services answer there too
    rig = TwistRig(client)
    rig.send([0.1, 0, 0, 0, 0, 0])
    client.pub_twist.publish(make_twist([float('nan')] * 6))     # a refused input
    rig.send([0.2, 0, 0, 0, 0, 0])
    for _ in range(12):                           # let a diagnostics report go out
        rig.advance_to((rig.c.now_ns // PERIOD_NS + 1) * PERIOD_NS)
    client.spin_until(lambda: diag_counter(client, 'cmd_vel_rejected') == 1, 'the report')
    statuses = [s for d in client.diags for s in d.status]
    assert {s.name for s in statuses} == {'crane_2_shaper: shaper', 'crane_2_shaper: inputs'}
    assert {s.hardware_id for s in statuses} == {client.fqn}
    assert any(s.name == 'crane_2_shaper: inputs' and s.level == s.WARN
               and s.message.startswith('cmd_vel: cmd_vel is not finite') for s in statuses)


# --------------------------------------------------------------------------
@pytest.mark.parametrize('sim_node', [('-p', 'shaper.method:=zvd', '-p',
                                       'input_timeout_s:=0.3')], indirect=True)
def test_silence_is_a_shaped_stop_then_the_stream_goes_quiet(sim_node):
    client, _ = sim_node
    rig = TwistRig(client)
    v = [1.0, 0.0, 0.0, 0.0, 0.0, 0.5]
    rig.advance_to(T0_NS + 3 * MS)
    rig.send(v)
    sent = rig.c.now_ns
    timeout_tick = None
    settle = None
    while True:
        nxt = (rig.c.now_ns // PERIOD_NS + 1) * PERIOD_NS
        if timeout_tick is None and nxt - sent >= 300 * MS:
            timeout_tick = nxt
            rig.log.append((nxt, 'in', [0.0] * 6))   # what the node must do: a zero command
            settle = nxt + ZVD.duration * 1e9
        rig.advance_to(nxt)
        if settle is not None and nxt >= settle:
            rig.active = False                       # the settled sample was the last
            break
    check_exact(rig, ZVD)
    assert rig.outputs[-1][1] == [0.0] * 6
    ys = [y[0] for _, y in rig.outputs]
    # The stop began before the step's second impulse: the output never got past A_2.
    assert max(ys) == pytest.approx(ZVD.amplitudes[1], abs=1e-12)
    n = len(rig.outputs)
    for _ in range(30):                              # quiet: no output for these ticks
        rig.advance_to((rig.c.now_ns // PERIOD_NS + 1) * PERIOD_NS)
    rig.send([0.0] * 6)                              # outputs arrive in order: none in between
    assert len(rig.outputs) == n + 1


# --------------------------------------------------------------------------
@pytest.mark.parametrize('sim_node', [('-p', 'shaper.method:=um_zv', '-p',
                                       'input_timeout_s:=1000.0', '-p',
                                       'max_velocity:=[0.0, 0.0, 0.0, 0.0, 0.0, 0.6]')],
                         indirect=True)
def test_velocity_limit_clamps_the_negative_shaper_overshoot_and_reports_it(sim_node):
    """UM-ZV (1, -1, 1) on an on-off-on command doubles it; the limit clamps one axis."""
    client, _ = sim_node
    rig = TwistRig(client)
    um = design_shaper('um_zv', 0.74)
    t = T0_NS + 1 * MS + 3
    on, off = [0.5, 0, 0, 0, 0, 0.5], [0.0] * 6
    gap = int(um.times[2] * 1e9)                     # back on one shaper length later
    run(rig, [(t, 'in', on), (t + 100 * MS, 'in', off), (t + gap, 'in', on),
              (t + 2000 * MS, 'end', None)])
    x = [y[0] for _, y in rig.outputs]
    wz = [y[5] for _, y in rig.outputs]
    assert max(x) == pytest.approx(1.0, abs=1e-9)    # twice the command: negative impulses ...
    assert max(wz) == 0.6                            # ... held at the limit on this axis
    for (ns, y) in rig.outputs:
        ref = reference(rig.log, um, ns)
        assert y[0] == pytest.approx(ref[0], abs=1e-9)
        assert y[5] == pytest.approx(max(-0.6, min(0.6, ref[5])), abs=1e-9)
    client.spin_until(lambda: (diag_counter(client, 'velocity_clamped') or 0) > 0,
                      'the clamp report')


# --------------------------------------------------------------------------
ZVD_21 = design_shaper('zvd', 2.1)
TWO_MODE = ZVD.convolve(ZVD_21)


@pytest.mark.parametrize('sim_node', [(
    '-p', 'shaper.method:=zvd', '-p', 'shaper.mode2.method:=zvd',
    '-p', 'shaper.mode2.frequency_hz:=2.1', '-p', 'input_timeout_s:=1000.0')], indirect=True)
def test_a_two_mode_shaper_is_the_product_and_a_retune_of_either_mode_is_bumpless(sim_node):
    """
    Retune a two-mode shaper in both modes, then its second mode mid-move.

    ZVD at 0.74 Hz * ZVD at 2.1 Hz; retuned in both modes by one request, then mid-move
    the second mode becomes EI (the same mean delay, so the travel needs no correction).
    """
    client, _ = sim_node
    # ~/active_shaper and shaper.times/amplitudes show the product (9 merged impulses).
    times, amps = active(client)
    np.testing.assert_allclose(times, TWO_MODE.times, rtol=0, atol=1e-12)
    np.testing.assert_allclose(amps, TWO_MODE.amplitudes, rtol=0, atol=1e-12)
    got = client.get_parameters(['shaper.times', 'shaper.amplitudes'])
    assert (got['shaper.times'], got['shaper.amplitudes']) == (times, amps)
    # One request touching both modes: one design, one shaper, one parameter event.
    rig = TwistRig(client)
    n = len(client.active)
    client.events.clear()
    run(rig, [(T0_NS + 5 * MS, 'retune', {'shaper__frequency_hz': 0.8,
                                          'shaper__mode2__frequency_hz': 2.0})])
    client.spin_until(lambda: design_events(client), 'the design event')
    (event,) = design_events(client)
    assert {p.name for p in event.changed_parameters} == {
        'shaper.frequency_hz', 'shaper.mode2.frequency_hz', 'shaper.times', 'shaper.amplitudes'}
    assert len(client.active) == n + 1
    both = design_shaper('zvd', 0.8).convolve(design_shaper('zvd', 2.0))
    np.testing.assert_allclose(rig.log[-1][2][1], both.times, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rig.log[-1][2][0], both.amplitudes, rtol=0, atol=1e-12)
    # A step, and mid-move (impulses of the product still to come) a second-mode retune.
    up = T0_NS + 17 * MS + 3
    switch = up + 700 * MS + 9
    v = [0.6, 0.0, 0.0, 0.0, 0.0, -0.2]
    run(rig, [(up, 'in', v), (switch, 'retune', {'shaper__mode2__method': 'ei'}),
              (switch, 'in', v)])
    after = design_shaper('zvd', 0.8).convolve(design_shaper('ei', 2.0))
    np.testing.assert_allclose(rig.log[-2][2][1], after.times, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rig.log[-2][2][0], after.amplitudes, rtol=0, atol=1e-12)
    # No jump at the switch: the output just after the retune is the one before it.
    np.testing.assert_allclose([y for ns, y in rig.outputs if ns == switch][-1],
                               [y for ns, y in rig.outputs if ns < switch][-1], rtol=0,
                               atol=1e-12)
    run(rig, [(switch + 600 * MS + 1, 'in', [0.0] * 6), (switch + 3000 * MS, 'end', None)])
    # Every output is the exact convolution with the product active at each change.
    check_exact(rig, TWO_MODE)
    assert rig.outputs[-1][1] == pytest.approx([0.0] * 6, abs=1e-12)


@pytest.mark.parametrize('sim_node', [(
    '-p', 'shaper.method:=zv', '-p', 'shaper.mode2.method:=zvd',
    '-p', 'shaper.mode2.frequency_hz:=2.1')], indirect=True)
def test_a_two_mode_request_either_factor_of_which_cannot_be_designed_is_refused(sim_node):
    client, _ = sim_node
    before = active(client)
    n = len(client.active)
    names = ['shaper.method', 'shaper.damping_ratio', 'shaper.mode2.method',
             'shaper.mode2.damping_ratio']
    values = client.get_parameters(names)
    # 3-hump EI has no solution at damping 0.9 (found in about a second of
    # the worker's CPU): the second factor, then the first.
    for factor in ('shaper.mode2', 'shaper'):
        key = factor.replace('.', '__')
        results = client.set_parameters(timeout=120.0, **{f'{key}__method': '3hump_ei',
                                                          f'{key}__damping_ratio': 0.9})
        for r in results:
            assert not r.successful and '\n' not in r.reason, results
            assert r.reason.startswith(f'cannot design: {factor}.*: 3-hump EI'), r.reason
        assert client.get_parameters(names) == values
    bad = client.set_parameters(shaper__mode2__method='bogus', shaper__frequency_hz=0.9)
    assert not bad[0].successful and 'shaper.mode2.method' in bad[0].reason
    assert bad[1].successful                              # the valid one is set
    client.spin_until(lambda: len(client.active) > n, 'the retuned first mode')
    # Nothing refused reached the active shaper; the valid change kept the second mode.
    assert len(client.active) == n + 1
    expected = design_shaper('zv', 0.9).convolve(ZVD_21)
    np.testing.assert_allclose(active(client)[0], expected.times, rtol=0, atol=1e-12)
    assert active(client) != before
    # Off again: the first mode alone.
    assert client.set_parameters(shaper__mode2__method='None')[0].successful
    client.spin_until(lambda: len(client.active) > n + 1, 'the one-mode shaper')
    np.testing.assert_allclose(active(client)[0], design_shaper('zv', 0.9).times, atol=1e-12)


# --------------------------------------------------------------------------
def test_on_the_wall_clock_the_node_streams_retunes_and_changes_rate(shaper_nodes):
    """The node as a crane runs it (wall clock, EventsExecutor, parameter thread)."""
    node = shaper_nodes.start('-p', 'shaper.method:=zvd', '-p', 'publish_rate_hz:=50.0',
                              '-p', 'input_timeout_s:=0.0', wait=False)
    client = node.client

    # The rate as the node publishes it: DDS source timestamps (the node's
    # publish times), so a descheduled test process does not change the count.
    published_ns = []
    client.node.create_subscription(Twist, 'cmd_vel_shaped',
                                    lambda _msg, info: published_ns.append(
                                        info['source_timestamp']), 1000)

    def published_in(start_ns, seconds):
        """Return the outputs the node published over `seconds` from `start_ns`."""
        end_ns = start_ns + int(seconds * 1e9)
        client.spin_until(lambda: published_ns and published_ns[-1] >= end_ns,
                          'outputs past the window')
        return sum(start_ns <= t < end_ns for t in published_ns)

    node.wait_ready()
    client.pub_twist.publish(make_twist([1.0, 0, 0, 0, 0, 0]))
    client.spin_until(lambda: client.twists, 'the immediate output')
    # The first impulse of the step passes at once (ZVD's A_1 is exactly 1/4).
    assert client.twists[0].linear.x == ZVD.amplitudes[0] == 0.25
    client.spin_until(lambda: client.twists[-1].linear.x == pytest.approx(1.0, abs=1e-12),
                      'the end of the shaped step', 10.0)
    at_50 = published_in(time.time_ns(), 1.0)
    assert client.set_parameters(publish_rate_hz=200.0)[0].successful
    at_200 = published_in(time.time_ns() + 100_000_000, 1.0)
    # A timer never runs ahead of its period; the new rate applies at once
    # (not after the old period), with room for a loaded machine.
    assert 25 <= at_50 <= 55 and at_200 >= 100, (at_50, at_200)
    # A robust design through the worker, answered from the parameter thread.
    n_active = len(client.active)
    res = client.set_parameters(shaper__method='um_si', shaper__insensitivity=0.5)
    assert all(r.successful for r in res), res
    client.spin_until(lambda: len(client.active) > n_active
                      and len(client.active[-1].data) > 6, 'the UM-SI shaper')
    msg = client.active[-1]
    n = msg.layout.dim[1].size
    amps = np.array(msg.data[n:])
    np.testing.assert_allclose(amps, [(-1.0) ** k for k in range(n)], atol=1e-9)
    refused = client.set_parameters(shaper__vtol=2.0)[0]
    assert not refused.successful and refused.reason
    assert published_in(time.time_ns(), 0.5) >= 40   # streaming on through all of it
    # Retuned while moving: keep_travel's pulse, then the held velocity again.
    client.spin_until(lambda: client.twists[-1].linear.x == pytest.approx(1.0, abs=1e-12),
                      'the held velocity after the retune', 20.0)


@pytest.mark.slow
def test_on_the_wall_clock_outputs_are_stamped_with_the_time_they_were_evaluated_at(shaper_nodes):
    """
    Stamped outputs carry their evaluation time; the shaper status its retune's.

    On the wall clock (the node reads it once per event, under its stream
    lock): an input's answer is stamped between the input's send and the
    output's publication (its DDS source timestamp), every output after the
    one before; ``active_since`` on /diagnostics lies between the retune's
    request and its reply. Replayed through the library at those times
    (inputs, timer outputs, the retune between the outputs stamped before
    and after it; keep_travel's correction in flight), every output is the
    library's to rounding.
    """
    node = shaper_nodes.start('-p', 'enable_stamped_cmd_vel:=true', '-p', 'shaper.method:=zvd',
                              '-p', 'publish_rate_hz:=50.0', '-p', 'input_timeout_s:=0.0',
                              wait=False)
    client = node.client
    outs = []               # (sequence, source timestamp, stamp, frame, linear.x)
    client.node.create_subscription(TwistStamped, 'cmd_vel_shaped', lambda m, info: outs.append(
        (info['publication_sequence_number'], info['source_timestamp'],
         stamp_ns(m.header.stamp), m.header.frame_id,
         m.twist.linear.x)), 1000)
    plan = [0.4, 0.2, 0.4, 0.0, 0.3, 0.0]
    sent = []

    def send(j):
        sent.append(time.time_ns())
        client.pub_twist.publish(make_twist([plan[j], 0, 0, 0, 0, 0], sent[-1], str(j)))
        client.spin_until(lambda: any(o[3] == str(j) for o in outs), f'the answer to input {j}')
        n = len(outs)
        client.spin_until(lambda: len(outs) >= n + 10, 'timer outputs')

    node.wait_ready()
    for j in range(3):
        send(j)
    asked = time.time_ns()
    assert all(r.successful for r in client.set_parameters(shaper__method='um_zv'))
    answered = time.time_ns()
    client.spin_until(lambda: node.status() and node.status()['designs_accepted'] == '1'
                      and len(client.active) == 2, 'the retune on /diagnostics')
    for j in range(3, len(plan)):
        send(j)
    n = len(outs)
    client.spin_until(lambda: len(outs) >= n + 200, 'the outputs settling')
    outs.sort()
    assert [o[0] for o in outs] == list(range(outs[0][0], outs[0][0] + len(outs)))
    stamps = [o[2] for o in outs]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert all(o[2] <= o[1] for o in outs)          # evaluated, then published
    frames = [o[3] for o in outs]
    for j, t_sent in enumerate(sent):
        answer = outs[frames.index(str(j))]
        assert t_sent <= answer[2] <= answer[1], (j, t_sent, answer)
    sec, nanosec = node.status()['active_since'].split('.')
    since = int(sec) * 1_000_000_000 + int(nanosec)
    assert asked <= since <= answered and since not in stamps
    shapers = [impulses(m.data[m.layout.dim[1].size:], m.data[:m.layout.dim[1].size])
               for m in client.active]
    events, kinds, ties = node_events(stamps, frames, lambda f: plan[int(f)],
                                      [(since, shapers[1])])
    assert ties == 0 and kinds.count('input') == len(plan) and kinds.count('tick') > 150
    ys, _ = replay(shapers[0], events)
    np.testing.assert_allclose(ys, [o[4] for o in outs], rtol=0, atol=1e-12 * max(plan))
    assert outs[-1][4] == pytest.approx(0.0, abs=1e-12)


# A stop soon after a retune, on the node: (first, second, retune after, stop after) in s.
# The quick suite takes the reported cases (a stop 2 s after a retune 0.3 s into the move).
RETUNE_PAIRS = (('zv', 'zvd'), ('um_zv', 'um_zvd'), ('um_si', 'zv'), ('zv', 'um_si'))
QUICK_STOP_CASES = (('zv', 'zvd', 2.0), ('um_zv', 'um_zvd', 2.0))
STOP_CASES = [(a, b, retune, stop) for a, b in RETUNE_PAIRS
              for retune, stop in ((0.3, 0.2), (1.5, 1.0), (0.3, 2.0), (1.5, 5.0))]


def drive(rig, events):
    """
    As :func:`run`; return the timeline for :func:`exact_travel.replay` (seconds from T0).

    Every output the rig records is a timer tick except an input's answer,
    and a retune acts between the outputs around it.
    """
    timeline = []

    def to(ns):
        n = len(rig.outputs)
        rig.advance_to(ns)
        timeline.extend(('tick', (t - T0_NS) * 1e-9, None) for t, _ in rig.outputs[n:])

    for ns, kind, payload in events:
        nxt = (rig.c.now_ns // rig.period + 1) * rig.period
        while nxt < ns:
            to(nxt)
            nxt += rig.period
        if ns > rig.c.now_ns:
            to(ns)
        if kind == 'in':
            rig.send(payload)
            timeline.append(('input', (ns - T0_NS) * 1e-9, payload[0]))
        else:
            assert all(r.successful for r in rig.retune(**payload))
            timeline.append(('retune', None, impulses(*rig.log[-1][2])))
    return timeline


@pytest.mark.parametrize(
    'sim_node, first, second, retune_after, stop_after',
    [pytest.param(('-p', f'shaper.method:={a}', '-p', 'input_timeout_s:=1000.0', '-p',
                   'publish_rate_hz:=50.0'), a, b, r, s, id=f'{a}-{b}-stop{s}',
                  marks=() if (a, b, s) in QUICK_STOP_CASES else pytest.mark.slow)
     for a, b, r, s in STOP_CASES], indirect=['sim_node'])
def test_a_stop_soon_after_a_retune_is_never_late_nor_worse_than_no_correction(
        sim_node, first, second, retune_after, stop_after):
    """
    0.4 m/s, a retune, a stop: the move as a drive sees it from the node's topics.

    The node's every output is the library's stream replayed from the same
    events (to 1e-12), so the replay's exact integral is the node's travel:
    its error is at most the uncorrected one (or 1e-3 of the move), the
    output is zero from when the later of the two shapers would have
    stopped, it leaves [0, v] no further than the uncorrected output does,
    and what the move could not pay is the debt on /diagnostics.
    """
    client, _ = sim_node
    rig = TwistRig(client, period_ns=20 * MS)
    m = client.active[-1]
    k = m.layout.dim[1].size
    shaper = impulses(m.data[k:], m.data[:k])
    v = 0.4
    up = T0_NS + 3 * MS + 1
    switch = up + int(retune_after * 1e9) + 7
    down = switch + int(stop_after * 1e9) + 3
    end = down + 3000 * MS
    timeline = drive(rig, [(up, 'in', [v] + [0.0] * 5),
                           (switch, 'retune', {'shaper__method': second}),
                           (down, 'in', [0.0] * 6), (end, 'in', [0.0] * 6)])
    xs = np.array([y[0] for _, y in rig.outputs])
    ys, ((travel, debt),) = replay(shaper, timeline, boundaries=[(end - T0_NS) * 1e-9])
    plain, ((plain_travel, _),) = replay(shaper, timeline, keep_travel=False,
                                         boundaries=[(end - T0_NS) * 1e-9])
    assert np.max(np.abs(xs - ys)) < 1e-12
    commanded = v * (down - up) * 1e-9
    error, uncorrected = abs(travel - commanded), abs(plain_travel - commanded)
    assert uncorrected > 0.01
    assert error <= max(1e-3 * commanded, uncorrected), (error, uncorrected)
    durations = [design_shaper(name, 0.74).times[-1] for name in (first, second)]
    moving = [ns for ns, y in rig.outputs if abs(y[0]) > 1e-12]
    assert moving[-1] < down + max(durations) * 1e9, (moving[-1] - down) * 1e-9
    assert xs.min() >= min(0.0, plain.min()) - 1e-12 and xs.max() <= max(v, plain.max()) + 1e-12
    assert abs(travel + debt - commanded) < 1e-9
    # The node reports the debt it carries into the next move.
    rig.advance_to(end + 200 * MS)
    client.spin_until(lambda: reported_debt(client) is not None, 'a travel_debt_cmd_vel report')
    assert reported_debt(client)[0] == pytest.approx(debt, abs=1e-12)


def reported_debt(client):
    """Return the newest travel_debt_cmd_vel on /diagnostics (six floats), or None."""
    for d in reversed(client.diags):
        for s in d.status:
            for kv in s.values:
                if kv.key == 'travel_debt_cmd_vel':
                    return json.loads(kv.value)
    return None
