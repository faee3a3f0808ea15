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
    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_vision --grid --marker-node

In-process: PayloadRenderer.render + PayloadTracker.locate per frame, and
the tracker node's locate_with_hook against locate, with and without a
double pendulum's hook in view.
ROS: payload_camera (trigger=state) and payload_tracker as processes, fed
joint_states for consecutive 30 fps frame times as fast as the pipeline
drains them (at most --window frames in flight), and payload_tracker alone
fed pre-rendered frames, as the crane node's embedded camera does. The
speed factor is frames per wall second / 30: how much faster than real
time the vision keeps up with a 30 fps camera. Medians over repeats.

--grid: per scene (clean, lab, harsh; harsh with a 2x2 board of markers on
the payload, marker_board 2x2), target (marker, blob) and exposure
(1/250, 1/60, 1/30 s), --frames frames of a payload at 1.2 m swinging
0.15 rad: the detection rate, the outliers the swing gate refused
(outlier_gate_rad --gate, as payload_tracker gates), the wrong points
(> 5 mrad) it still published, the error of the published points against
the position over the exposure (p50 / p99, mrad of angle from the camera
and mm at the true depth) and the time per frame (median / p95, wall and
CPU). The clean scene (160x120) is blurred here over the exposure as the
lab scene is; its blob row is the baseline of the times. A target that
cannot track a scene says why in its row.
--marker-node: the payload_tracker process (target marker) fed 640x480
lab frames (bgr8) as fast as it answers: frames per second published and
its CPU time per frame, beside the library's MarkerTracker.locate time per
frame on the same frames in the same run.
"""
import argparse
from collections import Counter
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


#: The grid's exposures, s, and the swing every row tracks: 0.15 rad at
#: 1.2 m (0.51 m/s at the bottom), half as much across.
EXPOSURES = (1 / 250, 1 / 60, 1 / 30)
LENGTH, AMPLITUDE = 1.2, 0.15
#: A point published this far off the truth is a wrong point.
WRONG_MRAD = 5.0


def _swing(t):
    """Return the grid's swing (swing_x, swing_y) at `t`, s: a free pendulum."""
    from input_shaper_ros.pendulum import GRAVITY
    w = np.sqrt(GRAVITY / LENGTH)
    return AMPLITUDE * np.cos(w * t), 0.5 * AMPLITUDE * np.sin(w * t)


class CleanScene:
    """The clean scene's camera (the bright sphere, 160x120), blurred over the exposure."""

    def __init__(self, exposure_s, seed):
        self.camera = PinholeCamera()
        self.lens = None
        self.exposure_s = float(exposure_s)
        self._renderer = PayloadRenderer(self.camera, noise_std=0.0)
        self._rng = np.random.default_rng(seed)

    def frame(self, t):
        """Return (frame, true position): the payload's mean over the exposure ending at `t`."""
        from crane_sim.marker_scene import EXPOSURE_STEPS
        backs = self.exposure_s * (1.0 - (np.arange(EXPOSURE_STEPS) + 0.5) / EXPOSURE_STEPS)
        points = [payload_in_camera(LENGTH, *_swing(t - b)) for b in backs]
        img = np.mean([self._renderer.scene(p) for p in points], axis=0)
        img += self._rng.standard_normal(img.shape) * 2.0 + 0.5     # the renderer's noise
        return np.clip(img, 0.0, 255.0).astype(np.uint8), np.mean(points, axis=0)


class LabScene:
    """The lab (or harsh) scene's camera, as payload_camera embeds it."""

    def __init__(self, exposure_s, seed, harsh, board=''):
        from crane_sim.marker_scene import LAB_CAMERA, LAB_LENS_DISTORTION, LabCamera
        self.camera, self.board = LAB_CAMERA, board
        self._lab = LabCamera(LAB_CAMERA, LAB_LENS_DISTORTION, seed=seed, exposure_s=exposure_s,
                              harsh=harsh, board=board)
        self.lens = self._lab.renderer_lens

    def frame(self, t):
        """Return (frame or None if dropped, the marker's mean position over the exposure)."""
        truth = np.mean([c for c, _ in self._lab.poses(t, LENGTH, *_swing(t))], axis=0)
        return self._lab.render(t, LENGTH, *_swing(t)), truth


