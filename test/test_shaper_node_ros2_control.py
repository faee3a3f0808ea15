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
The shaper node's ros2_control side on topics: trajectories, commands, the bypass.

A real node in a subprocess on the test's clock (use_sim_time): every
shaped trajectory is compared with :mod:`input_shaper_ros.trajectory_shaping`
run here on the same trajectories, start times and shaper, every command
with the convolution.
"""
from builtin_interfaces.msg import Duration
from input_shaper_ros.shapers import Shaper
from input_shaper_ros.stamps import split_ns, stamp_ns
from input_shaper_ros.trajectory_channel import trajectory_of
from input_shaper_ros.trajectory_shaping import TrajectoryShaper
from node_harness import active, node_status, PERIOD_NS, reference, T0_NS, to_time, TwistRig
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

pytestmark = pytest.mark.ros

MS = 1_000_000
NS = 1_000_000_000


def make_trajectory(names, times, positions, velocities=None, accelerations=None, stamp=0):
    msg = JointTrajectory(joint_names=list(names))
    msg.header.stamp = to_time(stamp)
    msg.header.frame_id = 'world'
    for k, t in enumerate(times):
        sec, nanosec = split_ns(int(round(t * NS)))
        p = JointTrajectoryPoint(positions=[float(v) for v in positions[k]],
                                 time_from_start=Duration(sec=sec, nanosec=nanosec))
        if velocities is not None:
            p.velocities = [float(v) for v in velocities[k]]
        if accelerations is not None:
            p.accelerations = [float(v) for v in accelerations[k]]
        msg.points.append(p)
    return msg


class TrajectoryPort:
    """joint_trajectory in, joint_trajectory_shaped out, on the test's client."""

    def __init__(self, client):
        self.c = client
        self.pub = client.node.create_publisher(JointTrajectory, 'joint_trajectory', 10)
        self.out = []
        client.node.create_subscription(JointTrajectory, 'joint_trajectory_shaped',
                                        self.out.append, 10)
        client.spin_until(lambda: self.pub.get_subscription_count() > 0
                          and client.node.count_publishers('joint_trajectory_shaped') > 0,
                          'the trajectory topics')

    def send(self, msg, expect=1):
        """Publish `msg`; return the shaped one (expect 1) or None."""
        n = len(self.out)
        self.pub.publish(msg)
        if expect:
            self.c.spin_until(lambda: len(self.out) > n, 'the shaped trajectory')
            assert len(self.out) == n + 1
            return self.out[-1]
        return None


def advance_until(client, cond, what):
    """Move the test's clock on 20 ms at a time (the node reports on its clock) until `cond`."""
    def step():
        if cond():
            return True
        client.set_clock(client.now_ns + 20 * MS)
        return False
    client.spin_until(step, what)


def node_shaper(client):
    times, amplitudes = active(client)
    return Shaper(amplitudes, times, 'node')


def assert_matches(msg, shaped, fields=('positions', 'velocities', 'accelerations')):
    """Assert the message is `shaped` (library) to the last bit: names, times, every value."""
    assert list(msg.joint_names) == list(shaped.names)
    assert [stamp_ns(p.time_from_start) for p in msg.points] == shaped.times_ns.tolist()
    for field in fields:
        want = getattr(shaped, field)
        got = [list(getattr(p, field)) for p in msg.points]
        if want is None:
            assert got == [[]] * len(msg.points)
        else:
            assert np.array_equal(np.array(got), want), field


@pytest.mark.parametrize('sim_node', [('-p', 'shaper.method:=um_zv', '-p',
                                       "joint_limits:=['trolley -0.5 2.0']")], indirect=True)
