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
Camera + tracker throughput: frames per second, and the sim-time speed factor.

Not collected by pytest. Run from the repository root::

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_vision            # in-process + ROS
    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_vision --no-ros   # in-process only
    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_vision --marker   # the lab marker

In-process: PayloadRenderer.render + PayloadTracker.locate per frame, and
the tracker node's locate_with_hook against locate, with and without a
double pendulum's hook in view.
ROS: payload_camera (trigger=state) and payload_tracker as processes, fed
joint_states for consecutive 30 fps frame times as fast as the pipeline
drains them (at most --window frames in flight), and payload_tracker alone
fed pre-rendered frames, as the crane node's embedded camera does. The
speed factor is frames per wall second / 30: how much faster than real
time the vision keeps up with a 30 fps camera. Medians over repeats.
--marker: the lab scene's marker (640x480, f = 500, plumb_bob k1 = -0.25,
textured floor, noise 2) on a payload swinging 0.15 rad at 1.2 m, per
exposure: detection rate, angle error from the camera (p50 / p99, mrad)
and the tracker's time per frame (median / p95, ms, one core); then the
harsh scene with one marker and with a 2x2 board of them.
"""
import argparse
import os
import tempfile
import time


from crane_sim.camera import payload_in_camera, PayloadRenderer, PinholeCamera
from crane_sim.tracker import PayloadTracker
from input_shaper_ros.node_processes import start_node, stop_nodes
from input_shaper_ros.stamps import set_stamp
import numpy as np


FPS = 30.0


def bench_in_process(frames, repeats):
    cam = PinholeCamera()
    renderer, tracker = PayloadRenderer(cam, seed=1), PayloadTracker(cam)
    print(f'in-process, {frames} frames x {repeats} repeats (median):')
    for length in (0.38, 1.0, 1.6):
        t = np.arange(frames) / FPS
        pts = payload_in_camera(length, 0.1 * np.sin(2 * t), 0.05 * np.cos(2 * t))
        imgs = [renderer.render(p) for p in pts]
        rates = {'render': [], 'locate': [], 'render+locate': []}
        for _ in range(repeats):
            t0 = time.perf_counter()
            for p in pts:
                renderer.render(p)
            t1 = time.perf_counter()
            for img in imgs:
                tracker.locate(img, range_m=length)
            t2 = time.perf_counter()
            for p in pts:
                tracker.locate(renderer.render(p), range_m=length)
            t3 = time.perf_counter()
            rates['render'].append(frames / (t1 - t0))
            rates['locate'].append(frames / (t2 - t1))
            rates['render+locate'].append(frames / (t3 - t2))
        line = ', '.join(f'{k} {np.median(v):7.0f} fps' for k, v in rates.items())
        both = np.median(rates['render+locate'])
        print(f'  L = {length:4.2f} m: {line}  -> speed factor {both / FPS:.0f}x at 30 fps')
    bench_hook(frames, repeats)


def bench_hook(frames, repeats):
    """Time the tracker node's path, locate_with_hook, against locate, without and with a hook."""
    cam = PinholeCamera()
    renderer, tracker = PayloadRenderer(cam, seed=1), PayloadTracker(cam)
    t = np.arange(frames) / FPS
    cable, rigging = 0.3, 0.2
    hooks = payload_in_camera(cable, 0.05 * np.sin(4.4 * t), 0.0 * t)
    payloads = hooks + payload_in_camera(rigging, 0.06 * np.sin(4.4 * t) + 0.01 * np.sin(15 * t),
                                         0.0 * t)
    single = [renderer.render(p) for p in payloads]
    double = [renderer.render(p, h) for p, h in zip(payloads, hooks)]
    cases = {
        'locate, payload alone (baseline)':
            lambda: [tracker.locate(img, range_m=cable + rigging) for img in single],
        'locate_with_hook, payload alone':
            lambda: [tracker.locate_with_hook(img, cable + rigging, cable) for img in single],
        'locate_with_hook, hook in front':
            lambda: [tracker.locate_with_hook(img, cable + rigging, cable) for img in double]}
    print(f'tracker with the hook, cable {cable} m + rigging {rigging} m (median):')
    for name, run in cases.items():
        rates = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            run()
            rates.append(frames / (time.perf_counter() - t0))
        print(f'  {name:<36} {np.median(rates):7.0f} fps -> speed factor '
              f'{np.median(rates) / FPS:.0f}x at 30 fps')


