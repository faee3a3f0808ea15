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
Two cranes on one ROS domain, each in its own namespace (``-r __ns:=/crane_k``).

Each crane is a shaper node and a simulated crane driven by its
``cmd_vel_shaped``; one is retuned, and each must keep its own shaper and
move only on its own commands.
"""
import os

from input_shaper_ros.node_processes import check_alive, log_tail, start_node, stop_nodes
from node_harness import active, make_twist
import pytest
from sensor_msgs.msg import JointState

FREQUENCY_HZ = 0.5           # both start with ZV at 0.5 Hz: its second impulse at 1 s
RETUNED_HZ = 1.0             # crane 2 is retuned: its second impulse at 0.5 s
SPEEDS = {1: 0.10, 2: 0.20}  # m/s, different so that crosstalk would show


def zv_times(frequency_hz):
    return [0.0, 0.5 / frequency_hz]


@pytest.mark.slow
def test_two_cranes_in_namespaces_are_shaped_and_retuned_independently(shaper_nodes, tmp_path):
    shapers, cranes, states = {}, {}, {}
    try:
        for k in SPEEDS:
            ns = f'/crane_{k}_{os.getpid()}'
            cranes[k] = start_node('crane_sim.crane_node', '-r', f'__ns:={ns}',
                                   '-r', 'cmd_vel:=cmd_vel_shaped',
                                   '-p', 'camera_enabled:=false',
                                   log=tmp_path / f'crane_{k}.log')
            shapers[k] = shaper_nodes.start(
                '-r', f'__ns:={ns}', '-r', f'/diagnostics:={ns}/diagnostics',
                '-p', 'shaper.method:=zv', '-p', f'shaper.frequency_hz:={FREQUENCY_HZ}',
                '-p', 'input_timeout_s:=0.0', ns=ns, log=f'shaper_{k}.log')
            states[k] = []
            shapers[k].client.node.create_subscription(JointState, 'joint_states',
                                                       states[k].append, 10)
        one, two = shapers[1].client, shapers[2].client

        # Retune crane 2 alone: crane 1's latched shaper stays as it was.
        assert two.set_parameters(shaper__frequency_hz=RETUNED_HZ)[0].successful
        two.spin_until(lambda: active(two)[0] == pytest.approx(zv_times(RETUNED_HZ)),
                       'crane 2 to latch its new shaper')
        one.executor.spin_once(timeout_sec=0.1)
        assert active(one)[0] == pytest.approx(zv_times(FREQUENCY_HZ))
        assert len(one.active) == 1

        # A velocity step on each crane's joint_command and cmd_vel: the
        # stamped joint output shows each crane's own impulse times.
        for k, node in shapers.items():
            step = JointState(name=['bridge'], velocity=[SPEEDS[k]])
            node.client.joints.clear()
            node.client.pub_joint.publish(step)
            node.client.pub_twist.publish(make_twist((SPEEDS[k], 0, 0, 0, 0, 0)))
        for k, node in shapers.items():
            c = node.client
            c.spin_until(lambda: c.joints and c.joints[-1].velocity[0] == SPEEDS[k],
                         f'crane {k} joint output to reach its step')
        for k, frequency_hz in ((1, FREQUENCY_HZ), (2, RETUNED_HZ)):
            outputs = [(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m.velocity[0])
                       for m in shapers[k].client.joints if m.velocity]
            start = next(t for t, v in outputs if v > 0.0)
            full = next(t for t, v in outputs if v == SPEEDS[k])
            assert {v for _, v in outputs} <= {0.0, SPEEDS[k] / 2, SPEEDS[k]}
            # The first output can come a little after the input's time, and
            # a tick can run late on a loaded machine (its stamp then is late
            # too): -0.1 / +0.25 s still keep the two cranes' 0.5 s apart.
            assert zv_times(frequency_hz)[1] - 0.1 <= full - start \
                <= zv_times(frequency_hz)[1] + 0.25

        # Each simulated crane runs at its own commanded speed, never the other's.
        for k, node in shapers.items():
            c = node.client
            c.spin_until(lambda: states[k] and abs(states[k][-1].velocity[0] - SPEEDS[k]) < 1e-3,
                         f'crane {k} to run at {SPEEDS[k]} m/s', timeout=30.0)
            check_alive([cranes[k]])
        # Crane 1 never ran at crane 2's speed (its PI servo overshoots a step by
        # some per cent; halfway to 0.2 m/s would be the other crane's command).
        assert max(abs(m.velocity[0]) for m in states[1]) < (SPEEDS[1] + SPEEDS[2]) / 2
    finally:
        codes = stop_nodes(list(cranes.values()))
    assert codes == [0] * len(cranes), {k: log_tail(tmp_path / f'crane_{k}.log') for k in cranes}