def _trackers(scene_name, scene, blob_contrast):
    """Return {target: (locate(img) -> TrackResult or None, tracker) or the reason it cannot}."""
    from crane_sim.marker_tracker import MarkerTracker
    if scene_name == 'clean':
        blob = PayloadTracker(scene.camera)
        marker = "the clean scene's payload carries no marker"
    else:
        # The lab frames are grey (bgr8 of grey: no hue for blob_color); the
        # light face stands out of the floor by brightness alone.
        blob = PayloadTracker(scene.camera, lens=scene.lens, min_contrast=blob_contrast)
        marker = MarkerTracker(scene.camera, 0.08, marker_id=0, lens=scene.lens,
                               board=scene.board)
        marker = (lambda img, tr=marker: tr.locate(img, range_m=LENGTH), marker)
    # As payload_tracker calls it (no rigging: no hook expected, no pair fitted).
    blob = (lambda img, tr=blob: tr.locate_with_hook(img, range_m=LENGTH, hook_range_m=LENGTH,
                                                     expect_hook=False, fit_pair=False)[0],
            blob)
    return {'marker': marker, 'blob': blob}


def _times(seconds):
    """Return 'median / p95' of `seconds`, in ms."""
    ms = 1e3 * np.asarray(seconds)
    return f'{np.median(ms):.2f} / {np.percentile(ms, 95):.2f}'


class Row:
    """One scene x target x exposure: what the tracker, gated as in payload_tracker, published."""

    def __init__(self, gate_rad):
        from crane_sim.swing_gate import SwingGate
        self.gate = SwingGate(gate_rad)
        self.delivered, self.detected, self.refused = 0, 0, 0
        self.mrad, self.mm, self.misses = [], [], Counter()
        self.wall, self.cpu = [], []

    def track(self, t, img, truth, locate, tracker):
        """Locate the payload in `img` (time it), gate it, and keep its error against `truth`."""
        from crane_sim.camera import swing_from_payload
        self.delivered += 1
        t0, c0 = time.perf_counter(), time.process_time()
        res = locate(img)
        accepted = res is not None and self.gate.accept(
            t, *swing_from_payload(np.array([res.x, res.y, res.z])))
        self.wall.append(time.perf_counter() - t0)
        self.cpu.append(time.process_time() - c0)
        if res is None:
            self.misses[tracker.last_failure] += 1
            return
        self.detected += 1
        if not accepted:
            self.refused += 1
            return
        seen = np.array([res.x, res.y, res.z])
        cos = seen @ truth / np.linalg.norm(seen) / np.linalg.norm(truth)
        self.mrad.append(1e3 * np.arccos(min(1.0, cos)))
        # mm at the true depth: where the seen ray crosses the truth's z plane.
        self.mm.append(1e3 * np.linalg.norm(seen * truth[2] / seen[2] - truth))

    def missed(self):
        """Return why frames were not found ('not_found 3, ...'), '' if none were."""
        return ', '.join(f'{k} {v}' for k, v in self.misses.most_common())

    def verdict(self):
        """Return '' if the target tracks the scene, else why not (one line)."""
        good = sum(e <= WRONG_MRAD for e in self.mrad)
        if good >= 0.5 * self.delivered:
            return ''
        if self.detected < 0.5 * self.delivered:
            return (f'cannot track: found in {100 * self.detected / self.delivered:.0f} % '
                    f'({self.missed()})')
        return (f'cannot track: {len(self.mrad) - good} of {len(self.mrad)} points published '
                f'are > {WRONG_MRAD:g} mrad off (median {np.median(self.mm):.0f} mm): it '
                f'locks onto something else as bright')

    def line(self, scene, target, exposure_s):
        """Return the row as a markdown table line."""
        head = f'| {scene} | {target} | 1/{1 / exposure_s:.0f} s |'
        pct = (lambda a, q: np.percentile(a, q) if len(a) else np.nan)
        return (f'{head} {100 * self.detected / self.delivered:.1f} % of {self.delivered} | '
                f'{self.refused} | {sum(e > WRONG_MRAD for e in self.mrad)} | '
                f'{pct(self.mrad, 50):.3f} / {pct(self.mrad, 99):.3f} | '
                f'{pct(self.mm, 50):.2f} / {pct(self.mm, 99):.2f} | '
                f'{_times(self.wall)} (CPU {_times(self.cpu)}) | '
                f'{self.verdict() or self.missed()} |')


