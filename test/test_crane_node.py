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

"""crane_sim node surface: free-running sim clock, topics, clean exit on SIGINT/SIGTERM."""
import math
import os
import signal
import subprocess
import sys
import time

from geometry_msgs.msg import Vector3
from input_shaper_ros.node_processes import start_node
from input_shaper_ros.stamps import stamp_ns, stamp_seconds
import numpy as np
import pytest
import rclpy
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, JointState

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.parametrize(
    'sig', [signal.SIGINT, pytest.param(signal.SIGTERM, marks=pytest.mark.slow)])
def test_free_running_clock_topics_and_clean_exit(sig):
    ns = f'/crane_node_test_{os.getpid()}_{int(sig)}'
    proc = start_node('crane_sim.crane_node', '-r', f'__ns:={ns}', '-r', f'/clock:={ns}/clock',
                      '-p', 'publish_clock:=true', '-p', 'real_time_factor:=0.0',
                      stdout=None, stderr=subprocess.PIPE, text=True)
    rclpy.init()
    try:
        node = Node('probe', namespace=ns)
        got = {'clock': [], 'js': [], 'img': 0}
        node.create_subscription(Clock, 'clock',
                                 lambda m: got['clock'].append(stamp_seconds(m.clock)), 10)
        node.create_subscription(JointState, 'joint_states', lambda m: got['js'].append(m), 10)
        node.create_subscription(Image, 'camera/image_raw',
                                 lambda m: got.__setitem__('img', got['img'] + 1),
                                 qos_profile_sensor_data)
        deadline = time.monotonic() + 30.0
        while (len(got['clock']) < 50 or got['img'] < 5) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        # A camera driver's profile by default: best effort.
        offered = [i.qos_profile.reliability for i in
                   node.get_publishers_info_by_topic(f'{ns}/camera/image_raw')]
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=15)
    assert proc.returncode == 0, err
    assert 'Traceback' not in err
    assert offered == [ReliabilityPolicy.BEST_EFFORT]
    clock = got['clock']
    assert len(clock) >= 50 and all(b > a for a, b in zip(clock, clock[1:]))
    js = got['js'][-1]
    assert list(js.name) == ['bridge', 'trolley', 'hoist', 'payload_swing_x', 'payload_swing_y']
    assert js.position[2] == pytest.approx(0.4536, abs=1e-3)      # the 0.74 Hz cable
    assert got['img'] >= 5


@pytest.mark.slow
def test_crane_demo_prints_the_table_and_writes_the_figure(tmp_path):
    out = tmp_path / 'demo.png'
    res = subprocess.run([sys.executable, '-m', 'crane_sim.demo', '--quiet', '--plot', str(out),
                          '--shaper', 'zv'], cwd=ROOT, capture_output=True, text=True,
                         timeout=180)
    assert res.returncode == 0, res.stderr[-2000:]
    lines = {ln.split()[0]: ln.split() for ln in res.stdout.splitlines() if ln.strip()}
    assert float(lines['unshaped'][1]) > 20.0          # mm of residual swing
    assert float(lines['zv'][2]) < 5.0                  # percent of unshaped
    assert out.stat().st_size > 10_000


def _random_value(rng, name):
    """Return a value a fuzzer would send: valid, out of range, non-finite or mistyped."""
    from crane_sim.crane_node import CRANE_PARAMETERS
    p = CRANE_PARAMETERS.by_name.get(name)
    kind = rng.integers(8)
    if kind == 0:
        return float(rng.choice([math.nan, math.inf, -math.inf, 1e308, -1e308, -0.0]))
    if kind == 1:
        return str(rng.choice(['', 'abc', '1.0', 'nan', 'true']))
    if kind == 2:
        return bool(rng.integers(2))
    if kind == 3:
        return int(rng.choice([-(2 ** 62), -2, -1, 0, 1, 7, 200, 2 ** 32, 2 ** 62]))
    if kind == 4:
        return [float(v) for v in rng.normal(size=rng.integers(0, 3))]
    if p is not None and p.kind == 'double' and p.low is not None:
        lo, hi = p.low, p.high
        return float(rng.choice([lo, hi, rng.uniform(lo, hi), lo - 1.0, hi * 2.0 + 1.0]))
    return (p.default if p else 1.0) if kind == 5 else float(rng.normal() * 10.0)


