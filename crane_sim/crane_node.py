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
ROS adapter of the simulated crane (``ros2 run input_shaper_ros crane_sim``).

Node ``crane_sim``. Topics (relative, remappable):

======  =======================  ==============================  ==========================
dir     name                     type                            what
======  =======================  ==============================  ==========================
in      ``cmd_vel``              geometry_msgs/Twist             linear.x bridge, .y trolley
                                                                 (m/s), .z hoist rate (m/s)
in      ``commands``             std_msgs/Float64MultiArray      [bridge, trolley, hoist]
                                                                 velocities (m/s), as a
                                                                 forward_command_controller
in      ``joint_trajectory``     trajectory_msgs/JointTrajectory joints bridge, trolley, hoist;
                                                                 followed as
                                                                 joint_trajectory_controller
                                                                 does (:mod:`.trajectory_follower`)
in      ``sim/schedule``         std_msgs/Float64MultiArray      [run_until, camera_from,
                                                                 event times...] (s)
out     ``joint_states``         sensor_msgs/JointState          bridge, trolley (m), hoist
                                                                 (cable m), payload_swing_x/y
                                                                 (rad) [+ hook_swing_x/y]
out     ``camera/image_raw``     sensor_msgs/Image               embedded camera: ``scene``,
                                                                 ``encoding`` (below)
out     ``camera/camera_info``   sensor_msgs/CameraInfo
out     ``/clock``               rosgraph_msgs/Clock             when ``publish_clock``
out     ``sim/executed``         std_msgs/Float64MultiArray      what a schedule ran (below)
srv     ``~/reset``              std_srvs/Trigger                payload at rest under the
                                                                 trolley, cable at
                                                                 ``cable_length_m``, axes
                                                                 coasting at the command
======  =======================  ==============================  ==========================

A velocity command (``cmd_vel`` or ``commands``) ends the trajectory being
followed; a trajectory takes over from the held command. A trajectory's
``header.stamp`` is its start on the crane's clock (zero: on arrival).

Time (see :mod:`crane_sim.simclock`): with ``publish_clock`` false the crane
runs in real time and stamps with the wall clock. With ``publish_clock`` true
it owns ``/clock``: free-running at ``real_time_factor`` (0 = as fast as it
can) until the first ``sim/schedule`` message, then only as far as the
latest schedule's ``run_until``, waiting at each event tick for the command
that the shaper computes for that instant. While it waits (at an event tick
or for the next schedule) it sends its current ``/clock`` again every 20 ms
of wall time: subscribers take ``/clock`` best-effort with a history of one,
so a tick lost on a loaded machine would otherwise leave the shaper at an
older time, stamping the next input early or missing an impulse.

What ran (``sim/executed``): when the ticks of a schedule are done the crane
publishes one message whose ``layout.dim`` labels name its sections, in
order: ``run_until`` (1 value), ``events`` (the event ticks it ticked, s),
``late_events`` (event ticks at which no new command came within
``event_timeout_s``), ``bridge`` (position m, velocity m/s at the end) and
``applied`` (rows of 4, ``stride`` 4: sim time s, then the bridge, trolley and
hoist command it applied then) with every command change applied since the
previous report. A client compares this with the move it planned.