def bench_grid(frames, gate_rad, blob_contrast):
    """
    Print the scene x target x exposure grid: error, detection, outliers, time per frame.

    Each scene's frames are rendered once and given to both targets; the
    time per frame is the tracker's call and the gate, one core.
    """
    print(f'grid: {frames} frames at 30 fps per row; payload at {LENGTH} m swinging '
          f'{AMPLITUDE} rad; outlier_gate_rad {gate_rad}; blob min_contrast {blob_contrast} '
          f'on the lab scenes; errors of the published points against the position over '
          f'the exposure')
    print('| scene | target | exposure | detected | outliers refused | wrong (> 5 mrad) '
          'published | error p50 / p99 (mrad) | error p50 / p99 (mm at the true depth) | '
          'time per frame median / p95, wall (CPU), ms | why not found |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    for name in ('clean', 'lab', 'harsh', 'harsh, 2x2 board'):
        for exposure in EXPOSURES:
            scene = CleanScene(exposure, seed=3) if name == 'clean' else \
                LabScene(exposure, seed=5, harsh=name.startswith('harsh'),
                         board='2x2' if 'board' in name else '')
            targets = _trackers(name, scene, blob_contrast)
            rows = {k: Row(gate_rad) for k, v in targets.items() if not isinstance(v, str)}
            for k in range(frames):
                t = k / FPS
                img, truth = scene.frame(t)
                if img is None:
                    continue        # dropped by the camera: no frame to track
                for target, row in rows.items():
                    row.track(t, img, truth, *targets[target])
            for target, how in targets.items():
                if isinstance(how, str):
                    print(f'| {name} | {target} | 1/{1 / exposure:.0f} s | - | - | - | - | - | '
                          f'- | cannot track: {how} |')
                else:
                    print(rows[target].line(name, target, exposure))


def _start(module, *params):
    return start_node(module, *[a for p in params for a in ('-p', p)])


class Feeder:
    """An rclpy node playing the crane and the camera to payload_tracker; counts its answers."""

    def __init__(self, name, window):
        os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        os.environ.setdefault('ROS_DOMAIN_ID', '77')
        os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='ros_log_'))
        import rclpy
        from geometry_msgs.msg import PointStamped
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import CameraInfo, Image, JointState

        self.rclpy, self.window = rclpy, int(window)
        rclpy.init()
        self.node = rclpy.create_node(name)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.got = []
        self.node.create_subscription(PointStamped, 'payload/position', self.got.append, qos)
        self.state_pub = self.node.create_publisher(JointState, 'joint_states', qos)
        self.image_pub = self.node.create_publisher(Image, 'camera/image_raw', qos)
        self.info_pub = self.node.create_publisher(CameraInfo, 'camera/camera_info', qos)
        self.ex = rclpy.executors.SingleThreadedExecutor()
        self.ex.add_node(self.node)

    def run(self, n, publish_frame, timeout=60.0):
        """
        Call ``publish_frame(k)`` for k < n, at most `window` unanswered; (frames/s, answered).

        A frame is answered by a payload/position.
        """
        self.got.clear()
        sent = 0
        t0 = time.perf_counter()
        deadline = time.monotonic() + timeout
        while len(self.got) < n and time.monotonic() < deadline:
            while sent < n and sent - len(self.got) < self.window:
                publish_frame(sent)
                sent += 1
            self.ex.spin_once(timeout_sec=0.005)
        answered = len(self.got)
        if answered < n and timeout >= 60.0:
            print(f'    (only {answered} of {n} frames came back)')
        return answered / (time.perf_counter() - t0), answered

    def warm_up(self, publish_frame):
        """Feed frames until five in a row come back (30 s at most)."""
        end = time.monotonic() + 30.0
        while time.monotonic() < end and self.run(5, publish_frame, timeout=1.0)[1] < 5:
            pass

    def close(self):
        self.node.destroy_node()
        self.rclpy.shutdown()