class ScheduledCrane:
    """
    A crane_sim process held on sim/schedule, and a node that drives it (context manager).

    Held on a schedule the crane integrates only what it is told to, so a
    test that fuzzes it (a real_time_factor of 0, say) spends no CPU meanwhile.
    """

    def __init__(self, name, *params):
        self.ns = f'/{name}_{os.getpid()}'
        self.proc = start_node(
            'crane_sim.crane_node', '-r', f'__ns:={self.ns}', '-r', f'/clock:={self.ns}/clock',
            '-p', 'publish_clock:=true', *[a for p in params for a in ('-p', p)],
            stdout=None, stderr=subprocess.PIPE, text=True)

    def __enter__(self):
        from std_msgs.msg import Float64MultiArray
        from crane_sim.simclock import report_sections
        rclpy.init()
        self.node = Node('driver', namespace=self.ns)
        self.clock, self.reports = [], []
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(
            Clock, 'clock', lambda m: self.clock.append(stamp_seconds(m.clock)), reliable)
        self.node.create_subscription(Float64MultiArray, 'sim/executed', lambda m: self.reports
                                      .append(report_sections(m.layout.dim, m.data)), reliable)
        self._sched = self.node.create_publisher(Float64MultiArray, 'sim/schedule', 10)
        self._F64 = Float64MultiArray
        self.spin_until(lambda: self.clock and self.node.count_subscribers('sim/schedule') > 0,
                        'the crane', 30.0)
        return self

    def __exit__(self, *exc):
        self.node.destroy_node()
        rclpy.try_shutdown()
        self.proc.send_signal(signal.SIGINT)
        try:
            _, err = self.proc.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()                # outlive the test it must not
            _, err = self.proc.communicate()
            pytest.fail(f'crane_sim did not stop on SIGINT: {err}')
        assert self.proc.returncode == 0 and 'Traceback' not in err, err

    def spin_until(self, cond, what, timeout=60.0):
        deadline = time.monotonic() + timeout
        while not cond():
            assert self.proc.poll() is None, self.proc.stderr.read()
            assert time.monotonic() < deadline, f'timed out waiting for {what}'
            rclpy.spin_once(self.node, timeout_sec=0.01)

    def schedule(self, run_until, events=()):
        self._sched.publish(self._F64(data=[run_until, math.inf] + [float(e) for e in events]))

    def report(self, run_until):
        """Wait for the crane's report of the run to `run_until`; return it."""
        self.spin_until(lambda: any(r['run_until'] == run_until for r in self.reports),
                        f'the report of the run to {run_until}')
        return next(r for r in self.reports if r['run_until'] == run_until)

    def run_to(self, run_until, events=()):
        self.schedule(run_until, events)
        return self.report(run_until)


