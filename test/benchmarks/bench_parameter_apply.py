#!/usr/bin/env python3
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
Benchmark the shaper node's parameter apply path against rclpy's own, in one run.

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_parameter_apply [--requests 400]

The CPU a request costs the node's process is what the output stream
competes with for the GIL. Measured from outside (``/proc/<pid>/stat``,
utime + stime over the requests, minus the same wall time idle), with the
round trip seen by the client:

* baseline: a plain rclpy node serving its parameters with rclpy's own
  services, one double parameter and an on-set callback that accepts;
* the shaper node, a closed-form retune of one design parameter
  (``shaper.method`` zv <-> zvd);
* the shaper node, one plain ``set_parameters`` of three design parameters
  (what ``ros2 param load`` sends), designed and latched once.
"""
import argparse
import pathlib
import sys
import tempfile
import time

from input_shaper_ros.node_processes import cpu_seconds, start_node as start_process, stop_node
from node_harness import Client, private_ns, start_node
import numpy as np

PLAIN = """
import rclpy
from rcl_interfaces.msg import SetParametersResult
rclpy.init()
node = rclpy.create_node('input_shaper')
node.declare_parameter('gain', 1.0)
node.add_on_set_parameters_callback(lambda ps: SetParametersResult(successful=True))
try:
    rclpy.spin(node)
except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
    pass
"""


def measure(client, pid, requests, values_of):
    for k in range(20):                                   # warm up
        client.set_parameters(**values_of(k))
    trips = []
    c0, t0 = cpu_seconds(pid), time.monotonic()
    for k in range(requests):
        start = time.perf_counter()
        results = client.set_parameters(**values_of(k))
        trips.append(time.perf_counter() - start)
        assert all(r.successful for r in results), results
    busy, wall = cpu_seconds(pid) - c0, time.monotonic() - t0
    i0 = cpu_seconds(pid)
    time.sleep(wall)                                      # the same wall time, idle
    idle = cpu_seconds(pid) - i0
    return 1e3 * (busy - idle) / requests, 1e3 * np.median(trips), 1e3 * np.percentile(trips, 99)


def main():
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--requests', type=int, default=400)
    args = parser.parse_args()
    rows = []
    log = pathlib.Path(tempfile.mkdtemp()) / 'node.log'
    for what in ('rclpy node, 1 parameter', 'shaper node, 1 design parameter',
                 'shaper node, 3 design parameters'):
        ns, remaps = private_ns()
        if what.startswith('rclpy'):
            proc = start_process('rclpy', *remaps, name='plain rclpy node',
                                 command=[sys.executable, '-c', PLAIN])
            values_of = (lambda k: {'gain': 1.0 + k % 2})
        else:
            proc = start_node(*remaps, '-p', 'input_timeout_s:=0.0', log=log)
            if '3' in what:
                values_of = (lambda k: {'shaper__method': 'zvd' if k % 2 else 'zv',
                                        'shaper__frequency_hz': 0.74 + 0.001 * (k % 7),
                                        'shaper__damping_ratio': 0.01 * (k % 3)})
            else:
                values_of = (lambda k: {'shaper__method': 'zvd' if k % 2 else 'zv'})
        client = Client(ns)
        try:
            client.spin_until(client.set_client.service_is_ready, 'the node', 60.0)
            rows.append((what, *measure(client, proc.pid, args.requests, values_of)))
        finally:
            client.close()
            stop_node(proc)
    print(f'{args.requests} requests each; CPU of the node process per request '
          '(idle-corrected), round trip at the client')
    print(f'{"":34s} {"CPU ms":>8s} {"p50 ms":>8s} {"p99 ms":>8s}')
    for what, cpu, p50, p99 in rows:
        print(f'{what:34s} {cpu:8.2f} {p50:8.2f} {p99:8.2f}')


if __name__ == '__main__':
    main()
