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
``payload_tracker``: payload position and swing from camera frames alone.

Thin rclpy adapter over `crane_sim.tracker`. Per ``camera/image_raw`` frame
(with the K of ``camera/camera_info``) it publishes ``payload/position``
(PointStamped, camera frame, metres) and ``payload/swing`` (Vector3Stamped:
x, y = swing angles in rad, z = distance used, m), stamped with the frame's
stamp. The only other input is the hoist length from ``joint_states``, the
range to the payload (the encoder a real crane has). Frames without a
payload publish nothing; they are counted on ``/diagnostics``.

A double pendulum's hook, if in view (a sphere darker than the floor, in
front of the payload), is located too and published on ``hook/position``
(PointStamped, camera frame, at the hoist length's range); the payload is
then placed on its ray ``payload_offset_m`` (the rigging) from the hook.
"""
import bisect
from collections import Counter, deque
import sys
import time

from crane_sim.camera import payload_below_hook, PinholeCamera, swing_from_payload
from crane_sim.camera_node import IMAGE_QOS, image_qos, IMAGE_QOS_HELP, QOS
from crane_sim.tracker import PayloadTracker
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, Vector3Stamped
from input_shaper_ros.parameter_table import Param, ParameterTable
from input_shaper_ros.ros_main import declare_table, spin_node
from input_shaper_ros.stamps import stamp_ns as _ns
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, JointState

#: Every parameter is taken at start and fixed after.
TRACKER_PARAMETERS = ParameterTable((
    Param('payload_radius_m', 0.03, 'Payload radius, m (range from apparent size).',
          start_only=True),
    Param('payload_offset_m', 0.0, 'Payload centre distance beyond the hoist length, m.',
          start_only=True),
    Param('use_hoist_length', True, 'Range from joint_states hoist; else from apparent size.',
          kind='bool', start_only=True),
    Param('min_contrast', 25.0, 'Least payload brightness above background, grey levels.',
          start_only=True),
    Param('min_area_px', 3, 'Smallest blob accepted, px.', kind='int', start_only=True),
    Param('payload_level', 220.0, 'Payload grey level, as calibrated (hook in view only).',
          start_only=True),
    Param('hook_level', 5.0, 'Hook grey level, darker than the floor, as calibrated.',
          start_only=True),
    Param('hook_radius_m', 0.012, 'Hook block radius, m.', start_only=True),
    Param('diagnostics_period_s', 1.0, 'Period of /diagnostics, s of the node clock.',
          0.05, 60.0, start_only=True),
    # The best-effort default reads reliable and best-effort cameras alike.
    Param('image_qos', 'sensor_data', IMAGE_QOS_HELP, kind='string',
          choices=tuple(sorted(IMAGE_QOS)), start_only=True, ros_range=False),
), ints_as_doubles=True)


class PayloadTrackerNode(Node):
    """Subscribes camera/image_raw, camera/camera_info, joint_states; publishes payload/*."""

    def __init__(self, **kwargs):
        super().__init__('payload_tracker', **kwargs)
        self.p = declare_table(self, TRACKER_PARAMETERS)   # ValueError: a bad -p, one line
        self.tracker = None
        self._info_key = None
        self._pending = deque(maxlen=30)    # frames that came before any CameraInfo
        self._waiting = deque()             # (arrival, frame) newer than the newest hoist
        self._hoist = deque(maxlen=512)     # (stamp ns, length), in arrival order
        self.counts = Counter()
        self._last_failure = ('', 0.0)
        self._pos_pub = self.create_publisher(PointStamped, 'payload/position', QOS)
        self._swing_pub = self.create_publisher(Vector3Stamped, 'payload/swing', QOS)
        self._hook_pub = self.create_publisher(PointStamped, 'hook/position', QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        camera_qos = image_qos(self.p['image_qos'])
        self.create_subscription(CameraInfo, 'camera/camera_info', self._on_info, camera_qos)
        self.create_subscription(Image, 'camera/image_raw', self._on_image, camera_qos)
        if self.p['use_hoist_length']:
            self.create_subscription(JointState, 'joint_states', self._on_state, QOS)
        self.create_timer(self.p['diagnostics_period_s'], self._publish_diagnostics)
        # Wall clock: frames must not wait for a state that never comes, even
        # when the sim clock has stopped.
        self.create_timer(0.05, self._flush_waiting, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_info(self, msg):
        key = (msg.width, msg.height, tuple(msg.k))
        if not (msg.width > 0 and msg.height > 0 and len(msg.k) == 9
                and all(np.isfinite(msg.k)) and msg.k[0] > 0 and msg.k[4] > 0):
            self.get_logger().warn(f'refused a camera_info with no usable camera model: '
                                   f'{msg.width}x{msg.height}, K {list(msg.k)}',
                                   throttle_duration_sec=5.0)
            return
        if key != self._info_key:
            self._info_key = key
            cam = PinholeCamera.from_k(msg.width, msg.height, msg.k)
            self.tracker = PayloadTracker(cam, self.p['payload_radius_m'],
                                          min_contrast=self.p['min_contrast'],
                                          min_area_px=self.p['min_area_px'],
                                          payload_level=self.p['payload_level'],
                                          hook_level=self.p['hook_level'],
                                          hook_radius_m=self.p['hook_radius_m'])
        while self._pending:
            self._on_image(self._pending.popleft())

    def _on_state(self, msg):
        if 'hoist' in msg.name and len(msg.position) == len(msg.name):
            length = msg.position[msg.name.index('hoist')]
            t = _ns(msg.header.stamp)
            self._hoist.append((t, length))
            while self._waiting and _ns(self._waiting[0][1].header.stamp) <= t:
                self._track(self._waiting.popleft()[1])

    def _range_at(self, t_ns):
        """Hoist length at the frame time, interpolated (it changes while hoisting)."""
        if not self._hoist:
            return None
        hs = sorted(self._hoist)
        i = bisect.bisect_left(hs, (t_ns, -np.inf))
        if i == 0:
            return hs[0][1]
        if i == len(hs):
            return hs[-1][1]
        (t0, l0), (t1, l1) = hs[i - 1], hs[i]
        return l0 + (l1 - l0) * (t_ns - t0) / (t1 - t0) if t1 > t0 else l1

    def _on_image(self, msg):
        if self.tracker is None:
            if len(self._pending) == self._pending.maxlen:
                self.counts['frames'] += 1
                self._fail('no_camera_info', self._pending.popleft().header.stamp)
            self._pending.append(msg)
            return
        # The frame's state reaches us on another topic, maybe later: wait
        # for it (a few frames at most) rather than use a stale hoist length.
        if self.p['use_hoist_length'] and (not self._hoist
                                           or _ns(msg.header.stamp) > self._hoist[-1][0]):
            self._waiting.append((time.monotonic(), msg))
            if len(self._waiting) <= 5:
                return
            msg = self._waiting.popleft()[1]
        self._track(msg)

    def _flush_waiting(self):
        """Track frames that waited 0.2 s for their state, with the newest hoist length."""
        while self._waiting and time.monotonic() - self._waiting[0][0] > 0.2:
            self._track(self._waiting.popleft()[1])

    def _track(self, msg):
        self.counts['frames'] += 1
        cam = self.tracker.camera
        if msg.encoding != 'mono8' or (msg.height, msg.width) != (cam.height, cam.width) \
                or msg.step < msg.width or len(msg.data) != msg.height * msg.step:
            return self._fail('bad_image', msg.header.stamp)
        img = np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.step)[:, :msg.width]
        hoist = self._range_at(_ns(msg.header.stamp))
        dist = None if hoist is None else hoist + self.p['payload_offset_m']
        res, hook = self.tracker.locate_with_hook(img, range_m=dist, hook_range_m=hoist)
        if hook is not None:
            hook_msg = PointStamped(header=msg.header)
            hook_msg.point.x, hook_msg.point.y, hook_msg.point.z = hook.x, hook.y, hook.z
            self._hook_pub.publish(hook_msg)
        if res is None:
            return self._fail(self.tracker.last_failure, msg.header.stamp)
        self.counts['tracked'] += 1
        point = [res.x, res.y, res.z]
        length, sx, sy = swing_from_payload(point)
        if hook is not None and self.p['payload_offset_m'] > 0.0:
            # On its ray, the payload is the rigging's length from the hook: its exact range.
            point = payload_below_hook([hook.x, hook.y, hook.z], self.p['payload_offset_m'],
                                       sx, sy)
            length = float(np.linalg.norm(point))
        pos = PointStamped(header=msg.header)
        pos.point.x, pos.point.y, pos.point.z = (float(v) for v in point)
        swing = Vector3Stamped(header=msg.header)
        swing.vector.x, swing.vector.y, swing.vector.z = float(sx), float(sy), float(length)
        self._pos_pub.publish(pos)
        self._swing_pub.publish(swing)

    def _fail(self, reason, stamp):
        self.counts[reason] += 1
        self.counts['lost'] += 1
        self._last_failure = (reason, _ns(stamp) * 1e-9)
        self.get_logger().warn(f'payload not tracked ({reason}) in the frame at '
                               f'{_ns(stamp) * 1e-9:.3f} s; {self.counts["lost"]} so far',
                               throttle_duration_sec=2.0)

    def _publish_diagnostics(self):
        st = DiagnosticStatus(name=f'{self.get_name()}: payload', hardware_id='payload_camera')
        lost = self.counts['lost']
        st.level = DiagnosticStatus.OK if lost == 0 else DiagnosticStatus.WARN
        st.message = ('tracking' if lost == 0 else f'payload not found in {lost} frames')
        keys = ('frames', 'tracked', 'lost', 'not_found', 'too_small', 'border',
                'bad_image', 'no_camera_info')
        st.values = [KeyValue(key=k, value=str(self.counts[k])) for k in keys]
        st.values += [KeyValue(key='last_failure', value=self._last_failure[0]),
                      KeyValue(key='last_failure_stamp', value=f'{self._last_failure[1]:.9f}')]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)


def main(args=None):
    """Run the tracker node; SIGINT and SIGTERM exit with status 0."""
    return spin_node(PayloadTrackerNode, args, config_errors=(ValueError,))


if __name__ == '__main__':
    sys.exit(main())