def test_seeded_fuzz_of_parameters_and_reset_every_request_answered_node_stays_up():
    """
    300 random sets (one and several parameters, plain and atomic) and resets.

    Every request is answered; each parameter is accepted exactly when it is
    valid (check_parameter, not read-only), a refusal gives a reason, nothing
    refused changes a value, and the node still runs its schedules after.
    """
    import numpy as np
    from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
    from rclpy.parameter import Parameter, parameter_value_to_python
    from std_srvs.srv import Trigger
    from crane_sim.crane_node import check_parameter, CRANE_PARAMETERS as PARAMS

    rng = np.random.default_rng(20261215)
    names = list(PARAMS.names) + ['no_such_parameter']
    with ScheduledCrane('crane_fuzz', 'camera_rate_hz:=5.0') as crane:
        node = crane.node
        plain = node.create_client(SetParameters, 'crane_sim/set_parameters')
        atomic = node.create_client(SetParametersAtomically, 'crane_sim/set_parameters_atomically')
        get = node.create_client(GetParameters, 'crane_sim/get_parameters')
        reset = node.create_client(Trigger, 'crane_sim/reset')

        def call(client, request):
            future = client.call_async(request)
            crane.spin_until(future.done, f'an answer of {client.srv_name}', 10.0)
            return future.result()

        for client in (plain, atomic, get, reset):
            assert client.wait_for_service(timeout_sec=30.0), client.srv_name
        t_hold = round(crane.clock[-1] + 0.1, 3)
        crane.run_to(t_hold)
        current = PARAMS.defaults()
        current.update(publish_clock=True, camera_rate_hz=5.0)      # as started
        outcomes = []
        for k in range(300):
            chosen = [str(rng.choice(names)) for _ in range(int(rng.integers(1, 4)))]
            values = [_random_value(rng, n) for n in chosen]
            msgs = [Parameter(n, value=v).to_parameter_msg() for n, v in zip(chosen, values)]
            ok = [n in PARAMS and not PARAMS[n].start_only and not check_parameter(n, v)
                  for n, v in zip(chosen, values)]
            outcomes += ok
            if rng.integers(2):
                results = call(plain, SetParameters.Request(parameters=msgs)).results
                assert len(results) == len(msgs)
                for n, v, good, res in zip(chosen, values, ok, results):
                    assert res.successful == good, (k, n, v, res.reason)
                    if good:
                        current[n] = v
                    else:
                        assert res.reason.strip() and '\n' not in res.reason, (n, v)
            else:
                res = call(atomic, SetParametersAtomically.Request(parameters=msgs)).result
                assert res.successful == all(ok), (k, chosen, values, res.reason)
                if all(ok):
                    current.update(zip(chosen, values))
                else:
                    assert res.reason.strip(), (chosen, values)
            if rng.integers(3) == 0:
                res = call(reset, Trigger.Request())
                assert res.success and res.message, res.message
        assert outcomes.count(True) > 50 and outcomes.count(False) > 50   # both paths taken
        # Nothing refused changed a value; the node still runs a schedule.
        got = call(get, GetParameters.Request(names=list(current))).values
        assert {n: parameter_value_to_python(v) for n, v in zip(current, got)} == current
        report = crane.run_to(t_hold + 0.5)     # with whatever settings the fuzz left
        assert report['late_events'] == [] and report['applied'] == []
        crane.spin_until(lambda: crane.clock[-1] >= t_hold + 0.5 - 1e-6, 'the clock at the end')


def test_an_event_tick_waits_for_its_command_not_for_a_rounding_of_the_held_one():
    """
    Make the rig's race on purpose: the crane applies the event's real command.

    The rig's race, made on purpose: at an event tick a reply that only
    changes the last bit of the held command comes first (the shaper's output
    after it re-sums its running total, answering an earlier uniform tick),
    the event's own command 60 ms of wall time later. The crane must apply the
    real command at the event time, and report exactly that on sim/executed.
    """
    import numpy as np
    from geometry_msgs.msg import Twist

    with ScheduledCrane('crane_event', 'camera_enabled:=false', 'event_timeout_s:=5.0') as crane:
        cmd = crane.node.create_publisher(Twist, 'cmd_vel', 10)

        def send(vx):
            cmd.publish(Twist(linear=Vector3(x=float(vx))))

        crane.spin_until(lambda: crane.node.count_subscribers('cmd_vel') > 0, 'cmd_vel')
        t0 = round(crane.clock[-1] + 0.3, 3)
        crane.run_to(t0)                            # hold the free-running clock there
        t1 = t0 + 0.3
        send(0.15)                                  # the pass-through at t0 (a barrier)
        crane.schedule(t0 + 0.5, events=[t0, t1])
        crane.spin_until(lambda: crane.clock[-1] >= t1, 'the event tick')
        send(np.nextafter(0.15, 1.0))               # a rounding of the held command
        wait = time.monotonic() + 0.06
        crane.spin_until(lambda: time.monotonic() > wait, '')
        assert crane.clock[-1] < t1 + 1e-5          # the crane still waits at the event
        send(0.3)                                   # the event's own command
        report = crane.report(t0 + 0.5)
        assert report['events'] == pytest.approx([t1], abs=1e-9)
        assert report['late_events'] == []
        assert len(report['applied']) == 2
        assert np.array(report['applied'])[:, :2].ravel() == pytest.approx(
            [t0, 0.15, t1, 0.3], abs=1e-9)
        assert report['bridge'][1] > 0.2            # the servo follows the new command


