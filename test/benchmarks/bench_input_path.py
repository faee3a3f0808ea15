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
The shaper node's CPU per input and its full garbage collections, against an older checkout.

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_input_path [--baseline OLD_CHECKOUT]
        [--inputs 3000] [--repeats 7]

Times, in one process per checkout (the same interpreter, one after the
other, so both see the same machine):

* ``CommandStream.input`` (the library: validation, the streaming shaper,
  the travel keeper) for a 6-channel Twist, UM-SI at 0.0001 Hz so only the
  first impulse is ever due, a retune every 1000 inputs;
* the node's ``cmd_vel`` callback called directly (``_on_cmd_vel``: the
  check, the library, the clamp and message, the publish, nobody
  subscribed), a real rclpy node, not spun;
* a full garbage collection (``gc.collect()``) in that process, with the
node made, before and after ``gc.freeze()`` (what the nodes do before they
spin: :func:`input_shaper_ros.ros_main.spin_node`).

Prints the median over the repeats (µs per input) and, with --baseline,
the baseline's and the ratio. Every input changes two channels, as the
latency benchmark's do (to k and k mod 1000: well inside the node's
command limit, so none is refused).
"""
import argparse
import gc
import json
import os
import pathlib
import statistics
import time

from benchmarks.checkouts import run_in_checkout

ROOT = pathlib.Path(__file__).resolve().parents[2]


def measure(inputs, repeats):
    """{name: [µs per input, per repeat]} for the importable package."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', '62')
    import rclpy
    from geometry_msgs.msg import Twist
    from input_shaper_ros import shapers
    from input_shaper_ros.command_stream import CommandStream
    from input_shaper_ros.shaper_node import ShaperNode
    um = shapers.design(shapers.DesignRequest('um_si', 0.0001, insensitivity=0.5))
    sna = shapers.design(shapers.DesignRequest('sna_si', 0.0001, insensitivity=0.5,
                                               negative_amplitude=0.5))
    out = {'library': [], 'callback': []}
    stream, t, k = CommandStream(um, 6), 0.0, 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inputs):
            k, t = k + 1, t + 0.001
            stream.input(t, (float(k), float(k % 1000), 0.0, 0.0, 0.0, 0.0))
            if k % 1000 == 0:
                stream.set_shaper(sna if k % 2000 else um, keep_travel=False)
        out['library'].append(1e6 * (time.perf_counter() - t0) / inputs)
    rclpy.init(args=['--ros-args', '-p', 'shaper.method:=um_si', '-p',
                     'shaper.insensitivity:=0.5', '-p', 'shaper.frequency_hz:=0.0001',
                     '-p', 'input_timeout_s:=0.0', '-p', 'keep_travel:=false',
                     '--log-level', 'warn'])
    node, msg = ShaperNode(), Twist()
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inputs):
            k += 1
            msg.linear.x, msg.linear.y = float(k), float(k % 1000)
            node._on_cmd_vel(msg)
        out['callback'].append(1e6 * (time.perf_counter() - t0) / inputs)
    out['full collection'] = [_collect_ms() for _ in range(repeats)]
    gc.freeze()         # as ros_main.spin_node does before spinning
    out['full collection, frozen'] = [_collect_ms() for _ in range(repeats)]
    refused = node._stats['cmd_vel_rejected']
    if refused:
        raise SystemExit(f'{refused} inputs refused: the figures would not be of the path')
    return out


def _collect_ms():
    """Milliseconds of one full garbage collection in this process."""
    t0 = time.perf_counter()
    gc.collect()
    return 1e3 * (time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    ap.add_argument('--baseline', help='an older checkout (its package is timed too)')
    ap.add_argument('--inputs', type=int, default=3000)
    ap.add_argument('--repeats', type=int, default=7)
    ap.add_argument('--json', action='store_true', help='(internal) print the figures as JSON')
    args = ap.parse_args()
    if args.json:
        print(json.dumps(measure(args.inputs, args.repeats)), flush=True)
        os._exit(0)     # the node's design worker and DDS threads: no orderly teardown needed

    def run(checkout):
        out = run_in_checkout(checkout, ['-m', __spec__.name, '--json', '--inputs',
                                         str(args.inputs), '--repeats', str(args.repeats)])
        return json.loads(out.strip().splitlines()[-1])

    now = run(ROOT)
    old = run(pathlib.Path(args.baseline).resolve()) if args.baseline else None
    print(f'CPU per input, warm, median of {args.repeats} x {args.inputs} inputs (µs); '
          f'a full garbage collection in that process, median of {args.repeats} (ms)')
    for name in now:
        line = f'  {name:23s} now {statistics.median(now[name]):7.2f}'
        if old:
            a, b = statistics.median(old[name]), statistics.median(now[name])
            line += f'   baseline {a:7.2f}   ratio now/baseline {b / a:.2f}'
        print(line)


if __name__ == '__main__':
    main()