def bench_marker(frames):
    """Time the marker tracker on lab frames: detection, error and time per frame, per exposure."""
    from crane_sim.lens import Lens
    from crane_sim.marker_scene import marker_pose, MarkerRenderer
    from crane_sim.marker_tracker import MarkerTracker
    from input_shaper_ros.pendulum import GRAVITY

    cam = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5)
    fields = cam.camera_info_fields()
    lens = Lens.from_camera_info(640, 480, 'plumb_bob', [-0.25, 0.07, 0.0, 0.0, 0.0],
                                 fields['k'], fields['r'], fields['p'])
    length, amplitude = 1.2, 0.15
    w = np.sqrt(GRAVITY / length)
    print(f'marker (DICT_4X4_50, 80 mm) at {length} m, swing {amplitude} rad '
          f'(peak {amplitude * w * length:.2f} m/s), {frames} frames:')
    for exposure in (0.0, 1 / 250, 1 / 60, 1 / 30):
        renderer = MarkerRenderer(cam, 0.08, seed=3, lens=lens, floor_depth_m=2.5)
        tracker = MarkerTracker(cam, 0.08, lens=lens)
        errors, times = [], []
        for k in range(frames):
            t = k / FPS
            steps = 8 if exposure else 1
            backs = [exposure * (1.0 - (i + 0.5) / steps) for i in range(steps)]
            poses = [marker_pose(length, amplitude * np.cos(w * (t - b)),
                                 0.5 * amplitude * np.sin(w * (t - b)), 0.2 * t) for b in backs]
            img = renderer.render(poses)
            t0 = time.perf_counter()
            res = tracker.locate(img, range_m=length)
            times.append(time.perf_counter() - t0)
            if res is not None:
                # Against the mean position over the exposure (what a frame shows).
                truth = np.mean([c for c, _ in poses], axis=0)
                seen = np.array([res.x, res.y, res.z])
                errors.append(1e3 * np.arccos(min(1.0, seen @ truth / np.linalg.norm(seen)
                                                  / np.linalg.norm(truth))))
        p50, p99 = (np.percentile(errors, q) for q in (50, 99)) if errors else (np.nan,) * 2
        print(f'  exposure {exposure * 1e3:5.1f} ms: detected {100 * len(errors) / frames:5.1f} %,'
              f' error p50 {p50:.3f} / p99 {p99:.3f} mrad, time per frame '
              f'{1e3 * np.median(times):.2f} / p95 {1e3 * np.percentile(times, 95):.2f} ms')
    for board in ('', '2x2'):
        bench_harsh(3 * frames, length, amplitude, w, board)


def bench_harsh(frames, length, amplitude, w, board=''):
    """Time the marker tracker (marker_id 0, or a board from id 0) on the harsh scene."""
    from crane_sim.marker_scene import LAB_CAMERA, LAB_LENS_DISTORTION, LabCamera
    from crane_sim.marker_tracker import MarkerTracker

    lab = LabCamera(LAB_CAMERA, LAB_LENS_DISTORTION, seed=5, harsh=True, board=board)
    tracker = MarkerTracker(LAB_CAMERA, 0.08, marker_id=0, lens=lab.renderer_lens, board=board)
    errors, times, dropped, misses = [], [], 0, {}
    for k in range(frames):
        t = k / FPS
        swing = (amplitude * np.cos(w * t), 0.5 * amplitude * np.sin(w * t))
        truth = np.mean([c for c, _ in lab.poses(t, length, *swing)], axis=0)
        img = lab.render(t, length, *swing)
        if img is None:
            dropped += 1
            continue
        t0 = time.perf_counter()
        res = tracker.locate(img, range_m=length)
        times.append(time.perf_counter() - t0)
        if res is None:
            misses[tracker.last_failure] = misses.get(tracker.last_failure, 0) + 1
            continue
        seen = np.array([res.x, res.y, res.z])
        errors.append(1e3 * np.arccos(min(1.0, seen @ truth / np.linalg.norm(seen)
                                          / np.linalg.norm(truth))))
    errors = np.array(errors)
    delivered = frames - dropped
    what = f'{board} board (gap 0.02 m)' if board else 'one marker'
    print(f'  harsh, {what}, 1/60 s, {frames} frames ({dropped} dropped): detected '
          f'{100 * errors.size / delivered:.1f} % of {delivered} (missed: {misses}), '
          f'wrong (> 5 mrad) {int(np.sum(errors > 5.0))}, error p50 {np.median(errors):.3f} / '
          f'p99 {np.percentile(errors, 99):.3f} / max {errors.max():.3f} mrad, time per frame '
          f'{1e3 * np.median(times):.2f} / p95 {1e3 * np.percentile(times, 95):.2f} ms')


