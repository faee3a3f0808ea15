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
Drive a shaper node in a subprocess on a test-owned /clock (use_sim_time).

The test is the only source of time, so every output's time is known: after
the clock is published, the node's timer output for that time is awaited
before anything else happens, and an input's immediate output is awaited
before the clock moves again. Waits are bounded by a generous wall-clock
timeout that only catches a hung node; nothing here depends on how fast the
machine is.
"""
import os
import pathlib
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped
from input_shaper_ros import node_processes
from input_shaper_ros.node_processes import check_alive, NodeExited
from input_shaper_ros.node_processes import stop_node  # noqa: F401 (the tests take it here)
from input_shaper_ros.stamps import make_stamp, stamp_ns
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.srv import (DescribeParameters, GetParameters, SetParameters,
                                SetParametersAtomically)
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

ROOT = pathlib.Path(__file__).resolve().parents[1]
WAIT_S = 30.0          # a hung node, not a slow one
PERIOD_NS = 10_000_000  # publish_rate_hz 100
T0_NS = 100 * 1_000_000_000


def start_node(*ros_args, cmd=None, log=None, cwd=ROOT, env=None):
    """Start the shaper node (or `cmd`); `ros_args` go after ``--ros-args``, output to `log`."""
    return node_processes.start_node('input_shaper_ros.shaper_node', *ros_args, command=cmd,
                                     name='input_shaper', log=log, cwd=cwd, env=env)


_count = [0]


def private_ns():
    """
    Return a namespace no one else's node uses, and the remaps that keep us in it.

    Other test runs on this machine may share the ROS domain: the node's
    absolute topics (/clock, /diagnostics) move into the namespace too.
    """
    _count[0] += 1
    ns = f'/shaper_test_{os.getpid()}_{_count[0]}'
    return ns, ['-r', f'__ns:={ns}', '-r', f'/clock:={ns}/clock',
                '-r', f'/diagnostics:={ns}/diagnostics']


#: xdist workers the per-worker domains (conftest: base + worker) leave room for.
MAX_WORKERS = 4
#: Node numbers domain_of gives out: ``k`` in 0..DOMAINS - 1.
DOMAINS = 16


def domain_of(k):
    """
    Return a ROS domain of its own for node `k`, within this suite's block of 20.

    For nodes a params file names (``input_shaper:``), which cannot be moved
    into a namespace. The suite's INPUT_SHAPER_TEST_DOMAIN_BASE b (40 by
    default) owns domains b..b+19: b + worker for the xdist workers
    (conftest), b + 4 + k here, so suites with bases 20 apart never meet.
    Numbers are given per test, not per worker (the config test uses one per
    config file from 0, the ament test the last), so tests running at once
    in two workers never share a domain.

    Raises
    ------
    ValueError
        `k` out of range, or a base that puts the domain beyond 232.

    """
    if not 0 <= k < DOMAINS:
        raise ValueError(f'domain_of: node {k} is not in 0..{DOMAINS - 1}')
    base = int(os.environ.get('INPUT_SHAPER_TEST_DOMAIN_BASE', '40'))
    domain = base + MAX_WORKERS + k
    if domain > 232:                     # the highest ROS domain id
        raise ValueError(f'domain_of: INPUT_SHAPER_TEST_DOMAIN_BASE={base} puts node {k} on '
                         f'ROS domain {domain}, beyond 232')
    return domain


def to_time(ns):
    """Return a builtin_interfaces Time of `ns` nanoseconds."""
    return make_stamp(Time, ns)


def twist_values(msg):
    """Return the six axes of a Twist or TwistStamped."""
    msg = getattr(msg, 'twist', msg)
    return [msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y,
            msg.angular.z]


def make_twist(u, stamp_ns=None, frame_id=''):
    """Return a Twist of `u`; a TwistStamped if `stamp_ns` is given (0: stamp unset)."""
    m = Twist()
    m.linear.x, m.linear.y, m.linear.z, m.angular.x, m.angular.y, m.angular.z = map(float, u)
    if stamp_ns is None:
        return m
    out = TwistStamped(twist=m)
    out.header.stamp, out.header.frame_id = to_time(stamp_ns), frame_id
    return out


class Client:
    """
    The test's own rclpy node: clock, inputs, outputs, parameter calls.

    `stamped`: cmd_vel and cmd_vel_shaped are TwistStamped (a node with
    ``enable_stamped_cmd_vel``); `node_name`: the shaper node's (remapped) name.
    """

    def __init__(self, ns='', domain_id=None, stamped=False, node_name='input_shaper'):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.ns = ns
        self.stamped = stamped
        self.fqn = f'{ns}/{node_name}'
        self.node = rclpy.create_node('shaper_test_client', namespace=ns or None,
                                      context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        n = self.node
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.pub_clock = n.create_publisher(Clock, f'{ns}/clock', 10)
        twist_type = TwistStamped if stamped else Twist
        self.pub_twist = n.create_publisher(twist_type, 'cmd_vel', 10)
        self.pub_joint = n.create_publisher(JointState, 'joint_command', 10)
        self.twists, self.joints, self.active, self.diags, self.events = [], [], [], [], []
        n.create_subscription(twist_type, 'cmd_vel_shaped', self.twists.append, 100)
        n.create_subscription(JointState, 'joint_command_shaped', self.joints.append, 100)
        n.create_subscription(Float64MultiArray, f'{self.fqn}/active_shaper',
                              self.active.append, latched)
        n.create_subscription(DiagnosticArray, f'{ns}/diagnostics', self.diags.append, 100)
        n.create_subscription(ParameterEvent, '/parameter_events', self.events.append, 100)
        self.set_client = n.create_client(SetParameters, f'{self.fqn}/set_parameters')
        self.atomic_client = n.create_client(SetParametersAtomically,
                                             f'{self.fqn}/set_parameters_atomically')
        self.get_client = n.create_client(GetParameters, f'{self.fqn}/get_parameters')
        self.describe_client = n.create_client(DescribeParameters,
                                               f'{self.fqn}/describe_parameters')
        self.now_ns = None
        self.clock_confirmed = False

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def spin_until(self, cond, what, timeout=WAIT_S):
        deadline = time.monotonic() + timeout
        nudge = time.monotonic() + 0.5
        while not cond():
            now = time.monotonic()
            if now > deadline:
                raise AssertionError(f'timed out waiting for {what}')
            if now > nudge and self.now_ns is not None:
                # /clock is best effort: a sample lost on a loaded machine is
                # sent again (the same time again changes nothing).
                self.pub_clock.publish(Clock(clock=to_time(self.now_ns)))
                nudge = now + 0.5
            self.executor.spin_once(timeout_sec=0.05)

    def wait_ready(self, proc, sim_time=True):
        """Wait until the node is up, has published its shaper and sees our topics."""
        def ready():
            try:
                check_alive([proc])
            except NodeExited as exc:
                raise AssertionError(str(exc)) from None
            return (self.active and self.set_client.service_is_ready()
                    and (self.pub_clock.get_subscription_count() > 0 or not sim_time)
                    and self.pub_twist.get_subscription_count() > 0
                    and self.pub_joint.get_subscription_count() > 0
                    and self.node.count_publishers('cmd_vel_shaped') > 0
                    and self.node.count_publishers('joint_command_shaped') > 0)
        self.spin_until(ready, 'the node to come up', 60.0)

    # ------------------------------------------------------------- time
    def set_clock(self, ns):
        self.now_ns = ns
        self.clock_confirmed = False    # until an answer shows the node has it
        self.pub_clock.publish(Clock(clock=to_time(ns)))

    def sync_clock(self, ns):
        """Publish the clock until a parameter event stamped `ns` proves the node has it."""
        self.set_clock(ns)
        for _ in range(200):
            self.events.clear()
            self.set_parameters(max_joint_velocity=0.0)
            self.spin_until(lambda: any(e.node == self.fqn for e in self.events),
                            'a parameter event')
            stamp = [e.stamp for e in self.events if e.node == self.fqn][-1]
            if stamp_ns(stamp) == ns:
                self.clock_confirmed = True
                return
            self.set_clock(ns)
        raise AssertionError('the node never took the test clock')

    # ------------------------------------------------------- parameters
    def set_parameters(self, timeout=WAIT_S, **values):
        """
        Set parameters as `ros2 param set` does (set_parameters); return the results.

        `timeout`: longer for a robust design, which the node's niced worker
        runs slowly on a loaded machine.
        """
        req = SetParameters.Request()
        req.parameters = [Parameter(k.replace('__', '.'), value=v).to_parameter_msg()
                          for k, v in values.items()]
        future = self.set_client.call_async(req)
        self.spin_until(future.done, 'set_parameters', timeout)
        return future.result().results

    def call(self, client, request, timeout=WAIT_S):
        """Call a service and wait for the answer (a hung service fails the test)."""
        self.spin_until(client.service_is_ready, client.srv_name)
        future = client.call_async(request)
        self.spin_until(future.done, client.srv_name, timeout)
        return future.result()

    def set_messages(self, msgs, atomic=False):
        """set_parameters (or _atomically) with rcl_interfaces/Parameter messages as given."""
        if atomic:
            return [self.call(self.atomic_client,
                              SetParametersAtomically.Request(parameters=msgs)).result]
        return self.call(self.set_client, SetParameters.Request(parameters=msgs)).results

    def get_parameters(self, names):
        """Return the node's values of `names`, as Python values."""
        res = self.call(self.get_client, GetParameters.Request(names=list(names)))
        return {n: parameter_value_to_python(v) for n, v in zip(names, res.values)}

    def get_parameter(self, name):
        """Return the node's value of parameter `name` (what `ros2 param get` asks)."""
        self.spin_until(self.get_client.service_is_ready, 'get_parameters')
        future = self.get_client.call_async(GetParameters.Request(names=[name]))
        self.spin_until(future.done, 'get_parameters')
        return parameter_value_to_python(future.result().values[0])


