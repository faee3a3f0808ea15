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

"""The managed shaper node on topics, driven by its lifecycle services (wall clock)."""
import sys
import time

from input_shaper_ros.node_processes import is_running
from input_shaper_ros.shapers import design_shaper
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from node_harness import active, make_twist, node_status
import pytest

pytestmark = pytest.mark.ros

MANAGED = [sys.executable, '-m', 'input_shaper_ros.managed_shaper_node']
ZVD = design_shaper('zvd', 0.74)


class Lifecycle:
    """The node's ``~/change_state`` and ``~/get_state``, through the test's client."""

    def __init__(self, client):
        self.c = client
        self.change = client.node.create_client(ChangeState, f'{client.fqn}/change_state')
        self.get = client.node.create_client(GetState, f'{client.fqn}/get_state')
        self._until_answered()

    def _until_answered(self, deadline_s=60.0):
        """
        Ask get_state until an answer comes: the node's replies then reach us.

        A service seen as ready has matched our requests, not yet our reader
        of its replies: a reply sent before that is lost (Fast DDS gives up
        on it after a timeout), and a lost change_state reply could not be
        asked again. get_state can.
        """
        deadline = time.monotonic() + deadline_s
        while True:
            self.c.spin_until(self.get.service_is_ready, self.get.srv_name, deadline_s)
            future = self.get.call_async(GetState.Request())
            try:
                self.c.spin_until(future.done, self.get.srv_name, 5.0)
                return
            except AssertionError:
                if time.monotonic() > deadline:
                    raise

    def state(self):
        return self.c.call(self.get, GetState.Request()).current_state.label

    def go(self, transition):
        req = ChangeState.Request(transition=Transition(id=transition))
        return self.c.call(self.change, req, timeout=60.0).success


def speeds(client, start=0):
    return [m.linear.x for m in client.twists[start:]]


@pytest.mark.slow          # ~12 s: two shaped moves and stops on the wall clock
def test_the_managed_node_shapes_only_when_active_and_deactivation_is_a_shaped_stop(
        shaper_nodes):
    node = shaper_nodes.start('-p', 'shaper.method:=zvd', '-p', 'input_timeout_s:=0.0',
                              cmd=MANAGED, wait=False)
    c = node.client
    life = Lifecycle(c)
    assert life.state() == 'unconfigured'
    assert not c.active                                     # nothing designed yet
    assert life.go(Transition.TRANSITION_CONFIGURE) and life.state() == 'inactive'
    c.spin_until(lambda: node_status(c).get('design_worker_pid', 'None') != 'None',
                 'the design worker')
    worker = int(node_status(c)['design_worker_pid'])
    assert is_running(worker) and active(c)[1] == list(ZVD.amplitudes)
    c.spin_until(lambda: c.pub_twist.get_subscription_count() > 0
                 and c.node.count_publishers('cmd_vel_shaped') > 0, 'the topics')
    c.pub_twist.publish(make_twist([0.9, 0, 0, 0, 0, 0]))   # inactive: no output
    for speed in (0.4, 0.2):        # active twice, each time from rest
        assert life.go(Transition.TRANSITION_ACTIVATE) and life.state() == 'active'
        n = len(c.twists)
        c.pub_twist.publish(make_twist([speed, 0, 0, 0, 0, 0]))
        c.spin_until(lambda: len(c.twists) > n, 'the first output')
        # The first output is the first impulse of this input: nothing came before.
        assert speeds(c, n)[0] == speed * ZVD.amplitudes[0]
        c.spin_until(lambda: speeds(c)[-1] == pytest.approx(speed, abs=1e-12),
                     'the held speed', 10.0)
        m = len(c.twists)
        assert life.go(Transition.TRANSITION_DEACTIVATE)      # returns once the stop played
        assert life.state() == 'inactive'
        c.spin_until(lambda: speeds(c)[-1] == 0.0, 'the end of the stop')
        stop = speeds(c, m)
        # Shaped: ZVD's steps down from the speed (to 3/4, then 1/4 of it), never a jump
        # (the first samples may be the stream's last ones before the transition).
        levels = [speed * f for f in (1.0, 0.75, 0.25, 0.0)]
        steps = [min(range(4), key=lambda k: abs(v - levels[k])) for v in stop]
        assert all(abs(v - levels[k]) < 1e-12 for v, k in zip(stop, steps)), stop
        assert sorted(set(steps)) == [0, 1, 2, 3] or sorted(set(steps)) == [1, 2, 3], stop
        assert steps == sorted(steps) and stop[-1] == 0.0, stop
        c.pub_twist.publish(make_twist([0.7, 0, 0, 0, 0, 0]))   # inactive again: dropped
    assert life.go(Transition.TRANSITION_CLEANUP) and life.state() == 'unconfigured'
    c.spin_until(lambda: not is_running(worker), 'the worker to end')
    c.spin_until(lambda: not c.node.count_publishers('cmd_vel_shaped'), 'the topics to go')
    assert life.go(Transition.TRANSITION_CONFIGURE) and life.state() == 'inactive'
    assert c.get_parameter('shaper.method') == 'zvd'            # configured again as set
    c.spin_until(lambda: node_status(c).get('design_worker_pid', 'None') not in (
        'None', str(worker)), 'the new design worker')
    worker = int(node_status(c)['design_worker_pid'])
    assert life.go(Transition.TRANSITION_INACTIVE_SHUTDOWN) and life.state() == 'finalized'
    c.spin_until(lambda: not is_running(worker), 'the worker to end')
    assert node.proc.poll() is None                  # up until told to stop (teardown: SIGINT)