def test_trajectories_are_shaped_whole_replaced_continuously_and_refused_with_a_reason(sim_node):
    client, _ = sim_node
    port = TrajectoryPort(client)
    shaper = node_shaper(client)
    mirror = TrajectoryShaper()
    names = ['bridge', 'trolley', 'hoist']
    # A planner's move with positions, velocities and accelerations, to start at T0 + 1 s.
    t = [0.0, 0.7, 1.6, 2.5]
    pos = [[0, 0, 0.5], [0.2, 0.1, 0.5], [0.9, 0.4, 0.6], [1.0, 0.5, 0.6]]
    vel = [[0, 0, 0], [0.5, 0.3, 0.1], [0.3, 0.2, 0.0], [0, 0, 0]]
    acc = [[0, 0, 0], [0.2, 0.1, 0.0], [-0.4, -0.2, -0.1], [0, 0, 0]]
    start = T0_NS + NS
    first = make_trajectory(names, t, pos, vel, acc, stamp=start)
    out = port.send(first)
    want = mirror.shape(trajectory_of(first), start, shaper.amplitudes, shaper.times, 0.01)
    assert stamp_ns(out.header.stamp) == start and out.header.frame_id == 'world'
    assert_matches(out, want)
    assert out.points[-1].velocities.tolist() == [0.0] * 3
    assert abs(stamp_ns(out.points[-1].time_from_start) - (2.5 + shaper.duration) * NS) <= 2

    # A new plan during the move, 1.2 s in (a point of the first output): led in from
    # where the reference is, the output goes on from where it is.
    switch = start + 1200 * MS
    second = make_trajectory(names, [0.5, 1.5], [[0.8, 0.0, 0.6], [0.4, -0.2, 0.6]],
                             [[0.0] * 3, [0.0] * 3], stamp=switch)
    out2 = port.send(second)
    want2 = mirror.shape(trajectory_of(second), switch, shaper.amplitudes, shaper.times, 0.01)
    assert want2.replaced
    assert_matches(out2, want2, ('positions', 'velocities'))
    assert out2.points[0].accelerations.tolist() == []
    np.testing.assert_allclose(out2.points[0].positions, out.points[120].positions, atol=1e-12)
    np.testing.assert_allclose(out2.points[0].velocities, out.points[120].velocities,
                               atol=1e-12)

    # A zero stamp starts on arrival (node time now) and is passed on as zero.
    third = make_trajectory(['hoist'], [0.0, 1.0], [[0.6], [0.4]])
    out3 = port.send(third)
    assert stamp_ns(out3.header.stamp) == 0
    assert_matches(out3, mirror.shape(trajectory_of(third), client.now_ns, shaper.amplitudes,
                                      shaper.times, 0.01))

    bad = [
        make_trajectory(names, [], []),                                     # empty
        make_trajectory(names, [0.0, 1.0, 0.5], pos[:3]),                   # unsorted
        make_trajectory(names, [0.0, 1.0, 1.0], pos[:3]),                   # repeated time
        make_trajectory(names, [0.0, 1.0], [pos[0], pos[1][:2]]),           # mismatched
        make_trajectory(names, [0.0, 1.0], [pos[0], [0.1, float('nan'), 0.0]]),
        make_trajectory(['bridge', 'bridge', 'hoist'], [0.0], [pos[0]]),
        make_trajectory(names, [0.0, 1.0], [pos[0], [0.1, 2.25, 0.0]]),   # beyond 2.0
    ]
    for msg in bad:
        port.send(msg, expect=0)
    port.send(make_trajectory(['hoist'], [0.0], [[0.4]]))    # the only output since
    advance_until(client, lambda: node_status(client, 'inputs').get(
        'joint_trajectory_rejected') == str(len(bad)), 'the refusals counted')
    report = node_status(client, 'trajectory')
    assert report['trajectories_shaped'] == '4' and report['trajectory_joints'] == '[hoist]'
    faults = [kv.value for d in client.diags for st in d.status for kv in st.values
              if kv.key == 'last_fault']
    assert any('trolley reaches 2.25 at' in f and '0.25 above upper limit 2' in f
               for f in faults), faults
    assert float(report['trajectory_added_duration_s']) == pytest.approx(shaper.duration,
                                                                         abs=1e-9)