def bench_ros(frames, repeats, window):
    import array

    from sensor_msgs.msg import CameraInfo, Image, JointState

    feeder = Feeder('bench_vision', window)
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
        return m

    def frames_of(n, with_camera):
        """Return publish_frame(k) for n frames made now (not timed)."""
        msgs = []
        for k in range(n):
            clock[0] += period_ns
            args = (clock[0], 1.0, 0.1 * np.sin(0.1 * k), 0.05)
            msgs.append((state(*args), None if with_camera else frame(*args)))

        def publish_frame(k):
            js, img = msgs[k]
            feeder.state_pub.publish(js)
            if img is not None:
                info.header.stamp = img.header.stamp
                feeder.info_pub.publish(info)
                feeder.image_pub.publish(img)
        return publish_frame

    # Lossless camera topics, as the rig runs them: a best-effort reader
    # keeps 5 frames and would drop some of the `window` in flight.
    for label, with_camera, procs in (
            ('payload_camera + payload_tracker', True,
             lambda: [_start('crane_sim.camera_node', 'trigger:=state', 'seed:=1',
                             'image_qos:=reliable'),
                      _start('crane_sim.tracker_node', 'image_qos:=reliable')]),
            ('payload_tracker alone (frames from here)', False,
             lambda: [_start('crane_sim.tracker_node', 'image_qos:=reliable')])):
        ps = procs()
        try:
            end = time.monotonic() + 30.0
            while time.monotonic() < end:  # warm up until frames come through
                if feeder.run(5, frames_of(5, with_camera), timeout=1.0)[1] == 5:
                    break
            rates = [feeder.run(frames, frames_of(frames, with_camera))[0]
                     for _ in range(repeats)]
            med = float(np.median(rates))
            print(f'  {label}: {med:6.0f} frames/s wall (min {min(rates):.0f}, max '
                  f'{max(rates):.0f}) -> speed factor {med / FPS:.1f}x at 30 fps')
        finally:
            stop_nodes(ps, timeout=10)
    feeder.close()