@pytest.mark.parametrize('arg, text', [
    ('cable_length_m:=abc', 'cable_length_m must be a number'),
    ('clock_rate_hz:=0.0', 'clock_rate_hz must be in [1, 1000]'),
    ('camera_enabled:=3', 'camera_enabled'),
    ('camera_seed:=-5', 'camera_seed must be in [-1, 4294967295]'),
    ('scene:=foggy', 'scene must be one of'), ('exposure_s:=2.0', 'exposure_s must be in')])
def test_a_bad_start_up_parameter_is_a_one_line_error(arg, text):
    res = subprocess.run([sys.executable, '-m', 'crane_sim.crane_node', '--ros-args', '-p', arg],
                         cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and text in lines[0], res.stderr


@pytest.mark.slow
def test_the_crane_follows_a_joint_trajectory_and_takes_controller_commands():
    """
    joint_trajectory is followed to its last point; commands are taken in joint order.

    The trajectory names trolley before bridge (the crane maps names, not
    places); a commands array of the wrong length is refused and never
    applied, the next one is.
    """
    from std_msgs.msg import Float64MultiArray
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    from input_shaper_ros.stamps import make_stamp
    from input_shaper_ros.trajectory_shaping import check_trajectory, sample
    from builtin_interfaces.msg import Duration

    with ScheduledCrane('crane_traj', 'camera_enabled:=false', 'event_timeout_s:=5.0') as crane:
        js = []
        crane.node.create_subscription(JointState, 'joint_states', js.append, 100)
        traj_pub = crane.node.create_publisher(JointTrajectory, 'joint_trajectory', 10)
        cmd_pub = crane.node.create_publisher(Float64MultiArray, 'commands', 10)
        crane.spin_until(lambda: traj_pub.get_subscription_count() > 0
                         and cmd_pub.get_subscription_count() > 0, 'the crane to subscribe')
        t0 = round(crane.clock[-1] + 0.1, 3)
        crane.run_to(t0)
        # A planner's point-to-point move: 0.3 m of bridge, 0.1 m of trolley, 2 s.
        times, bridge, trolley = [0.5, 1.5, 2.5], [0.0, 0.15, 0.3], [0.0, 0.05, 0.1]
        msg = JointTrajectory(joint_names=['trolley', 'bridge'])
        for t, x, y in zip(times, bridge, trolley):
            msg.points.append(JointTrajectoryPoint(
                positions=[y, x], velocities=[0.0, 0.0],
                time_from_start=make_stamp(Duration, round(t * 1e9))))
        traj_pub.publish(msg)
        # An event now is a barrier: the crane runs once it holds the trajectory.
        t_end = t0 + 6.0
        crane.run_to(t_end, events=[t0])
        crane.spin_until(lambda: js and js[-1].header.stamp.sec + 1e-9 * js[-1].header.stamp
                         .nanosec >= t_end - 0.02, 'the last joint_states')
        last = js[-1]
        assert last.position[0] == pytest.approx(0.3, abs=1e-3)
        assert last.position[1] == pytest.approx(0.1, abs=1e-3)
        assert max(abs(v) for v in last.velocity[:3]) < 1e-3
        ref = check_trajectory(['bridge'], times, [[x] for x in bridge], [[0.0]] * 3)
        stamps = [stamp_seconds(m.header.stamp) - t0 for m in js]
        x_ref = sample(ref, stamps)[0][:, 0]
        # Followed: the 2 Hz servo lags the cubics' 0.9 m/s^2 by about a centimetre.
        assert max(abs(m.position[0] - r) for m, r in zip(js, x_ref)) < 0.02

        # A wrong-length array is refused; the next command is applied, alone.
        cmd_pub.publish(Float64MultiArray(data=[0.1, 0.2]))
        cmd_pub.publish(Float64MultiArray(data=[0.05, 0.0, 0.0]))
        report = crane.run_to(t_end + 2.0, events=[t_end])
        assert [row[1:] for row in report['applied']] == [(0.05, 0.0, 0.0)]
        assert report['bridge'][1] == pytest.approx(0.05, abs=1e-3)


def _in_process_crane(ctx, **params):
    """Start a CraneNode in this process (context `ctx`), capturing its frames and states."""
    from rclpy.parameter import Parameter

    from crane_sim.crane_node import CraneNode
    node = CraneNode(context=ctx, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()])
    frames, states = [], []
    node.img_pub.publish = frames.append
    node.js_pub.publish = states.append
    return node, frames, states