def test_a_bad_parameter_file_fails_the_configure_transition_with_one_line(shaper_nodes):
    node = shaper_nodes.start('-p', 'shaper.vtol:=2.0', cmd=MANAGED, wait=False)
    life = Lifecycle(node.client)
    assert not life.go(Transition.TRANSITION_CONFIGURE)
    assert life.state() == 'unconfigured'
    lines = [line for line in node.log.read_text().splitlines() if 'configure failed' in line]
    assert len(lines) == 1 and 'shaper.vtol' in lines[0], lines


@pytest.mark.slow
def test_fuzz_transitions_in_any_order_are_answered_and_never_shape_wrong(shaper_nodes):
    import math

    import numpy as np

    rng = np.random.default_rng(20261221)
    node = shaper_nodes.start('-p', 'shaper.method:=zv', '-p', 'input_timeout_s:=0.2',
                              cmd=MANAGED, wait=False)
    c = node.client
    life = Lifecycle(c)
    labels = {'unconfigured', 'inactive', 'active', 'finalized'}
    ids = [Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_CLEANUP,
           Transition.TRANSITION_ACTIVATE, Transition.TRANSITION_DEACTIVATE,
           Transition.TRANSITION_UNCONFIGURED_SHUTDOWN, Transition.TRANSITION_INACTIVE_SHUTDOWN,
           Transition.TRANSITION_ACTIVE_SHUTDOWN, 99]
    answered = 0
    for k in range(60):
        if rng.random() < 0.4:
            c.pub_twist.publish(make_twist([float(rng.uniform(0, 0.5)), 0, 0, 0, 0, 0]))
        transition = int(rng.choice(ids[:4] if k < 50 else ids))    # shutdown near the end
        life.go(transition)                                          # answered, either way
        answered += 1
        assert life.state() in labels
        c.executor.spin_once(timeout_sec=0.01)
    assert answered == 60 and node.proc.poll() is None
    assert all(math.isfinite(v) and -1e-12 <= v <= 0.5 for v in speeds(c))
    if life.state() != 'finalized':     # still usable: configured and active, it shapes
        for t in (Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE):
            life.go(t)
        assert life.state() == 'active'
        n = len(c.twists)
        c.pub_twist.publish(make_twist([0.3, 0, 0, 0, 0, 0]))
        c.spin_until(lambda: len(c.twists) > n, 'an output')
        assert speeds(c, n)[0] == pytest.approx(0.15, abs=1e-12)
