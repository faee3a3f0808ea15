"""ROS adapter of the simulated crane (``ros2 run input_shaper_ros crane_sim``).

Node ``crane_sim``. Topics (relative, remappable):

======  =======================  ==============================  ==========================
dir     name                     type                            what
======  =======================  ==============================  ==========================
in      ``cmd_vel``              geometry_msgs/Twist             linear.x bridge, .y trolley
                                                                 (m/s), .z hoist rate (m/s)
in      ``sim/schedule``         std_msgs/Float64MultiArray      [run_until, camera_from,
                                                                 event times...] (s)
out     ``joint_states``         sensor_msgs/JointState          bridge, trolley (m), hoist
                                                                 (cable m), payload_swing_x/y
                                                                 (rad) [+ hook_swing_x/y]
out     ``camera/image_raw``     sensor_msgs/Image (mono8)       embedded camera
out     ``camera/camera_info``   sensor_msgs/CameraInfo
out     ``/clock``               rosgraph_msgs/Clock             when ``publish_clock``
srv     ``~/reset``              std_srvs/Trigger                payload at rest under the
                                                                 trolley, cable at
                                                                 ``cable_length_m``, axes
                                                                 coasting at the command
======  =======================  ==============================  ==========================

Time (see :mod:`crane_sim.simclock`): with ``publish_clock`` false the crane
runs in real time and stamps with the wall clock. With ``publish_clock`` true
it owns ``/clock``: free-running at ``real_time_factor`` (0 = as fast as it
can) until the first ``sim/schedule`` message, then only as far as the
latest schedule's ``run_until``, waiting at each event tick for the command
that the shaper computes for that instant.
"""
import math
import sys
import time

import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import Twist
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from input_shaper_ros.ros_main import spin_node

from .dynamics import DESIGN_LENGTH, Crane, CraneParams
from .simclock import NOW_TOLERANCE_S, plan_ticks, tick_ns


def _desc(text, lo=None, hi=None, read_only=False):
    # Float ranges also take integers on the command line (-p clock_rate_hz:=200).
    d = ParameterDescriptor(description=text, read_only=read_only, dynamic_typing=lo is not None)
    if lo is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi))]
    return d


_PARAMS = {
    # name: (default, descriptor)
    'cable_length_m': (DESIGN_LENGTH, _desc('Cable length applied by ~/reset (m)', 0.2, 2.0)),
    'rigging_length_m': (0.0, _desc('Hook-to-payload length; > 0 = double pendulum (m)',
                                    0.0, 1.0, read_only=True)),
    'servo_bandwidth_hz': (2.0, _desc('Velocity servo closed-loop bandwidth (Hz)', 0.1, 50.0,
                                      read_only=True)),
    'accel_limit': (10.0, _desc('Axis acceleration limit (m/s^2)', 0.01, 100.0, read_only=True)),
    'velocity_limit': (0.5, _desc('Axis velocity limit (m/s)', 0.01, 10.0, read_only=True)),
    'swing_damping_ratio': (0.0, _desc('Viscous swing damping ratio', 0.0, 0.99,
                                       read_only=True)),
    'max_step_s': (0.002, _desc('Longest RK4 step (s)', 1e-5, 0.02, read_only=True)),
    'publish_clock': (False, _desc('Own /clock and run in simulated time', read_only=True)),
    'real_time_factor': (1.0, _desc('Free-running speed vs wall time; 0 = as fast as possible',
                                    0.0, 1000.0)),
    'clock_rate_hz': (100.0, _desc('Uniform /clock tick rate (Hz of sim time)', 1.0, 1000.0)),
    'joint_state_rate_hz': (60.0, _desc('joint_states rate (Hz of sim time)', 1.0, 1000.0)),
    'camera_enabled': (True, _desc('Render and publish camera frames in-process '
                                   '(a change applies at the next ~/reset)')),
    'camera_rate_hz': (30.0, _desc('Camera frame rate (Hz of sim time)', 1.0, 240.0)),
    'camera_noise_std': (2.0, _desc('Camera pixel noise (grey levels)', 0.0, 50.0)),
    'camera_seed': (-1, ParameterDescriptor(description='Camera noise seed; -1 = random')),
    'event_timeout_s': (0.5, _desc('Wall time to wait at an event tick for the command', 0.0,
                                   60.0)),
}


