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
The shaper_tuner node on topics: real tuner and shaper nodes in their own processes.

The test plays the crane and the tracker: it publishes ``joint_states`` and
``payload/position`` of moves made by the real crane dynamics, camera
renderer and OpenCV tracker (offline, test/swing_records.py), stamped with
the simulation's time. The tuner retunes the real shaper node, whose
parameters the test reads back.
"""
import math
import signal
import subprocess
import sys
import time

from crane_sim.dynamics import natural_frequency_hz
from input_shaper_ros.node_processes import child_env, start_node
from input_shaper_ros.shapers import design_shaper
from input_shaper_ros.stamps import make_stamp, seconds_ns
from node_harness import private_ns, ROOT, stop_node
import numpy as np
import pytest
from swing_records import RATE_HZ, SimulatedCrane, VELOCITY

pytestmark = pytest.mark.ros

WAIT_S = 60.0


def start(module, *ros_args, log=None):
    return start_node(module, *ros_args, log=log,
                      env=child_env(FASTDDS_BUILTIN_TRANSPORTS='UDPv4'))


class Crane:
    """The test's node: publishes the simulated crane's joint_states and tracked positions."""

    def __init__(self, ns, tuner='shaper_tuner'):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PointStamped, Vector3Stamped
        from rcl_interfaces.srv import GetParameters, SetParameters
        from sensor_msgs.msg import JointState

        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node('tuner_test', namespace=ns, context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.JointState, self.PointStamped = JointState, PointStamped
        self.GetParameters, self.SetParameters = GetParameters, SetParameters
        self.js_pub = self.node.create_publisher(JointState, 'joint_states', qos)
        self.pos_pub = self.node.create_publisher(PointStamped, 'payload/position', qos)
        self.estimates, self.diags = [], []
        self.node.create_subscription(Vector3Stamped, f'{tuner}/estimate',
                                      self.estimates.append, 100)
        self.node.create_subscription(DiagnosticArray, f'{ns}/diagnostics', self._on_diag, 100)
        self.shaper_get = self.node.create_client(GetParameters, 'input_shaper/get_parameters')
        self.tuner_set = self.node.create_client(SetParameters, f'{tuner}/set_parameters')
        self.tuner_status = {}

    def _on_diag(self, msg):
        for st in msg.status:
            if st.name == 'shaper_tuner: tuner':
                self.tuner_status = {kv.key: kv.value for kv in st.values}
                self.diags.append(self.tuner_status)

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)

    def spin_until(self, cond, what, timeout=WAIT_S):
        deadline = time.monotonic() + timeout
        while not cond():
            assert time.monotonic() < deadline, f'timed out waiting for {what}'
            self.ex.spin_once(timeout_sec=0.02)

    def call(self, client, request):
        self.spin_until(client.service_is_ready, client.srv_name)
        future = client.call_async(request)
        self.spin_until(future.done, client.srv_name)
        return future.result()

    def shaper_frequency(self):
        from rclpy.parameter import parameter_value_to_python
        res = self.call(self.shaper_get, self.GetParameters.Request(
            names=['shaper.frequency_hz', 'shaper.damping_ratio']))
        return [parameter_value_to_python(v) for v in res.values]

    def set_tuner(self, **values):
        from rclpy.parameter import Parameter
        req = self.SetParameters.Request(parameters=[
            Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        return self.call(self.tuner_set, req).results

    def publish(self, axes, frame):
        t, x, y, length, vx, vy = axes
        js = self.JointState(name=['bridge', 'trolley', 'hoist'], position=[x, y, length],
                             velocity=[vx, vy, 0.0])
        js.header.stamp = _time(t)
        self.js_pub.publish(js)
        if frame is not None:
            p = self.PointStamped()
            p.header.stamp = _time(frame[0])
            p.point.x, p.point.y, p.point.z = frame[1], frame[2], length
            self.pos_pub.publish(p)
        self.ex.spin_once(timeout_sec=0.002)     # paced: 30 Hz of data at about 15x

    def records(self):
        return int(self.tuner_status.get('records', 0))


def _time(t):
    from builtin_interfaces.msg import Time
    return make_stamp(Time, seconds_ns(t))


def play_move(crane, sim, shaper, frames=lambda f: f, rest=1.5, after=9.0, to=None):
    """Rest, a shaped bridge start or stop (or a change to `to`), `after` s; the tuner's record."""
    n = crane.records()
    for _ in range(int(rest * RATE_HZ)):
        crane.publish(*sim.sample())
    to = (0.0 if sim.level else VELOCITY) if to is None else to
    sim.step_velocity(sim.t + 1 / RATE_HZ, to, shaper)
    for _ in range(int(after * RATE_HZ)):
        axes, frame = sim.sample()
        crane.publish(axes, None if frame is None else frames(frame))
    crane.spin_until(lambda: crane.records() > n, 'the tuner to close the record')
    assert crane.records() == n + 1
    return dict(crane.tuner_status)


@pytest.fixture
def rig(tmp_path):
    ns, remaps = private_ns()
    shaper = start('input_shaper_ros.shaper_node', *remaps, log=tmp_path / 'shaper.log')
    tuner = start('input_shaper_ros.tuner_node', *remaps, '-p', 'target_node:=input_shaper',
                  '-p', 'mode:=identify', log=tmp_path / 'tuner.log')
    crane = Crane(ns)
    try:
        crane.spin_until(lambda: crane.tuner_status.get('shaper_frequency_hz') == '0.740000'
                         and crane.js_pub.get_subscription_count() > 0
                         and crane.pos_pub.get_subscription_count() > 0,
                         'the tuner to see the shaper and our topics')
        yield crane, tuner
    finally:
        crane.close()
        codes = [stop_node(p) for p in (tuner, shaper)]
        print((tmp_path / 'tuner.log').read_text())
        assert codes == [0, 0], codes


