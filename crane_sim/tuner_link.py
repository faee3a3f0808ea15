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
The ``shaper_tuner`` node on a rig: its process, and what a session reads of it.

The tuner joins the rig's namespace and clock; the rig's node follows its
``/diagnostics`` status and the shaper's parameter events, and runs the
sim in chunks, camera on, until the tuner has done what a move needs.
"""
import math

from input_shaper_ros.shaper_params import request_from_values
from input_shaper_ros.shapers import design
from input_shaper_ros.stamps import stamp_seconds
import numpy as np

from .analysis import ExperimentError

__all__ = ['TunerLink', 'run_chunk']

#: Sim time one :func:`run_chunk` runs by default, s.
CHUNK_S = 0.25


class TunerLink:
    """
    The ``shaper_tuner`` process on a rig, and what the session reads of it.

    Parameters
    ----------
    rig : crane_sim.rig.Rig
        Started; the tuner joins its namespace and clock, and is stopped
        with the rig's other processes.

    """

    def __init__(self, rig, timeout=60.0):
        from diagnostic_msgs.msg import DiagnosticArray
        from rcl_interfaces.msg import ParameterEvent
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import parameter_value_to_python
        from sensor_msgs.msg import JointState

        self.rig = rig
        rig.add_node('shaper_tuner', 'input_shaper_ros.tuner_node',
                     'use_sim_time:=true', 'target_node:=input_shaper', 'mode:=off',
                     remaps=[f'/diagnostics:={rig.ns}/diagnostics'])
        self.status = {}
        self.shaper = {}          # shaper.* parameters of input_shaper, from its events
        self._designed = (None, None)
        self._to_python = parameter_value_to_python
        node = rig.node
        node.create_subscription(DiagnosticArray, 'diagnostics', self._on_diag, 50)
        node.create_subscription(ParameterEvent, '/parameter_events', self._on_event, 100)
        node.create_subscription(JointState, 'joint_states', self._on_joint_states, 10)
        self.cable_length, self._length_stamp = None, -math.inf
        self.client = node.create_client(SetParameters, 'shaper_tuner/set_parameters')
        rig.wait(lambda: self.client.service_is_ready() and self.status.get(
            'shaper_frequency_hz', '') != '', 'the tuner to come up and see the shaper', timeout)
        self.mode = 'off'

    def _on_diag(self, msg):
        for st in msg.status:
            if st.name == 'shaper_tuner: tuner':
                self.status = {kv.key: kv.value for kv in st.values}

    def _on_joint_states(self, msg):
        if 'hoist' in msg.name:
            self.cable_length = float(msg.position[list(msg.name).index('hoist')])
            self._length_stamp = stamp_seconds(msg.header.stamp)

    def length_now(self):
        """Return the cable length (m) the crane reports at the rig's current sim time."""
        t = self.rig.t_clock
        self.rig.wait(lambda: self.cable_length is not None and self._length_stamp
                      >= t - 1.5 / self.rig.camera_rate_hz, 'the hoist length')
        return self.cable_length

    def _on_event(self, msg):
        if msg.node == f'{self.rig.ns}/input_shaper':
            for p in list(msg.new_parameters) + list(msg.changed_parameters):
                if p.name.startswith('shaper.'):
                    self.shaper[p.name] = self._to_python(p.value)

    def count(self, key):
        return int(self.status.get(key, 0))

    def set_mode(self, mode):
        if mode != self.mode:
            self.rig.set_parameters(self.client, {'mode': mode}, 'tuner mode')
            self.rig.wait(lambda: self.status.get('mode') == mode, f'tuner mode {mode}')
            self.mode = mode

    def frequency_hz(self):
        """Return the frequency the shaper node is set to now (as its parameter events say)."""
        self.rig.wait(lambda: 'shaper.frequency_hz' in self.shaper, "the shaper's frequency")
        return float(self.shaper['shaper.frequency_hz'])

    def settle(self, timeout=30.0):
        """
        Until no retune is in flight and the shaper's active impulses are its parameters'.

        Then they are the rig's planned shaper: the rig checks every move
        against the shaper it expects, and the tuner's retunes change it.
        """
        rig = self.rig
        rig.wait(lambda: self.status.get('retune_pending') == 'false' and self.count(
            'retunes_requested') == self.count('retunes_done') + self.count('retunes_failed'),
            "the tuner's retune", timeout)
        # The parameters' events and ~/active_shaper come on two topics, in either order.
        rig.wait(lambda: self._matches(rig.active), 'the retuned shaper on ~/active_shaper',
                 timeout)
        rig.planned = tuple(np.array(a) for a in rig.active)

    def _matches(self, active):
        key = tuple(sorted((k, str(v)) for k, v in self.shaper.items()
                           if k not in ('shaper.amplitudes', 'shaper.times')))
        if key != self._designed[0]:
            self._designed = (key, design(request_from_values(self.shaper)).times)
        expected = self._designed[1]
        return active is not None and len(active[0]) == len(expected) \
            and np.allclose(active[0], expected, rtol=0.0, atol=1e-9)

    def wait_seeing(self, max_sim_s=10.0):
        """
        Run the sim until the tuner has taken joint_states and tracked frames.

        Its coming up (service, diagnostics) says nothing of its own
        subscriptions: on a loaded machine they can match the crane's and the
        tracker's publishers after a first move, which it would then never see.
        """
        rig = self.rig
        t_end = rig.t_clock + max_sim_s
        while not (self.count('joint_states_received') and
                   self.count('payload_positions_received')):
            if rig.t_clock > t_end:
                raise ExperimentError(f'the tuner took no joint_states or no payload position in '
                                      f'{max_sim_s:g} s')
            run_chunk(rig)

    def run_until_record(self, records_before, max_sim_s=30.0):
        """Run the sim, camera on, until the tuner closes a record: (estimate or None, reason)."""
        rig = self.rig
        identified = self.count('identified')
        t_end = rig.t_clock + max_sim_s
        while self.count('records') <= records_before:
            if rig.t_clock > t_end:
                raise ExperimentError(f'the tuner closed no record in {max_sim_s:g} s')
            run_chunk(rig)
        # One diagnostics message carries the record count and its outcome.
        if self.count('identified') > identified:
            return float(self.status['last_estimate_hz']), ''
        return None, self.status.get('last_refusal', '')

    def run_until_quiet(self, quiet_s=0.6, max_sim_s=20.0):
        """Run the sim until no retune was requested for `quiet_s` and none is in flight."""
        rig = self.rig
        t_end = rig.t_clock + max_sim_s
        last, since = self.count('retunes_requested'), rig.t_clock
        while rig.t_clock - since < quiet_s or self.status.get('retune_pending') != 'false':
            if rig.t_clock > t_end:
                raise ExperimentError('the tuner kept retuning after the hoist')
            run_chunk(rig)
            if self.count('retunes_requested') != last:
                last, since = self.count('retunes_requested'), rig.t_clock
        self.settle()


def run_chunk(rig, duration=CHUNK_S):
    """Run the sim `duration` s with the camera on (every frame tracked)."""
    t0 = rig.t_clock
    rig.run_observed(t0, t0 + duration)
    rig.run_to_end(answer=False)
