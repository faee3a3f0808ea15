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
The travel keeper's cost per input on the soak's input, keep_travel on against off.

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_travel_keeper [--duration 60]
        [--tail-moves 4] [--input-rate 1000]

No ROS: a six-channel CommandStream (the node's cmd_vel stream) takes the
soak's moves (bench_soak.py's profile, 0.4 m/s) at --input-rate, with a
retune every 0.5 s round the soak's designs for --duration seconds, then
--tail-moves moves without (the soak's settle tail). A stop delayed over a
ramp delays every change of the ramp, so at 1 kHz about a thousand delayed
changes are in flight at once; in the tail, dips pay the debt left. Two
runs on the same input, keep_travel on and off. Prints the time per input
(p50 / p99 / max, us), the total and the most delayed changes in flight.
"""
import argparse
import math
import sys
import time

from benchmarks.bench_soak import DESIGNS, MOVE_S, profile
from input_shaper_ros.command_stream import CommandStream
from input_shaper_ros.shapers import design_shaper
import numpy as np


def run(args, keep_travel):
    """Return the cost per input (us), the outputs and the most delayed changes in flight."""
    shapers = [design_shaper(**dict({'frequency_hz': 0.74}, **d)) for d in DESIGNS]
    stream = CommandStream(design_shaper('um_zv', 0.74), 6)
    costs, ys, most = [], [], 0
    retune, r = 0.3, 0
    moves = math.ceil(args.duration / MOVE_S) + args.tail_moves
    for k in range(int(moves * MOVE_S * args.input_rate)):
        t = 0.05 + k / args.input_rate
        while retune < min(t, args.duration):
            stream.set_shaper(shapers[r % len(shapers)], keep_travel)
            r, retune = r + 1, retune + 0.5
        u = [profile(k, args.input_rate)[2], 0.0, 0.0, 0.0, 0.0, 0.0]
        start = time.perf_counter()
        y = stream.input(t, u)
        costs.append(time.perf_counter() - start)
        ys.append(y[0])
        most = max(most, len(stream.travel.delayed))
    return np.array(costs) * 1e6, np.array(ys), most


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    ap.add_argument('--duration', type=float, default=60.0, help='input seconds with retunes')
    ap.add_argument('--tail-moves', type=int, default=4,
                    help='moves without retunes after --duration (dips pay the debt there)')
    ap.add_argument('--input-rate', type=float, default=1000.0, help='inputs a second')
    args = ap.parse_args()
    runs = {'keep_travel': run(args, True), 'keep_travel off': run(args, False)}
    print(f"\n{args.duration:g} s of the soak's moves at {args.input_rate:g} Hz, a retune "
          f'every 0.5 s round {len(DESIGNS)} designs, then {args.tail_moves} moves without '
          '(us per input)')
    print(f'  {"":30s} {"p50":>8s} {"p99":>8s} {"max":>9s} {"total s":>8s} {"delayed":>8s}')
    for name, (costs, _, most) in runs.items():
        print(f'  {name:30s} {np.percentile(costs, 50):8.1f} {np.percentile(costs, 99):8.1f} '
              f'{costs.max():9.1f} {costs.sum() * 1e-6:8.2f} {most:8d}')


if __name__ == '__main__':
    sys.exit(main())