@pytest.mark.slow          # simulated moves through the tuner node, one after another
def test_bad_moves_never_retune_and_a_move_at_a_new_length_does(rig):
    crane, _ = rig
    length = 1.0
    f = natural_frequency_hz(length)
    sim = SimulatedCrane(length, seed=3)
    zv = design_shaper('zv', 0.74)
    count = {'n': 0}

    def nan_frame(frame):
        count['n'] += 1
        return (frame[0], math.nan, frame[2]) if count['n'] == 60 else frame

    rng = np.random.default_rng(4)
    bad = [('non-finite', nan_frame),
           ('missing', lambda frame: frame if rng.random() > 0.3 else None),
           ('camera frames', lambda frame: None)]
    for reason, frames in bad:
        status = play_move(crane, sim, zv, frames)
        assert reason in status['last_refusal'], status
        assert status['retunes_requested'] == '0' and crane.estimates == []
        assert crane.shaper_frequency() == [0.74, 0.0]
    # A nudge of 4 mm/s: the camera cannot see its swing against its noise.
    status = play_move(crane, sim, zv, to=sim.level + 0.004)
    assert status['refused'] == '4', status
    assert status['retunes_requested'] == '0' and crane.estimates == []
    assert crane.shaper_frequency() == [0.74, 0.0]
    before = status
    status = play_move(crane, sim, zv)
    assert status['identified'] == '1' and status['refused'] == '4'
    for key in ('joint_states_received', 'payload_positions_received'):   # what it took
        assert int(status[key]) > int(before[key]) > 0, (key, before, status)
    assert len(crane.estimates) == 1
    est = crane.estimates[0].vector
    assert abs(est.x / f - 1) < 0.01 and 0 < est.z < 0.005 * est.x
    crane.spin_until(lambda: crane.tuner_status.get('retunes_done') == '1', 'the retune')
    got_f, got_z = crane.shaper_frequency()
    assert got_f == pytest.approx(est.x) and got_z == 0.0
    assert float(crane.tuner_status['shaper_frequency_hz']) == pytest.approx(est.x, rel=1e-6)
    # A second move at this length, shaped at the estimate: nothing to change.
    status = play_move(crane, sim, design_shaper('zv', got_f))
    assert status['identified'] == '2' and status['retunes_requested'] == '1'
    assert crane.shaper_frequency()[0] == got_f


@pytest.mark.slow
def test_a_damped_crane_retunes_the_shaper_with_its_damping_ratio(rig):
    crane, _ = rig
    sim = SimulatedCrane(0.8, damping_ratio=0.05, seed=6)
    status = play_move(crane, sim, design_shaper('zv', 0.74))
    assert status['identified'] == '1', status
    assert abs(float(status['last_damping_ratio']) - 0.05) < 0.01
    crane.spin_until(lambda: crane.tuner_status.get('retunes_done') == '1', 'the retune')
    f, zeta = crane.shaper_frequency()
    assert abs(zeta - 0.05) < 0.01 and zeta == pytest.approx(crane.estimates[0].vector.y)
    assert abs(f / natural_frequency_hz(0.8) - 1) < 0.01


def test_parameters_are_validated_with_reasons(rig):
    crane, tuner = rig
    for values, match in (({'mode': 'auto'}, 'mode must be one of'),
                          ({'retune_threshold': 5.0}, ''),
                          ({'frequency_range_hz': [2.0, 0.5]}, 'low < high'),
                          ({'target_node': '/elsewhere'}, '')):
        (res,) = crane.set_tuner(**values)
        assert not res.successful and match in res.reason and res.reason
    (res,) = crane.set_tuner(mode='both')
    assert res.successful
    crane.spin_until(lambda: crane.tuner_status.get('mode') == 'both', 'mode both')
    assert tuner.poll() is None


@pytest.mark.parametrize(
    'sig', [signal.SIGINT, pytest.param(signal.SIGTERM, marks=pytest.mark.slow)])
def test_starts_stops_and_is_remappable(tmp_path, sig):
    ns, remaps = private_ns()
    proc = start('input_shaper_ros.tuner_node', *remaps, '-r', '__node:=my_tuner',
                 '-r', 'payload/position:=tracked', '-r', 'joint_states:=encoders',
                 log=tmp_path / 'tuner.log')
    crane = Crane(ns, tuner='my_tuner')
    try:
        n = crane.node
        crane.spin_until(lambda: n.count_subscribers(f'{ns}/tracked') > 0
                         and n.count_subscribers(f'{ns}/encoders') > 0
                         and n.count_publishers(f'{ns}/my_tuner/estimate') > 0
                         and crane.tuner_status.get('target_node') == '/input_shaper',
                         'the remapped topics')
        assert n.count_subscribers(f'{ns}/payload/position') == 0
        assert crane.tuner_status['shaper_frequency_hz'] == ''     # no shaper node here
    finally:
        crane.close()
        proc.send_signal(sig)
        rc = proc.wait(15)
    assert rc == 0, (tmp_path / 'tuner.log').read_text()


@pytest.mark.slow
def test_a_bad_start_up_setting_exits_2_with_one_line(tmp_path):
    done = subprocess.run([sys.executable, '-m', 'input_shaper_ros.tuner_node', '--ros-args',
                           '-p', 'mode:=sometimes'], cwd=ROOT, env=child_env(),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "shaper_tuner: mode must be one of off, identify, schedule, both, got 'sometimes'"]
    done = subprocess.run([sys.executable, '-m', 'input_shaper_ros.tuner_node', '--ros-args',
                           '-p', 'target_node:=3'], cwd=ROOT, env=child_env(),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