def active(client):
    """Return (times, amplitudes) of the latched ~/active_shaper."""
    m = client.active[-1]
    n = m.layout.dim[1].size
    return list(m.data[:n]), list(m.data[n:])


def design_events(client):
    """Return the node's parameter events that carry design parameters."""
    return [e for e in client.events if e.node == client.fqn
            and any(p.name.startswith('shaper.') and p.name not in ('shaper.times',
                                                                    'shaper.amplitudes')
                    for p in e.changed_parameters)]


def diag_counter(client, key):
    """Return the newest integer `key` the node reported on /diagnostics, or None."""
    for d in reversed(client.diags):
        for s in d.status:
            for kv in s.values:
                if kv.key == key:
                    return int(kv.value)
    return None


def node_status(client, section='shaper'):
    """
    Return the newest values the node reported on /diagnostics for `section`, or {}.

    The status is named after the node (``input_shaper: shaper``, or the
    remapped name's).
    """
    name = f'{client.fqn.rsplit("/", 1)[-1]}: {section}'
    for d in reversed(client.diags):
        for s in d.status:
            if s.name == name:
                return {kv.key: kv.value for kv in s.values}
    return {}


class TwistRig:
    """
    A timeline on the clock: ticks, inputs, retunes; every output recorded.

    ``log`` holds (time_ns, kind, payload) for the reference: kind 'in' with the
    6-vector, 'shaper' with (amplitudes, times); ``outputs`` holds
    (time_ns, 6-vector) for every message the node published.
    """

    def __init__(self, client, period_ns=PERIOD_NS):
        self.c = client
        self.period = period_ns
        self.active = False
        self.outputs, self.log = [], []
        self.frames = []        # frame_id of each stamped output

    def _expect(self, n, what):
        target = len(self.outputs) + n
        self.c.spin_until(lambda: len(self.c.twists) >= target, what)
        assert len(self.c.twists) == target, f'extra output while waiting for {what}'
        for m in self.c.twists[len(self.outputs):]:
            if self.c.stamped:           # stamped with the node's clock at the output
                stamp = m.header.stamp
                assert stamp_ns(stamp) == self.c.now_ns
                self.frames.append(m.header.frame_id)
            self.outputs.append((self.c.now_ns, twist_values(m)))

    def advance_to(self, ns):
        old = self.c.now_ns
        assert ns > old
        self.c.set_clock(ns)
        # A timer output at `ns` proves the node has the new clock; without
        # one, an input sent next could overtake /clock (another topic).
        if self.active and ns // self.period > old // self.period:
            self._expect(1, f'the timer output at {ns}')
            self.c.clock_confirmed = True

    def ensure_clock(self):
        """Before an input: make sure the node's clock is `now_ns`."""
        if not self.c.clock_confirmed:
            self.c.sync_clock(self.c.now_ns)

    def send(self, u, frame_id='base_link'):
        """Publish `u` (stamped now on a stamped client) and await its immediate output."""
        self.ensure_clock()
        stamp = self.c.now_ns if self.c.stamped else None
        self.c.pub_twist.publish(make_twist(u, stamp, frame_id))
        self.log.append((self.c.now_ns, 'in', [float(v) for v in u]))
        self.active = True
        self._expect(1, f'the immediate output at {self.c.now_ns}')

    def retune(self, **values):
        n = len(self.c.active)
        results = self.c.set_parameters(**values)
        if all(r.successful for r in results):
            self.c.spin_until(lambda: len(self.c.active) > n, 'the new active shaper')
            m = self.c.active[-1]
            k = m.layout.dim[1].size
            self.log.append((self.c.now_ns, 'shaper', (list(m.data[k:]), list(m.data[:k]))))
        return results


def reference(log, shaper, t_ns, initial=None):
    """sum_i A_i u(t - t_i) over every change, each with the shaper active at its arrival."""
    amps, times = list(shaper.amplitudes), list(shaper.times)
    held = list(initial) if initial is not None else None
    t = t_ns * 1e-9
    y = None
    for ns, kind, payload in log:
        if kind == 'shaper':
            amps, times = payload
            continue
        if held is None:
            held = [0.0] * len(payload)
        if y is None:
            y = list(held)
        du = [a - b for a, b in zip(payload, held)]
        held = list(payload)
        tau = ns * 1e-9
        for a, off in zip(amps, times):
            if tau + off <= t:
                y = [yy + a * d for yy, d in zip(y, du)]
    return y
