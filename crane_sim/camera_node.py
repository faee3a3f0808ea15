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
``payload_camera``: renders the trolley camera's view of the payload from joint_states.

Thin rclpy adapter over `crane_sim.camera`. With ``trigger: timer`` (the
default), every 1 / frame_rate_hz of the node's clock (ROS time, so
``use_sim_time`` works) it renders the newest joint state not yet rendered.
With ``trigger: state`` it renders the first joint state whose stamp reaches
each frame time (stamps every 1 / frame_rate_hz of the crane's time): lockstep
with a simulator stepping faster than real time, independent of how /clock
and joint_states interleave, so sweeps are repeatable. Either way it
publishes ``camera/camera_info`` and ``camera/image_raw``, both stamped with
the rendered state's stamp.

``scene: clean`` (the default) draws the bright payload sphere in mono8.
``scene: lab`` draws what a real rig's camera sees of a payload carrying a
marker (`crane_sim.marker_scene`): the marker on the payload's top face,
tilting with the swing and turning slowly about the rope, through a
plumb_bob lens (``lens_distortion``, published in camera_info), over a
textured floor ``floor_depth_m`` below that passes under as the crane
travels, blurred by
the motion over ``exposure_s`` (the swing interpolated from the previous
frame's state), with noise, sent as ``encoding`` (bgr8 by default), the
camera ``camera_offset_m`` beside the suspension point along x.
With the camera beside the suspension point the rope shows, a thin dark
line from the frame's edge to the payload.
``scene: harsh`` is lab with the light changing by +-50 % over seconds and
flickering, two markers of other ids and three light patches of the
payload face's grey and apparent size on the floor, a hook block passing
over the payload every 4 s, 2 % of frames dropped and stamps jittered
(2 ms standard deviation).

With ``video_device`` or ``video_file`` it is a camera driver instead
(OpenCV VideoCapture): every 1 / frame_rate_hz it publishes the next frame,
stamped at capture, with the camera_info of ``camera_info_url`` (the YAML
that ROS camera_calibration writes; without one, uncalibrated, K all
zeros, as drivers send it). A file is played once, from when
``camera/image_raw`` has a reader.

A double pendulum's joint_states (``hook_swing_x``, ``hook_swing_y``) also
draw the hook at the hoist length, in front of the payload, which then
hangs ``payload_offset_m`` (the rigging) below the hook.
"""
import array
import sys

from crane_sim.camera import (OPTICAL_FRAME, payload_below_hook, payload_in_camera,
                              PayloadRenderer, PinholeCamera)
from crane_sim.image_formats import encode_image, ENCODINGS
from crane_sim.lens import camera_info_from_yaml
from crane_sim.marker_scene import LAB_LENS_DISTORTION, LabCamera, MARKER_SCENES
from input_shaper_ros.parameter_table import Param, ParameterTable
from input_shaper_ros.ros_main import declare_table, spin_node
from input_shaper_ros.stamps import make_stamp, stamp_ns
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image, JointState

#: Reliable, keep last 100 on both sides: a reader that falls behind a burst
#: (a simulator stepping much faster than real time) would silently lose
#: samples overwritten in a shorter history. 100 frames are 1.9 MB.
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                 reliability=ReliabilityPolicy.RELIABLE)

#: ``image_qos`` of the camera topics: ``sensor_data`` (best effort, keep last
#: 5: what camera drivers offer, and a reader that matches reliable and
#: best-effort cameras alike) or ``reliable`` (lossless, keep last 200 for
#: bursts of a simulation far faster than real time: what the exact-timing
#: experiment uses end to end; 200 frames are 3.8 MB).
IMAGE_QOS = {'sensor_data': qos_profile_sensor_data,
             'reliable': QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200,
                                    reliability=ReliabilityPolicy.RELIABLE)}
IMAGE_QOS_HELP = ("Camera topics' QoS: 'sensor_data' (best effort) or 'reliable' (lossless)")


def scene_encoding(scene, encoding=''):
    """Return the encoding frames of `scene` are sent in: `encoding`, or the scene's own."""
    return encoding or ('bgr8' if scene in MARKER_SCENES else 'mono8')


def frame_data(img, encoding):
    """Return (step, bytes) of the uint8 frame `img` (grey or BGR) sent in `encoding`."""
    if encoding == 'mono8' and img.ndim == 2:
        return img.shape[1], img.tobytes()
    return encode_image(img, encoding)


def image_qos(kind):
    """Return the QoS profile named by an ``image_qos`` parameter value."""
    try:
        return IMAGE_QOS[kind]
    except (KeyError, TypeError):
        raise ValueError(f'image_qos must be one of {", ".join(sorted(IMAGE_QOS))}, '
                         f'got {kind!r}') from None


#: Every parameter is taken at start and fixed after.
CAMERA_PARAMETERS = ParameterTable((
    Param('frame_rate_hz', 30.0, 'Frames per second of the node clock (ROS time).', 0.01,
          1000.0, start_only=True),
    Param('trigger', 'timer', "'timer': node-clock timer; 'state': joint_states stamps.",
          kind='string', choices=('timer', 'state'), start_only=True, ros_range=False),
    Param('width', 160, 'Image width, px.', kind='int', start_only=True),
    Param('height', 120, 'Image height, px.', kind='int', start_only=True),
    Param('fx', 75.0, 'Focal length x, px.', start_only=True),
    Param('fy', 75.0, 'Focal length y, px.', start_only=True),
    Param('cx', 79.5, 'Principal point x, px.', start_only=True),
    Param('cy', 59.5, 'Principal point y, px.', start_only=True),
    Param('payload_radius_m', 0.03, 'Radius of the payload sphere, m.', start_only=True),
    Param('payload_offset_m', 0.0, 'Payload centre distance beyond the hoist length, m.',
          start_only=True),
    Param('noise_std', 2.0, 'Gaussian pixel noise, grey levels.', start_only=True),
    Param('seed', -1, 'Noise seed; negative for a random seed.', kind='int', start_only=True),
    Param('frame_id', OPTICAL_FRAME, 'frame_id of the published images.', kind='string',
          start_only=True),
    Param('image_qos', 'sensor_data', IMAGE_QOS_HELP, kind='string',
          choices=tuple(sorted(IMAGE_QOS)), start_only=True, ros_range=False),
    Param('scene', 'clean', "'clean': the bright sphere, mono8; 'lab': a marker on the "
          "payload through a real lens, in colour; 'harsh': lab with changing light, other "
          "markers and patches of the payload's grey on the floor, the hook across, dropped "
          'frames, stamp jitter.', kind='string',
          choices=('clean', 'lab', 'harsh'), start_only=True, ros_range=False),
    Param('encoding', '', "Image encoding sent; '' = the scene's (clean mono8, lab bgr8).",
          kind='string', choices=('',) + tuple(ENCODINGS), start_only=True, ros_range=False),
    Param('marker_dictionary', 'DICT_4X4_50', 'OpenCV dictionary of the marker (lab).',
          kind='string', start_only=True),
    Param('marker_id', 0, 'Id of the marker on the payload (lab).', 0, 1 << 20, kind='int',
          start_only=True),
    Param('marker_size_m', 0.08, "Side of the marker's black square, m (lab).", 1e-3, 10.0,
          start_only=True),
    Param('marker_turn_rate', 0.2, 'How fast the payload turns about the rope, rad/s (lab).',
          -10.0, 10.0, start_only=True),
    Param('lens_distortion', list(LAB_LENS_DISTORTION), 'plumb_bob D of the lens (lab): '
          'k1 k2 p1 p2 k3.', kind='double_array', start_only=True),
    Param('camera_offset_m', 0.0, 'The camera this far beside the suspension point, along '
          '+x, m (lab): the rope then shows as a line to the payload.', -5.0, 5.0,
          start_only=True),
    Param('floor_depth_m', 2.5, 'A textured floor with boxes this far below the camera, m, '
          'passing under as the crane travels (lab); 0 = a plain floor.', 0.0, 100.0,
          start_only=True),
    Param('exposure_s', 1.0 / 60.0, 'Exposure time, s (lab): the payload integrated over it, '
          'the frame stamped at its end.', 0.0, 0.5, start_only=True),
    Param('video_device', '', "A real camera instead of the rendering, e.g. '/dev/video0' "
          '(OpenCV VideoCapture).', kind='string', start_only=True),
    Param('video_file', '', 'A video file instead of the rendering, played once from when '
          'camera/image_raw has a reader.', kind='string', start_only=True),
    Param('camera_info_url', '', "The source's calibration, file:///...yaml as ROS "
          "camera_calibration writes it; '' = uncalibrated (K all zeros).", kind='string',
          start_only=True),
), ints_as_doubles=True)


class PayloadCameraNode(Node):
    """Subscribes joint_states, publishes camera/image_raw and camera/camera_info."""

    def __init__(self, **kwargs):
        super().__init__('payload_camera', **kwargs)
        p = declare_table(self, CAMERA_PARAMETERS)       # ValueError: a bad -p, one line
        self._source = None
        if p['video_device'] or p['video_file']:
            self._open_source(p)        # a real source: nothing is rendered
            return
        self.camera = PinholeCamera(p['width'], p['height'], p['fx'], p['fy'], p['cx'], p['cy'])
        seed = None if p['seed'] < 0 else p['seed']
        self._lab = p['scene'] in MARKER_SCENES
        self._encoding = scene_encoding(p['scene'], p['encoding'])
        self._offset = p['payload_offset_m']
        if self._lab:
            # A bad D or dictionary raises ValueError: the start's one-line refusal.
            self.renderer = LabCamera(self.camera, p['lens_distortion'], p['marker_size_m'],
                                      p['marker_id'], p['marker_dictionary'], p['noise_std'],
                                      seed, p['floor_depth_m'], p['exposure_s'],
                                      p['marker_turn_rate'], p['camera_offset_m'],
                                      self._offset, harsh=p['scene'] == 'harsh')
            info = self.renderer.info_fields
        else:
            self.renderer = PayloadRenderer(self.camera, p['payload_radius_m'], p['noise_std'],
                                            seed=seed)
            info = self.camera.camera_info_fields()
        self._info = CameraInfo(**info)
        self._info.header.frame_id = p['frame_id']
        self._frame_id = p['frame_id']
        self._state = None          # (stamp msg, hoist, swing_x, swing_y, hook swing or None)
        self._travel = (0.0, 0.0)   # bridge, trolley of the newest state (the floor moves)
        self._rendered_stamp = None
        qos = image_qos(p['image_qos'])
        self._image_pub = self.create_publisher(Image, 'camera/image_raw', qos)
        self._info_pub = self.create_publisher(CameraInfo, 'camera/camera_info', qos)
        self.create_subscription(JointState, 'joint_states', self._on_state, QOS)
        self._period_ns = int(round(1e9 / p['frame_rate_hz']))
        self._next_frame_ns = None
        self._by_state = p['trigger'] == 'state'
        if not self._by_state:
            self.create_timer(1.0 / p['frame_rate_hz'], self._on_timer)

    def _open_source(self, p):
        """Publish what a camera driver would from a device or a file; ValueError if it cannot."""
        import cv2
        if p['video_device'] and p['video_file']:
            raise ValueError('set video_device or video_file, not both')
        name = p['video_device'] or p['video_file']
        self._source = cv2.VideoCapture(name)
        if not self._source.isOpened():
            raise ValueError(f'could not open {name!r} with OpenCV VideoCapture')
        width = int(self._source.get(cv2.CAP_PROP_FRAME_WIDTH))
        height = int(self._source.get(cv2.CAP_PROP_FRAME_HEIGHT))
        if p['camera_info_url']:
            info = camera_info_from_yaml(p['camera_info_url'])
            if (info['width'], info['height']) != (width, height):
                raise ValueError(f"{p['camera_info_url']} is for {info['width']}x"
                                 f"{info['height']}, {name} gives {width}x{height}")
        else:               # as a driver without a calibration: K all zeros
            info = {'width': width, 'height': height, 'distortion_model': 'plumb_bob',
                    'd': [0.0] * 5, 'k': [0.0] * 9, 'r': [0.0] * 9, 'p': [0.0] * 12}
            self.get_logger().warn(f'{name}: no camera_info_url, camera_info uncalibrated')
        self._info = CameraInfo(**info)
        self._info.header.frame_id = self._frame_id = p['frame_id']
        self._encoding = p['encoding'] or 'bgr8'
        self._from_file = bool(p['video_file'])
        self._played = 0
        qos = image_qos(p['image_qos'])
        self._image_pub = self.create_publisher(Image, 'camera/image_raw', qos)
        self._info_pub = self.create_publisher(CameraInfo, 'camera/camera_info', qos)
        self._source_timer = self.create_timer(1.0 / p['frame_rate_hz'], self._on_capture)

    def _on_capture(self):
        # A file waits for a reader (a matched one), so that it is seen whole.
        if self._from_file and self._image_pub.get_subscription_count() == 0:
            return
        ok, frame = self._source.read()
        stamp = self.get_clock().now().to_msg()         # at capture
        if not ok:
            self._source_timer.cancel()
            self.get_logger().warn(f'video source ended after {self._played} frames'
                                   if self._from_file else 'video device gave no frame')
            return
        self._played += 1
        if frame.ndim == 2 or self._encoding != 'bgr8':
            step, data = encode_image(frame, self._encoding)
        else:
            step, data = frame.shape[1] * 3, frame.tobytes()
        msg = Image(height=frame.shape[0], width=frame.shape[1], encoding=self._encoding,
                    is_bigendian=0, step=step)
        msg.data = array.array('B', data)
        msg.header.stamp = self._info.header.stamp = stamp
        msg.header.frame_id = self._frame_id
        self._info_pub.publish(self._info)
        self._image_pub.publish(msg)

    def close(self):
        """Release the video source (spin_node calls it at the end)."""
        if self._source is not None:
            self._source.release()

    def _on_state(self, msg):
        try:
            pos = dict(zip(msg.name, msg.position))
            state = (pos['hoist'], pos['payload_swing_x'], pos['payload_swing_y'],
                     (pos['hook_swing_x'], pos['hook_swing_y']) if 'hook_swing_x' in pos else None)
        except KeyError as exc:
            self.get_logger().warn(f'joint_states without {exc}', throttle_duration_sec=5.0)
            return
        stamp = msg.header.stamp
        if stamp.sec == 0 and stamp.nanosec == 0:
            stamp = self.get_clock().now().to_msg()
        self._state = (stamp, *state)
        self._travel = (pos.get('bridge', 0.0), pos.get('trolley', 0.0))
        if self._by_state:
            t = stamp_ns(stamp)
            if self._next_frame_ns is None:
                self._next_frame_ns = t
            if t >= self._next_frame_ns:
                # Skip, never burst, frame times a coarse state stream jumped over.
                self._next_frame_ns += self._period_ns * (
                    1 + (t - self._next_frame_ns) // self._period_ns)
                self._on_timer()

    def _on_timer(self):
        # Render each state once: a stalled crane gives no duplicate frames.
        if self._state is None or self._state[0] == self._rendered_stamp:
            return
        stamp, hoist, sx, sy, hook_swing = self._state
        self._rendered_stamp = stamp
        if self._lab:
            img = self.renderer.render(stamp_ns(stamp) * 1e-9, hoist, sx, sy, self._travel)
            if img is None:
                return              # harsh: a dropped frame
            jitter_ns = int(self.renderer.stamp_jitter_s() * 1e9)
            if jitter_ns:
                stamp = make_stamp(type(stamp), stamp_ns(stamp) + jitter_ns)
        elif hook_swing is None:
            img = self.renderer.render(payload_in_camera(hoist + self._offset, sx, sy))
        else:
            hook = payload_in_camera(hoist, *hook_swing)
            img = self.renderer.render(payload_below_hook(hook, self._offset, sx, sy), hook)
        step, data = frame_data(img, self._encoding)
        msg = Image(height=img.shape[0], width=img.shape[1], encoding=self._encoding,
                    is_bigendian=0, step=step)
        msg.data = array.array('B', data)  # array.array skips per-byte checks
        msg.header.stamp = stamp
        msg.header.frame_id = self._frame_id
        self._info.header.stamp = stamp
        self._info_pub.publish(self._info)
        self._image_pub.publish(msg)


def main(args=None):
    """Run the camera node; SIGINT and SIGTERM exit with status 0."""
    return spin_node(PayloadCameraNode, args, config_errors=(ValueError,))


if __name__ == '__main__':
    sys.exit(main())