def _cpu_s(pid):
    """Return the CPU time (user + system, all threads) process `pid` has used, s."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def bench_marker_node(frames, repeats, window):
    """
    Time payload_tracker (target marker) as a process on 640x480 lab frames, beside the library.

    The frames (lab scene, 1/60 s, bgr8 as payload_camera sends them) are
    rendered first and fed with their joint_states and camera_info as fast
    as the node answers (at most `window` in flight, reliable). Only frames
    the library tracks are sent, so that each one is answered.
    """
    import array

    import cv2
    from crane_sim.marker_tracker import MarkerTracker
    from sensor_msgs.msg import CameraInfo, Image, JointState

    scene = LabScene(1 / 60, seed=7, harsh=False)
    tracker = MarkerTracker(scene.camera, 0.08, marker_id=0, lens=scene.lens)
    greys = [scene.frame(k / FPS)[0] for k in range(60)]
    greys = [g for g in greys if tracker.locate(g, range_m=LENGTH) is not None]
    wall, cpu = [], []
    for _ in range(max(1, frames // len(greys))):
        for g in greys:
            t0, c0 = time.perf_counter(), time.process_time()
            tracker.locate(g, range_m=LENGTH)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
    print(f'marker at 640x480 (lab, 1/60 s), {len(greys)} frames of 60 tracked, '
          f'{len(wall)} calls (OpenCV threads {cv2.getNumThreads()}):')
    print(f'  library, MarkerTracker.locate: median / p95 {_times(wall)} ms per frame wall, '
          f'{_times(cpu)} ms CPU -> {1 / np.median(cpu):.0f} frames/s of one core')

    feeder = Feeder('bench_marker_node', window)
    info = CameraInfo(**scene._lab.info_fields)
    images = [Image(height=g.shape[0], width=g.shape[1], encoding='bgr8', step=3 * g.shape[1],
                    data=array.array('B', cv2.cvtColor(g, cv2.COLOR_GRAY2BGR).tobytes()))
              for g in greys]
    state = JointState(name=['hoist'], position=[LENGTH])
    clock = [0]

    def publish_frame(k):
        clock[0] += int(round(1e9 / FPS))
        image = images[k % len(images)]
        for msg, pub in ((state, feeder.state_pub), (info, feeder.info_pub),
                         (image, feeder.image_pub)):
            set_stamp(msg.header.stamp, clock[0])
            pub.publish(msg)

    proc = _start('crane_sim.tracker_node', 'target:=marker', 'marker_id:=0',
                  'image_qos:=reliable')
    try:
        feeder.warm_up(publish_frame)
        rates, cpu, ours = [], [], []
        for _ in range(repeats):
            before, c0 = _cpu_s(proc.pid), time.process_time()
            rate, answered = feeder.run(frames, publish_frame)
            cpu.append(1e3 * (_cpu_s(proc.pid) - before) / max(answered, 1))
            ours.append(1e3 * (time.process_time() - c0) / max(answered, 1))
            rates.append(rate)
        print(f'  payload_tracker process (bgr8 frames, window {window}): '
              f'{np.median(rates):.0f} frames/s published (min {min(rates):.0f}, max '
              f'{max(rates):.0f}), its CPU {np.median(cpu):.2f} ms per frame (all its '
              f'threads) -> {1e3 / np.median(cpu):.0f} frames/s of one core; this feeder '
              f'{np.median(ours):.2f} ms CPU per frame')
    finally:
        stop_nodes([proc], timeout=10)
        feeder.close()


def bench_rope(frames, offset_m=0.1, exposure_s=1 / 60):
    """Track the lab marker, the camera `offset_m` beside the suspension point, rope off / on."""
    from crane_sim.marker_scene import LAB_CAMERA, LAB_LENS_DISTORTION, LabCamera
    from crane_sim.marker_tracker import MarkerTracker
    for rope in (False, True):
        lab = LabCamera(LAB_CAMERA, LAB_LENS_DISTORTION, seed=3, exposure_s=exposure_s,
                        camera_offset_m=offset_m)
        diameter = lab.renderer.rope_diameter_m
        if not rope:
            lab.renderer.rope_diameter_m = 0.0      # the same frames, no rope
        tracker = MarkerTracker(LAB_CAMERA, 0.08, marker_id=0, lens=lab.renderer_lens)
        errors, times = [], []
        for k in range(frames):
            t = k / FPS
            truth = np.mean([c for c, _ in lab.poses(t, LENGTH, *_swing(t))], axis=0)
            img = lab.render(t, LENGTH, *_swing(t))
            t0 = time.perf_counter()
            res = tracker.locate(img, range_m=LENGTH, suspension_point=lab.suspension_point)
            times.append(time.perf_counter() - t0)
            if res is not None:
                seen = np.array([res.x, res.y, res.z])
                errors.append(1e3 * np.arccos(min(1.0, seen @ truth / np.linalg.norm(seen)
                                                  / np.linalg.norm(truth))))
        print(f'  lab, camera {offset_m} m aside, rope '
              f"{f'{1e3 * diameter:.1f} mm' if rope else 'not drawn'}: detected "
              f'{100 * len(errors) / frames:5.1f} %, error p50 {np.median(errors):.3f} / p99 '
              f'{np.percentile(errors, 99):.3f} / max {max(errors):.3f} mrad, time per frame '
              f'{_times(times)} ms')


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--frames', type=int, default=300)
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--window', type=int, default=20, help='frames in flight (ROS)')
    ap.add_argument('--no-ros', action='store_true')
    ap.add_argument('--grid', action='store_true',
                    help='the scene x target x exposure grid (no clean throughput run)')
    ap.add_argument('--marker-node', action='store_true',
                    help='payload_tracker (target marker) fed 640x480 lab frames, beside the '
                    'library (no clean throughput run)')
    ap.add_argument('--rope', action='store_true',
                    help='the lab marker with the camera 0.1 m beside the suspension point, '
                    'without and with the rope drawn')
    ap.add_argument('--gate', type=float, default=0.02, help='outlier_gate_rad of the grid')
    ap.add_argument('--blob-contrast', type=float, default=120.0,
                    help='blob min_contrast on the lab scenes')
    a = ap.parse_args()
    print(f'load average {" ".join(f"{x:.2f}" for x in os.getloadavg())}, '
          f'{os.cpu_count()} cores')
    if a.rope:
        return bench_rope(a.frames)
    if a.grid or a.marker_node:
        if a.grid:
            bench_grid(a.frames, a.gate, a.blob_contrast)
        if a.marker_node:
            bench_marker_node(a.frames, a.repeats, a.window)
        print(f'load average {" ".join(f"{x:.2f}" for x in os.getloadavg())}')
        return
    bench_in_process(a.frames, a.repeats)
    if not a.no_ros:
        print(f'ROS processes, {a.frames} frames x {a.repeats} repeats, '
              f'window {a.window} (median):')
        bench_ros(a.frames, a.repeats, a.window)


if __name__ == '__main__':
    main()
