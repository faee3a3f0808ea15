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
The shaper node managed: ``ros2 run input_shaper_ros managed_shaper_node``.

Node ``input_shaper``, the shaper node's parameters and topics, as a
lifecycle node (rclpy.lifecycle), driven by ``~/change_state``:

* configure: the parameters read and checked, the design worker started,
  the shaper designed, the topics made (a bad parameter file fails the
  transition with one line);
* activate: inputs taken, outputs on;
* deactivate: a shaped stop (velocities to zero through the shaper, played
  to the end at the output rate, positions held), then the outputs
  inactive: never an unshaped stop;
* cleanup, shutdown: the worker ended, the topics and services gone.

In ``inactive`` inputs give no output; ``/diagnostics`` goes on reporting.
"""
import sys
import time

from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.logging import LoggingSeverity

from . import shapers
from .command_stream import CommandStream, JointCommandStream
from .ros_main import keep_freed_memory, log_line, spin_node
from .shaper_node import ShaperNode

__all__ = ['ManagedShaperNode', 'main']

#: Longest a deactivation's shaped stop may play, s (a shaper lasts seconds).
STOP_LIMIT_S = 120.0
#: Deactivation's silence: every live velocity input stops at once.
_AT_ONCE = 1e-9


class ManagedShaperNode(ShaperNode, LifecycleNode):
    """The shaper node as a lifecycle node; see the module docstring."""

    def __init__(self, **kwargs):
        LifecycleNode.__init__(self, 'input_shaper', start_parameter_services=False, **kwargs)
        self._configured = False
        # rclpy's change_state raises for a transition the state does not have
        # (RCLError), which would end the executor's spin: every lifecycle
        # service answers instead (ChangeState: success false).
        for srv in (self._service_change_state, self._service_get_state,
                    self._service_get_available_states,
                    self._service_get_available_transitions, self._service_get_transition_graph):
            srv.callback = self._answering(srv.callback)

    def _answering(self, handler):
        def serve(request, response):
            try:
                return handler(request, response)
            except Exception as exc:
                log_line(self.get_logger(), LoggingSeverity.WARN,
                         f'lifecycle request refused: {type(exc).__name__}: {exc}')
                return type(response)()         # ChangeState: success false
        return serve

    def _transition(self, name, step):
        """Run `step`; a failure is logged in one line and fails the transition."""
        try:
            step()
            return TransitionCallbackReturn.SUCCESS
        except (ValueError, shapers.ShaperDesignError) as exc:
            log_line(self.get_logger(), LoggingSeverity.ERROR, f'{name} failed: {exc}')
            return TransitionCallbackReturn.FAILURE
        except Exception as exc:        # rclpy would return ERROR and say nothing
            log_line(self.get_logger(), LoggingSeverity.ERROR,
                     f'{name} failed: {type(exc).__name__}: {exc}')
            return TransitionCallbackReturn.ERROR

    def on_configure(self, state):
        def configure():
            self._worker = None
            try:
                self._setup(self.create_lifecycle_publisher)
            except Exception:
                if self._worker is not None:     # a bad QoS override comes after it started
                    self._worker.close()
                raise
            self._accepting = False
            self._configured = True
            self._params.start()
        return self._transition('configure', configure)

    def on_activate(self, state):
        def activate():
            with self._lock:            # from rest: the streams start afresh
                self._twist = CommandStream(self._shaper, 6)
                self._joints = JointCommandStream(self._shaper)
                self._twist_stamp = None
                self._trajectories.shaper.reset()
                self._epoch_ns = self._last_ns = None
            self._accepting = True
        result = self._transition('activate', activate)
        if result == TransitionCallbackReturn.SUCCESS:
            return LifecycleNode.on_activate(self, state)     # the publishers on
        return result

    def on_deactivate(self, state):
        result = self._transition('deactivate', self._shaped_stop)
        if result == TransitionCallbackReturn.SUCCESS:
            return LifecycleNode.on_deactivate(self, state)   # then the publishers off
        return result

    def on_cleanup(self, state):
        return self._transition('cleanup', self._end)

    def on_shutdown(self, state):
        return self._transition('shutdown', self._end)

    def on_error(self, state):
        return self._transition('error processing', self._end)

    def _shaped_stop(self):
        """
        Stop every stream through the shaper, publishing it to the end at the output rate.

        Played on the streams' own time (each sample one output period after
        the last, paced by the wall clock), so it ends whatever the node's
        clock does meanwhile (a stopped /clock included).
        """
        self._accepting = False
        period_ns = int(round(1e9 / self._settings.publish_rate_hz))
        with self._lock:
            ns = self._now()
        deadline = time.monotonic() + STOP_LIMIT_S
        timeout = _AT_ONCE
        while self._twist.active or (self._joints.stream is not None
                                     and self._joints.stream.active):
            if time.monotonic() > deadline:
                raise ValueError(f'the shaped stop did not end within {STOP_LIMIT_S:g} s')
            self._stream_tick(timeout, ns)
            timeout = _AT_ONCE
            ns += period_ns
            time.sleep(period_ns * 1e-9)
        with self._lock:                # the node's clock goes on from the stop's end
            self._last_ns = None

    def _end(self):
        """Cleanup and shutdown: the worker ended, topics, timers and services gone."""
        if self._configured:
            self._teardown(self.destroy_lifecycle_publisher)
            self._configured = False

    def close(self):
        if getattr(self, '_configured', False):
            super().close()


def main(args=None):
    """Entry point of ``ros2 run input_shaper_ros managed_shaper_node``."""
    sys.setswitchinterval(5e-4)
    keep_freed_memory()
    return spin_node(ManagedShaperNode, args, name='managed_shaper_node')


if __name__ == '__main__':
    sys.exit(main())
