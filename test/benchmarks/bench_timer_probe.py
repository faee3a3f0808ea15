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
What delays the shaper node's output timer: its ticks, timed inside the node.

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_timer_probe [--rate 500] [--seconds 20]
        [--switch-interval 5e-4] [--no-redesign]

Runs the real ShaperNode in this process, spun as ``shaper_node`` spins it
(EventsExecutor, parameter services on their own thread, design worker
process), with a stream active and the harness' redesigner asking
for a UM-SI / SNA-SI design every second from another process. The node's
callbacks are timed where they run (a wrapper records start and end on the
monotonic clock; nothing else changes). Prints:

* |interval - period| between output ticks, p50 / p90 / p99, for the ticks
  whose interval met parameter-thread work (a set-parameters callback
  ending within 2 ms before or during it) and for the others;
* how long each callback ran, and on which thread.

The outside view (against a plain rclpy timer, through DDS) is
bench_shaper_node.py's jitter phase; this one says which work a late tick
waited for.
"""
import argparse
import json
import os
import sys
import threading
import time

from benchmarks.bench_shaper_node import REDESIGNS
from benchmarks.harness import bench_env, role_command, start, stop

TIMED = ('_tick', '_diag_tick', '_on_cmd_vel', '_on_set_parameters', '_apply',
         '_publish_active')
LOG = []       # (callback, start ns, end ns, thread name)


def timed(name, method):
    def wrapper(self, *args, **kwargs):
        t0 = time.monotonic_ns()
        try:
            return method(self, *args, **kwargs)
        finally:
            LOG.append((name, t0, time.monotonic_ns(), threading.current_thread().name))
    return wrapper


def instrumented_node_module():
    """
    Return input_shaper_ros.shaper_node with TIMED's methods timed.

    Timed here only, not in the design worker, which imports this file afresh.
    """
    from input_shaper_ros import shaper_node
    for name in TIMED:
        setattr(shaper_node.ShaperNode, name, timed(name, getattr(shaper_node.ShaperNode, name)))
    return shaper_node


def run(args):
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions
    from rclpy.task import Future
    shaper_node = instrumented_node_module()
    sys.setswitchinterval(args.switch_interval)
    rclpy.init(args=['--ros-args', '-p', f'publish_rate_hz:={args.rate}',
                     '-p', 'shaper.method:=um_si', '-p', 'shaper.insensitivity:=0.5',
                     '-p', 'shaper.frequency_hz:=0.001', '-p', 'input_timeout_s:=0.0',
                     '-p', 'keep_travel:=false'],
               signal_handler_options=SignalHandlerOptions.NO)
    node = shaper_node.ShaperNode()
    node._on_cmd_vel(Twist())            # an active stream: every tick publishes
    redesigner = None
    if not args.no_redesign:
        env = bench_env(63)         # the domain and the log folder main() chose
        redesigner = start(role_command('benchmarks.harness', 'redesigner', '--designs',
                                        json.dumps(REDESIGNS['um_si']), '--out', os.devnull),
                           env)
    executor = EventsExecutor()
    executor.add_node(node)
    never = Future()
    end = time.monotonic() + args.seconds
    try:
        while time.monotonic() < end:
            executor.spin_until_future_complete(never, timeout_sec=0.25)
    finally:
        if redesigner is not None:
            stop([redesigner])
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()


def report(args):
    import numpy as np
    period = 1e9 / args.rate
    ticks = np.array([s for n, s, _, _ in LOG if n == '_tick'])
    work = np.array([(s, e) for n, s, e, th in LOG
                     if n == '_on_set_parameters' and th != 'MainThread']).reshape(-1, 2)
    near, other = [], []
    for lo, hi in zip(ticks[:-1], ticks[1:]):
        hit = bool(np.any((work[:, 0] < hi) & (work[:, 1] > lo - 2e6))) if len(work) else False
        (near if hit else other).append(abs(hi - lo - period) * 1e-6)
    print(f'\noutput timer at {args.rate:g} Hz for {args.seconds:g} s, switch interval '
          f'{args.switch_interval:g} s, redesign every 1 s: {not args.no_redesign}; load '
          f'average {os.getloadavg()[0]:.1f} ({os.cpu_count()} CPUs)')
    print(f'  {"|interval - period| (ms)":40s} {"ticks":>6s} {"p50":>7s} {"p90":>7s} '
          f'{"p99":>7s} {"max":>7s}')
    for name, xs in (('met parameter-thread work', near), ('the others', other)):
        if xs:
            print(f'  {name:40s} {len(xs):6d} {np.percentile(xs, 50):7.3f} '
                  f'{np.percentile(xs, 90):7.3f} {np.percentile(xs, 99):7.3f} {max(xs):7.3f}')
    print(f'\n  {"callback (ms)":40s} {"calls":>6s} {"p50":>7s} {"p90":>7s} {"p99":>7s} '
          f'{"max":>7s}')
    runs = {}
    for n, s, e, th in LOG:
        runs.setdefault((n, th), []).append((e - s) * 1e-6)
    for (n, th), xs in sorted(runs.items()):
        print(f'  {n + " (" + th + ")":40s} {len(xs):6d} {np.percentile(xs, 50):7.3f} '
              f'{np.percentile(xs, 90):7.3f} {np.percentile(xs, 99):7.3f} {max(xs):7.3f}')


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    ap.add_argument('--rate', type=float, default=500.0, help='publish_rate_hz')
    ap.add_argument('--seconds', type=float, default=20.0)
    ap.add_argument('--switch-interval', type=float, default=5e-4,
                    help="Python's GIL switch interval (shaper_node sets 5e-4)")
    ap.add_argument('--no-redesign', action='store_true')
    args = ap.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', '63')
    run(args)
    report(args)
    return 0


if __name__ == '__main__':
    sys.exit(main())
