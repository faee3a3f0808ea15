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
payload_camera + payload_tracker as real processes, driven by joint_states.

The test plays the crane: it publishes joint_states (and /clock under sim
time) with known swings, and checks the tracker's published positions
against the rendered ground truth, by stamp.
"""
import signal
import subprocess
import time

from crane_sim.camera import payload_in_camera, PinholeCamera, swing_from_payload
from hypothesis import given, HealthCheck, settings, strategies as st
from input_shaper_ros.node_processes import child_env, start_node
from input_shaper_ros.stamps import set_stamp, stamp_ns
import numpy as np
import pytest
from suite_size import size

pytestmark = pytest.mark.ros

CAM = PinholeCamera()
PERIOD_NS = 33_333_334  # a hair over 1/30 s: every step crosses a frame time


def start(module, *params):
    env = child_env(FASTDDS_BUILTIN_TRANSPORTS='UDPv4')  # no shared memory left behind
    return start_node(module, *[a for p in params for a in ('-p', p)], env=env,
                      stdout=subprocess.PIPE, text=True)


def stop(procs, sig=signal.SIGINT):
    """
    SIGINT or SIGTERM to each node; [(status, output)]. Each must stop within 10 s.

    All are signalled first and all are reaped (killed if need be) before a
    failure is reported, so no node outlives the test to disturb the next one.
    """
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(sig)
    outs, stuck = [], []
    for proc in procs:
        try:
            out, _ = proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
            stuck.append(f'{proc.args[2]} did not stop on {sig!r}:\n{out}')
        outs.append((proc.returncode, out))
    if stuck:
        pytest.fail('\n'.join(stuck))
    return outs


class Harness:
    """In-process test node: the crane's publishers and the tracker's subscribers."""

    def __init__(self, image_qos='reliable'):
        import rclpy
        import rclpy.executors
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from geometry_msgs.msg import PointStamped, Vector3Stamped
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from crane_sim.camera_node import image_qos as camera_qos
        from sensor_msgs.msg import Image, JointState

        self.rclpy = rclpy
        self.image_qos = image_qos
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node('vision_test', context=self.ctx)
        self.ex = rclpy.executors.SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.JointState, self.Clock = JointState, Clock
        self.WARN, self.ERROR = DiagnosticStatus.WARN, DiagnosticStatus.ERROR
        self.state_pub = self.node.create_publisher(JointState, 'joint_states', qos)
        self.clock_pub = self.node.create_publisher(Clock, '/clock', qos)
        self.images, self.positions, self.swings, self.diags = {}, {}, {}, []
        self.hooks = {}
        self.min_stamp = 0  # messages of the warm-up are ignored
        self.node.create_subscription(Image, 'camera/image_raw', self._keeper(self.images),
                                      camera_qos(image_qos))
        for typ, topic, store in ((PointStamped, 'payload/position', self.positions),
                                  (PointStamped, 'hook/position', self.hooks),
                                  (Vector3Stamped, 'payload/swing', self.swings)):
            self.node.create_subscription(typ, topic, self._keeper(store), qos)
        self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                      lambda m: self.diags.append(m), qos)

    def _keeper(self, store):
        def keep(msg):
            t = stamp_ns(msg.header.stamp)
            if t >= self.min_stamp:
                store[t] = msg
        return keep

    def spin_until(self, cond, timeout=30.0):
        end = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > end:
                return False
            self.ex.spin_once(timeout_sec=0.02)
        return True

    def connected(self, procs):
        n = self.node
        return (n.count_subscribers('joint_states') >= 2
                and n.count_publishers('payload/position') >= 1
                and n.count_publishers('camera/image_raw') >= 1
                and n.count_subscribers('camera/image_raw') >= 2
                and n.count_subscribers('camera/camera_info') >= 1
                and all(p.poll() is None for p in procs))

    def warm_up(self, procs, clock=False, offset=0.0):
        """
        Wait until camera -> tracker -> test delivers; returns the next free stamp.

        The graph shows endpoints before the DDS readers and writers have
        matched, and reliable delivery only reaches matched readers, so feed
        frames until one comes all the way through.
        """
        # Deadlines, not expected times: on a loaded machine (load 12 on the 2
        # cores) three nodes took 18 s to be seen and 20 s more to deliver.
        assert self.spin_until(lambda: self.connected(procs), 60.0), [p.poll() for p in procs]
        t = 0
        end = time.monotonic() + 60.0

        # Through, and with the hoist length: joint_states reach the tracker too.
        def through():
            return any(abs(m.vector.z - 0.6 - offset) < 1e-9 for m in self.swings.values())
        while not through():
            assert time.monotonic() < end, 'no frame made it through the pipeline'
            t += PERIOD_NS
            self.publish_state(t, 0.6, 0.0, 0.0, clock)
            self.spin_until(through, 0.2)
        # Under load the tracker may still have a backlog of warm-up frames (a
        # reliable reader keeps 200): the test's frames would queue behind it.
        # It answers in order, so the last one answered means none is left (a
        # best-effort link may have dropped that one: then the wait just ends).
        self.spin_until(lambda: t in self.swings, 30.0)
        self.min_stamp = t + PERIOD_NS
        self.images.clear()
        self.positions.clear()
        self.swings.clear()
        self.hooks.clear()
        return self.min_stamp

    def publish_state(self, t_ns, length, sx, sy, clock=False, hook=None):
        msg = self.JointState()
        set_stamp(msg.header.stamp, t_ns)
        msg.name = ['bridge', 'trolley', 'hoist', 'payload_swing_x', 'payload_swing_y']
        msg.position = [0.0, 0.0, float(length), float(sx), float(sy)]
        if hook is not None:            # a double pendulum's, as the crane reports it
            msg.name += ['hook_swing_x', 'hook_swing_y']
            msg.position = list(msg.position) + [float(hook[0]), float(hook[1])]
        self.state_pub.publish(msg)
        if clock:
            c = self.Clock()
            c.clock = msg.header.stamp
            self.clock_pub.publish(c)

    def diag_values(self):
        if not self.diags:
            return {}
        return {kv.key: kv.value for kv in self.diags[-1].status[0].values}

    def close(self):
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)


@pytest.fixture
def harness(request):
    h = Harness(getattr(request, 'param', 'reliable'))
    yield h
    h.close()


def error_px(pos, truth):
    return np.hypot(pos.point.x - truth[0], pos.point.y - truth[1]) * CAM.fx / truth[2]


def test_tracker_matches_ground_truth_and_skips_lost_frames(harness):
    procs = [start('crane_sim.camera_node', 'trigger:=state', 'seed:=3', 'image_qos:=reliable'),
             start('crane_sim.tracker_node', 'diagnostics_period_s:=0.2', 'image_qos:=reliable')]
    try:
        t0 = harness.warm_up(procs)
        n = 48
        lost = {20, 21}  # swung out of view
        truth = {}
        for k in range(n):
            t = t0 + k * PERIOD_NS
            length = 0.45 + 1.1 * k / n  # hoisting: the tracker must follow the range
            sx, sy = 0.12 * np.sin(0.4 * k), 0.08 * np.cos(0.3 * k)
            if k in lost:
                sy = 1.0
            harness.publish_state(t, length, sx, sy)
            truth[t] = (length, sx, sy, payload_in_camera(length, sx, sy))
            assert harness.spin_until(lambda: t in harness.images, 30.0), k
            if k == 30:
                # Between frame times: no frame in 'state' trigger mode.
                harness.publish_state(t + PERIOD_NS // 3, length, sx, sy)
        assert harness.spin_until(lambda: len(harness.positions) >= n - len(lost)
                                  and len(harness.swings) >= n - len(lost), 30.0), \
            (len(harness.positions), len(harness.swings), harness.diag_values())
        assert len(harness.images) == n
        lost_stamps = {t0 + k * PERIOD_NS for k in lost}
        assert set(harness.positions) == set(truth) - lost_stamps
        worst_mm = 0.0
        for t, pos in harness.positions.items():
            length, sx, sy, p = truth[t]
            assert pos.header.frame_id == 'payload_camera_optical'
            # 0.15 px is > 5 sigma of the noise-limited centroid at 1.5 m.
            assert error_px(pos, p) < 0.15
            worst_mm = max(worst_mm, 1e3 * np.linalg.norm(
                [pos.point.x - p[0], pos.point.y - p[1], pos.point.z - p[2]]))
            sw = harness.swings[t]
            assert sw.vector.z == pytest.approx(length, abs=1e-9)
            assert np.degrees(abs(sw.vector.x - sx)) < 0.12
            assert np.degrees(abs(sw.vector.y - sy)) < 0.12
        assert worst_mm < 3.0
        # The lost frames were reported, and the tracker kept going.
        # (Counts include the warm-up frames, all of them in view.)
        assert harness.spin_until(lambda: harness.diag_values().get('lost') == '2', 30.0), \
            harness.diag_values()
        assert harness.spin_until(
            lambda: int(harness.diag_values()['tracked']) >= n - 2 + 1, 30.0)
        d = harness.diag_values()
        assert int(d['frames']) == int(d['tracked']) + 2 and d['not_found'] == '2'
        assert d['last_failure'] == 'not_found'
        assert float(d['last_failure_stamp']) == pytest.approx((t0 + 21 * PERIOD_NS) * 1e-9)
        assert harness.diags[-1].status[0].level == harness.WARN
        assert all(p.poll() is None for p in procs)
    finally:
        outs = stop(procs)
    for code, out in outs:
        assert code == 0, out
        assert 'Traceback' not in out, out
    assert 'payload not tracked (not_found)' in outs[1][1]


@pytest.mark.parametrize(
    'harness', ['sensor_data', pytest.param('reliable', marks=pytest.mark.slow)], indirect=True)
def test_default_tracker_follows_a_best_effort_or_a_reliable_camera(harness):
    """
    The tracker's default (best-effort) reader matches either camera profile.

    A best-effort link may drop a sample (that is its contract): a frame not
    tracked within 2 s is sent once more, and the test counts those resends.
    """
    camera = start('crane_sim.camera_node', 'trigger:=state', 'seed:=5',
                   f'image_qos:={harness.image_qos}')
    procs = [camera, start('crane_sim.tracker_node')]
    try:
        t0 = harness.warm_up(procs)
        offered = harness.node.get_publishers_info_by_topic('/camera/image_raw')
        assert [i.qos_profile.reliability.name for i in offered] == \
            [{'sensor_data': 'BEST_EFFORT', 'reliable': 'RELIABLE'}[harness.image_qos]]
        n, resends = 20, 0
        for k in range(n):
            t = t0 + k * PERIOD_NS
            sx = 0.1 * np.sin(0.5 * k)
            for _ in range(3):
                harness.publish_state(t, 0.7, sx, 0.02)
                if harness.spin_until(lambda: t in harness.positions, 2.0):
                    break
                resends += 1
            assert t in harness.positions, (k, resends)
            assert error_px(harness.positions[t], payload_in_camera(0.7, sx, 0.02)) < 0.15
        assert resends <= n // 4
    finally:
        outs = stop(procs)
    for code, out in outs:
        assert code == 0, out


@pytest.mark.slow
def test_camera_draws_the_hook_and_the_tracker_reports_both(harness):
    """Double-pendulum joint_states: hook and payload found on their topics, by stamp."""
    from crane_sim.camera import payload_below_hook
    rigging = 0.2
    procs = [start('crane_sim.camera_node', 'trigger:=state', 'seed:=5',
                   f'payload_offset_m:={rigging}', 'image_qos:=reliable'),
             start('crane_sim.tracker_node', f'payload_offset_m:={rigging}',
                   'image_qos:=reliable')]
    try:
        t0 = harness.warm_up(procs, offset=rigging)
        truth = {}
        for k in range(12):
            t = t0 + k * PERIOD_NS
            hook_swing = (0.05 * np.sin(0.5 * k), 0.02 * np.cos(0.4 * k))
            hook = payload_in_camera(0.4, *hook_swing)
            # The payload's own swing differs from the hook's (the second mode).
            payload = hook + payload_in_camera(rigging, 0.08 * np.sin(0.5 * k + 1), 0.0)
            _, sx, sy = swing_from_payload(payload)
            harness.publish_state(t, 0.4, sx, sy, hook=hook_swing)
            truth[t] = (hook, payload_below_hook(hook, rigging, sx, sy))
            assert harness.spin_until(lambda: t in harness.images, 30.0), k
        assert harness.spin_until(lambda: len(harness.hooks) == len(truth)
                                  and len(harness.positions) == len(truth), 30.0), \
            (len(harness.hooks), len(harness.positions))
        for t, (hook, payload) in truth.items():
            for msg, point in ((harness.hooks[t], hook), (harness.positions[t], payload)):
                err = np.array([msg.point.x, msg.point.y, msg.point.z]) - point
                assert np.max(np.abs(err)) < 3e-4, (t, err)
    finally:
        stop(procs)


@pytest.mark.slow
def test_timer_trigger_runs_on_sim_time(harness):
    procs = [start('crane_sim.camera_node', 'use_sim_time:=true', 'seed:=4',
                   'image_qos:=reliable'),
             start('crane_sim.tracker_node', 'use_sim_time:=true', 'image_qos:=reliable')]
    try:
        t0 = harness.warm_up(procs, clock=True)
        n = 30
        truth = {}
        for k in range(n):
            t = t0 + k * PERIOD_NS
            sx, sy = 0.1 * np.sin(0.5 * k), -0.05
            truth[t] = payload_in_camera(0.8, sx, sy)
            before = len(harness.images)
            harness.publish_state(t, 0.8, sx, sy, clock=True)
            harness.spin_until(lambda: len(harness.images) > before, 2.0)
        # Timer frames render whichever state is newest when /clock ticks,
        # so a frame may be a step late or (rarely) skipped, never invented.
        assert harness.spin_until(lambda: len(harness.positions) >= len(harness.images)
                                  and len(harness.swings) >= len(harness.images), 30.0)
        assert len(harness.images) >= n // 2
        assert set(harness.images) <= set(truth)
        for t, pos in harness.positions.items():
            assert error_px(pos, truth[t]) < 0.15
            _, sx, _ = swing_from_payload(truth[t])
            assert harness.swings[t].vector.x == pytest.approx(sx, abs=2e-3)
        # New states without /clock advancing: the ROS-time timer does not fire.
        count = len(harness.images)
        last = max(truth)
        for j in range(1, 6):
            harness.publish_state(last + j * 1000, 0.8, 0.0, 0.0)
        harness.spin_until(lambda: False, 0.5)
        assert len(harness.images) == count
        assert all(p.poll() is None for p in procs)
    finally:
        outs = stop(procs, signal.SIGTERM)
    for code, out in outs:
        assert code == 0, out
        assert 'Traceback' not in out, out


def test_tracker_node_callbacks_in_process():
    """Frames before any CameraInfo wait for it; the range is interpolated by stamp."""
    import array

    import rclpy
    from sensor_msgs.msg import CameraInfo, Image, JointState

    from crane_sim.camera import PayloadRenderer
    from crane_sim.tracker_node import PayloadTrackerNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = PayloadTrackerNode(context=ctx)
        published = []
        node._pos_pub.publish = published.append
        renderer = PayloadRenderer(CAM, seed=1)

        def state(t_ns, length):
            m = JointState(name=['hoist'], position=[length])
            set_stamp(m.header.stamp, t_ns)
            return m

        def frame(t_ns, length):
            img = renderer.render(payload_in_camera(length, 0.1, -0.05))
            m = Image(height=120, width=160, encoding='mono8', step=160,
                      data=array.array('B', img.tobytes()))
            set_stamp(m.header.stamp, t_ns)
            return m

        node._on_state(state(1_000_000_000, 0.8))
        node._on_state(state(2_000_000_000, 1.2))
        node._on_image(frame(1_500_000_000, 1.0))   # no CameraInfo yet: held
        assert published == [] and node.counts['frames'] == 0
        node._on_info(CameraInfo(**CAM.camera_info_fields()))
        assert len(published) == 1
        p = published[0].point
        assert np.linalg.norm([p.x, p.y, p.z]) == pytest.approx(1.0, abs=1e-12)
        node._on_image(frame(2_500_000_000, 1.3))   # newer than any state: waits
        assert len(published) == 1
        node._on_state(state(2_600_000_000, 1.3))
        assert len(published) == 2
        p = published[1].point
        assert np.linalg.norm([p.x, p.y, p.z]) == pytest.approx(1.2 + 0.1 * 5 / 6, abs=1e-12)
        assert node.counts['frames'] == node.counts['tracked'] == 2
        # Malformed input is counted and dropped; no callback raises.
        node._on_state(JointState(name=['hoist'], position=[]))
        node._on_state(state(2_600_000_000, float('nan')))
        for bad in ({'step': 100}, {'data': array.array('B', bytes(10))},
                    {'encoding': 'rgb8'}, {'encoding': '32FC1'}):
            m = frame(2_600_000_000, 1.3)
            for key, value in bad.items():
                setattr(m, key, value)
            node._on_image(m)
        assert node.counts['bad_image'] == 4 and node.counts['tracked'] == 2
        assert node._frame_refusal.startswith("encoding '32FC1' is not one of mono8")
        node._on_image(frame(2_600_000_000, 1.3))     # and it still tracks
        assert node.counts['tracked'] == 3 and len(published) == 3
        # A camera_info it cannot use: nothing from the frames under it.
        node._on_info(CameraInfo(width=160, height=120))        # K all zeros
        node._on_image(frame(2_600_000_000, 1.3))
        assert node.counts['bad_camera_info'] == 1 and len(published) == 3
        assert 'K is all zeros' in node._model_refusal
        node._on_info(CameraInfo(**CAM.camera_info_fields()))   # calibrated again
        node._on_image(frame(2_600_000_000, 1.3))
        assert node.counts['tracked'] == 4 and len(published) == 4
        assert node.counts['internal_error'] == 0
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


DRIVER_RANGE = 0.9
DRIVER_TRUTH = payload_in_camera(DRIVER_RANGE, 0.12, -0.08)


class InProcessTracker:
    """A PayloadTrackerNode in this process, its callbacks called directly, its output kept."""

    def __init__(self, **params):
        import rclpy
        from rclpy.parameter import Parameter

        from crane_sim.tracker_node import PayloadTrackerNode

        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = PayloadTrackerNode(
            context=self.ctx, parameter_overrides=[Parameter(k, value=v)
                                                   for k, v in params.items()])
        self.published = []
        self.node._pos_pub.publish = self.published.append

    def info(self, cam=CAM, **fields):
        from sensor_msgs.msg import CameraInfo
        self.node._on_info(CameraInfo(**dict(cam.camera_info_fields(), **fields)))

    def frame(self, msg, t_ns=1_000_000_000, hoist=DRIVER_RANGE):
        """Feed the hoist length then `msg`, both at `t_ns`; return the point published or None."""
        from sensor_msgs.msg import JointState
        state = JointState(name=['hoist'], position=[hoist])
        set_stamp(state.header.stamp, t_ns)
        self.node._on_state(state)
        set_stamp(msg.header.stamp, t_ns)
        before = len(self.published)
        self.node._on_image(msg)
        return self.published[-1].point if len(self.published) > before else None

    def close(self):
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)


@pytest.fixture
def in_process():
    made = []

    def make(**params):
        made.append(InProcessTracker(**params))
        return made[-1]
    yield make
    for tracker in made:
        tracker.close()


def driver_frame():
    from crane_sim.camera import PayloadRenderer
    return PayloadRenderer(CAM, seed=21).render(DRIVER_TRUTH)


def expected_point(grey):
    """Return the tracker's point on the mono8 frame (at the hoist's range)."""
    from crane_sim.tracker import PayloadTracker
    res = PayloadTracker(CAM).locate(grey, range_m=DRIVER_RANGE)
    return np.array([res.x, res.y, res.z])


@pytest.mark.opencv
def test_tracker_node_reads_what_drivers_send_in_process(in_process):
    """Every encoding (padded rows), and JPEG / PNG with image_transport compressed."""
    from crane_sim.image_formats import ENCODINGS
    from driver_frames import compressed_bytes, image_fields
    from sensor_msgs.msg import CompressedImage, Image

    grey = driver_frame()
    want = expected_point(grey)
    raw = in_process()
    raw.info()
    for encoding in ENCODINGS:
        p = raw.frame(Image(**image_fields(grey, encoding, pad=5)))
        assert p is not None, (encoding, raw.node._frame_refusal)
        # Lossless encodings: the same point; YUV and Bayer as test_image_formats.
        lossy = encoding.startswith(('yuv', 'bayer'))
        assert np.abs([p.x - want[0], p.y - want[1], p.z - want[2]]).max() < \
            (0.3e-3 if lossy else 1e-12), encoding
    assert raw.node.counts['tracked'] == len(ENCODINGS)
    comp = in_process(image_transport='compressed')
    comp.info()
    for fmt, ext in (('bgr8; jpeg compressed bgr8', '.jpg'), ('png', '.png')):
        p = comp.frame(CompressedImage(format=fmt, data=compressed_bytes(grey, ext)))
        assert p is not None, comp.node._frame_refusal
        assert np.abs([p.x - want[0], p.y - want[1], p.z - want[2]]).max() < 0.5e-3
    bad = compressed_bytes(grey)[:-100]
    assert comp.frame(CompressedImage(format='jpeg', data=bad)) is None
    assert 'truncated' in comp.node._frame_refusal
    assert comp.node.counts['bad_image'] == 1 and comp.node.counts['tracked'] == 2


@pytest.mark.opencv
def test_tracker_node_finds_a_coloured_payload_by_blob_color(in_process):
    from sensor_msgs.msg import Image

    from driver_frames import coloured_frame, image_fields

    frame = coloured_frame(CAM, DRIVER_TRUTH, (40, 40, 210))
    frame[10:22, 130:150] = 250                 # a white box, brighter than the payload
    tracker = in_process(blob_color=[170.0, 80.0, 60.0, 10.0, 255.0, 255.0])
    tracker.info()
    p = tracker.frame(Image(**image_fields(frame, 'rgb8')))
    assert np.linalg.norm([p.x - DRIVER_TRUTH[0], p.y - DRIVER_TRUTH[1],
                           p.z - DRIVER_TRUTH[2]]) < 1e-3
    assert tracker.frame(Image(**image_fields(driver_frame(), 'mono8'))) is None
    assert tracker.node._frame_refusal == \
        'blob_color needs a colour frame; a grey one has no hue'


@pytest.mark.opencv
def test_tracker_node_tracks_a_marker_board_in_process(in_process):
    """
    ``marker_board: 2x2``: the board's centre, with the hook block over one of its markers.

    A board the dictionary cannot hold, or a bad string, is refused at start in one line.
    """
    import rclpy
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import CameraInfo, Image

    from crane_sim.marker_scene import LAB_CAMERA, LAB_LENS_DISTORTION, LabCamera, marker_pose
    from crane_sim.marker_tracker import board_object_points, MarkerTracker
    from crane_sim.tracker_node import PayloadTrackerNode
    from driver_frames import image_fields

    for bad, why in (({'marker_board': '2y2'}, "is not ''"),
                     ({'marker_board': '2x2', 'marker_id': -1}, 'marker_id >= 0'),
                     ({'marker_board': '2x2', 'marker_id': 48}, 'needs ids up to 51'),
                     ({'marker_board': '2x2', 'marker_board_gap_m': 0.0}, 'marker_board_gap_m')):
        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        try:
            with pytest.raises(ValueError, match=why) as refused:
                PayloadTrackerNode(context=ctx, parameter_overrides=[
                    Parameter(k, value=v) for k, v in dict(bad, target='marker').items()])
            assert '\n' not in str(refused.value)
        finally:
            rclpy.try_shutdown(context=ctx)
    lab = LabCamera(LAB_CAMERA, LAB_LENS_DISTORTION, seed=3, board='2x2', board_gap_m=0.03)
    node = in_process(target='marker', marker_board='2x2', marker_id=0, marker_board_gap_m=0.03)
    node.node._on_info(CameraInfo(**lab.info_fields))
    alone = MarkerTracker(LAB_CAMERA, 0.08, marker_id=0, lens=lab.renderer_lens, board='2x2',
                          board_gap_m=0.03)
    radius, level, above = LabCamera.HOOK
    for k, hidden in enumerate((0, 3)):
        centre, rot = marker_pose(DRIVER_RANGE, 0.1 - 0.2 * k, 0.05, 0.4 + k)
        marker = centre + board_object_points(alone.board)[hidden].mean(axis=0) @ rot.T
        hook = marker * (1.0 - above / np.linalg.norm(marker))
        grey = lab.renderer.render([(centre, rot)], occluders=[(hook, radius, level)])
        p = node.frame(Image(**image_fields(grey, 'mono8')), t_ns=(k + 1) * 10 ** 9)
        assert p is not None, node.node._last_failure
        want = alone.locate(grey, range_m=DRIVER_RANGE)
        assert [p.x, p.y, p.z] == [want.x, want.y, want.z]
        seen = np.array([p.x, p.y, p.z])
        assert 1e3 * np.arccos(seen @ centre / np.linalg.norm(seen) / DRIVER_RANGE) < 1.0


@pytest.mark.opencv
def test_tracker_node_refuses_a_jump_off_the_swing_as_an_outlier(in_process):
    from sensor_msgs.msg import Image

    from crane_sim.camera import PayloadRenderer
    from driver_frames import image_fields

    renderer = PayloadRenderer(CAM, seed=4)
    tracker = in_process(outlier_gate_rad=0.01)
    tracker.info()
    w = np.sqrt(9.80665 / DRIVER_RANGE)
    seen = []
    for k in range(12):
        t = k / 30
        sx = 0.1 * np.cos(w * t) + (0.05 if k == 8 else 0.0)    # frame 8: something else
        grey = renderer.render(payload_in_camera(DRIVER_RANGE, sx, 0.02))
        seen.append(tracker.frame(Image(**image_fields(grey, 'mono8')), int(1e9 + t * 1e9))
                    is not None)
    assert seen == [k != 8 for k in range(12)]
    assert tracker.node.counts['outliers'] == 1 and tracker.node.counts['lost'] == 1


@pytest.mark.opencv
def test_tracker_node_takes_the_lens_of_camera_info_out(in_process):
    """A plumb_bob camera_info: the frame's distortion is taken out; ignored, it is not."""
    from sensor_msgs.msg import Image

    from driver_frames import distorted_frame, image_fields

    from crane_sim.camera import PayloadRenderer

    d = [-0.25, 0.06, 0.0, 0.0, 0.0]
    truth = payload_in_camera(DRIVER_RANGE, 0.45, 0.3)      # 40 px off centre of 80
    grey = PayloadRenderer(CAM, seed=6).render(truth)
    frame = Image(**image_fields(distorted_frame('plumb_bob', d, CAM, grey), 'mono8'))
    errors = []
    for coefficients in (d, [0.0] * 5):
        tracker = in_process()
        tracker.info(d=coefficients)
        p = tracker.frame(frame)
        errors.append(np.linalg.norm([p.x - truth[0], p.y - truth[1], p.z - truth[2]]))
    assert errors[0] < 0.5e-3 and errors[1] > 3e-3, errors


