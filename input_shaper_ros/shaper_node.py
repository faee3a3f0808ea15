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
The real-time shaper node: ``ros2 run input_shaper_ros shaper_node``.

A thin rclpy adapter: parameters, topics, QoS, clock and threads. The
shaping is :mod:`input_shaper_ros.streaming`, the stream rules
:mod:`input_shaper_ros.command_stream`, the parameter rules and settings
:mod:`input_shaper_ros.shaper_params`, the design sets
:mod:`input_shaper_ros.design_queue` (on :mod:`input_shaper_ros.design_worker`),
the report :mod:`input_shaper_ros.shaper_diagnostics`, the trajectories
:mod:`input_shaper_ros.trajectory_channel`.

Two threads. The streams (inputs, output timer) run under rclpy's
EventsExecutor, whose per-callback cost is a third of the
SingleThreadedExecutor's (on ``use_sim_time`` under the latter, see
:meth:`ShaperNode.on_wall_clock`). The parameter services are served by
:class:`~input_shaper_ros.ros_main.ParameterHost` on a thread of their own:
``set_parameters`` and ``set_parameters_atomically`` are coroutines that
hand the design to a worker process and ``await`` it, so an optimisation
never holds the stream; the reply (accept, or refuse with the reason) goes
out when the design is done. A request is handled whole
(:func:`~input_shaper_ros.shaper_params.plan_request`): a plain
``set_parameters`` of several design parameters (``ros2 param load``) is
designed once and latched once, each invalid parameter refused with its
reason. Design sets are taken in order; one still waiting when a newer one
arrives is refused as superseded. The streams are guarded by one lock, held
for microseconds.
"""
import copy
import math
import sys
import threading

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist, TwistStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.logging import LoggingSeverity
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import InvalidQosOverridesError, QoSOverridingOptions
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory

from . import shapers
from .command_stream import (check_stamp, check_values, CommandStream, InputFault,
                             JointCommandStream)
from .design_queue import DesignQueue
from .design_worker import design_product, DesignWorker, one_line
from .ros_main import (as_parameter, declare_table, keep_freed_memory, log_line, ParameterHost,
                       spin_node, Throttled)
from .shaper_diagnostics import describe, diagnostics, Snapshot, stream_state, travel_debt
from .shaper_params import (AXES, check_parameter, check_request, DESIGN_KEYS, node_settings,
                            PARAMETERS, plan_request, shaper_request, START_ONLY, UnreadableValue,
                            USE_SIM_TIME, wants_design)
from .stamps import set_stamp, stamp_ns
from .trajectory_channel import TrajectoryChannel

DIAG_HZ = 10.0                  # /diagnostics reports a second
DIAG_PERIOD_NS = 95_000_000     # a tick's report: at 10 Hz and up, within the ticks' rounding
_OK, _WARN = DiagnosticStatus.OK, DiagnosticStatus.WARN
_INFO, _WARN_LOG = LoggingSeverity.INFO, LoggingSeverity.WARN
#: The bypass's shaper (``enabled`` false): the output is the input.
IDENTITY = shapers.Shaper([1.0], [0.0], 'identity')


class ShaperNode(Node):
    """
    Shapes ``cmd_vel`` and ``joint_command``; retunable through parameters.

    ``cmd_vel`` is a Twist, or with ``enable_stamped_cmd_vel`` (at start) a
    TwistStamped whose stamps follow the joint_command rules
    (:func:`~input_shaper_ros.command_stream.check_stamp`); ``cmd_vel_shaped``
    is then a TwistStamped too, carrying the input's ``frame_id`` and
    stamped with the node time at which the output was evaluated (the very
    clock reading the shaper used; ``joint_command_shaped`` likewise). The
    shaper status on ``/diagnostics`` gives, beside ``designs_accepted``,
    ``active_since``: the node time (``sec.nanosec``) at which the active
    shaper took over, read under the stream lock, so a retune is placed
    exactly between the two outputs it came between.
    """

    def __init__(self, **kwargs):
        super().__init__('input_shaper', start_parameter_services=False, **kwargs)
        self._setup(self.create_publisher)
        self._params.start()             # last: a request may come at once

    def _setup(self, create_output):
        """
        Make what the node runs by: parameters, design, worker, streams, topics, timers.

        `create_output` makes the publishers of the shaped commands (the
        managed node's are lifecycle publishers). Parameters declared before
        (a managed node configured again) keep their values. Raises
        ValueError or ShaperDesignError (one line) for a bad parameter file.
        """
        if self.has_parameter(PARAMETERS.rows[0].name):
            values = {p.name: self.get_parameter(p.name).value for p in PARAMETERS}
        else:
            values = declare_table(self, PARAMETERS, check=check_parameter)
        self._request = shaper_request(values)           # ShaperDesignError: bad config
        self._designed = design_product(self._request)   # a parameter file: one design
        self._settings = node_settings(values)
        # The active shaper: the designed one, or the bypass's identity.
        self._shaper = self._designed if self._settings.enabled else IDENTITY
        self._worker = DesignWorker(start_now=True)
        self._queue = DesignQueue(self._worker, self._new_future, self._report_due)
        self._lock = threading.Lock()                    # streams and counters
        self._ticked = threading.Condition()             # notified after each output tick
        self._ticks = self._aligned_at = 0               # ticks so far; at the last _after_tick
        self._internal = threading.local()               # the plan a service set carries
        self._epoch_ns = self._last_ns = None
        self._active_since_ns = self.get_clock().now().nanoseconds
        self._stats = {'cmd_vel_rejected': 0, 'joint_command_rejected': 0, 'clamped': 0,
                       'designs_accepted': 0, 'designs_refused': 0,
                       'joint_trajectory_rejected': 0, 'commands_rejected': 0}
        self._last_fault = self._design_error = ''
        self._diag_dirty = True
        self._twist = CommandStream(self._shaper, 6)
        self._joints = JointCommandStream(self._shaper)
        self._stamped = values['enable_stamped_cmd_vel']
        twist_type = TwistStamped if self._stamped else Twist
        self._twist_out = twist_type()
        self._twist_stamp = None        # stamp of the last stamped cmd_vel taken, s
        self._trajectories = TrajectoryChannel()
        # forward_command_controller's side: commands in these joints' order.
        self._command_joints = list(values['command_joints'])
        self._command_field = values['command_interface']

        self._accepting = True          # inputs taken and outputs published
        qos = QoSProfile(depth=10)
        # The command topics take QoS overrides from the parameter file
        # (qos_overrides./<topic>.publisher|subscription.reliability, ...).
        self._input_subscriptions = []
        pub = self._overridable(create_output)

        def sub(*args):
            self._input_subscriptions.append(self._overridable(self.create_subscription)(*args))
        self._pub_twist = pub(twist_type, 'cmd_vel_shaped', qos)
        self._pub_joints = pub(JointState, 'joint_command_shaped', qos)
        self._pub_active = self.create_publisher(
            Float64MultiArray, '~/active_shaper',
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', qos)
        # Deep enough that a descheduled node drops no command (a reliable
        # reader keeps only its depth; the oldest waiting input would go).
        inputs = QoSProfile(depth=values['input_queue_depth'])
        sub(twist_type, 'cmd_vel', self._on_cmd_vel, inputs)
        sub(JointState, 'joint_command', self._on_joint_command, inputs)
        self._pub_trajectory = pub(JointTrajectory, 'joint_trajectory_shaped', qos)
        sub(JointTrajectory, 'joint_trajectory', self._on_joint_trajectory, qos)
        self._pub_commands = None
        if self._command_joints:
            self._pub_commands = pub(Float64MultiArray, 'commands_shaped', qos)
            sub(Float64MultiArray, 'commands', self._on_commands, inputs)
        self._timer = self.create_timer(1.0 / self._settings.publish_rate_hz, self._tick)
        self._diag_timer_handle = self.create_timer(1.0 / DIAG_HZ, self._diag_timer)
        self._diag_count, self._diag_last_ns = 0, -math.inf
        # On the wall clock, the tick paces the services and the reports
        # (_after_tick, _diag_timer); on /clock the node time stands still
        # between the crane's steps, so neither waits for a tick there.
        self._paced = self.on_wall_clock()
        self._publish_active()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._params = ParameterHost(self, self._srv_set_parameters,
                                     self._srv_set_parameters_atomically)
        # ~/enable on the parameter services' thread, as every other parameter set.
        self._params.node.create_service(SetBool, f'{self.get_name()}/enable', self._srv_enable)
        self._throttled = Throttled(self.get_logger())
        bypassed = '' if self._settings.enabled else ' (bypassed: enabled is false)'
        self._log(_INFO, f'active shaper: {describe(self._designed)}{bypassed}')

    def _teardown(self, destroy_output):
        """
        Undo :meth:`_setup`: services, worker, topics and timers gone (parameters kept).

        `destroy_output` destroys what `create_output` made.
        """
        self._accepting = False
        self.remove_on_set_parameters_callback(self._on_set_parameters)
        self.close()
        for entity in self._input_subscriptions:
            self.destroy_subscription(entity)
        for entity in (self._pub_twist, self._pub_joints, self._pub_trajectory,
                       self._pub_commands):
            if entity is not None:
                destroy_output(entity)
        self.destroy_publisher(self._pub_active)
        self.destroy_publisher(self._pub_diag)
        for timer in (self._timer, self._diag_timer_handle):
            self.destroy_timer(timer)

    @staticmethod
    def _overridable(create):
        """
        Return `create` (publisher, subscription) taking QoS overrides of history, depth, ...

        rclpy writes the overrides into the profile it is given: each entity
        gets a copy. A bad override (an unknown reliability, say) is a bad
        parameter file: ValueError, one line.
        """
        def make(msg_type, topic, *args):
            args = [copy.copy(a) if isinstance(a, QoSProfile) else a for a in args]
            try:
                return create(msg_type, topic, *args,
                              qos_overriding_options=QoSOverridingOptions.with_default_policies())
            except (RuntimeError, InvalidQosOverridesError) as exc:
                if 'QoS override' not in str(exc):
                    raise
                raise ValueError(f'{topic}: {one_line(exc)}') from None
        return make

    # ----------------------------------------------------------- parameters
    def _values(self):
        names = DESIGN_KEYS + START_ONLY + (USE_SIM_TIME,)
        return {k: self.get_parameter(k).value for k in names}

    async def _srv_set_parameters(self, request, response):
        # The whole request at once (rclpy's handler sets one parameter at a
        # time): one design, one latched shaper, a result per parameter.
        response.results = await self._set(request.parameters, atomic=False)
        return response

    async def _srv_set_parameters_atomically(self, request, response):
        results = await self._set(request.parameters, atomic=True)
        response.result = next((r for r in results if not r.successful),
                               SetParametersResult(successful=True))
        return response

    async def _set(self, msgs, atomic):
        """Check the request; with a design, wait for its turn; plan it once, design, set."""
        self._after_tick()
        items = [_item(m) for m in msgs]
        checked = check_request(self._values(), items)
        turn = wants_design(items, checked, atomic)
        if turn and not await self._queue.turn():
            plan = plan_request(self._values(), items, atomic, checked)
            plan.refuse_design('superseded by a newer set_parameters request')
            return self._commit(plan, None)
        try:
            plan = plan_request(self._values(), items, atomic, checked)   # after earlier sets
            shaper = await self._design(plan) if plan.request is not None else None
            return self._commit(plan, shaper)
        finally:
            if turn:
                self._queue.release()

    async def _design(self, plan):
        try:
            timeout = plan.changes.get('design_timeout_s', self._settings.design_timeout_s)
            return await self._queue.design(plan.request, timeout)
        except shapers.ShaperDesignError as exc:
            plan.refuse_design(f'cannot design: {exc}')
            return None

    def _report_due(self):
        self._diag_dirty = True

    def _new_future(self):
        """Return an awaitable future on the services' executor (its callback wakes it)."""
        future = Future(executor=self._params.executor)
        future.add_done_callback(lambda _: None)
        return future

    def _commit(self, plan, shaper):
        """Set the plan's changes in one rclpy set (descriptors, callback, one event)."""
        if plan.changes:
            self._after_tick()
            params = [as_parameter(k, v, PARAMETERS[k].kind if k in PARAMETERS else None)
                      for k, v in plan.changes.items()]
            self._internal.plan = (plan, shaper, params)
            try:
                result = self.set_parameters_atomically(params)
            finally:
                self._internal.plan = None
            if not result.successful:
                plan.refuse_all(result.reason)
        self._report(plan, shaper)
        return [SetParametersResult(successful=r is None, reason=r or '') for r in plan.reasons]

    def _report(self, plan, shaper):
        """One log line per request; a refused design parameter goes to /diagnostics."""
        refused = plan.refusals
        design_refused = [r for n, r in refused if n in DESIGN_KEYS or plan.atomic]
        if design_refused and any(n in DESIGN_KEYS for n in plan.names):
            self._design_error = f'refused: {design_refused[0]}'
            self._stats['designs_refused'] += 1
            self._diag_dirty = True
        active = ''
        if shaper is not None:
            bypassed = '' if self._settings.enabled else ' (bypassed: enabled is false)'
            active = f'active shaper: {describe(self._designed)}{bypassed}'
        if refused:
            reasons = '; '.join(dict.fromkeys(r for _, r in refused))
            self._log(_WARN_LOG, f'refused {reasons}' + (f' | {active}' if active else ''))
        elif active:
            self._log(_INFO, active)

    def _after_tick(self):
        """
        Wait (on the services' thread) until just after the next output tick.

        The services' work holds Python's GIL while it runs, the stream's
        thread waits for it; begun right after a tick it is done before the
        next (a request's work is ~1 ms), so a retune delays no output. No
        wait if no tick has passed since the last one (the work goes on in
        the same gap). Only on the wall clock at output periods of 20 ms or
        less: the wait is at most one period.
        """
        period = 1.0 / self._settings.publish_rate_hz
        if self._paced and period <= 0.02:
            with self._ticked:
                if self._ticks != self._aligned_at:
                    self._ticked.wait(period + 0.005)
                self._aligned_at = self._ticks

    def _on_set_parameters(self, params):
        # Every set ends here, after rclpy's descriptor checks: from the
        # services with its plan designed (_set), or from code (planned and
        # designed now, blocking the caller). Never raises.
        try:
            prepared = getattr(self._internal, 'plan', None)
            if prepared is None:
                plan = plan_request(self._values(), [(p.name, p.value) for p in params], True)
                shaper = None
                if plan.request is not None:
                    try:
                        shaper = self._worker.design(plan.request,
                                                     self._settings.design_timeout_s)
                    except shapers.ShaperDesignError as exc:
                        plan.refuse_design(f'cannot design: {exc}')
                if plan.refusals:
                    return SetParametersResult(successful=False, reason=plan.refusals[0][1])
                self._apply(plan.changes, shaper, plan.request)
            else:
                plan, shaper, params = prepared
                self._apply(plan.changes, shaper, plan.request)
                if shaper is not None:
                    # Our own list, which rclpy stores and announces after this
                    # callback: the read-only parameters go out in the request's
                    # one parameter event.
                    params.extend(self._shown)
            return SetParametersResult(successful=True)
        except Exception as exc:
            return SetParametersResult(
                successful=False, reason=f'internal error: {type(exc).__name__}: {one_line(exc)}')

    def _apply(self, new, shaper, request):
        rate = self._settings.publish_rate_hz
        self._settings = node_settings(new, self._settings)
        if self._settings.publish_rate_hz != rate:
            self._timer.timer_period_ns = int(round(1e9 / self._settings.publish_rate_hz))
            self._timer.reset()     # else the EventsExecutor waits out the old period
        keep_travel = self._settings.keep_travel
        with self._lock:        # one snapshot: the shaper, its count and its start agree
            if shaper is not None:
                self._designed, self._request = shaper, request
                self._stats['designs_accepted'] += 1
            # A design, or the bypass switched: the streams retune.
            active = self._designed if self._settings.enabled else IDENTITY
            switched = active is not self._shaper
            if switched:
                # Between two stream events, in lock order: the clock read
                # here places the retune among the outputs' stamps.
                self._active_since_ns = self._now()
                self._twist.set_shaper(active, keep_travel)
                self._joints.set_shaper(active, keep_travel)
                self._shaper = active
        if shaper is not None:
            self._design_error = ''
        if switched:
            self._publish_active()

    def _publish_active(self):
        s = self._shaper
        n = len(s.times)
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label='row', size=2, stride=2 * n),
                          MultiArrayDimension(label='impulse', size=n, stride=n)]
        msg.data = [float(v) for v in s.times] + [float(v) for v in s.amplitudes]
        self._pub_active.publish(msg)
        # The read-only parameters that show it, straight into rclpy's store
        # (descriptor-read-only: no nested set, no callbacks).
        self._shown = [Parameter('shaper.amplitudes', Parameter.Type.DOUBLE_ARRAY, msg.data[n:]),
                       Parameter('shaper.times', Parameter.Type.DOUBLE_ARRAY, msg.data[:n])]
        for p in self._shown:
            self._parameters[p.name] = p
        self._diag_dirty = True

    def _log(self, severity, message):
        log_line(self.get_logger(), severity, message)

    def _srv_enable(self, request, response):
        """``~/enable``: set the parameter ``enabled`` (the same set, checks and event)."""
        try:
            self._after_tick()
            result = self.set_parameters([Parameter('enabled', value=bool(request.data))])[0]
            response.success = result.successful
            response.message = result.reason if not result.successful else (
                'shaping on' if request.data else 'bypass on: the identity shaper')
        except Exception as exc:            # answered whatever happens
            response.success = False
            response.message = f'internal error: {type(exc).__name__}: {one_line(exc)}'
        return response

    # --------------------------------------------------------------- inputs
    def _now(self):
        """Node time in ns (the clock's integer); resets streams on a jump back."""
        ns = self.get_clock().now().nanoseconds
        if self._epoch_ns is None:
            self._epoch_ns = ns
        if self._last_ns is not None and ns < self._last_ns:
            self._twist = CommandStream(self._shaper, 6)
            self._joints = JointCommandStream(self._shaper)
            self._twist_stamp = None
            self._trajectories.shaper.reset()
            self._epoch_ns = ns
            self._fault('clock', 'time jumped back; streams reset')
        self._last_ns = ns
        return ns

    def _seconds(self, ns):
        """Node time `ns` in the streams' seconds (since the first reading)."""
        return (ns - self._epoch_ns) * 1e-9

    def _stamp(self, header):
        """Return a header stamp in node seconds (as :meth:`_seconds`), None if unset (0)."""
        ns = stamp_ns(header.stamp)
        return None if ns == 0 else self._seconds(ns)

    def _on_cmd_vel(self, msg):
        if not self._accepting:
            return
        twist = msg.twist if self._stamped else msg
        u = (twist.linear.x, twist.linear.y, twist.linear.z,
             twist.angular.x, twist.angular.y, twist.angular.z)
        with self._lock:
            ns = self._now()
            t = self._seconds(ns)
            try:
                values = check_values(u, 'cmd_vel')
                if self._stamped:
                    stamp = self._stamp(msg.header)
                    check_stamp(stamp, self._twist_stamp, t, self._settings.input_timeout_s,
                                'cmd_vel')
                y = self._twist.input(t, values)
            except Exception as exc:        # refused (InputFault, ValueError); never raised
                return self._fault('cmd_vel', exc)
            if self._stamped:
                if stamp is not None:
                    self._twist_stamp = stamp
                self._twist_out.header.frame_id = msg.header.frame_id
            out = self._twist_msg(y, ns)
        self._pub_twist.publish(out)

    def _on_joint_command(self, msg):
        if not self._accepting:
            return
        with self._lock:
            ns = self._now()
            t = self._seconds(ns)
            stamp = self._stamp(msg.header)
            try:
                self._joints.check(msg.name, msg.position, msg.velocity, stamp, t,
                                   self._settings.input_timeout_s)
                self._check_command_joints(msg)
                y = self._joints.input(t, msg.name, msg.position, msg.velocity, stamp)
            except Exception as exc:        # refused (InputFault, ValueError); never raised
                return self._fault('joint_command', exc)
            out = self._joint_msg(y, ns)
        self._publish_joints(out)

    def _check_command_joints(self, msg):
        """With ``command_joints``, a joint_command must carry each, with the commanded field."""
        if not self._command_joints:
            return
        missing = [n for n in self._command_joints if n not in msg.name]
        if missing:
            raise InputFault(f'joint_command lacks command joint {missing[0]} '
                             f'(command_joints: {", ".join(self._command_joints)})')
        if not len(getattr(msg, self._command_field)):
            raise InputFault(f'joint_command has no {self._command_field} '
                             f'(command_interface {self._command_field})')

    def _on_commands(self, msg):
        if not self._accepting:
            return
        names, n = self._command_joints, len(self._command_joints)
        with self._lock:
            ns = self._now()
            t = self._seconds(ns)
            try:
                if len(msg.data) != n:
                    raise InputFault(f'commands has {len(msg.data)} values for {n} '
                                     f'command_joints ({", ".join(names)})')
                values = list(msg.data)
                position, velocity = ((values, []) if self._command_field == 'position'
                                      else ([], values))
                self._joints.check(names, position, velocity, None, t,
                                   self._settings.input_timeout_s)
                y = self._joints.input(t, names, position, velocity)
            except Exception as exc:        # refused (InputFault, ValueError); never raised
                return self._fault('commands', exc)
            out = self._joint_msg(y, ns)
        self._publish_joints(out)

    def _publish_joints(self, out):
        """Publish a shaped JointState, and its command_joints' field on commands_shaped."""
        self._pub_joints.publish(out)
        if self._pub_commands is not None:
            values = getattr(out, self._command_field)
            index = {name: k for k, name in enumerate(out.name)}
            self._pub_commands.publish(Float64MultiArray(
                data=[float(values[index[n]]) for n in self._command_joints]))

    def _on_joint_trajectory(self, msg):
        if not self._accepting:
            return
        with self._lock:        # the clock and the settings; the shaping needs no lock
            ns = self._now()
            shaper, settings = self._shaper, self._settings
        try:
            out, shaped = self._trajectories.take(msg, ns, shaper, settings.trajectory_sample_s,
                                                  settings.joint_limits)
        except Exception as exc:            # refused (TrajectoryError, ...); never raised
            with self._lock:
                return self._fault('joint_trajectory', exc)
        self._pub_trajectory.publish(out)
        self._log(_INFO, f'joint_trajectory shaped: {shaped.summary()}')
        self._diag_dirty = True

    def _tick(self):
        if self._accepting:
            ns = self._stream_tick(self._settings.input_timeout_s)
        else:                       # inactive (the managed node): only the reports go on
            with self._lock:
                ns = self._now()
        if self._paced:
            with self._ticked:
                self._ticks += 1
                self._ticked.notify_all()
        if self._paced and self._settings.publish_rate_hz >= DIAG_HZ \
                and ns - self._diag_last_ns >= DIAG_PERIOD_NS:
            self._diag_last_ns = ns
            self._diag_tick()

    def _stream_tick(self, timeout, ns=None):
        """
        Publish the streams' outputs at node time `ns` (now if None); return `ns`.

        A velocity input silent `timeout` seconds (0: never) is taken as zero
        (the managed node's deactivation: a tiny timeout stops at once).
        """
        with self._lock:
            ns = self._now() if ns is None else ns
            t = self._seconds(ns)
            y, stop1 = self._twist.tick(t, timeout)
            j, stop2 = self._joints.tick(t, timeout)
            twist = None if y is None else self._twist_msg(y, ns)
            joints = None if j is None else self._joint_msg(j, ns)
        if (stop1 or stop2) and timeout >= 1e-6:
            source = 'cmd_vel' if stop1 else 'joint_command'
            self._log(_INFO, f'{source} silent for {timeout:g} s: velocity to zero '
                             '(shaped stop), positions held')
            self._diag_dirty = True
        if twist is not None:
            self._pub_twist.publish(twist)
        if joints is not None:
            self._publish_joints(joints)
        return ns

    def _fault(self, source, exc):
        self._stats[f'{source}_rejected'] = self._stats.get(f'{source}_rejected', 0) + 1
        self._last_fault = f'{source}: {exc}'
        self._diag_dirty = True
        self._throttled.warn(source, f'refused {self._last_fault}')

    # --------------------------------------------------------------- output
    def _clamp(self, value, limit, what):
        if abs(value) <= limit:
            return value
        self._stats['clamped'] += 1
        self._diag_dirty = True
        self._throttled.warn(what, f'{what} clamped to {limit:g}')
        return math.copysign(limit, value)

    def _twist_msg(self, y, ns):
        """Return the Twist(Stamped) of output `y`, evaluated at node time `ns`."""
        limits = self._settings.velocity_limits
        v = [self._clamp(float(y[k]), limits[k], AXES[k]) for k in range(6)]
        msg = self._twist_out      # reused: publish() serialises it at once (stream thread)
        twist = msg.twist if self._stamped else msg
        if self._stamped:          # the frame is the last input's (set on input)
            set_stamp(msg.header.stamp, ns)
        twist.linear.x, twist.linear.y, twist.linear.z = v[:3]
        twist.angular.x, twist.angular.y, twist.angular.z = v[3:]
        return msg

    def _joint_msg(self, y, ns):
        names, pos, vel = y
        msg = JointState()
        set_stamp(msg.header.stamp, ns)
        msg.name = names
        msg.position = pos
        limit = self._settings.joint_velocity_limit
        msg.velocity = [self._clamp(v, limit, f'{n} velocity') for n, v in zip(names, vel)]
        return msg

    # ---------------------------------------------------------- diagnostics
    def _diag_timer(self):
        # On the wall clock from 10 Hz output up, an output tick reports,
        # right after its publish: a timer of its own would fall due with
        # every tenth tick (both start together) and delay it by ~0.5 ms.
        if not self._paced or self._settings.publish_rate_hz < DIAG_HZ:
            self._diag_tick()

    def _diag_tick(self):
        self._diag_count += 1
        if not self._diag_dirty and self._diag_count % 10:
            return                  # full report once a second, or at once on news
        self._diag_dirty = False
        settings = self._settings
        with self._lock:
            # One snapshot: the shaper, its count and its start agree.
            snap = Snapshot(
                shaper=self._shaper, request=self._request,
                active_since_ns=self._active_since_ns, stats=dict(self._stats),
                states=(stream_state(self._twist), stream_state(self._joints.stream)),
                debts=(travel_debt(self._twist), travel_debt(self._joints.stream)),
                fault=self._last_fault, design_error=self._design_error,
                designing=self._queue.designing, worker_pid=self._worker.pid,
                worker_restarts=self._worker.restarts, input_timeout_s=settings.input_timeout_s,
                publish_rate_hz=settings.publish_rate_hz, enabled=settings.enabled,
                trajectory=self._trajectories.figures())
            self._last_fault = ''
        # Named after the node as it runs (remapped too), so two shapers on
        # one robot report apart; hardware_id: the fully qualified name.
        name, hardware_id = self.get_name(), self.get_fully_qualified_name()
        msg = DiagnosticArray(status=[
            DiagnosticStatus(level=_WARN if st.warn else _OK, name=f'{name}: {st.name}',
                             hardware_id=hardware_id, message=st.message,
                             values=[KeyValue(key=k, value=v) for k, v in st.values])
            for st in diagnostics(snap)])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._pub_diag.publish(msg)

    def on_wall_clock(self):
        """
        Return True unless ``use_sim_time`` (then the SingleThreadedExecutor runs the node).

        rclpy 7.1.6's EventsExecutor can miss a /clock update and leave a
        sim-time timer asleep (seen in this package's tests).
        """
        return not self.get_parameter('use_sim_time').value

    def close(self):
        self._params.close()
        self._worker.close()


def _item(msg):
    """(name, value) of a parameter message; a type ROS does not define is refused later."""
    try:
        return msg.name, Parameter.from_parameter_msg(msg).value
    except ValueError:
        return msg.name, UnreadableValue(msg.value.type)


def main(args=None):
    """Entry point of ``ros2 run input_shaper_ros shaper_node``."""
    # The parameter thread and the design worker's reply thread hand the GIL
    # back to the stream within 0.5 ms (Python's default is 5 ms).
    sys.setswitchinterval(5e-4)
    keep_freed_memory()     # a shaped trajectory's numpy temporaries stay in the heap
    return spin_node(ShaperNode, args, config_errors=(shapers.ShaperDesignError, ValueError),
                     name='shaper_node', events_executor=ShaperNode.on_wall_clock)


if __name__ == '__main__':
    sys.exit(main())