def test_the_clean_scene_sends_the_renderer_s_frames_as_they_are():
    """The paper's sweep runs on it: mono8 160x120, the rendered bytes, stamps on the frame."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node, frames, _ = _in_process_crane(ctx, camera_seed=3)
        rendered = []
        render = node.renderer.render
        node.renderer.render = lambda *a: rendered.append(render(*a)) or rendered[-1]
        node.crane.set_command(0.1, 0.0)
        node.integrate_to(0.5)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    assert len(frames) == len(rendered) == 16
    for k, (msg, img) in enumerate(zip(frames, rendered)):
        assert (msg.encoding, msg.width, msg.height, msg.step) == ('mono8', 160, 120, 160)
        assert bytes(msg.data) == img.tobytes()
        dt = stamp_ns(msg.header.stamp) - stamp_ns(frames[0].header.stamp)
        assert abs(dt - k * 1e9 / 30.0) <= 1.0       # on the frame times: no jitter


@pytest.mark.slow           # 90 harsh 640x480 frames, rendered and tracked
@pytest.mark.opencv
def test_the_harsh_scene_drops_frames_and_the_tracker_reads_the_others():
    """Harsh scene, rgb8, a 10 ms exposure, the camera 0.1 m beside the rope."""
    from crane_sim.image_formats import image_array
    from crane_sim.lens import Lens
    from crane_sim.marker_tracker import MarkerTracker
    from crane_sim.camera import payload_in_camera

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        # Its own clock: stamps are the sim's times. On the wall clock they carry
        # the start's offset, and frame k (1/30 s) need not land on state 2k (1/60 s).
        node, frames, states = _in_process_crane(
            ctx, scene='harsh', encoding='rgb8', exposure_s=0.01, camera_offset_m=0.1,
            camera_seed=4, cable_length_m=1.0, publish_clock=True)
        info = node.info
        node.crane.set_command(0.15, 0.0)       # a swing to follow
        node.integrate_to(0.6)
        node.crane.set_command(0.0, 0.0)
        node.integrate_to(3.0)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    assert (info.width, info.height, info.distortion_model) == (640, 480, 'plumb_bob')
    assert info.d[0] == pytest.approx(-0.25)
    rendered = 91                               # 0, 1/30, ..., 3 s
    assert rendered - 6 < len(frames) < rendered, len(frames)      # 2 % dropped
    lens = Lens.from_camera_info(info.width, info.height, info.distortion_model, info.d,
                                 info.k, info.r, info.p)
    tracker = MarkerTracker(lens.pinhole, 0.08, marker_id=0, lens=lens)
    top = np.array([-0.1, 0.0, 0.0])
    truth = {round(stamp_seconds(m.header.stamp) * 60): dict(zip(m.name, m.position))
             for m in states}
    found, jitter = 0, []
    for msg in frames:
        assert msg.encoding == 'rgb8' and msg.step == 3 * 640
        t = stamp_seconds(msg.header.stamp)
        k = round(t * 30)
        jitter.append(t - k / 30.0)
        img = image_array(msg.encoding, msg.width, msg.height, msg.step, msg.data)
        res = tracker.locate(img, range_m=1.0, suspension_point=top)
        if res is None:
            continue
        found += 1
        # The middle of the exposure: between this frame's state and the one 1/60 s before.
        now, before = truth[2 * k], truth.get(2 * k - 1, truth[2 * k])
        swing = [(now[j] + before[j]) / 2.0 for j in ('payload_swing_x', 'payload_swing_y')]
        centre = payload_in_camera(now['hoist'], *swing) + top
        seen = np.array([res.x, res.y, res.z])
        error = np.arccos(min(1.0, seen @ centre / np.linalg.norm(seen) / np.linalg.norm(centre)))
        assert error < 5e-3, (t, error)
    assert found >= 0.85 * len(frames), (found, len(frames))
    assert 0.0 < np.std(jitter) < 0.005         # stamps jittered by about 2 ms
