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
The self-tuning node: ``ros2 run input_shaper_ros shaper_tuner`` (node ``shaper_tuner``).

A thin rclpy adapter over :class:`input_shaper_ros.tuning.SelfTuner`: it
feeds the camera-measured swing and the axis motion in, and carries the
retunes out to the shaper node. All names are relative and remappable.

======  ==========================  ==============================  ==========================
dir     name                        type                            what
======  ==========================  ==============================  ==========================
in      ``payload/position``        geometry_msgs/PointStamped      payload from the tracker
                                                                    (camera frame: x bridge,
                                                                    y trolley, m)
in      ``joint_states``            sensor_msgs/JointState          bridge, trolley (m, m/s),
                                                                    hoist (cable length, m)
in      ``/parameter_events``       rcl_interfaces/ParameterEvent   the target's
                                                                    ``shaper.frequency_hz`` and
                                                                    ``shaper.damping_ratio``
out     ``~/estimate``              geometry_msgs/Vector3Stamped    each accepted estimate:
                                                                    x frequency (Hz), y damping
                                                                    ratio, z std of x (Hz);
                                                                    stamp = end of the record
out     ``/diagnostics``            diagnostic_msgs/DiagnosticArray state, last estimate or
                                                                    refusal, retunes, l0
client  ``<target>/set_parameters_atomically``, ``<target>/get_parameters``
======  ==========================  ==============================  ==========================