The embedded camera takes payload_camera's ``scene`` (``clean``: the
bright sphere, 160x120 mono8, the paper's sweep; ``lab``: a marker on the
payload through a real lens, 640x480 colour, the rope a line to it when
``camera_offset_m`` puts the camera beside the suspension point; ``harsh``:
lab with changing light, distractors, the hook across the payload, 2 % of
frames dropped, stamps jittered), ``encoding`` (default: the scene's),
``exposure_s`` and ``camera_offset_m``, with their meaning
(:mod:`crane_sim.camera_node`).

Parameters (:data:`CRANE_PARAMETERS`) are checked (type, range, finite)
before anything is set; a refused set says why and changes nothing. No
callback raises.
"""
import math
import sys
import time

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import Twist
from input_shaper_ros.parameter_table import Param, ParameterTable
from input_shaper_ros.ros_main import declare_table, refuse_invalid_sets, spin_node
from input_shaper_ros.stamps import make_stamp, stamp_ns
from input_shaper_ros.trajectory_channel import trajectory_of
from input_shaper_ros.trajectory_shaping import TrajectoryError
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from .camera_node import (CAMERA_PARAMETERS, frame_data, IMAGE_QOS, image_qos, IMAGE_QOS_HELP,
                          scene_encoding)
from .dynamics import Crane, CraneParams, DESIGN_LENGTH
from .marker_scene import MARKER_SCENES
from .simclock import COMMAND_TOLERANCE, NOW_TOLERANCE_S, plan_ticks, tick_ns
from .trajectory_follower import AXES, FOLLOW_RATE_HZ, TrajectoryFollower

#: Wall seconds between re-sends of the current /clock while the crane waits.
CLOCK_RESEND_S = 0.02

#: payload_camera's parameters that crane_sim's embedded camera takes as they are.
CAMERA_SCENE_PARAMETERS = ('scene', 'encoding', 'exposure_s', 'camera_offset_m')


CRANE_PARAMETERS = ParameterTable((
    Param('cable_length_m', DESIGN_LENGTH, 'Cable length applied by ~/reset (m)', 0.2, 2.0),
    Param('rigging_length_m', 0.0, 'Hook-to-payload length; > 0 = double pendulum (m)',
          0.0, 1.0, start_only=True),
    Param('hook_mass_kg', 0.5, 'Hook block mass, double pendulum (kg)', 0.01, 1000.0,
          start_only=True),
    Param('payload_mass_kg', 1.0, 'Payload mass, double pendulum (kg)', 0.01, 1000.0,
          start_only=True),
    Param('servo_bandwidth_hz', 2.0, 'Velocity servo closed-loop bandwidth (Hz)', 0.1, 50.0,
          start_only=True),
    Param('accel_limit', 10.0, 'Axis acceleration limit (m/s^2)', 0.01, 100.0, start_only=True),
    Param('velocity_limit', 0.5, 'Axis velocity limit (m/s)', 0.01, 10.0, start_only=True),
    Param('swing_damping_ratio', 0.0, 'Viscous swing damping ratio', 0.0, 0.99,
          start_only=True),
    Param('max_step_s', 0.002, 'Longest RK4 step (s)', 1e-5, 0.02, start_only=True),
    Param('publish_clock', False, 'Own /clock and run in simulated time', kind='bool',
          start_only=True),
    Param('real_time_factor', 1.0, 'Free-running speed vs wall time; 0 = as fast as possible',
          0.0, 1000.0),
    Param('clock_rate_hz', 100.0, 'Uniform /clock tick rate (Hz of sim time)', 1.0, 1000.0),
    Param('joint_state_rate_hz', 60.0, 'joint_states rate (Hz of sim time)', 1.0, 1000.0),
    Param('camera_enabled', True, 'Render and publish camera frames in-process '
          '(a change applies at the next ~/reset)', kind='bool'),
    Param('camera_rate_hz', 30.0, 'Camera frame rate (Hz of sim time)', 1.0, 240.0),
    Param('camera_noise_std', 2.0, 'Camera pixel noise (grey levels)', 0.0, 50.0),
    # -1 (random) or a seed kept to 32 bits; checked here, not by ROS, for the reason.
    Param('camera_seed', -1, 'Camera noise seed; -1 = random', -1, 2 ** 32 - 1, kind='int',
          ros_range=False),
    Param('image_qos', 'sensor_data', IMAGE_QOS_HELP, kind='string',
          choices=tuple(sorted(IMAGE_QOS)), start_only=True),
    # The embedded camera's scene, as payload_camera's (the same rows: one meaning).
    *(CAMERA_PARAMETERS[name] for name in CAMERA_SCENE_PARAMETERS),
    Param('event_timeout_s', 0.5, 'Wall time to wait at an event tick for the command', 0.0,
          60.0),
), ints_as_doubles=True, others=())


def check_parameter(name, value):
    """Why `value` is not a valid setting of crane parameter `name`, or '' if it is."""
    return CRANE_PARAMETERS.check(name, value)[1] or ''


class CraneNode(Node):
    """The crane simulation on topics; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__('crane_sim', **kwargs)
        declare_table(self, CRANE_PARAMETERS)       # ValueError: a bad -p, one line
        p = self.p
        self.crane = Crane(CraneParams(
            length=p('cable_length_m'), rigging_length=p('rigging_length_m'),
            hook_mass=p('hook_mass_kg'), payload_mass=p('payload_mass_kg'),
            servo_bandwidth_hz=p('servo_bandwidth_hz'), accel_limit=p('accel_limit'),
            velocity_limit=p('velocity_limit'), swing_damping_ratio=p('swing_damping_ratio'),
            max_step=p('max_step_s')))
        self.own_clock = bool(p('publish_clock'))
        self._wall0 = time.monotonic()
        self._sim0 = 0.0
        self._stamp0_ns = 0 if self.own_clock else self.get_clock().now().nanoseconds
        self.schedule = None            # (run_until, camera_from, events) once scheduled
        self._changes = 0               # commands received that changed the command
        self._next_js = 0.0
        self._next_frame = 0.0
        self._camera_stale = False
        self._applied = []              # (t, vx, vy, hoist) command changes since the report
        self._events_ticked, self._late_events = [], []
        self._last_clock_ns, self._clock_sent = None, 0.0
        self.follower = TrajectoryFollower()
        self._next_follow = 0.0
        self._make_camera()
        refuse_invalid_sets(self, CRANE_PARAMETERS, self._on_params)

        self.create_subscription(Twist, 'cmd_vel', self._on_cmd, 10)
        self.create_subscription(Float64MultiArray, 'commands', self._on_commands, 10)
        self.create_subscription(JointTrajectory, 'joint_trajectory', self._on_trajectory, 10)
        self.create_subscription(Float64MultiArray, 'sim/schedule', self._on_schedule, 10)
        self.js_pub = self.create_publisher(JointState, 'joint_states', 10)
        cam_qos = image_qos(self.p('image_qos'))
        self.img_pub = self.create_publisher(Image, 'camera/image_raw', cam_qos)
        self.info_pub = self.create_publisher(CameraInfo, 'camera/camera_info', cam_qos)
        self.clock_pub = (self.create_publisher(Clock, '/clock', 10) if self.own_clock else None)
        self.report_pub = self.create_publisher(
            Float64MultiArray, 'sim/executed',
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.create_service(Trigger, '~/reset', self._on_reset)

    def p(self, name):
        return self.get_parameter(name).value

    # -------------------------------------------------------------- callbacks
    def _make_camera(self):
        self.renderer = None
        scene = self.p('scene')
        self._lab = scene in MARKER_SCENES
        self._encoding = scene_encoding(scene, self.p('encoding'))
        if not self.p('camera_enabled'):
            return
        from .camera import PayloadRenderer, PinholeCamera, OPTICAL_FRAME
        seed = int(self.p('camera_seed'))
        seed = None if seed < 0 else seed
        noise = float(self.p('camera_noise_std'))
        if self._lab:
            from .marker_scene import LabCamera, LAB_CAMERA, LAB_LENS_DISTORTION
            self.camera = LAB_CAMERA
            self.renderer = LabCamera(LAB_CAMERA, LAB_LENS_DISTORTION, noise_std=noise,
                                      seed=seed, exposure_s=self.p('exposure_s'),
                                      camera_offset_m=self.p('camera_offset_m'),
                                      harsh=scene == 'harsh')
            fields = self.renderer.info_fields
        else:
            self.camera = PinholeCamera()
            self.renderer = PayloadRenderer(self.camera, noise_std=noise, seed=seed)
            fields = self.camera.camera_info_fields()
        self.frame_id = OPTICAL_FRAME
        self.info = CameraInfo()
        for key, value in fields.items():
            setattr(self.info, key, value)
        self.info.header.frame_id = self.frame_id

    def _on_params(self, values):
        # (checked by CRANE_PARAMETERS; rclpy has refused the start-only ones.)
        if 'real_time_factor' in values:     # pace from here on at the new factor
            self._wall0, self._sim0 = time.monotonic(), self.crane.state.t
        if values.keys() & {'camera_enabled', 'camera_noise_std', 'camera_seed'}:
            self._camera_stale = True   # rebuilt at the next ~/reset (values set by then)

    def _on_cmd(self, msg):
        try:
            self._take_command((msg.linear.x, msg.linear.y, msg.linear.z), 'cmd_vel')
        except Exception as exc:            # noqa: BLE001
            self.get_logger().error(f'cmd_vel refused: {exc!r}')

    def _on_commands(self, msg):
        try:
            if len(msg.data) != len(AXES):
                self.get_logger().warning(
                    f'refused commands of {len(msg.data)} values: {len(AXES)} needed '
                    f'({", ".join(AXES)})')
                return
            self._take_command(msg.data, 'commands')
        except Exception as exc:            # noqa: BLE001
            self.get_logger().error(f'commands refused: {exc!r}')

    def _take_command(self, values, what):
        """Hold the velocity command `values` (bridge, trolley, hoist rate) if finite."""
        cmd = tuple(float(v) for v in values)
        if not all(math.isfinite(v) for v in cmd):
            self.get_logger().warning(f'refused a non-finite {what} {cmd}')
            return
        self.follower.stop()
        # Last-bit differences are no change (see COMMAND_TOLERANCE): an
        # event tick waits for its own command, not for a rounding.
        if max(abs(a - b) for a, b in zip(cmd, self.crane.command)) > COMMAND_TOLERANCE:
            self._changes += 1
            self.crane.set_command(*cmd)
            self._applied.append((self.crane.state.t,) + cmd)

    def _on_trajectory(self, msg):
        try:
            traj = trajectory_of(msg)
            s = self.crane.state
            ns = stamp_ns(msg.header.stamp)
            start = (ns - self._stamp0_ns) * 1e-9 if ns else s.t
            self.follower.take(traj, start, (s.x, s.y, s.length), (s.vx, s.vy, s.rate))
        except TrajectoryError as exc:
            self.get_logger().warning(f'refused a joint_trajectory: {exc}')
            return
        except Exception as exc:            # noqa: BLE001
            self.get_logger().error(f'joint_trajectory refused: {exc!r}')
            return
        self._changes += 1              # an event tick waiting for a command has it
        self._next_follow = s.t
        self.get_logger().info(f'following {len(traj.times)} points of '
                               f'{", ".join(traj.names)} from t = {start:.3f} s')

    def _on_schedule(self, msg):
        try:
            data = [float(v) for v in msg.data]
            if len(data) < 2 or math.isnan(data[1]) or not all(
                    math.isfinite(v) for v in data[:1] + data[2:]):
                self.get_logger().warning('sim/schedule needs [run_until, camera_from, '
                                          'events...], finite')
                return
            ticks = plan_ticks(self.crane.state.t, data[0], 1.0 / self.p('clock_rate_hz'),
                               data[2:])
        except Exception as exc:            # noqa: BLE001
            self.get_logger().error(f'sim/schedule refused: {exc!r}')
            return
        self.schedule = (data[0], data[1], data[2:])
        # An event at the current time is a barrier: the command computed for
        # now (e.g. the shaper's pass-through of a new input) must have arrived.
        self._barrier = any(abs(e - self.crane.state.t) < NOW_TOLERANCE_S for e in data[2:])
        self._ticks = ticks
        if not ticks:                   # nothing to run: report at once
            self._report(data[0])

    def _on_reset(self, request, response):
        try:
            length = float(self.p('cable_length_m'))
            self.crane.reset(length, t=self.crane.state.t, keep_motion=True)
            if self._camera_stale:
                self._make_camera()
                self._camera_stale = False
            response.success, response.message = True, f'reset at {length:g} m'
        except Exception as exc:            # noqa: BLE001 (ValueError: a length out of range)
            response.success, response.message = False, f'reset refused: {exc}'
        return response

    def _report(self, run_until):
        """Publish what the schedule ending at `run_until` ran (see the module docstring)."""
        s = self.crane.state
        sections = [('run_until', [float(run_until)], 1),
                    ('events', self._events_ticked, 1),
                    ('late_events', self._late_events, 1),
                    ('bridge', [s.x, s.vx], 1),
                    ('applied', [v for row in self._applied for v in row], 4)]
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label=label, size=len(values), stride=stride)
                          for label, values, stride in sections]
        msg.data = [float(v) for _, values, _ in sections for v in values]
        self.report_pub.publish(msg)
        self._applied, self._events_ticked, self._late_events = [], [], []

    # ---------------------------------------------------------------- output
    def _stamp(self, t):
        return make_stamp(TimeMsg, self._stamp0_ns + round(t * 1e9))

    def _publish_joint_states(self, t):
        s = self.crane.state
        dist, px, py = self.crane.payload_swing()
        msg = JointState()
        msg.header.stamp = self._stamp(t)
        msg.name = ['bridge', 'trolley', 'hoist', 'payload_swing_x', 'payload_swing_y']
        position = [s.x, s.y, s.length, px, py]
        # Swing rates are exact for the single pendulum; for the double one
        # the payload's are not states, so they are reported as NaN.
        velocity = [s.vx, s.vy, s.rate, s.wx, s.wy]
        if self.crane.params.double:
            velocity[3:5] = [float('nan')] * 2
            msg.name += ['hook_swing_x', 'hook_swing_y']
            position += [s.swing_x, s.swing_y]
            velocity += [s.wx, s.wy]
        msg.position, msg.velocity = position, velocity
        self.js_pub.publish(msg)

    def _publish_frame(self, t):
        msg = Image()
        jitter = 0.0
        if not self._lab:
            # A double pendulum's hook hangs in view, in front of the payload.
            hook = self.crane.hook_offset() if self.crane.params.double else None
            img = self.renderer.render(self.crane.payload_offset(), hook)
        else:           # the lab: the marker on the payload (the hook is not drawn)
            s = self.crane.state
            img = self.renderer.render(t, *self.crane.payload_swing(), travel=(s.x, s.y))
            if img is None:
                return              # harsh: a dropped frame, nothing sent
            jitter = self.renderer.stamp_jitter_s()     # harsh: stamps off the exposure
        msg.encoding = self._encoding
        msg.step, msg.data = frame_data(img, self._encoding)
        msg.header.stamp = self._stamp(t + jitter)
        msg.header.frame_id = self.frame_id
        msg.height, msg.width = img.shape
        msg.is_bigendian = 0
        self.img_pub.publish(msg)
        self.info.header.stamp = msg.header.stamp
        self.info_pub.publish(self.info)

    def _publish_clock(self, ns):
        if self.clock_pub is not None:
            self._last_clock_ns, self._clock_sent = ns, time.monotonic()
            self.clock_pub.publish(Clock(clock=make_stamp(TimeMsg, ns)))

    def _resend_clock(self):
        """Send the current /clock again if CLOCK_RESEND_S has passed (a lost tick heals)."""
        if self._last_clock_ns is not None and \
                time.monotonic() - self._clock_sent >= CLOCK_RESEND_S:
            self._publish_clock(self._last_clock_ns)

    # ------------------------------------------------------------- the loop
    def integrate_to(self, t_end, camera_from=-math.inf):
        """
        Advance the crane to `t_end`, publishing joint states and frames on the way.

        Frames are rendered at multiples of the frame period from `camera_from` on.
        """
        js_period = 1.0 / self.p('joint_state_rate_hz')
        cam = self.renderer is not None and t_end >= camera_from
        frame_period = 1.0 / self.p('camera_rate_hz')
        follow_period = 1.0 / FOLLOW_RATE_HZ
        while True:
            t = self.crane.state.t
            nxt = [t_end]
            if self.follower.active:
                if t >= self._next_follow - 1e-12:
                    s = self.crane.state
                    self.crane.set_command(*self.follower.command(
                        t, (s.x, s.y, s.length), self.crane.command))
                    self._next_follow = follow_period * (math.floor(t / follow_period + 1e-9)
                                                         + 1)
                nxt.append(self._next_follow)
            self._next_js = max(self._next_js, js_period * math.ceil(t / js_period - 1e-9))
            nxt.append(self._next_js)
            if cam:
                self._next_frame = max(self._next_frame, frame_period * math.ceil(
                    max(t, camera_from) / frame_period - 1e-9))
                nxt.append(self._next_frame)
            t_next = min(nxt)
            if t_next > t_end:
                t_next = t_end
            self.crane.advance_to(t_next)
            if abs(t_next - self._next_js) < 1e-12:
                self._publish_joint_states(t_next)
                self._next_js = t_next + js_period
            if cam and abs(t_next - self._next_frame) < 1e-12:
                self._publish_frame(t_next)
                self._next_frame = t_next + frame_period
            elif not cam:
                self._next_frame = 0.0
            if t_next >= t_end:
                return

    def wait_for_change(self, executor, changes_before):
        """Spin until a command differing from the held one arrives (bounded wait)."""
        deadline = time.monotonic() + self.p('event_timeout_s')
        while self._changes == changes_before and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=max(0.0, min(CLOCK_RESEND_S,
                                                        deadline - time.monotonic())))
            self._resend_clock()
        if self._changes == changes_before:
            self.get_logger().debug(f'no command change at event tick t={self.crane.state.t:.6f}')
            return False
        return True

    def run(self, executor):
        """Run the main loop: callbacks between ticks, integration between them."""
        self._ticks = []
        self._barrier = False
        mark = 0                       # command changes seen when the last run ended
        while rclpy.ok():
            # One callback per tick (spin_once costs ~0.2 ms): commands arrive
            # at most about once per tick, and event ticks wait for theirs.
            executor.spin_once(timeout_sec=0.0)
            if self.schedule is None:
                self._free_step(executor)
                continue
            if not self._ticks:
                executor.spin_once(timeout_sec=CLOCK_RESEND_S)
                self._resend_clock()
                continue
            if self._barrier:
                self._barrier = False
                self.wait_for_change(executor, mark)
            t_tick, is_event = self._ticks.pop(0)
            self.integrate_to(t_tick, camera_from=self.schedule[1])
            self._publish_clock(tick_ns(t_tick, event=is_event))
            if is_event:
                self._events_ticked.append(t_tick)
                if not self.wait_for_change(executor, self._changes):
                    self._late_events.append(t_tick)
            if not self._ticks:
                mark = self._changes     # the run is over: later changes are news
                self._report(t_tick)

    def _free_step(self, executor):
        t_next = self.crane.state.t + 1.0 / self.p('clock_rate_hz')
        rtf = self.p('real_time_factor') if self.own_clock else 1.0
        if rtf > 0.0:
            wall_due = self._wall0 + (t_next - self._sim0) / rtf
            while time.monotonic() < wall_due and self.schedule is None:
                executor.spin_once(timeout_sec=max(0.0, min(0.05, wall_due - time.monotonic())))
            if self.schedule is not None:
                return
        else:
            self._wall0, self._sim0 = time.monotonic(), t_next
        self.integrate_to(t_next)
        self._publish_clock(tick_ns(t_next))


def main(args=None):
    """Entry point: run until SIGINT/SIGTERM, exit 0."""
    return spin_node(CraneNode, args, run=CraneNode.run, config_errors=(ValueError,),
                     name='crane_sim')


if __name__ == '__main__':
    sys.exit(main())
