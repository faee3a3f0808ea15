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
Faults: the design worker dies, the shaper node is killed and restarted.

Real processes, real signals: the design worker's pid comes from the node's
/diagnostics, and is checked to be the node's child in /proc.
"""
import os
import signal
import time

from input_shaper_ros.node_processes import parent_pid
from input_shaper_ros.shapers import design_shaper
from node_harness import active, make_twist, node_status, private_ns
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
import yaml

pytestmark = pytest.mark.ros


def worker_pid(client, not_in=()):
    client.spin_until(lambda: node_status(client).get('design_worker_pid', 'None') != 'None'
                      and int(node_status(client)['design_worker_pid']) not in not_in,
                      'a (new) design worker on /diagnostics', 60.0)
    return int(node_status(client)['design_worker_pid'])


def test_a_killed_design_worker_refuses_the_design_in_flight_and_is_restarted(shaper_nodes):
    node = shaper_nodes.start('-p', 'shaper.method:=zvd', '-p', 'input_timeout_s:=0.0',
                              '-p', 'publish_rate_hz:=100.0')
    client, proc = node.client, node.proc
    first = worker_pid(client)
    assert parent_pid(first) == proc.pid                # the node's own child
    before = active(client)
    client.pub_twist.publish(make_twist([0.4, 0, 0, 0, 0, 0]))   # streams from now on
    client.spin_until(lambda: client.twists, 'the stream')
    # A design of seconds (a numerical optimisation in the worker) ...
    req = SetParameters.Request(parameters=[
        Parameter(k, value=v).to_parameter_msg()
        for k, v in (('shaper.method', 'um_si'), ('shaper.vtol', 0.01),
                     ('shaper.insensitivity', 0.8))])
    future = client.set_client.call_async(req)
    client.spin_until(lambda: node_status(client).get('designing') == 'um_si',
                      'the design in flight')
    # ... whose worker is killed.
    n_out, t_kill = len(client.twists), time.monotonic()
    os.kill(first, signal.SIGKILL)
    client.spin_until(future.done, 'the answer')
    results = future.result().results
    assert [r.successful for r in results] == [False] * 3
    assert all('died' in r.reason and '\n' not in r.reason for r in results), results
    # The stream never stopped: 100 Hz on through the fault.
    client.spin_until(lambda: time.monotonic() > t_kill + 1.0, 'a second of stream')
    assert len(client.twists) - n_out >= 50
    assert active(client) == before
    got = client.get_parameters(['shaper.method', 'shaper.vtol'])
    assert got == {'shaper.method': 'zvd', 'shaper.vtol': 0.05}
    # A new worker, and the next design succeeds in it.
    second = worker_pid(client, not_in=(first,))
    assert parent_pid(second) == proc.pid
    client.spin_until(lambda: parent_pid(first) is None, 'the killed worker reaped')
    n_active = len(client.active)
    assert all(r.successful for r in client.set_parameters(shaper__method='um_zv'))
    client.spin_until(lambda: len(client.active) > n_active, 'the UM-ZV shaper')
    np.testing.assert_allclose(active(client)[1], [1.0, -1.0, 1.0], atol=1e-9)
    assert int(node_status(client)['design_worker_restarts']) >= 1
    # Killed while idle: replaced without waiting for a design.
    os.kill(second, signal.SIGKILL)
    third = worker_pid(client, not_in=(first, second))
    assert parent_pid(third) == proc.pid
    n_active = len(client.active)
    assert all(r.successful for r in client.set_parameters(shaper__method='um_zvd'))
    client.spin_until(lambda: len(client.active) > n_active, 'the UM-ZVD shaper')
    np.testing.assert_allclose(active(client)[0], design_shaper('um_zvd').times, atol=1e-9)


@pytest.mark.slow
def test_a_killed_node_comes_back_with_its_configured_shaper_and_parameters(
        shaper_nodes, tmp_path):
    ns, remaps = private_ns()
    params = tmp_path / 'crane.yaml'
    design = {'method': 'sna_zvd', 'frequency_hz': 0.8, 'negative_amplitude': 0.25}
    params.write_text(yaml.safe_dump({f'{ns}/input_shaper': {'ros__parameters': {
        'shaper': design, 'publish_rate_hz': 200.0, 'input_timeout_s': 0.7}}}))
    names = ['shaper.method', 'shaper.frequency_hz', 'shaper.negative_amplitude',
             'publish_rate_hz', 'input_timeout_s']
    expected = {'shaper.method': 'sna_zvd', 'shaper.frequency_hz': 0.8,
                'shaper.negative_amplitude': 0.25, 'publish_rate_hz': 200.0,
                'input_timeout_s': 0.7}
    seen = []
    for run in range(2):
        node = shaper_nodes.start(*remaps, '--params-file', str(params), ns=ns,
                                  log=f'node{run}.log')
        client = node.client                   # a late joiner each time
        worker = worker_pid(client)
        seen.append((active(client), client.get_parameters(names)))
        assert seen[-1][1] == expected
        # The file is one design at start: one shaper, one log line.
        assert node.log.read_text().count('active shaper:') == 1, node.log.read_text()
        if run == 0:
            # A retune at run time does not outlive the process.
            n_active = len(client.active)
            assert all(r.successful for r in client.set_parameters(shaper__method='zvd'))
            client.spin_until(lambda: len(client.active) > n_active, 'the ZVD shaper')
            node.kill()                        # kill -9
            # Its design worker does not outlive it either.
            client.spin_until(lambda: parent_pid(worker) is None, 'the orphaned worker gone')
    assert seen[0] == seen[1]
    times, amps = seen[1][0]
    ref = design_shaper(**design)
    np.testing.assert_allclose(times, ref.times, atol=1e-9)
    np.testing.assert_allclose(amps, ref.amplitudes, atol=1e-9)