class CraneNode(Node):
    """The crane simulation on topics; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__('crane_sim', **kwargs)
        for name, (default, desc) in _PARAMS.items():
            self.declare_parameter(name, default, desc)
        p = self.p
        self.crane = Crane(CraneParams(
            length=p('cable_length_m'), rigging_length=p('rigging_length_m'),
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
        self._make_camera()
        self.add_on_set_parameters_callback(self._on_params)

        self.create_subscription(Twist, 'cmd_vel', self._on_cmd, 10)
        self.create_subscription(Float64MultiArray, 'sim/schedule', self._on_schedule, 10)
        self.js_pub = self.create_publisher(JointState, 'joint_states', 10)
        cam_qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
        self.img_pub = self.create_publisher(Image, 'camera/image_raw', cam_qos)
        self.info_pub = self.create_publisher(CameraInfo, 'camera/camera_info', cam_qos)
        self.clock_pub = (self.create_publisher(Clock, '/clock', 10) if self.own_clock else None)
        self.create_service(Trigger, '~/reset', self._on_reset)

    def p(self, name):
        return self.get_parameter(name).value

    # -------------------------------------------------------------- callbacks
    def _make_camera(self):
        self.renderer = None
        if not self.p('camera_enabled'):
            return
        from .camera import PayloadRenderer, PinholeCamera, OPTICAL_FRAME
        seed = int(self.p('camera_seed'))
        self.camera = PinholeCamera()
        self.renderer = PayloadRenderer(self.camera, noise_std=float(self.p('camera_noise_std')),
                                        seed=None if seed < 0 else seed)
        self.frame_id = OPTICAL_FRAME
        self.info = self._camera_info()

    def _camera_info(self):
        info = CameraInfo()
        for key, value in self.camera.camera_info_fields().items():
            setattr(info, key, value)
        info.header.frame_id = self.frame_id
        return info

    def _on_params(self, params):
        names = {q.name for q in params}
        if 'real_time_factor' in names:     # pace from here on at the new factor
            self._wall0, self._sim0 = time.monotonic(), self.crane.state.t
        if names & {'camera_enabled', 'camera_noise_std', 'camera_seed'}:
            self._camera_stale = True     # rebuilt at the next ~/reset (values set by then)
        return SetParametersResult(successful=True)

    def _on_cmd(self, msg):
        cmd = (msg.linear.x, msg.linear.y, msg.linear.z)
        if not all(math.isfinite(v) for v in cmd):
            self.get_logger().warning(f'refused a non-finite cmd_vel {cmd}')
            return
        if cmd != self.crane.command:
            self._changes += 1
            self.crane.set_command(*cmd)

    def _on_schedule(self, msg):
        data = list(msg.data)
        if len(data) < 2 or math.isnan(data[1]) or not all(
                math.isfinite(v) for v in data[:1] + data[2:]):
            self.get_logger().warning('sim/schedule needs [run_until, camera_from, events...]')
            return
        self.schedule = (data[0], data[1], data[2:])
        # An event at the current time is a barrier: the command computed for
        # now (e.g. the shaper's pass-through of a new input) must have arrived.
        self._barrier = any(abs(e - self.crane.state.t) < NOW_TOLERANCE_S for e in data[2:])
        self._ticks = plan_ticks(self.crane.state.t, data[0], 1.0 / self.p('clock_rate_hz'),
                                 data[2:])

    def _on_reset(self, request, response):
        length = float(self.p('cable_length_m'))
        try:
            self.crane.reset(length, t=self.crane.state.t, keep_motion=True)
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            return response
        if self._camera_stale:
            self._make_camera()
            self._camera_stale = False
        response.success, response.message = True, f'reset at {length:g} m'
        return response

    # ---------------------------------------------------------------- output
    def _stamp(self, t):
        ns = self._stamp0_ns + round(t * 1e9)
        return TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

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
        img = self.renderer.render(self.crane.payload_offset())
        msg = Image()
        msg.header.stamp = self._stamp(t)
        msg.header.frame_id = self.frame_id
        msg.height, msg.width = img.shape
        msg.encoding, msg.is_bigendian, msg.step = 'mono8', 0, img.shape[1]
        msg.data = img.tobytes()
        self.img_pub.publish(msg)
        self.info.header.stamp = msg.header.stamp
        self.info_pub.publish(self.info)

    def _publish_clock(self, ns):
        if self.clock_pub is not None:
            self.clock_pub.publish(Clock(clock=TimeMsg(sec=ns // 1_000_000_000,
                                                       nanosec=ns % 1_000_000_000)))

    # ------------------------------------------------------------- the loop
    def integrate_to(self, t_end, camera_from=-math.inf):
        """Advance the crane to `t_end`, publishing joint states and frames on the way.

        Frames are rendered at multiples of the frame period from `camera_from` on.
        """
        js_period = 1.0 / self.p('joint_state_rate_hz')
        cam = self.renderer is not None and t_end >= camera_from
        frame_period = 1.0 / self.p('camera_rate_hz')
        while True:
            t = self.crane.state.t
            nxt = [t_end]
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
            executor.spin_once(timeout_sec=max(0.0, min(0.05, deadline - time.monotonic())))
        if self._changes == changes_before:
            self.get_logger().debug(f'no command change at event tick t={self.crane.state.t:.6f}')

    def run(self, executor):
        """Main loop: callbacks between ticks, integration between them."""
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
                executor.spin_once(timeout_sec=0.02)
                continue
            if self._barrier:
                self._barrier = False
                self.wait_for_change(executor, mark)
            t_tick, is_event = self._ticks.pop(0)
            self.integrate_to(t_tick, camera_from=self.schedule[1])
            self._publish_clock(tick_ns(t_tick, event=is_event))
            if is_event:
                self.wait_for_change(executor, self._changes)
            if not self._ticks:
                mark = self._changes     # the run is over: later changes are news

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
    return spin_node(CraneNode, args, run=CraneNode.run)


if __name__ == '__main__':
    sys.exit(main())