@pytest.mark.slow          # the quick suite has the limits and the figures in the test above
def test_the_trajectory_figures_are_on_diagnostics_and_the_limit_refusal_names_joint_and_amount(
        shaper_nodes):
    node = shaper_nodes.start('-p', 'shaper.method:=zv', '-p',
                              "joint_limits:=['bridge 0 1']", sim_time=True)
    client = node.client
    port = TrajectoryPort(client)
    port.send(make_trajectory(['bridge', 'trolley'], [0.0, 2.0], [[0.0, 0.0], [1.0, -0.5]]))
    advance_until(client, lambda: node_status(client, 'trajectory').get(
        'trajectories_shaped') == '1', 'the trajectory report')
    report = node_status(client, 'trajectory')
    half_period = node_shaper(client).times[1]
    deviation = [float(v) for v in report['trajectory_max_deviation'].strip('[]').split(',')]
    np.testing.assert_allclose(deviation, [0.25 * half_period, 0.125 * half_period], rtol=1e-9)
    port.send(make_trajectory(['bridge'], [0.0, 1.0], [[0.0], [1.25]]), expect=0)
    advance_until(client, lambda: 'bridge reaches 1.25' in node_status(client, 'inputs').get(
        'last_fault', ''), 'the limit refusal')
    assert '0.25 above upper limit 1' in node_status(client, 'inputs')['last_fault']
    assert 'bridge reaches 1.25' in node.log.read_text()


