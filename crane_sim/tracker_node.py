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
(any encoding of `crane_sim.image_formats`; with ``image_transport:
compressed`` a CompressedImage on ``camera/image_raw/compressed``), through
the lens of ``camera/camera_info`` (`crane_sim.lens`: its binning and ROI
too; a frame of another size is refused), it publishes ``payload/position``
(PointStamped, camera frame, metres) and ``payload/swing`` (Vector3Stamped:
x, y = swing angles in rad, z = distance used, m), stamped with the frame's
stamp. The only other input is the hoist length from ``joint_states``, the
range to the payload (the encoder a real crane has). Frames without a
payload, frames it cannot read (``bad_image``) and frames under a
camera_info it cannot use (``bad_camera_info``) publish nothing; they are
counted on ``/diagnostics`` with the last reason.

With ``target: marker`` it tracks an ArUco / AprilTag marker instead
(`crane_sim.marker_tracker`): ``payload/position`` is the marker's centre,
or with ``marker_board`` (``'2x2'``) the centre of a board of markers,
measured from whichever of them the hook leaves in view.
The range is the hoist length from ``suspension_point`` (the camera centre
by default), and the swing is measured about it.

A double pendulum's hook (blob target), if in view (a sphere darker than the floor, in
front of the payload), is located too and published on ``hook/position``
(PointStamped, camera frame, at the hoist length's range); the payload is
then placed on its ray ``payload_offset_m`` (the rigging) from the hook.
"""
import bisect
from collections import Counter, deque
import sys
import time

from crane_sim.camera import payload_below_hook, swing_from_payload
from crane_sim.camera_node import IMAGE_QOS, image_qos, IMAGE_QOS_HELP, QOS
from crane_sim.image_formats import (colour_mask_image, compressed_array, image_array,
                                     UnreadableImage)
from crane_sim.lens import Lens, UnusableCameraModel
from crane_sim.marker_tracker import (board_grid, marker_board, marker_dictionary,
                                      MARKER_FAILURES, MarkerTracker)
from crane_sim.swing_gate import SwingGate
from crane_sim.tracker import FAILURE_REASONS, PayloadTracker
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, Vector3Stamped
from input_shaper_ros.design_worker import one_line
from input_shaper_ros.parameter_table import Param, ParameterTable
from input_shaper_ros.ros_main import declare_table, spin_node
from input_shaper_ros.stamps import stamp_ns as _ns
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, JointState


def _read_by(parse):
    """Return a Param check taking a value `parse` reads (its ValueError is the refusal)."""
    def check(name, value):
        try:
            parse(value)
        except ValueError as exc:
            return None, str(exc)
        return value, None
    return check


def _check_colour(name, value):
    if not any(value):
        return value, None          # [] or all zeros: brightness, no colour
    limits = (180, 255, 255) * 2
    if len(value) != 6 or not all(0 <= v <= hi for v, hi in zip(value, limits)):
        return None, (f'{name} must be 6 numbers h_low s_low v_low h_high s_high v_high '
                      f'(H 0-180, S and V 0-255; all 0 = off), got {value}')
    return value, None


def _check_point(name, value):
    if len(value) != 3 or not all(np.isfinite(value)):
        return None, f'{name} must be 3 finite numbers (x, y, z, m), got {value}'
    return value, None


#: Every parameter is taken at start and fixed after.
TRACKER_PARAMETERS = ParameterTable((
    Param('target', 'blob', "'blob': the bright payload; 'marker': an ArUco / AprilTag marker "
          'on it.', kind='string', choices=('blob', 'marker'), start_only=True,
          ros_range=False),
    Param('marker_dictionary', 'DICT_4X4_50', 'OpenCV marker dictionary (target marker).',
          kind='string', check=_read_by(marker_dictionary), start_only=True),
    Param('marker_id', -1, 'Marker to track; -1: the one marker in view.', -1, 1 << 20,
          kind='int', start_only=True),
    Param('marker_size_m', 0.08, "Side of the marker's black square, m.", 1e-3, 10.0,
          start_only=True),
    Param('marker_board', '', "'': one marker; 'COLSxROWS' ('2x2'): a board of markers of "
          'side marker_size_m, ids from marker_id up; payload/position is its centre.',
          kind='string', check=_read_by(board_grid), start_only=True),
    Param('marker_board_gap_m', 0.02, "Space between the board's markers, m.", 1e-4, 10.0,
          start_only=True),
    Param('blob_color', [0.0] * 6, 'Payload colour, OpenCV HSV: h_low s_low v_low h_high '
          's_high v_high (H 0-180; h_low > h_high wraps); all 0 = by brightness.',
          kind='double_array',
          check=_check_colour, start_only=True),
    Param('suspension_point', [0.0, 0.0, 0.0], 'Where the rope hangs from, camera optical '
          'frame (x, y, z), m; the range and the swing are about it.', kind='double_array',
          check=_check_point, start_only=True),
    Param('outlier_gate_rad', 0.0, "Refuse a swing this far from the pendulum's prediction, "
          'rad (counted as outliers); 0 = off. Wider than the trolley acceleration moves it '
          'between frames.', 0.0, 1.0, start_only=True),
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
    Param('image_transport', 'raw', "'raw': Image on camera/image_raw; 'compressed': "
          'CompressedImage (jpeg, png) on camera/image_raw/compressed.', kind='string',
          choices=('raw', 'compressed'), start_only=True, ros_range=False),
    Param('image_is_rectified', False, 'Frames are rectified (image_rect): use camera_info '
          'P and R, not K and D.', kind='bool', start_only=True),
), ints_as_doubles=True)

#: Counters on /diagnostics: frames, their outcome, and why frames were lost.
DIAGNOSTIC_COUNTS = ('frames', 'tracked', 'lost') + FAILURE_REASONS + MARKER_FAILURES + (
    'outliers', 'bad_image', 'bad_camera_info', 'no_camera_info', 'internal_error',
    'camera_info_refused')


class PayloadTrackerNode(Node):
    """Subscribes camera/image_raw, camera/camera_info, joint_states; publishes payload/*."""

    def __init__(self, **kwargs):
        super().__init__('payload_tracker', **kwargs)
        self.p = declare_table(self, TRACKER_PARAMETERS)   # ValueError: a bad -p, one line
        if self.p['target'] == 'marker':    # the board's ids against the dictionary, one line
            marker_board(self.p['marker_board'], self.p['marker_dictionary'],
                         self.p['marker_id'], self.p['marker_size_m'],
                         self.p['marker_board_gap_m'])
        self.tracker = None
        self._lens = None                   # the newest usable camera_info's
        self._info_key = None
        self._model_refusal = ''            # why the newest camera_info is not used
        point = np.asarray(self.p['suspension_point'], dtype=float)
        self._suspension = point if np.any(point) else None
        self._frame_refusal = ''
        self._gate = SwingGate(self.p['outlier_gate_rad']) if self.p['outlier_gate_rad'] else None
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
        if self.p['image_transport'] == 'compressed':
            # As image_transport: the raw topic's resolved name (remaps and all) + /compressed.
            topic = self.resolve_topic_name('camera/image_raw') + '/compressed'
            self.create_subscription(CompressedImage, topic, self._on_image, camera_qos)
        else:
            self.create_subscription(Image, 'camera/image_raw', self._on_image, camera_qos)
        if self.p['use_hoist_length']:
            self.create_subscription(JointState, 'joint_states', self._on_state, QOS)
        self.create_timer(self.p['diagnostics_period_s'], self._publish_diagnostics)
        # Wall clock: frames must not wait for a state that never comes, even
        # when the sim clock has stopped.
        self.create_timer(0.05, self._flush_waiting, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_info(self, msg):
        roi = (msg.roi.x_offset, msg.roi.y_offset, msg.roi.width, msg.roi.height)
        key = (msg.width, msg.height, msg.distortion_model, tuple(msg.d), tuple(msg.k),
               tuple(msg.r), tuple(msg.p), msg.binning_x, msg.binning_y, roi)
        if key != self._info_key:
            self._info_key = key
            try:
                lens = Lens.from_camera_info(msg.width, msg.height, msg.distortion_model,
                                             msg.d, msg.k, msg.r, msg.p,
                                             self.p['image_is_rectified'], msg.binning_x,
                                             msg.binning_y, roi)
            except UnusableCameraModel as exc:
                # Frames under a model we cannot use give no positions at all.
                self.tracker, self._lens, self._model_refusal = None, None, str(exc)
            else:
                self._model_refusal = ''
                self._lens, self.tracker = lens, self._make_tracker(lens)
        if self._model_refusal:
            self.counts['camera_info_refused'] += 1
            self.get_logger().warn(f'refused camera_info: {self._model_refusal}',
                                   throttle_duration_sec=5.0)
        while self._pending:
            self._on_image(self._pending.popleft())

    def _make_tracker(self, lens):
        p = self.p
        if p['target'] == 'marker':
            return MarkerTracker(lens.pinhole, p['marker_size_m'], p['marker_dictionary'],
                                 p['marker_id'], lens=lens, board=p['marker_board'],
                                 board_gap_m=p['marker_board_gap_m'])
        return PayloadTracker(lens.pinhole, p['payload_radius_m'],
                              min_contrast=p['min_contrast'], min_area_px=p['min_area_px'],
                              payload_level=p['payload_level'], hook_level=p['hook_level'],
                              hook_radius_m=p['hook_radius_m'], lens=lens,
                              suspension_point=self._suspension)

    def _on_state(self, msg):
        if 'hoist' in msg.name and len(msg.position) == len(msg.name):
            length = msg.position[msg.name.index('hoist')]
            if not np.isfinite(length):
                return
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
            if self._model_refusal:
                self.counts['frames'] += 1
                return self._fail('bad_camera_info', msg.header.stamp)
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

    def _pixels(self, msg):
        """Return the frame as the tracker's grey array; UnreadableImage says why not."""
        colour = any(self.p['blob_color']) and self.p['target'] == 'blob'
        if isinstance(msg, CompressedImage):
            img = compressed_array(msg.format, msg.data, colour)
        else:
            img = image_array(msg.encoding, msg.width, msg.height, msg.step, msg.data,
                              msg.is_bigendian, colour)
        if colour:
            img = colour_mask_image(img, self.p['blob_color'])
        wrong_size = self._lens.frame_refusal(img.shape[1], img.shape[0])
        if wrong_size:
            raise UnreadableImage(wrong_size)
        return img

    def _track(self, msg):
        self.counts['frames'] += 1
        if self.tracker is None:    # its camera_info was refused while it waited for its state
            return self._fail('bad_camera_info', msg.header.stamp)
        try:
            img = self._pixels(msg)
        except UnreadableImage as exc:
            self._frame_refusal = str(exc)
            return self._fail('bad_image', msg.header.stamp)
        try:
            self._publish_tracked(msg, img)
        except Exception as exc:    # a frame must never stop the tracker: counted, named
            self._frame_refusal = f'{type(exc).__name__}: {one_line(exc)}'
            self._fail('internal_error', msg.header.stamp)

    def _publish_tracked(self, msg, img):
        hoist = self._range_at(_ns(msg.header.stamp))
        dist = None if hoist is None else hoist + self.p['payload_offset_m']
        if isinstance(self.tracker, MarkerTracker):
            res, hook = self.tracker.locate(img, range_m=dist,
                                            suspension_point=self._suspension), None
        else:
            double = self.p['payload_offset_m'] > 0.0     # rigging: a double pendulum
            res, hook = self.tracker.locate_with_hook(img, range_m=dist, hook_range_m=hoist,
                                                      expect_hook=double, fit_pair=double)
        if hook is not None:
            hook_msg = PointStamped(header=msg.header)
            hook_msg.point.x, hook_msg.point.y, hook_msg.point.z = hook.x, hook.y, hook.z
            self._hook_pub.publish(hook_msg)
        if res is None:
            return self._fail(self.tracker.last_failure, msg.header.stamp)
        point = np.array([res.x, res.y, res.z])
        length, sx, sy = swing_from_payload(point if self._suspension is None
                                            else point - self._suspension)
        if self._gate is not None and not self._gate.accept(_ns(msg.header.stamp) * 1e-9,
                                                            length, sx, sy):
            return self._fail('outliers', msg.header.stamp)
        self.counts['tracked'] += 1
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
        why = {'bad_image': self._frame_refusal, 'internal_error': self._frame_refusal,
               'bad_camera_info': self._model_refusal}.get(reason)
        self.get_logger().warn(f'payload not tracked ({reason}{": " + why if why else ""}) '
                               f'in the frame at {_ns(stamp) * 1e-9:.3f} s; '
                               f'{self.counts["lost"]} so far', throttle_duration_sec=2.0)

    def _publish_diagnostics(self):
        st = DiagnosticStatus(name=f'{self.get_name()}: payload', hardware_id='payload_camera')
        lost = self.counts['lost']
        st.level = DiagnosticStatus.OK if lost == 0 else DiagnosticStatus.WARN
        st.message = ('tracking' if lost == 0 else f'payload not found in {lost} frames')
        if self._model_refusal:
            st.level = DiagnosticStatus.ERROR
            st.message = f'camera_info refused: {self._model_refusal}'
        st.values = [KeyValue(key=k, value=str(self.counts[k])) for k in DIAGNOSTIC_COUNTS]
        st.values += [KeyValue(key='last_failure', value=self._last_failure[0]),
                      KeyValue(key='last_failure_stamp', value=f'{self._last_failure[1]:.9f}'),
                      KeyValue(key='frame_refusal', value=self._frame_refusal),
                      KeyValue(key='camera_info_refusal', value=self._model_refusal)]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)


def main(args=None):
    """Run the tracker node; SIGINT and SIGTERM exit with status 0."""
    return spin_node(PayloadTrackerNode, args, config_errors=(ValueError,))


if __name__ == '__main__':
    sys.exit(main())