@pytest.mark.opencv
def test_tracker_node_takes_a_rectified_frame_through_p(in_process):
    """image_is_rectified: P (here a camera twice as wide) is the frame's camera, K not used."""
    from sensor_msgs.msg import Image

    from crane_sim.camera import PayloadRenderer
    from driver_frames import image_fields

    wide = PinholeCamera(320, 240, 150.0, 150.0, 159.5, 119.5)
    grey = PayloadRenderer(wide, seed=2).render(DRIVER_TRUTH)
    rect = in_process(image_is_rectified=True)
    rect.info(wide, k=[0.0] * 9, distortion_model='')     # only P counts
    p = rect.frame(Image(**image_fields(grey, 'mono8')))
    assert p is not None, rect.node._model_refusal
    assert np.linalg.norm([p.x - DRIVER_TRUTH[0], p.y - DRIVER_TRUTH[1],
                           p.z - DRIVER_TRUTH[2]]) < 0.5e-3
    unrect = in_process()
    unrect.info(wide, k=[0.0] * 9)
    assert unrect.frame(Image(**image_fields(grey, 'mono8'))) is None
    assert unrect.node.counts['bad_camera_info'] == 1


@pytest.mark.opencv
def test_tracker_node_reads_a_cropped_or_binned_frame_by_camera_info(in_process):
    """camera_info ROI and binning: the window's pixels are the full frame's rays."""
    from sensor_msgs.msg import Image, RegionOfInterest

    from crane_sim.camera import PayloadRenderer
    from driver_frames import image_fields

    full = PinholeCamera(320, 240, 150.0, 150.0, 159.5, 119.5)
    grey = PayloadRenderer(full, seed=3).render(DRIVER_TRUTH)
    crop = Image(**image_fields(np.ascontiguousarray(grey[40:200, 60:300]), 'mono8'))
    # Binned 2x2 as image_geometry reads it (full pixel u is binned pixel u / 2).
    binned_cam = PinholeCamera(160, 120, 75.0, 75.0, 79.75, 59.75)
    binned = Image(**image_fields(PayloadRenderer(binned_cam, seed=3).render(DRIVER_TRUTH),
                                  'mono8'))
    roi = RegionOfInterest(x_offset=60, y_offset=40, width=240, height=160)

    def error(p):
        return np.linalg.norm([p.x - DRIVER_TRUTH[0], p.y - DRIVER_TRUTH[1],
                               p.z - DRIVER_TRUTH[2]])
    tracker = in_process()
    tracker.info(full, roi=roi)
    assert error(tracker.frame(crop)) < 0.3e-3, tracker.node._frame_refusal
    assert tracker.frame(Image(**image_fields(grey, 'mono8'))) is None     # the full frame
    assert tracker.node._frame_refusal == ('a 320x240 frame under a 240x160 camera_info (the '
                                           '240x160 window at (60, 40) of 320x240, binned 1x1)')
    tracker.info(full, binning_x=2, binning_y=2)
    assert error(tracker.frame(binned)) < 0.3e-3, tracker.node._frame_refusal
    assert tracker.node.counts['tracked'] == 2 and tracker.node.counts['bad_image'] == 1
    # The crop read as a camera of its own size, the offset ignored: centimetres off.
    tracker.info(PinholeCamera(240, 160, 150.0, 150.0, 159.5, 119.5))
    assert error(tracker.frame(crop)) > 0.02
    # A window beyond the calibrated frame: the camera_info is refused, nothing published.
    tracker.info(full, roi=RegionOfInterest(x_offset=100, y_offset=0, width=240, height=160))
    assert 'not a window of the 320x240 calibrated frame' in tracker.node._model_refusal
    assert tracker.frame(crop) is None and tracker.node.counts['bad_camera_info'] == 1


