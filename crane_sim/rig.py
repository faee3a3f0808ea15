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
The crane experiment's rig: the node processes and the rclpy node that drives them.

Everything is on topics, in separate processes, under simulated time::

    experiment --cmd_vel--> input_shaper --cmd_vel_shaped--> crane_sim
      (or --commands--> ... --commands_shaped-->, or --joint_trajectory--> ...
       --joint_trajectory_shaped-->: the rig's `interface`)
    crane_sim --camera/image_raw, joint_states (hoist)--> payload_tracker
    payload_tracker --payload/position--> experiment
    crane_sim --/clock--> all;  experiment --sim/schedule--> crane_sim

The crane steps time only as the rig schedules it, ticking the clock at the
exact impulse times (read from the shaper's ``~/active_shaper``) and waiting
there for the shaper's new output (see :mod:`crane_sim.simclock`). Between
runs the shaper is retuned through its ``set_parameters`` service, and the
crane is put back at rest with its ``~/reset`` service.

A node process that exits stops the experiment with an error that names
the node. Each move is run and checked by :mod:`crane_sim.moves`.
"""
import math
import os
import signal
import sys
import time

from input_shaper_ros.node_processes import (check_alive, cpu_seconds, NodeExited, start_node,
                                             stop_nodes)
from input_shaper_ros.shaper_params import NO_MODE2
from input_shaper_ros.shapers import ShaperDesignError
from input_shaper_ros.stamps import stamp_seconds
import numpy as np

from .analysis import (check_executed, ExperimentError, LENGTH_RANGE_M, MODE2_PREFIX,
                       MOVE_VELOCITY, NOW_TOLERANCE_S, planned_commands, planned_shaper)
from .dynamics import CraneParams
from .marker_scene import MARKER_SCENES
from .moves import checked_move, checked_trajectory_move, is_planned
from .simclock import report_sections
from .swing_gate import gate_for
from .trajectory_follower import AXES

__all__ = ['add_rig_options', 'INTERFACES', 'PROCESS_NAMES', 'Rig']

#: The node processes of a :class:`Rig`, in start order (the camera renders in crane_sim).
PROCESS_NAMES = ('crane_sim', 'payload_tracker', 'input_shaper')

#: In the lab and harsh scenes the trolley's camera sits this far beside the
#: suspension point (along +x, m): the rope shows as a line to the payload.
LAB_CAMERA_OFFSET_M = 0.1


PROBE_VELOCITY = 0.01      # m/s: the start-up probe's bridge step
PROBE_DISTANCE = 0.002     # m: the start-up probe's bridge move (trajectory interface)

#: How moves reach the crane: shaper input -> output topic, the crane's input remapped to it.
INTERFACES = {'cmd_vel': ('cmd_vel', 'cmd_vel_shaped'),
              'commands': ('commands', 'commands_shaped'),
              'trajectory': ('joint_trajectory', 'joint_trajectory_shaped')}


def add_rig_options(parser):
    """Add the command-line options of a :class:`Rig` (``--scene``, ``--interface``)."""
    parser.add_argument('--scene', choices=('clean', 'lab', 'harsh'), default='clean',
                        help="the camera's scene: clean (default, the paper's sweep), lab "
                             '(a marker on the payload through a real lens, 640x480 colour) '
                             'or harsh (lab with changing light, distractors, the hook across '
                             'the payload, dropped frames, stamp jitter)')
    parser.add_argument('--interface', choices=tuple(INTERFACES), default='cmd_vel',
                        help='how moves reach the crane: cmd_vel (a velocity step, Twist), '
                             'commands (the step as a forward_command_controller array) or '
                             'trajectory (a planned point-to-point JointTrajectory, shaped '
                             'whole); default cmd_vel')


class Rig:
    """
    Shaper node, crane (with camera) and tracker as processes, driven from here.

    Parameters
    ----------
    namespace : str
        Namespace of every node and topic (and of the clock), so that several
        rigs can share a ROS domain.
    camera_rate_hz : float
        Frames per second of simulated time.
    shaper_command : list of str or None
        Command line of the shaper node (``--ros-args`` are appended);
        default runs ``input_shaper_ros.shaper_node`` with this interpreter.
    log : callable
        Progress messages (stderr by default).
    chunk_frames : int
        Frames per measurement chunk (flow control: at most two chunks are in
        flight, well inside the camera publisher's reliable history of 200).
    record_truth : bool
        Also record ``joint_states`` (ground truth) and ``payload/swing``.
    record : str or path-like, optional
        Write every topic of the loop (:data:`crane_sim.recorder.LOOP_TOPICS`)
        to this ROS 2 bag (MCAP) while the rig runs.
    camera_seed : int
        Seed of the camera noise (the sweep is repeatable).
    rigging_length, hook_mass, payload_mass : float
        With `rigging_length` > 0 the crane is a double pendulum (cable to
        the hook, rigging to the payload, masses in kg); the tracker then
        also reports the hook, and :meth:`move` measures both modes.
    node_params : sequence of str
        ``name:=value`` settings given to every node process (after its own);
        a node ignores one it does not declare.
    scene : str
        The camera's scene: ``clean`` (the bright sphere), ``lab`` (a
        marker on the payload, a real lens) or ``harsh`` (lab with changing
        light, distractors, the hook across, dropped frames). In lab and
        harsh the camera sits :data:`LAB_CAMERA_OFFSET_M` beside the
        suspension point (the rope in view), and the tracker tracks the
        crane's marker (id 0) about that point and refuses outliers
        (:meth:`outlier_gate_rad`). See :mod:`crane_sim.camera_node`.
    interface : str
        How moves go through the shaper to the crane (:data:`INTERFACES`):
        ``cmd_vel`` (Twist), ``commands`` (Float64MultiArray in the crane's
        joint order, as a forward_command_controller) or ``trajectory``
        (JointTrajectory, as a joint_trajectory_controller: each move a
        planned point-to-point trajectory, see
        :func:`crane_sim.moves.checked_trajectory_move`).

    """

    def __init__(self, namespace=None, camera_rate_hz=30.0, shaper_command=None,
                 velocity=MOVE_VELOCITY, log=None, startup_timeout=30.0, chunk_frames=60,
                 record_truth=False, camera_seed=1, rigging_length=0.0,
                 hook_mass=CraneParams.hook_mass, payload_mass=CraneParams.payload_mass,
                 record=None, node_params=(), scene='clean', interface='cmd_vel'):
        if interface not in INTERFACES:
            raise ExperimentError(f"interface must be one of {', '.join(INTERFACES)}, "
                                  f'got {interface!r}')
        self.interface = interface
        self.ns = namespace or f'/crane_experiment_{os.getpid()}'
        self.camera_rate_hz = float(camera_rate_hz)
        self.velocity = float(velocity)
        self.log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
        self.shaper_command = shaper_command
        self.startup_timeout = startup_timeout
        self.chunk_frames = int(chunk_frames)
        self.record_truth = bool(record_truth)
        self.camera_seed = int(camera_seed)
        self.rigging_length = float(rigging_length)
        self.hook_mass, self.payload_mass = float(hook_mass), float(payload_mass)
        self._mode2_set = False   # whether the shaper node was last given a second factor
        self.record = record      # an .mcap path: every topic of the loop is recorded there
        self.node_params = tuple(node_params)
        self.scene = str(scene)
        self.recorder = None
        self.procs = []           # NodeProcess of each node (PROCESS_NAMES, then any added)
        self.node = None
        self.level = 0.0          # bridge velocity command held now
        self.bridge = (0.0, 0.0)  # bridge position, velocity at the crane's last report
        self._crane_set = {}      # crane parameters as last set
        self.frames_tracked = 0
        self.refused_moves = 0    # moves refused (and run again) so far

    # ------------------------------------------------------------ lifecycle
    def outlier_gate_rad(self):
        """
        Return the tracker's outlier gate for this rig, rad.

        The narrowest the true swing passes (:func:`crane_sim.swing_gate.gate_for`)
        at the rig's frame rate on the shortest cable it runs, a frame lost
        in between, when a move's velocity step starts: the servo's first
        acceleration is its gain times the step, within the axis limit.
        """
        crane = CraneParams()
        acceleration = min(crane.kp * abs(self.velocity), crane.accel_limit)
        return gate_for(self.camera_rate_hz, LENGTH_RANGE_M[0], acceleration)

    def ros_args(self, *params):
        """Return ``--ros-args`` putting a node in the rig's namespace and clock, `params` set."""
        args = ['--ros-args', '-r', f'__ns:={self.ns}', '-r', f'/clock:={self.ns}/clock',
                '--log-level', 'warn']
        for p in params + self.node_params:
            args += ['-p', p]
        return args

    def start(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.parameter import Parameter
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from geometry_msgs.msg import PointStamped, Twist
        from rcl_interfaces.srv import SetParameters
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64MultiArray
        from std_srvs.srv import Trigger
        from trajectory_msgs.msg import JointTrajectory

        topic_in, topic_out = INTERFACES[self.interface]
        lab = self.scene in MARKER_SCENES
        self.add_node('crane_sim', 'crane_sim.crane_node',
                      'publish_clock:=true', 'use_sim_time:=false', 'clock_rate_hz:=5.0',
                      f'camera_rate_hz:={self.camera_rate_hz}',
                      f'joint_state_rate_hz:={self.camera_rate_hz}',
                      f'camera_seed:={self.camera_seed}',
                      'max_step_s:=0.005', 'event_timeout_s:=1.0', 'image_qos:=reliable',
                      f'rigging_length_m:={self.rigging_length}',
                      f'hook_mass_kg:={self.hook_mass}', f'payload_mass_kg:={self.payload_mass}',
                      f'scene:={self.scene}',
                      *([f'camera_offset_m:={LAB_CAMERA_OFFSET_M}'] if lab else []),
                      remaps=[f'{topic_in}:={topic_out}'])
        # Lossless camera path: every frame of a move is measured. In the lab the
        # tracker reads the marker the crane's camera draws (its size and
        # dictionary are the defaults of both) and no other, about the
        # suspension point beside the camera.
        marker = ['target:=marker', 'marker_id:=0',
                  f'outlier_gate_rad:={self.outlier_gate_rad():.6f}',
                  f'suspension_point:=[{-LAB_CAMERA_OFFSET_M}, 0.0, 0.0]']
        self.add_node('payload_tracker', 'crane_sim.tracker_node',
                      'use_sim_time:=true', 'image_qos:=reliable',
                      f'payload_offset_m:={self.rigging_length}',
                      *(marker if lab else []))
        self.add_node('input_shaper', 'input_shaper_ros.shaper_node',
                      'use_sim_time:=true', 'publish_rate_hz:=1000.0', 'input_timeout_s:=1000.0',
                      # retunes happen with the velocity held between runs; the crane samples
                      # the command at impulse times only, so no smooth travel pulse may be added
                      'keep_travel:=false', *self._interface_params(),
                      command=self.shaper_command)

        if not rclpy.ok():
            rclpy.init(args=['--ros-args', '-r', f'/clock:={self.ns}/clock'])
            self._owns_rclpy = True
        else:
            self._owns_rclpy = False
        self._Parameter, self._Twist, self._F64 = Parameter, Twist, Float64MultiArray
        self._SetParameters, self._Trigger = SetParameters, Trigger
        node = Node('crane_experiment', namespace=self.ns,
                    parameter_overrides=[Parameter('use_sim_time', value=True)],
                    cli_args=['--ros-args', '-r', f'/clock:={self.ns}/clock'])
        self.node = node
        if self.record:
            from .recorder import LOOP_TOPICS, RELIABLE, SENSOR, TopicRecorder
            # The rig's camera path is reliable end to end: so is its recording.
            self.recorder = TopicRecorder(node, self.record, [
                (topic, kind_type, RELIABLE if kind == SENSOR else kind)
                for topic, kind_type, kind in LOOP_TOPICS])
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(node)
        self.t_clock = None
        self.shaped = []          # (wall arrival, (x, y, z)) of cmd_vel_shaped
        self._shaped_at_clock = -1
        self.samples = []         # (stamp s, x, y) from payload/position
        self.hook_samples = []    # (stamp s, x, y) from hook/position (double pendulum)
        self.truth = []           # (stamp s, hoist m, swing_x, swing_y) if record_truth
        self.swings = []          # (stamp s, swing_x, swing_y, distance) if record_truth
        self.active = None        # (times, amplitudes) of the shaper node
        self.planned = None       # (times, amplitudes) the last retune asked for
        self.reports = []         # the crane's sim/executed reports, as dicts
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(Clock, 'clock', self._on_clock, 10)
        node.create_subscription(Float64MultiArray, 'sim/executed', self._on_executed,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.trajectories = []    # joint_trajectory_shaped messages received
        if self.interface == 'cmd_vel':
            node.create_subscription(Twist, topic_out, self._on_shaped, 100)
            self.cmd_pub = node.create_publisher(Twist, topic_in, 10)
        elif self.interface == 'commands':
            node.create_subscription(Float64MultiArray, topic_out, self._on_commands_shaped, 100)
            self.cmd_pub = node.create_publisher(Float64MultiArray, topic_in, 10)
        else:
            node.create_subscription(JointTrajectory, topic_out, self.trajectories.append, 10)
            self.trajectory_pub = node.create_publisher(JointTrajectory, topic_in, 10)
            self.cmd_pub = None
        node.create_subscription(PointStamped, 'payload/position', self._on_position, reliable)
        node.create_subscription(PointStamped, 'hook/position', self._on_hook, reliable)
        if self.record_truth:
            from geometry_msgs.msg import Vector3Stamped
            from sensor_msgs.msg import JointState
            node.create_subscription(JointState, 'joint_states', self._on_truth, reliable)
            node.create_subscription(Vector3Stamped, 'payload/swing', self._on_swing, reliable)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(Float64MultiArray, 'input_shaper/active_shaper',
                                 self._on_active, latched)
        self.sched_pub = node.create_publisher(Float64MultiArray, 'sim/schedule', 10)
        self.shaper_params = node.create_client(SetParameters, 'input_shaper/set_parameters')
        self.crane_params = node.create_client(SetParameters, 'crane_sim/set_parameters')
        self.crane_reset = node.create_client(Trigger, 'crane_sim/reset')
        deadline = time.monotonic() + self.startup_timeout
        for client in (self.shaper_params, self.crane_params, self.crane_reset):
            while not client.service_is_ready():
                self.check_nodes()
                if time.monotonic() > deadline:
                    raise ExperimentError(f'timed out waiting for {client.srv_name}')
                self.executor.spin_once(timeout_sec=0.05)
        self.wait(lambda: (node.count_publishers('payload/position') > 0
                           and node.count_subscribers('camera/image_raw') > 0
                           and node.count_subscribers(topic_in) > 0
                           and node.count_publishers(topic_out) > 0),
                  'the tracker and shaper topics', self.startup_timeout)
        # The crane free-runs until its first schedule; hold it at its next tick.
        self.wait(lambda: self.t_clock is not None, 'the sim clock', self.startup_timeout)
        self.schedule(self.t_clock + 0.05)
        self.wait(lambda: self.active is not None, "the shaper's active_shaper",
                  self.startup_timeout)
        self.run_to_end()
        self._probe_camera_path(time.monotonic() + self.startup_timeout)
        if self.interface == 'trajectory':
            self._probe_trajectory_path(time.monotonic() + self.startup_timeout)
        else:
            self._probe_command_path(time.monotonic() + self.startup_timeout)
        return self

    def _probe_camera_path(self, deadline):
        """
        Run the camera until a frame comes back tracked: crane -> tracker -> us matched.

        Graph discovery seen from this node says nothing of whether the crane's
        image writer has matched the tracker's reader (or the tracker's writer
        ours); frames sent before that are lost, so measure only once one came through.
        """
        while True:
            t0 = self.t_clock
            n0 = len(self.samples)
            self.run_observed(t0, t0 + 3.0 / self.camera_rate_hz)     # three frames
            if len(self.samples) > n0:
                del self.samples[:]
                self.frames_tracked = 0
                return
            self.check_nodes()
            if time.monotonic() > deadline:
                raise ExperimentError('timed out waiting for the first tracked camera frame')

    def _probe_command_path(self, deadline):
        """
        Step the bridge command and back until the crane reports both as planned; then reset.

        As for the camera, graph counts say nothing of whether the crane's
        command reader has matched the shaper's writer: a command sent
        before that is lost, and the first move would be refused for it.
        """
        times, amps = self.active
        while True:
            why = ''
            for old, new in ((0.0, PROBE_VELOCITY), (PROBE_VELOCITY, 0.0)):
                t0 = self.t_clock
                del self.reports[:]
                planned = planned_commands(t0, amps, times, old, new)
                self.command(new, old + amps[0] * (new - old))
                events = [t for t, _ in planned]
                # Observed like a move: the camera runs whenever the crane does.
                self.run_observed(t0, t0 + times[-1] + 0.05, events=events)
                self.run_to_end()
                why = why or self.why_not_as_planned(planned, events, t0)
            self._end_probe()
            if not why:
                return
            self.check_nodes()
            if time.monotonic() > deadline:
                raise ExperimentError(f'the crane did not run the start-up probe: {why}')

    def _interface_params(self):
        """Return the shaper's settings for the interface: commands in the crane's joints."""
        if self.interface == 'commands':
            return [f"command_joints:=[{', '.join(AXES)}]", 'command_interface:=velocity']
        return []

    def _end_probe(self):
        """Reset the crane after a start-up probe and forget what the camera saw of it."""
        self.reset_crane()
        del self.samples[:], self.hook_samples[:]
        self.frames_tracked = 0

    def _probe_trajectory_path(self, deadline):
        """Send a small bridge move until the crane reports it followed to its end; reset."""
        while True:
            x0 = self.bridge[0]
            t0 = self.t_clock
            traj = self.send_trajectory(t0, [0.0, 0.2], [x0, x0 + PROBE_DISTANCE], [0.0, 0.0])
            self.run_observed(t0, t0 + traj + 1.5, events=[t0])
            self.run_to_end()
            self._end_probe()
            if abs(self.bridge[0] - (x0 + PROBE_DISTANCE)) < 1e-4:
                return
            self.check_nodes()
            if time.monotonic() > deadline:
                raise ExperimentError('the crane did not follow the start-up probe '
                                      f'trajectory: bridge at {self.bridge[0]:.6f} m, '
                                      f'not {x0 + PROBE_DISTANCE:.6f} m')

    def send_trajectory(self, t0, times, positions, velocities):
        """
        Send a bridge trajectory starting at sim time `t0`; return its shaped duration, s.

        `times` from `t0` (s), `positions` (m) and `velocities` (m/s) per
        point. Waits for the shaper's joint_trajectory_shaped (the crane
        takes the same message).
        """
        from builtin_interfaces.msg import Duration, Time
        from input_shaper_ros.stamps import make_stamp
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
        msg = JointTrajectory(joint_names=['bridge'])
        msg.header.stamp = make_stamp(Time, round(t0 * 1e9))
        msg.points = [JointTrajectoryPoint(positions=[float(p)], velocities=[float(v)],
                                           time_from_start=make_stamp(Duration, round(t * 1e9)))
                      for t, p, v in zip(times, positions, velocities)]
        n0 = len(self.trajectories)
        self.trajectory_pub.publish(msg)
        self.wait(lambda: len(self.trajectories) > n0, "the shaper's joint_trajectory_shaped")
        last = self.trajectories[-1].points[-1].time_from_start
        return last.sec + 1e-9 * last.nanosec

    def why_not_as_planned(self, planned, events, t0):
        """'' if the crane's reports since `t0` show the `planned` commands run, else why not."""
        return check_executed(planned, [row for r in self.reports for row in r['applied']],
                              [e for e in events if e > t0 + NOW_TOLERANCE_S],
                              [e for r in self.reports for e in r['events']],
                              [e for r in self.reports for e in r['late_events']])

    def add_node(self, name, module, *params, remaps=(), command=None):
        """
        Start node process `name` (``python -m module``, or `command`) in the rig's namespace.

        `params` are ``name:=value`` settings, `remaps` ``from:=to`` remappings.
        Its stdout is discarded, its stderr is ours; it is watched by
        :meth:`check_nodes` and stopped by :meth:`close`.
        """
        args = self.ros_args(*params)
        for remap in remaps:
            args += ['-r', remap]
        self.procs.append(start_node(module, *args, command=command, name=name, stderr=None))
        return self.procs[-1]

    def cpu_seconds(self):
        """CPU time (user + system, s) used so far by each node process and by this one."""
        out = {}
        for p in self.procs:
            try:
                out[p.name] = cpu_seconds(p.pid)
            except OSError:
                out[p.name] = float('nan')
        t = os.times()
        out['experiment'] = t.user + t.system
        return out

    def close(self):
        import rclpy
        if self.recorder is not None:
            self.recorder.close()
            self.log(f'recorded {sum(self.recorder.counts.values())} messages to '
                     f'{self.recorder.path}')
            self.recorder = None
        if self.node is not None:
            self.node.destroy_node()
            self.node = None
            if self._owns_rclpy:
                rclpy.try_shutdown()
        stop_nodes(self.procs, timeout=5.0, sig=signal.SIGTERM)
        self.procs = []

    def __enter__(self):
        try:
            return self.start()
        except BaseException:
            self.close()
            raise

    def __exit__(self, *exc):
        self.close()

    # ------------------------------------------------------------ callbacks
    def _on_clock(self, msg):
        t = stamp_seconds(msg.clock)
        if self.t_clock is None or t > self.t_clock:   # (a waiting crane re-sends its tick)
            self._shaped_at_clock = len(self.shaped)   # answers to this tick come after
        self.t_clock = t

    def _on_shaped(self, msg):
        self.shaped.append((time.monotonic(), (msg.linear.x, msg.linear.y, msg.linear.z)))

    def _on_position(self, msg):
        self.samples.append((stamp_seconds(msg.header.stamp), msg.point.x, msg.point.y))
        self.frames_tracked += 1

    def _on_hook(self, msg):
        self.hook_samples.append((stamp_seconds(msg.header.stamp), msg.point.x, msg.point.y))

    def _on_truth(self, msg):
        pos = dict(zip(msg.name, msg.position))
        self.truth.append((stamp_seconds(msg.header.stamp), pos['hoist'], pos['payload_swing_x'],
                           pos['payload_swing_y']))

    def _on_swing(self, msg):
        v = msg.vector
        self.swings.append((stamp_seconds(msg.header.stamp), v.x, v.y, v.z))

    def _on_commands_shaped(self, msg):
        self.shaped.append((time.monotonic(), tuple(msg.data[:3])))

    def _on_executed(self, msg):
        self.reports.append(report_sections(msg.layout.dim, msg.data))
        self.bridge = tuple(self.reports[-1]['bridge'])

    def _on_active(self, msg):
        data = list(msg.data)
        n = len(data) // 2
        self.active = (np.array(data[:n]), np.array(data[n:]))

    # -------------------------------------------------------------- helpers
    def check_nodes(self):
        """Raise a one-line ExperimentError naming a node process that has exited."""
        try:
            check_alive(self.procs)
        except NodeExited as exc:
            raise ExperimentError(f'{exc}; the experiment cannot go on') from None

    def wait(self, cond, what, timeout=10.0):
        """Spin until `cond()`; ExperimentError past `timeout` s or once a node has died."""
        deadline = time.monotonic() + timeout
        polled = time.monotonic()
        while not cond():
            now = time.monotonic()
            if now > deadline:
                self.check_nodes()
                raise ExperimentError(f'timed out waiting for {what}')
            if now - polled > 0.1:      # a dead node: say so now, not at the timeout
                self.check_nodes()
                polled = now
            self.executor.spin_once(timeout_sec=0.01)

    def _call(self, client, request, what, timeout=10.0):
        future = client.call_async(request)
        self.wait(future.done, what, timeout)
        return future.result()

    def set_parameters(self, client, values, what, timeout=60.0):
        req = self._SetParameters.Request()
        P = self._Parameter
        req.parameters = [(P(k, P.Type.DOUBLE_ARRAY, v) if isinstance(v, list)
                           else P(k, value=v)).to_parameter_msg() for k, v in values.items()]
        res = self._call(client, req, what, timeout)   # a design may take a while
        bad = [r.reason for r in res.results if not r.successful]
        if bad:
            raise ExperimentError(f'{what} refused: {bad[0]}')

    def schedule(self, run_until, camera_from=math.inf, events=()):
        self._run_until = float(run_until)
        msg = self._F64()
        msg.data = [float(run_until), float(camera_from)] + [float(e) for e in events]
        self.sched_pub.publish(msg)

    def run_to_end(self, timeout=60.0, answer=True):
        """Wait until the crane has ticked the schedule's last tick (and the shaper answered)."""
        target = self._run_until
        self.wait(lambda: self.t_clock is not None and self.t_clock >= target - 1e-6,
                  f'sim time {target:.3f} s', timeout)
        self.wait(lambda: any(abs(r['run_until'] - target) < 1e-9 for r in self.reports),
                  f"the crane's report of the run to {target:.3f} s", timeout)
        if not answer:
            return
        # The shaper's timer answers the last tick: after that it surely stamps
        # a new input with this time (bounded: it may have nothing due).
        deadline = time.monotonic() + 0.5
        while len(self.shaped) <= self._shaped_at_clock and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.005)
        # ... and a short quiet spell, so a late answer to an older tick was not it.
        quiet = time.monotonic() + 0.005
        while time.monotonic() < quiet:
            self.executor.spin_once(timeout_sec=0.002)

    def command(self, vx, expect):
        """Publish a bridge velocity step; wait for the shaper's pass-through, `expect`."""
        n0 = len(self.shaped)
        if self.interface == 'commands':
            self.cmd_pub.publish(self._F64(data=[float(vx), 0.0, 0.0]))
        else:
            msg = self._Twist()
            msg.linear.x = float(vx)
            self.cmd_pub.publish(msg)
        self.wait(lambda: any(abs(m[1][0] - expect) < 1e-9 for m in self.shaped[n0:]),
                  "the shaper's pass-through output")

    def configure(self, shaper_params, length, seed=None):
        """
        Retune the shaper (if `shaper_params`), set the crane's length (and seed), reset it.

        Crane parameters are sent only when they change: trials at one length
        differ by the camera noise, whose stream runs on from move to move.
        """
        if shaper_params:
            shaper_params = dict(shaper_params)
            mode2 = any(k.startswith(MODE2_PREFIX) for k in shaper_params)
            if self._mode2_set and not mode2:     # back to one mode: no second factor left
                shaper_params[MODE2_PREFIX + 'method'] = NO_MODE2
            # The node may design each parameter of a set in turn and publish
            # each result; the moves need the final one, whenever it comes.
            try:
                shaper = planned_shaper(shaper_params)
            except ShaperDesignError as exc:
                raise ExperimentError(f'shaper retune: {exc}') from None
            self.planned = (np.asarray(shaper.times, float), np.asarray(shaper.amplitudes, float))
            self.set_parameters(self.shaper_params, shaper_params, 'shaper retune')
            self._mode2_set = mode2
            self.wait(lambda: is_planned(self.active, self.planned),
                      'the retuned shaper on ~/active_shaper', 30.0)
        crane = {'cable_length_m': float(length)}
        if seed is not None:
            crane['camera_seed'] = int(seed)
        if crane != {k: self._crane_set.get(k) for k in crane}:
            self.set_parameters(self.crane_params, crane, 'crane settings')
            self._crane_set.update(crane)
        self.reset_crane()

    def reset_crane(self):
        """Payload at rest under the coasting trolley (the crane's ``~/reset``)."""
        res = self._call(self.crane_reset, self._Trigger.Request(), 'crane reset')
        if not res.success:
            raise ExperimentError(f'crane reset failed: {res.message}')
        del self.shaped[:]
        self._shaped_at_clock = -1      # (the last answer was already seen)

    def move(self, length, periods=1.5, whole=False):
        """
        One checked move with the planned shaper (:func:`crane_sim.moves.checked_move`).

        On the trajectory interface, a planned point-to-point move
        (:func:`crane_sim.moves.checked_trajectory_move`).
        """
        if self.interface == 'trajectory':
            return checked_trajectory_move(self, length, periods, whole)
        return checked_move(self, length, periods, whole)

    def run_observed(self, start, end, camera_from=None, events=()):
        """Run the sim from `start` to `end`, camera on from `camera_from`, all frames tracked."""
        camera_from = start if camera_from is None else camera_from
        # Chunks of frames with one chunk in flight: flow control, so frames
        # never outrun the camera publisher's reliable history (200) while the
        # tracker catches up; it then loses none.
        step = self.chunk_frames / self.camera_rate_hz
        ends = list(np.arange(camera_from + step, end - 1e-9, step)) + [end]
        prev = -math.inf
        for k, t in enumerate(ends):
            # Each event once: the first chunk also takes the barrier at `start`.
            self.schedule(t, camera_from=camera_from,
                          events=[e for e in events if prev < e <= t])
            prev = t
            self.run_to_end(answer=False)
            if k > 0 and ends[k - 1] >= camera_from:
                self._wait_frames(ends[k - 1])
        self._wait_frames(end)

    def drive(self, vx=0.0, hoist_rate=0.0, duration=1.0):
        """Command (bridge, hoist) velocities through the shaper and run `duration` s observed."""
        n0 = len(self.shaped)
        msg = self._Twist()
        msg.linear.x, msg.linear.z = float(vx), float(hoist_rate)
        self.cmd_pub.publish(msg)
        self.wait(lambda: len(self.shaped) > n0, "the shaper's output")
        self.level = float(vx)
        t0 = self.t_clock
        times = self.active[0]
        self.run_observed(t0, t0 + duration, events=[t0 + ti for ti in times])
        self.run_to_end(answer=True)

    def _wait_frames(self, until, timeout=3.0):
        """
        Until the tracker has reported the last frame at or before sim time `until`.

        Bounded, as it may miss a frame: gives up after `timeout` s in which no
        frame came, however long a loaded machine keeps it catching up (a
        double pendulum's frame costs the tracker ~20 ms: 3 s, not 1, on a
        machine ten times oversubscribed).
        """
        rate = self.camera_rate_hz
        last_frame = math.floor(until * rate + 1e-6) / rate
        deadline, seen = time.monotonic() + timeout, len(self.samples)
        while (not self.samples or self.samples[-1][0] < last_frame - 1e-6) \
                and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.005)
            if len(self.samples) > seen:
                deadline, seen = time.monotonic() + timeout, len(self.samples)
        if not self.samples or self.samples[-1][0] < last_frame - 1e-6:
            self.check_nodes()         # frames stopped: a dead tracker or crane, named
