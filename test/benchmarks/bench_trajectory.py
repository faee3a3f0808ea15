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
The shaper node's time per JointTrajectory, beside a plain copy of the message.

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_trajectory [--repeats 50]

A 10 s, 6-joint trajectory of 100 points with positions, velocities and
accelerations, shaped with UM-SI (I = 0.5, 0.74 Hz) at the default 0.01 s
spacing, in one process:

* ``node, fresh``: the node's ``joint_trajectory`` callback called directly
  (``_on_joint_trajectory``: reading and checking the message, shaping,
  building the output message, the publish, nobody subscribed), a real
  rclpy node, not spun; each trajectory stamped after the last one ended;
* ``node, replacing``: the same stamped 3 s into the one before, which it
  replaces (the spliced reference);
* ``library``: ``TrajectoryShaper.shape`` alone (the numbers);
* ``plain copy``: ``copy.deepcopy`` of the input message, and
  ``publish the input``: the input published as it is (what a relay costs).

Prints the median and the 90th percentile over the repeats (ms), of the
wall time and of the calling thread's CPU time (what the work costs, less
what a loaded machine adds by descheduling the process).
"""
import argparse
import copy
import os
import statistics
import time

import numpy as np


def trajectory_msg(joints=6, points=100, duration_s=10.0):
    """Return a smooth planner-like JointTrajectory: every point with p, v and a."""
    from builtin_interfaces.msg import Duration
    from input_shaper_ros.stamps import split_ns
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    t = np.linspace(0.0, duration_s, points)
    w = 2.0 * np.pi / duration_s
    phase = np.arange(joints)[None, :] * 0.3
    q = 0.5 * (1.0 - np.cos(w * t[:, None] + phase))
    dq = 0.5 * w * np.sin(w * t[:, None] + phase)
    ddq = 0.5 * w * w * np.cos(w * t[:, None] + phase)
    msg = JointTrajectory(joint_names=[f'joint_{k + 1}' for k in range(joints)])
    for k in range(points):
        sec, nanosec = split_ns(int(round(t[k] * 1e9)))
        msg.points.append(JointTrajectoryPoint(
            positions=q[k].tolist(), velocities=dq[k].tolist(), accelerations=ddq[k].tolist(),
            time_from_start=Duration(sec=sec, nanosec=nanosec)))
    return msg


def measure(repeats):
    """{name: [ms per call, per repeat]} and the output's size."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', '63')
    import rclpy
    from input_shaper_ros.ros_main import keep_freed_memory
    from input_shaper_ros.shaper_node import ShaperNode
    from input_shaper_ros.trajectory_channel import trajectory_of
    from input_shaper_ros.trajectory_shaping import TrajectoryShaper

    rclpy.init(args=['--ros-args', '-p', 'shaper.method:=um_si', '-p',
                     'shaper.insensitivity:=0.5', '--log-level', 'warn'])
    node = ShaperNode()
    keep_freed_memory()     # as shaper_node.main does
    shaper = node._shaper
    msg = trajectory_msg()
    pub = node.create_publisher(type(msg), 'bench_trajectory_copy', 10)
    out = {name: [] for name in ('node, fresh', 'node, replacing', 'library', 'plain copy',
                                 'publish the input')}

    def timed(name, call):
        c0, t0 = time.thread_time(), time.perf_counter()
        call()
        out[name].append((1e3 * (time.perf_counter() - t0), 1e3 * (time.thread_time() - c0)))

    library = TrajectoryShaper()
    start_s = node.get_clock().now().nanoseconds // 1_000_000_000
    for k in range(repeats):
        start_s += 100          # after the last one ended: shaped fresh
        msg.header.stamp.sec = start_s
        timed('node, fresh', lambda: node._on_joint_trajectory(msg))
        msg.header.stamp.sec = start_s + 3      # 3 s into it: spliced
        timed('node, replacing', lambda: node._on_joint_trajectory(msg))
        traj = trajectory_of(msg)
        timed('library', lambda: library.shape(traj, start_s * 1_000_000_000,
                                               shaper.amplitudes, shaper.times, 0.01))
        timed('plain copy', lambda: copy.deepcopy(msg))
        timed('publish the input', lambda: pub.publish(msg))
    refused = node._stats['joint_trajectory_rejected']
    if refused:
        raise SystemExit(f'{refused} trajectories refused: {node._last_fault}')
    points = len(node._trajectories.last.times_ns)
    return out, points, len(shaper.times), shaper.duration


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    ap.add_argument('--repeats', type=int, default=50)
    args = ap.parse_args()
    out, points, impulses, duration = measure(args.repeats)
    print(f'10 s, 6 joints, 100 points (p, v, a) -> {points} points, UM-SI '
          f'({impulses} impulses, {duration:.3f} s); {args.repeats} repeats (ms)')
    print(f'{"":20s}{"wall median":>12s}{"p90":>9s}{"CPU median":>12s}{"p90":>9s}')
    for name, pairs in out.items():
        line = f'  {name:18s}'
        for values in zip(*pairs):
            values = sorted(values)
            p90 = values[min(len(values) - 1, int(0.9 * len(values)))]
            line += f'{statistics.median(values):12.3f}{p90:9.3f}'
        print(line)
    os._exit(0)     # the node's design worker and DDS threads: no orderly teardown needed


if __name__ == '__main__':
    main()