# --------------------------------------------------------------------------
# Commands (forward_command_controller) and the bypass
# --------------------------------------------------------------------------
class CommandRig(TwistRig):
    """Velocity commands in: outputs on joint_command_shaped and commands_shaped."""

    def __init__(self, client, joints):
        super().__init__(client)
        self.joints = joints
        self.pub = client.node.create_publisher(Float64MultiArray, 'commands', 10)
        self.commands = []
        client.node.create_subscription(Float64MultiArray, 'commands_shaped',
                                        self.commands.append, 100)
        client.spin_until(lambda: self.pub.get_subscription_count() > 0
                          and client.node.count_publishers('commands_shaped') > 0,
                          'the commands topics')

    def _expect(self, n, what):
        c = self.c
        target = len(self.outputs) + n
        c.spin_until(lambda: len(c.joints) >= target and len(self.commands) >= target, what)
        assert len(c.joints) == target and len(self.commands) == target
        for m, cmd in zip(c.joints[len(self.outputs):], self.commands[len(self.outputs):]):
            index = {name: k for k, name in enumerate(m.name)}
            # commands_shaped: the JointState's velocities in command_joints order.
            assert list(cmd.data) == [m.velocity[index[j]] for j in self.joints]
            self.outputs.append((c.now_ns, list(cmd.data)))

    def send_commands(self, values, expect=1):
        self.ensure_clock()
        self.pub.publish(Float64MultiArray(data=[float(v) for v in values]))
        if expect:
            self.log.append((self.c.now_ns, 'in', [float(v) for v in values]))
            self.active = True
            self._expect(1, f'the command output at {self.c.now_ns}')

    def send_joint(self, msg, values, expect=1):
        self.ensure_clock()
        self.c.pub_joint.publish(msg)
        if expect:
            self.log.append((self.c.now_ns, 'in', values))
            self._expect(1, f'the joint output at {self.c.now_ns}')

    def tick_to(self, ns):
        while (self.c.now_ns // PERIOD_NS + 1) * PERIOD_NS < ns:
            self.advance_to((self.c.now_ns // PERIOD_NS + 1) * PERIOD_NS)
        self.advance_to(ns)


def check_exact(rig, shaper):
    for ns, y in rig.outputs:
        np.testing.assert_allclose(y, reference(rig.log, shaper, ns), rtol=0, atol=1e-9)


def set_enabled(client, rig, on):
    """Call ~/enable; log the shaper it makes active."""
    n = len(client.active)
    srv = client.node.create_client(SetBool, f'{client.fqn}/enable')
    res = client.call(srv, SetBool.Request(data=on))
    assert res.success, res.message
    client.spin_until(lambda: len(client.active) > n, 'the new active shaper')
    times, amplitudes = active(client)
    rig.log.append((client.now_ns, 'shaper', (amplitudes, times)))
    return res


@pytest.mark.parametrize('sim_node', [(
    '-p', 'shaper.method:=zvd', '-p', 'input_timeout_s:=1000.0', '-p', 'keep_travel:=false',
    '-p', "command_joints:=['bridge', 'trolley', 'hoist']", '-p',
    'command_interface:=velocity')], indirect=True)
def test_commands_are_shaped_in_order_refused_with_sizes_and_the_bypass_is_bumpless(
        sim_node, shaper_nodes):
    client, _ = sim_node
    joints = ['bridge', 'trolley', 'hoist']
    rig = CommandRig(client, joints)
    zvd = node_shaper(client)
    start = T0_NS + 7 * MS + 3
    rig.tick_to(start)
    rig.send_commands([0.2, -0.1, 0.0])
    assert rig.outputs[0][1] == pytest.approx([0.2 * zvd.amplitudes[0], -0.1 * zvd.amplitudes[0],
                                               0.0], abs=1e-15)
    rig.send_commands([0.2, 0.1], expect=0)                       # wrong length
    rig.send_joint(JointState(name=['trolley', 'bridge'], velocity=[0.0, 0.0]), None, expect=0)
    rig.tick_to(start + 400 * MS + 1)
    # A joint_command of the command joints goes out on commands_shaped too.
    rig.send_joint(JointState(name=joints, velocity=[0.3, -0.1, 0.05]), [0.3, -0.1, 0.05])
    rig.tick_to(start + 700 * MS + 9)
    # The bypass mid-move: the changes so far finish under ZVD, new ones pass at once.
    res = set_enabled(client, rig, False)
    assert res.message == 'bypass on: the identity shaper'
    assert client.get_parameter('enabled') is False
    assert active(client) == ([0.0], [1.0])
    rig.tick_to(start + 900 * MS)
    rig.send_commands([0.0, 0.0, 0.0])
    rig.tick_to(start + 1500 * MS)
    set_enabled(client, rig, True)
    rig.tick_to(start + 1600 * MS + 5)
    rig.send_commands([0.1, 0.1, 0.1])
    rig.tick_to(start + 3 * NS)
    check_exact(rig, zvd)
    assert rig.outputs[-1][1] == pytest.approx([0.1] * 3, abs=1e-12)
    status = node_status(client, 'inputs')
    assert status['commands_rejected'] == '1' and status['joint_command_rejected'] == '1'
    log = shaper_nodes.nodes[0].log.read_text()
    assert 'lacks command joint hoist' in log and 'commands has 2 values for 3' in log
    # A JointState in another order: commands_shaped still in command_joints order
    # (CommandRig checks each output against its JointState).
    client.pub_joint.publish(JointState(name=['hoist', 'trolley', 'bridge'],
                                        velocity=[0.05, -0.1, 0.3]))
    rig._expect(1, 'the reordered joint output')


# --------------------------------------------------------------------------
# Fuzz: trajectories, arrays and the bypass, on the wall clock
# --------------------------------------------------------------------------
JOINTS = ['bridge', 'trolley', 'hoist']
NAN, INF = float('nan'), float('inf')


def random_trajectory(rng):
    """Return (message, valid): a random trajectory, malformed in one way about half the time."""
    names = [str(n) for n in rng.permutation(JOINTS)[:int(rng.integers(1, 4))]]
    n = int(rng.integers(1, 6))
    times = list(np.cumsum(rng.uniform(0.05, 0.8, n)) - (0.0 if rng.random() < 0.5 else 0.05))
    fields = int(rng.integers(3))
    pos = rng.uniform(-0.8, 0.8, (n, len(names))).tolist()
    vel = rng.uniform(-0.5, 0.5, (n, len(names))).tolist() if fields >= 1 else None
    acc = rng.uniform(-0.5, 0.5, (n, len(names))).tolist() if fields == 2 else None
    malformed = False
    if rng.random() < 0.5:
        kind = int(rng.integers(9))
        malformed = kind in (0, 1, 4, 5, 7, 8) or (kind in (2, 3) and n > 1) or (
            kind == 6 and vel is not None and n > 1)
        if kind == 0:
            times, pos, vel, acc = [], [], None, None
        elif kind == 1:                                 # a name twice
            names, pos, vel, acc = names[:1] * 2, [row[:1] * 2 for row in pos], None, None
        elif kind == 2 and n > 1:
            times = times[::-1]
        elif kind == 3 and n > 1:
            times[1] = times[0]
        elif kind == 4:
            pos[-1][0] = float(rng.choice([NAN, INF, -INF, 1e12]))
        elif kind == 5:
            pos[0] = pos[0] + [0.0]
        elif kind == 6 and vel is not None and n > 1:   # velocities in some points only
            vel[-1] = []
        elif kind == 7:
            names = []
        elif kind == 8:
            times[0] = -1.0
    stamp = 0 if rng.random() < 0.7 else int(rng.integers(1, 10)) * NS
    return make_trajectory(names, times, pos, vel, acc, stamp=stamp), not malformed


@pytest.mark.slow
def test_fuzz_trajectories_commands_and_the_bypass_never_publish_anything_malformed(
        shaper_nodes):
    from suite_size import size
    from input_shaper_ros.trajectory_shaping import check_trajectory

    rng = np.random.default_rng(20261221)
    node = shaper_nodes.start('-p', 'shaper.method:=um_zv', '-p', "joint_limits:=['hoist -1 1']",
                              '-p', "command_joints:=['bridge', 'trolley', 'hoist']")
    client = node.client
    port = TrajectoryPort(client)
    commands = client.node.create_publisher(Float64MultiArray, 'commands', 10)
    shaped_commands = []
    client.node.create_subscription(Float64MultiArray, 'commands_shaped', shaped_commands.append,
                                    1000)
    enable = client.node.create_client(SetBool, f'{client.fqn}/enable')
    sent = {'valid': 0, 'malformed': 0}
    for group in range(size(200, 20)):
        valid_ends = []
        before = len(port.out)
        for _ in range(4):
            r = rng.random()
            if r < 0.6:
                msg, valid = random_trajectory(rng)
                port.send(msg, expect=0)
                sent['valid' if valid else 'malformed'] += 1
                if valid:
                    valid_ends.append((list(msg.joint_names), list(msg.points[-1].positions)))
            elif r < 0.9:
                data = rng.uniform(-0.3, 0.3, int(rng.choice([3, 3, 2, 4, 0]))).tolist()
                if data and rng.random() < 0.2:
                    data[0] = float(rng.choice([NAN, INF]))
                commands.publish(Float64MultiArray(data=data))
            else:           # the bypass toggled, mid-move
                res = client.call(enable, SetBool.Request(data=bool(rng.random() < 0.5)))
                assert res.success, res.message
        # A marker: once it is out, every trajectory before it has been handled.
        mark = (['hoist'], [group * 1e-3 + 0.5])
        port.send(make_trajectory(*mark[:1], [0.0], [mark[1]]), expect=0)

        def ends():
            return [(list(m.joint_names), list(m.points[-1].positions))
                    for m in port.out[before:]]
        client.spin_until(lambda: mark in ends(), 'the marker')
        group_out = port.out[before:before + ends().index(mark)]
        assert len(port.out) == before + len(group_out) + 1          # nothing after it
        for out in group_out:
            traj = check_trajectory(*_fields(out))        # well formed: never raises
            assert (list(out.joint_names), list(out.points[-1].positions)) in valid_ends
            if 'hoist' in traj.names:
                assert np.abs(traj.positions[:, traj.names.index('hoist')]).max() <= 1.0
        assert len(group_out) <= len(valid_ends)
    assert node.proc.poll() is None
    for m in shaped_commands:
        assert len(m.data) == 3 and all(np.isfinite(m.data))
    client.spin_until(lambda: node_status(client, 'inputs').get('joint_trajectory_rejected')
                      is not None and int(node_status(client, 'inputs')[
                          'joint_trajectory_rejected']) >= sent['malformed'],
                      'the refusals counted')
    print(sent, len(port.out), 'trajectories out,', len(shaped_commands), 'commands out')


def _fields(msg):
    points = msg.points
    return (list(msg.joint_names), [stamp_ns(p.time_from_start) * 1e-9 for p in points],
            [list(p.positions) for p in points], [list(p.velocities) for p in points],
            [list(p.accelerations) for p in points])


# --------------------------------------------------------------------------
# QoS from the parameter file
# --------------------------------------------------------------------------
@pytest.mark.slow
def test_qos_overrides_make_cmd_vel_best_effort_and_commands_stay_reliable(shaper_nodes, tmp_path):
    from geometry_msgs.msg import Twist
    from node_harness import make_twist, private_ns
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    ns, remaps = private_ns()
    params = tmp_path / 'qos.yaml'
    params.write_text(f'{ns}/input_shaper:\n  ros__parameters:\n'
                      f'    qos_overrides:\n      {ns}/cmd_vel:\n        subscription:\n'
                      '          reliability: best_effort\n          depth: 5\n'
                      '    command_joints: [bridge]\n')
    node = shaper_nodes.start(*remaps, '--params-file', str(params), ns=ns)
    client = node.client
    topics = ('cmd_vel', 'commands', 'joint_command', 'joint_trajectory')

    def shaper_readers():
        # The graph is learnt by discovery: the node's readers may not be known yet.
        return {topic: [i for i in client.node.get_subscriptions_info_by_topic(f'{ns}/{topic}')
                        if i.node_name == 'input_shaper'] for topic in topics}
    client.spin_until(lambda: all(shaper_readers().values()), "the shaper's four readers")
    readers = shaper_readers()
    assert readers['cmd_vel'][0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    for topic in topics[1:]:
        assert readers[topic][0].qos_profile.reliability == ReliabilityPolicy.RELIABLE, topic
    assert client.get_parameter(f'qos_overrides.{ns}/cmd_vel.subscription.reliability') \
        == 'best_effort'
    # A best-effort teleop reaches it (a reliable reader would not match it).
    teleop = client.node.create_publisher(
        Twist, 'cmd_vel', QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT))
    client.spin_until(lambda: teleop.get_subscription_count() > 0, 'the best-effort match')
    n = len(client.twists)
    # As a teleop does, at a rate: one best-effort sample can be lost (the
    # writer matched the reader before the reader matched the writer).
    command = make_twist([0.3, 0, 0, 0, 0, 0])
    resend = client.node.create_timer(0.2, lambda: teleop.publish(command))
    client.spin_until(lambda: len(client.twists) > n, 'the shaped teleop command')
    client.node.destroy_timer(resend)


@pytest.mark.slow
def test_a_bad_qos_override_stops_the_start_with_one_line(tmp_path):
    from input_shaper_ros.node_processes import child_env
    from node_harness import start_node

    log = tmp_path / 'node.log'
    proc = start_node('-p', 'qos_overrides./cmd_vel.subscription.reliability:=sometimes',
                      log=log, env=child_env())
    assert proc.wait(60) == 2
    text = log.read_text()
    assert 'Traceback' not in text and 'sometimes' in text, text