def test_a_frame_waiting_for_its_state_under_a_camera_info_refused_meanwhile(in_process):
    """The frame is counted as bad_camera_info when its state comes; nothing raises."""
    from sensor_msgs.msg import Image, JointState

    from driver_frames import image_fields

    tracker = in_process()
    tracker.info()
    frame = Image(**image_fields(driver_frame(), 'mono8'))
    set_stamp(frame.header.stamp, 2_000_000_000)
    tracker.node._on_image(frame)               # no hoist length yet: it waits
    tracker.info(binning_x=1000)                # refused: no pixels left
    state = JointState(name=['hoist'], position=[DRIVER_RANGE])
    set_stamp(state.header.stamp, 2_000_000_000)
    tracker.node._on_state(state)
    counts = tracker.node.counts
    assert counts['bad_camera_info'] == 1 and counts['frames'] == 1 and not tracker.published
    assert 'binning 1000x1 leaves no pixels' in tracker.node._model_refusal


@pytest.mark.opencv
@settings(max_examples=size(200, 40), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_fuzz_tracker_node_answers_bad_frames_and_models(data):
    """
    Random encodings, sizes, steps, truncated data, corrupt JPEG, NaN and zero models.

    And camera_info binning and ROI of any value (zero, huge, beyond the frame).
    """
    grey = driver_frame()
    compressed = data.draw(st.booleans())
    node = InProcessTracker(image_transport='compressed' if compressed else 'raw')
    try:
        _fuzz_one(node, data, grey, compressed)
    finally:
        node.close()


def _fuzz_one(node, data, grey, compressed):
    from crane_sim.image_formats import ENCODINGS
    from driver_frames import compressed_bytes, image_fields
    from sensor_msgs.msg import CompressedImage, Image, RegionOfInterest
    nan = float('nan')
    k = data.draw(st.sampled_from([CAM.k.ravel().tolist(), [0.0] * 9, [nan] * 9,
                                   [75.0, 0, 79.5, 0, nan, 59.5, 0, 0, 1]]))
    d = data.draw(st.sampled_from([[0.0] * 5, [-0.2, 0.05, 0, 0, 0], [nan] * 5, [0.1]]))
    model = data.draw(st.sampled_from(['plumb_bob', 'equidistant', 'rational_polynomial', '']))
    binning = data.draw(st.lists(st.sampled_from([0, 0, 1, 2, 3, 2 ** 32 - 1]),
                                 min_size=2, max_size=2))
    roi = RegionOfInterest(**dict(zip(('x_offset', 'y_offset', 'width', 'height'), data.draw(
        st.sampled_from([[0, 0, 0, 0], [0, 0, 0, 0], [10, 5, 80, 60], [100, 0, 80, 60],
                         [0, 0, 2 ** 32 - 1, 1], [3, 3, 0, 0]])))))
    node.info(k=k, d=d, distortion_model=model, binning_x=binning[0], binning_y=binning[1],
              roi=roi)
    for _ in range(3):
        if compressed:
            blob = bytearray(compressed_bytes(grey, data.draw(st.sampled_from(['.jpg', '.png']))))
            cut = data.draw(st.integers(0, len(blob) - 1))
            for at in data.draw(st.lists(st.integers(0, len(blob) - 1), max_size=4)):
                blob[at] ^= 0x5A
            msg = CompressedImage(format=data.draw(st.sampled_from(['jpeg', 'png', 'theora', ''])),
                                  data=bytes(blob[:len(blob) - cut]))
        else:
            fields = image_fields(grey, data.draw(st.sampled_from(list(ENCODINGS))),
                                  pad=data.draw(st.integers(0, 3)))
            fields['encoding'] = data.draw(st.sampled_from([fields['encoding'], '8UC1', 'bgr16']))
            fields['width'] += data.draw(st.sampled_from([0, 0, -1, 1]))
            fields['step'] += data.draw(st.sampled_from([0, 0, -1, 2]))
            fields['data'] = fields['data'][:len(fields['data']) - data.draw(st.integers(0, 2))]
            msg = Image(**fields)
        node.frame(msg)
    counts = node.node.counts
    assert counts['internal_error'] == 0, node.node._frame_refusal
    assert counts['frames'] == 3 == counts['tracked'] + counts['lost']
    if counts['bad_image']:
        assert node.node._frame_refusal and '\n' not in node.node._frame_refusal
    if counts['bad_camera_info']:
        assert node.node._model_refusal
    # And it still tracks, once it has a camera it can use.
    node.info()
    good = (CompressedImage(format='png', data=compressed_bytes(grey, '.png')) if compressed
            else Image(**image_fields(grey, 'mono8')))
    assert node.frame(good) is not None


@pytest.mark.opencv
def test_tracker_reads_a_compressed_camera_on_topics_and_reports_bad_input(harness):
    """
    The test is a USB camera driver: JPEG on camera/image_raw/compressed.

    Good frames are tracked; unreadable ones and a camera_info without a
    calibration publish nothing and are counted, with the reason, on
    /diagnostics; the node stays up and tracks again after them.
    """
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import CameraInfo, CompressedImage

    from crane_sim.camera import PayloadRenderer
    from driver_frames import compressed_bytes

    tracker = start('crane_sim.tracker_node', 'image_transport:=compressed',
                    'image_qos:=reliable', 'diagnostics_period_s:=0.1')
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    info_pub = harness.node.create_publisher(CameraInfo, 'camera/camera_info', qos)
    jpeg_pub = harness.node.create_publisher(CompressedImage, 'camera/image_raw/compressed', qos)
    renderer = PayloadRenderer(CAM, seed=8)
    good_info = CAM.camera_info_fields()

    def send_info(t, fields):
        msg = CameraInfo(**fields)
        set_stamp(msg.header.stamp, t)
        info_pub.publish(msg)

    def send(t, length, sx, sy, data=None, fmt='bgr8; jpeg compressed bgr8'):
        harness.publish_state(t, length, sx, sy)
        send_info(t, good_info)
        if data is None:
            data = compressed_bytes(renderer.render(payload_in_camera(length, sx, sy)))
        msg = CompressedImage(format=fmt, data=data)
        set_stamp(msg.header.stamp, t)
        jpeg_pub.publish(msg)

    def diag_is(key, value):
        return lambda: harness.diag_values().get(key) == value

    try:
        assert harness.spin_until(lambda: jpeg_pub.get_subscription_count() >= 1
                                  and info_pub.get_subscription_count() >= 1
                                  and harness.node.count_publishers('payload/position') >= 1
                                  and tracker.poll() is None, 60.0), tracker.poll()
        t, end = 0, time.monotonic() + 60.0
        while not harness.positions:        # until one frame made it through
            assert time.monotonic() < end, 'no compressed frame made it through the tracker'
            t += PERIOD_NS
            send(t, 0.6, 0.0, 0.0)
            harness.spin_until(lambda: harness.positions, 0.2)
        harness.min_stamp = t + PERIOD_NS
        harness.positions.clear()
        truth = {}
        for k in range(1, 11):
            sx, sy = 0.1 * np.sin(0.6 * k), 0.05 * np.cos(0.4 * k)
            send(t + k * PERIOD_NS, 0.8, sx, sy)
            truth[t + k * PERIOD_NS] = payload_in_camera(0.8, sx, sy)
        assert harness.spin_until(lambda: len(harness.positions) == len(truth), 30.0), \
            (len(harness.positions), harness.diag_values())
        for stamp, pos in harness.positions.items():
            assert error_px(pos, truth[stamp]) < 0.3      # JPEG at quality 90
        # Three frames it cannot read, then a good one.
        t += 20 * PERIOD_NS
        jpeg = compressed_bytes(renderer.render(payload_in_camera(0.8, 0.0, 0.0)))
        small = compressed_bytes(np.full((60, 80), 40, np.uint8), '.png')
        for k, (data, fmt) in enumerate(((jpeg[:-200], 'jpeg'), (jpeg, 'theora'),
                                         (small, 'png'))):
            send(t + k * PERIOD_NS, 0.8, 0.0, 0.0, data, fmt)
        send(t + 3 * PERIOD_NS, 0.8, 0.0, 0.0)
        assert harness.spin_until(lambda: t + 3 * PERIOD_NS in harness.positions, 30.0)
        assert not {t, t + PERIOD_NS, t + 2 * PERIOD_NS} & set(harness.positions)
        assert harness.spin_until(diag_is('bad_image', '3'), 30.0), harness.diag_values()
        assert harness.diag_values()['frame_refusal'] == \
            'a 80x60 frame under a 160x120 camera_info'
        # usb_cam's camera_info without a calibration (K all zeros): nothing published.
        t += 10 * PERIOD_NS
        send_info(t, dict(good_info, k=[0.0] * 9))
        assert harness.spin_until(lambda: 'K is all zeros' in
                                  harness.diag_values().get('camera_info_refusal', ''), 30.0)
        assert harness.diags[-1].status[0].level == harness.ERROR
        harness.publish_state(t, 0.8, 0.0, 0.0)
        msg = CompressedImage(format='jpeg', data=jpeg)
        set_stamp(msg.header.stamp, t)
        jpeg_pub.publish(msg)
        assert harness.spin_until(diag_is('bad_camera_info', '1'), 30.0), harness.diag_values()
        send_info(t, good_info)
        assert harness.spin_until(diag_is('camera_info_refusal', ''), 30.0)
        send(t + PERIOD_NS, 0.8, 0.0, 0.0)
        assert harness.spin_until(lambda: t + PERIOD_NS in harness.positions, 30.0)
        assert t not in harness.positions
        assert harness.diag_values()['internal_error'] == '0'
        assert tracker.poll() is None
    finally:
        (code, out), = stop([tracker])
    assert code == 0 and 'Traceback' not in out, out
    assert 'refused camera_info: camera_info K is all zeros' in out


@pytest.mark.slow          # 640x480 colour frames (the in-process tests cover the tracker)
@pytest.mark.opencv
def test_lab_camera_and_marker_tracker_on_topics(harness):
    """
    The lab scene to the marker target: bgr8 through a plumb_bob lens, the rope 0.1 m aside.

    The camera publishes its lens in camera_info; the tracker takes it out,
    finds the marker and places its centre on the hoist's sphere about the
    suspension point.
    """
    from crane_sim.marker_scene import marker_pose

    cam = ['width:=640', 'height:=480', 'fx:=500.0', 'fy:=500.0', 'cx:=319.5', 'cy:=239.5']
    hang = [-0.1, 0.0, 0.0]
    procs = [start('crane_sim.camera_node', 'trigger:=state', 'seed:=3', 'image_qos:=reliable',
                   'scene:=lab', 'camera_offset_m:=0.1', 'marker_turn_rate:=0.5',
                   'exposure_s:=0.0', *cam),   # the test's states jump: no blur
             start('crane_sim.tracker_node', 'image_qos:=reliable', 'target:=marker',
                   'suspension_point:=[-0.1, 0.0, 0.0]', 'diagnostics_period_s:=0.2')]
    try:
        t0 = harness.warm_up(procs)
        truth = {}
        for k in range(16):
            t = t0 + k * PERIOD_NS
            length, sx, sy = 1.0 + 0.02 * k, 0.15 * np.sin(0.5 * k), 0.1 * np.cos(0.3 * k)
            harness.publish_state(t, length, sx, sy)
            truth[t] = (length, sx, sy, marker_pose(length, sx, sy, suspension_point=hang)[0])
            assert harness.spin_until(lambda: t in harness.images, 30.0), k
        assert harness.spin_until(lambda: len(harness.swings) == len(truth), 30.0), \
            harness.diag_values()
        image = harness.images[t0]
        assert (image.encoding, image.width, image.height) == ('bgr8', 640, 480)
        for t, (length, sx, sy, centre) in truth.items():
            p = harness.positions[t].point
            seen = np.array([p.x, p.y, p.z])
            angle = np.arccos(seen @ centre / np.linalg.norm(seen) / np.linalg.norm(centre))
            assert 1e3 * angle < 1.0, (t, 1e3 * angle)
            sw = harness.swings[t].vector
            assert sw.z == pytest.approx(length, abs=1e-9)
            assert 1e3 * abs(sw.x - sx) < 1.5 and 1e3 * abs(sw.y - sy) < 1.5
        d = harness.diag_values()
        assert d['lost'] == '0' and d['internal_error'] == '0', d
    finally:
        outs = stop(procs)
    for code, out in outs:
        assert code == 0 and 'Traceback' not in out, out


def write_calibration_yaml(path, fields):
    """Write `fields` (CameraInfo's) as ROS camera_calibration's YAML file."""
    def matrix(rows, cols, data):
        return {'rows': rows, 'cols': cols, 'data': [float(v) for v in data]}
    import yaml
    doc = {'image_width': fields['width'], 'image_height': fields['height'],
           'camera_name': 'payload_camera',
           'camera_matrix': matrix(3, 3, fields['k']),
           'distortion_model': fields['distortion_model'],
           'distortion_coefficients': matrix(1, len(fields['d']), fields['d']),
           'rectification_matrix': matrix(3, 3, fields['r']),
           'projection_matrix': matrix(3, 4, fields['p'])}
    path.write_text(yaml.safe_dump(doc))


def test_a_video_source_that_cannot_be_opened_is_a_one_line_start_error():
    proc = start('crane_sim.camera_node', 'video_file:=/nonexistent/payload.avi')
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 2, out
    assert "could not open '/nonexistent/payload.avi' with OpenCV VideoCapture" in out
    assert 'Traceback' not in out


@pytest.mark.slow          # a video written, played through payload_camera to the tracker
@pytest.mark.opencv
def test_a_video_file_plays_through_payload_camera_to_the_tracker(harness, tmp_path):
    """
    Rendered lab frames in a video file (FFV1), played with their calibration YAML.

    The tracker gets the positions it gets from the frames themselves,
    within the codec's loss.
    """
    import cv2

    from crane_sim.lens import camera_info_from_yaml, Lens
    from crane_sim.marker_scene import LAB_CAMERA, LAB_LENS_DISTORTION, LabCamera
    from crane_sim.marker_tracker import MarkerTracker

    lab = LabCamera(LAB_CAMERA, LAB_LENS_DISTORTION, seed=2, exposure_s=0.0)
    frames = [lab.render(k / 30, 1.2, 0.15 * np.sin(0.4 * k), 0.1 * np.cos(0.3 * k))
              for k in range(24)]
    video = tmp_path / 'payload.avi'
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*'FFV1'), 30.0, (640, 480))
    assert writer.isOpened()
    for grey in frames:
        writer.write(cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR))
    writer.release()
    calibration = tmp_path / 'payload_camera.yaml'
    write_calibration_yaml(calibration, lab.info_fields)
    info = camera_info_from_yaml(f'file://{calibration}')
    assert info == dict(lab.info_fields, d=list(LAB_LENS_DISTORTION))
    lens = Lens.from_camera_info(**{k: info[k] for k in ('width', 'height', 'd', 'k', 'r',
                                                         'p')},
                                 distortion_model=info['distortion_model'])
    # The topic path's positions: the tracker on the frames as rendered.
    tracker = MarkerTracker(LAB_CAMERA, 0.08, lens=lens)
    expected = [tracker.locate(grey) for grey in frames]
    assert all(r is not None for r in expected)

    # On topics of their own: the file plays from its first reader, the tracker.
    video_topics = ['-r', 'camera/image_raw:=video/image_raw',
                    '-r', 'camera/camera_info:=video/camera_info']
    env = child_env(FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
    procs = [start_node('crane_sim.tracker_node', '-p', 'target:=marker',
                        '-p', 'use_hoist_length:=false', '-p', 'image_qos:=reliable',
                        *video_topics, env=env, stdout=subprocess.PIPE, text=True)]
    try:
        assert harness.spin_until(
            lambda: harness.node.count_subscribers('video/image_raw') >= 1, 60.0)
        procs.append(start_node('crane_sim.camera_node', '-p', f'video_file:={video}',
                                '-p', f'camera_info_url:=file://{calibration}',
                                '-p', 'image_qos:=reliable', *video_topics, env=env,
                                stdout=subprocess.PIPE, text=True))
        # Frames come in order; a reader matched late may miss the first ones.
        assert harness.spin_until(lambda: len(harness.positions) >= len(frames) - 3, 60.0), \
            len(harness.positions)
        harness.spin_until(lambda: len(harness.positions) == len(frames), 1.0)
        seen = [harness.positions[t].point for t in sorted(harness.positions)]
        worst = 0.0
        for p, want in zip(reversed(seen), reversed(expected)):
            worst = max(worst, np.linalg.norm([p.x - want.x, p.y - want.y, p.z - want.z]))
        # FFV1 through OpenCV: measured 0.0000 mm, 24 of 24 frames (lossless on grey).
        assert worst < 0.1e-3, worst
    finally:
        outs = stop(procs)
    for code, out in outs:
        assert code == 0 and 'Traceback' not in out, out


@pytest.mark.slow          # 150 frames at 640x480
@pytest.mark.opencv
def test_the_harsh_camera_drops_frames_and_jitters_stamps_in_process():
    import rclpy
    from rclpy.parameter import Parameter

    from crane_sim.camera_node import PayloadCameraNode
    from sensor_msgs.msg import JointState

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        params = {'scene': 'harsh', 'trigger': 'state', 'seed': 4, 'width': 640, 'height': 480,
                  'fx': 500.0, 'fy': 500.0, 'cx': 319.5, 'cy': 239.5}
        node = PayloadCameraNode(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        sent = []
        node._image_pub.publish = sent.append
        stamps = []
        for k in range(150):
            t = 1_000_000_000 + k * PERIOD_NS
            msg = JointState(name=['hoist', 'payload_swing_x', 'payload_swing_y'],
                             position=[1.2, 0.1 * np.sin(0.2 * k), 0.0])
            set_stamp(msg.header.stamp, t)
            stamps.append(t)
            node._on_state(msg)
        # 2 % dropped (seeded: 3 of 150), every other stamp within a few ms of its state's.
        assert 140 <= len(sent) < 150
        offsets = [min(abs(stamp_ns(m.header.stamp) - t) for t in stamps) for m in sent]
        assert 0 < np.median(offsets) and max(offsets) < 10_000_000
        assert all(m.encoding == 'bgr8' and m.width == 640 for m in sent)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