The payload *position* (displacement from the trolley, metres) is what the
identification models; ``payload/swing`` carries the same as angles.
Every sample is timed by its stamp, so ``use_sim_time`` and a paused
simulation need nothing special; diagnostics go out on the steady clock and
at once on every outcome. Callbacks never raise: a failure is logged,
counted on ``/diagnostics`` and changes nothing.
"""
import math
import sys

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, Vector3Stamped
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.srv import GetParameters, SetParametersAtomically
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from .ros_main import declare_table, refuse_invalid_sets, spin_node
from .stamps import make_stamp, seconds_ns, stamp_seconds
from .tuning import RecordOutcome, SelfTuner, settings_from_values, TUNER_PARAMETERS

_SHAPER_KEYS = ('shaper.frequency_hz', 'shaper.damping_ratio')
_OK, _WARN = DiagnosticStatus.OK, DiagnosticStatus.WARN


class ShaperTunerNode(Node):
    """Identifies the swing after each move and retunes the shaper node; see the module."""

    def __init__(self, **kwargs):
        super().__init__('shaper_tuner', **kwargs)
        values = declare_table(self, TUNER_PARAMETERS)              # ValueError: bad config
        self.tuner = SelfTuner(settings_from_values(values))
        target = values['target_node']
        if not target.startswith('/'):
            ns = self.get_namespace().rstrip('/')
            target = f'{ns}/{target}'
        self.target = target
        self.joints = (values['bridge_joint'], values['trolley_joint'], values['hoist_joint'])
        self.faults = {'bad_joint_states': 0, 'callback_errors': 0}
        # Taken so far, on /diagnostics: a caller can see the subscriptions matched.
        self.received = {'joint_states': 0, 'payload_positions': 0}
        self._last_fault = ''
        refuse_invalid_sets(self, TUNER_PARAMETERS, self.tuner.update_settings)

        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(PointStamped, 'payload/position', self._on_position, qos)
        self.create_subscription(JointState, 'joint_states', self._on_joint_states, qos)
        self.create_subscription(ParameterEvent, '/parameter_events', self._on_parameter_event,
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        self._pub_estimate = self.create_publisher(Vector3Stamped, '~/estimate', 10)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._set_client = self.create_client(SetParametersAtomically,
                                              f'{target}/set_parameters_atomically')
        self._get_client = self.create_client(GetParameters, f'{target}/get_parameters')
        self._asked_target = False
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # Steady clock: a paused simulation must not silence the diagnostics.
        self.create_timer(values['diagnostics_period_s'], self._publish_diagnostics,
                          clock=steady)
        self.create_timer(0.2, self._ask_target, clock=steady)
        self.get_logger().info(f'mode {values["mode"]}, retuning {target}')

    # ------------------------------------------------------------- helpers
    def _guard(self, what, fn, *args):
        """Run a callback body; an exception is logged and counted, never raised."""
        try:
            return fn(*args)
        except Exception as exc:           # noqa: BLE001 -- a callback must not raise
            self.faults['callback_errors'] += 1
            self._last_fault = f'{what}: {type(exc).__name__}: {exc}'
            self.get_logger().error(self._last_fault, throttle_duration_sec=2.0)
            return None

    def _handle(self, outcomes):
        for out in outcomes:
            if isinstance(out, RecordOutcome):
                self._report(out)
            else:
                self._retune(out)
        if outcomes:
            self._publish_diagnostics()

    def _report(self, out):
        if out.estimate is None:
            self.get_logger().info(f'move {out.start:.2f}-{out.end:.2f} s not identified: '
                                   f'{out.reason}')
            return
        est = out.estimate
        msg = Vector3Stamped()
        msg.header.stamp = self._time_msg(out.end)
        msg.header.frame_id = ''
        msg.vector.x, msg.vector.y, msg.vector.z = (est.frequency_hz, est.damping_ratio,
                                                    est.frequency_std_hz)
        self._pub_estimate.publish(msg)
        self.get_logger().info(f'move {out.start:.2f}-{out.end:.2f} s: {est.frequency_hz:.4f} '
                               f'+- {est.frequency_std_hz:.4f} Hz, damping '
                               f'{est.damping_ratio:.4f} +- {est.damping_std:.4f}')

    @staticmethod
    def _time_msg(t):
        return make_stamp(Time, seconds_ns(t))

    def _retune(self, req):
        if not self._set_client.service_is_ready():
            self.tuner.retune_done(False, f'{self.target} is not available')
            return
        msg = SetParametersAtomically.Request()
        msg.parameters = [Parameter(k, value=v).to_parameter_msg()
                          for k, v in req.parameters().items()]
        self.get_logger().info(f'retune {self.target}: {req.frequency_hz:.4f} Hz ({req.why})')
        future = self._set_client.call_async(msg)
        future.add_done_callback(lambda f: self._guard('retune reply', self._retune_reply, f))

    def _retune_reply(self, future):
        try:
            result = future.result().result
        except Exception as exc:           # noqa: BLE001 -- the call failed: a refusal
            self.tuner.retune_done(False, f'set_parameters_atomically failed: {exc}')
        else:
            self.tuner.retune_done(result.successful, result.reason)
            if not result.successful:
                self.get_logger().warn(f'{self.target} refused the retune: {result.reason}')
        self._publish_diagnostics()

    # ----------------------------------------------------------- callbacks
    def _on_position(self, msg):
        self._guard('payload/position', self._position, msg)

    def _position(self, msg):
        # NaN is kept: the record it falls in is then refused (never retunes).
        self.received['payload_positions'] += 1
        self.tuner.add_frame(stamp_seconds(msg.header.stamp), msg.point.x, msg.point.y)
        self._handle(self.tuner.step())

    def _on_joint_states(self, msg):
        self._guard('joint_states', self._joint_states, msg)

    def _joint_states(self, msg):
        names = list(msg.name)
        if not all(j in names for j in self.joints) or len(msg.position) != len(names) \
                or (len(msg.velocity) not in (0, len(names))):
            self.faults['bad_joint_states'] += 1
            self._last_fault = (f'joint_states without {", ".join(self.joints)} or with '
                                f'mismatched arrays')
            return
        self.received['joint_states'] += 1
        idx = [names.index(j) for j in self.joints]
        pos = [msg.position[i] for i in idx]
        vel = [msg.velocity[i] for i in idx[:2]] if msg.velocity else [math.nan, math.nan]
        self.tuner.add_axes(stamp_seconds(msg.header.stamp), pos[0], pos[1], pos[2], *vel)
        self._handle(self.tuner.step())

    def _on_parameter_event(self, msg):
        self._guard('parameter event', self._parameter_event, msg)

    def _parameter_event(self, msg):
        if msg.node != self.target:
            return
        values = {p.name: parameter_value_to_python(p.value)
                  for p in list(msg.new_parameters) + list(msg.changed_parameters)
                  if p.name in _SHAPER_KEYS}
        if values:
            self.tuner.set_shaper(values.get('shaper.frequency_hz'),
                                  values.get('shaper.damping_ratio'))

    def _ask_target(self):
        self._guard('get_parameters', self._ask)

    def _ask(self):
        """Until the target answers once: read its shaper's frequency and damping."""
        if self._asked_target or self.tuner.shaper is not None \
                or not self._get_client.service_is_ready():
            return
        self._asked_target = True
        future = self._get_client.call_async(GetParameters.Request(names=list(_SHAPER_KEYS)))
        future.add_done_callback(lambda f: self._guard('get_parameters reply', self._answer, f))

    def _answer(self, future):
        try:
            values = [parameter_value_to_python(v) for v in future.result().values]
        except Exception:                   # noqa: BLE001 -- ask again on the next tick
            self._asked_target = False
            return
        if len(values) == 2 and all(isinstance(v, float) for v in values) \
                and self.tuner.shaper is None:
            self.tuner.set_shaper(*values)

    # --------------------------------------------------------- diagnostics
    def _publish_diagnostics(self):
        self._guard('diagnostics', self._diagnostics)

    def _diagnostics(self):
        status = self.tuner.status()
        status.update({k: str(v) for k, v in self.faults.items()})
        status.update({f'{k}_received': str(v) for k, v in self.received.items()})
        status['last_fault'] = self._last_fault
        status['target_node'] = self.target
        problem = status['last_retune_error'] or self._last_fault
        if self.tuner.shaper is None:
            message = f'waiting for {self.target}'
        elif status['last_estimate_hz']:
            message = (f"{status['mode']}: estimate {float(status['last_estimate_hz']):.4f} Hz, "
                       f"shaper at {float(status['shaper_frequency_hz']):.4f} Hz")
        else:
            message = f"{status['mode']}: shaper at {float(status['shaper_frequency_hz']):.4f} Hz"
        st = DiagnosticStatus(level=_WARN if problem else _OK, name='shaper_tuner: tuner',
                              message=message, hardware_id=self.target,
                              values=[KeyValue(key=k, value=v) for k, v in status.items()])
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._pub_diag.publish(arr)


def main(args=None):
    """Run the tuner node; SIGINT and SIGTERM exit with status 0, a bad setting with 2."""
    return spin_node(ShaperTunerNode, args, name='shaper_tuner',
                     config_errors=(ValueError, ParameterException, NameValidationException))


if __name__ == '__main__':
    sys.exit(main())