def _start(module, *params):
    return start_node(module, *[a for p in params for a in ('-p', p)])


def bench_ros(frames, repeats, window):
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', '77')
    os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='ros_log_'))
    import rclpy
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import CameraInfo, Image, JointState
    import array

    rclpy.init()
    node = rclpy.create_node('bench_vision')
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    got = []
    node.create_subscription(PointStamped, 'payload/position', got.append, qos)
    js_pub = node.create_publisher(JointState, 'joint_states', qos)
    img_pub = node.create_publisher(Image, 'camera/image_raw', qos)
    info_pub = node.create_publisher(CameraInfo, 'camera/camera_info', qos)
    ex = rclpy.executors.SingleThreadedExecutor()
    ex.add_node(node)
    cam = PinholeCamera()
    renderer = PayloadRenderer(cam, seed=2)
    info = CameraInfo(**cam.camera_info_fields())
    period_ns = int(round(1e9 / FPS)) + 1
    clock = [0]

    def state(t_ns, length, sx, sy):
        m = JointState(name=['bridge', 'trolley', 'hoist', 'payload_swing_x', 'payload_swing_y'],
                       position=[0.0, 0.0, length, sx, sy])
        set_stamp(m.header.stamp, t_ns)
        return m

    def frame(t_ns, length, sx, sy):
        img = renderer.render(payload_in_camera(length, sx, sy))
        m = Image(height=cam.height, width=cam.width, encoding='mono8', step=cam.width,
                  data=array.array('B', img.tobytes()))
        set_stamp(m.header.stamp, t_ns)
        info.header.stamp = m.header.stamp
        return m

    def run(n, with_camera, timeout=60.0):
        """Feed n frames with at most `window` in flight; returns frames per second."""
        msgs = []
        for k in range(n):
            clock[0] += period_ns
            args = (clock[0], 1.0, 0.1 * np.sin(0.1 * k), 0.05)
            msgs.append((state(*args), None if with_camera else frame(*args)))
        got.clear()
        sent = 0
        t0 = time.perf_counter()
        deadline = time.monotonic() + timeout
        while len(got) < n and time.monotonic() < deadline:
            while sent < n and sent - len(got) < window:
                js, img = msgs[sent]
                js_pub.publish(js)
                if img is not None:
                    info_pub.publish(info)
                    img_pub.publish(img)
                sent += 1
            ex.spin_once(timeout_sec=0.005)
        dt = time.perf_counter() - t0
        if len(got) < n and timeout >= 60.0:
            print(f'    (only {len(got)} of {n} frames came back)')
        return len(got) / dt

    for label, with_camera, procs in (
            ('payload_camera + payload_tracker', True,
             lambda: [_start('crane_sim.camera_node', 'trigger:=state', 'seed:=1'),
                      _start('crane_sim.tracker_node')]),
            ('payload_tracker alone (frames from here)', False,
             lambda: [_start('crane_sim.tracker_node')])):
        ps = procs()
        try:
            end = time.monotonic() + 30.0
            while time.monotonic() < end:  # warm up until frames come through
                if run(5, with_camera, timeout=1.0) > 0 and len(got) == 5:
                    break
            rates = [run(frames, with_camera) for _ in range(repeats)]
            med = float(np.median(rates))
            print(f'  {label}: {med:6.0f} frames/s wall (min {min(rates):.0f}, max '
                  f'{max(rates):.0f}) -> speed factor {med / FPS:.1f}x at 30 fps')
        finally:
            stop_nodes(ps, timeout=10)
    node.destroy_node()
    rclpy.shutdown()


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--frames', type=int, default=300)
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--window', type=int, default=20, help='frames in flight (ROS)')
    ap.add_argument('--no-ros', action='store_true')
    ap.add_argument('--marker', action='store_true', help='the lab marker only')
    a = ap.parse_args()
    if a.marker:
        return bench_marker(a.frames)
    bench_in_process(a.frames, a.repeats)
    if not a.no_ros:
        print(f'ROS processes, {a.frames} frames x {a.repeats} repeats, '
              f'window {a.window} (median):')
        bench_ros(a.frames, a.repeats, a.window)


if __name__ == '__main__':
    main()
