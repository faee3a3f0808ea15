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
The travel keeper's cost per input on the soak's input: a heap of steps, row by row.

    .venv/bin/python test/benchmarks/bench_travel_keeper.py [--duration 30] [--input-rate 1000]

No ROS: a six-channel CommandStream (the node's cmd_vel stream) takes the
soak's moves (bench_soak.py's profile, 0.4 m/s) at --input-rate, with a
retune every 0.5 s round the soak's designs. A stop delayed over a ramp
delays every change of the ramp, so at 1 kHz about a thousand delayed
changes are in flight at once. Three runs on the same input: keep_travel
on (each delayed change's steps in a heap, added to a running sum as they
fall due), keep_travel on with every row evaluated at every input (the
keeper at first; the baseline), and keep_travel off. Prints the time per
input (p50 / p99 / max, us), the total, the most delayed changes in flight,
and the largest difference between the two keep_travel outputs (the same
stream, to rounding).
"""
import argparse
import pathlib
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parents[1]))
from bench_soak import DESIGNS, profile  # noqa: E402
from input_shaper_ros import command_stream  # noqa: E402
from input_shaper_ros.shapers import design_shaper  # noqa: E402
import numpy as np  # noqa: E402


class OneByOne(command_stream._Delayed):
    """The delayed changes evaluated row by row at every evaluation (the keeper at first)."""

    def _schedule(self, *change):
        pass                       # no heap of steps

    def value(self, t):
        return self._from_rows(t)


def run(args, keep_travel, delayed=None):
    shapers = [design_shaper(**dict({'frequency_hz': 0.74}, **d)) for d in DESIGNS]
    stream = command_stream.CommandStream(design_shaper('um_zv', 0.74), 6)
    if delayed is not None:
        stream.travel.delayed = delayed(6)
    costs, ys, most = [], [], 0
    retune, r = 0.3, 0
    for k in range(int(args.duration * args.input_rate)):
        t = 0.05 + k / args.input_rate
        while retune < t:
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
    ap.add_argument('--duration', type=float, default=30.0, help='input seconds')
    ap.add_argument('--input-rate', type=float, default=1000.0, help='inputs a second')
    args = ap.parse_args()
    runs = {'keep_travel, heap of steps': run(args, True),
            'keep_travel, row by row': run(args, True, OneByOne),
            'keep_travel off': run(args, False)}
    print(f"\n{args.duration:g} s of the soak's moves at {args.input_rate:g} Hz, a retune "
          f'every 0.5 s round {len(DESIGNS)} designs (us per input)')
    print(f'  {"":28s} {"p50":>8s} {"p99":>8s} {"max":>9s} {"total s":>8s} {"in flight":>9s}')
    for name, (costs, _, most) in runs.items():
        print(f'  {name:28s} {np.percentile(costs, 50):8.1f} {np.percentile(costs, 99):8.1f} '
              f'{costs.max():9.1f} {costs.sum() * 1e-6:8.2f} {most:9d}')
    a, b = runs['keep_travel, heap of steps'][1], runs['keep_travel, row by row'][1]
    print(f'  largest difference of the two keep_travel outputs: {np.max(np.abs(a - b)):.3g} m/s')


if __name__ == '__main__':
    sys.exit(main())
