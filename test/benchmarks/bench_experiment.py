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
Benchmark: the paper's full crane sweep in simulation, timed, with its figures.

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_experiment [OUT_DIR] [--trials N]

Runs the eight shapers of the paper's figures 12-17 (UM-ZV, UM-ZVD, UM-EI,
2-hump UM-EI, UM-SI, SNA-SI with A_max 0.25 / 0.5 / 0.75, SI ones at
I(5 %) = 0.5) at ten cable lengths 0.38-1.57 m, three trials each, plus the
unshaped references, all on topics (shaper node, crane with camera,
tracker) under simulated time. Prints the wall time, the simulated/real
speed factor, the camera frame rate kept up, the moves refused (the crane's
report differed from the plan; each was run once more), and the largest
|measured - theoretical| per shaper; writes ``crane_experiment.png`` (all
panels), one ``crane_experiment_<shaper>.png`` per pair of shapers as in the
paper's figures, and ``crane_experiment.json`` into OUT_DIR (default
``crane_figures``).
"""
import argparse
import json
import os
import sys
import time

from crane_sim.analysis import max_deviation, PAPER_LENGTHS, PAPER_SHAPERS, parse_spec  # noqa: E501
from crane_sim.experiment import plot_results, run_experiment
from crane_sim.rig import Rig


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('out', nargs='?', default='crane_figures')
    ap.add_argument('--trials', type=int, default=3)
    ap.add_argument('--lengths', type=int, default=len(PAPER_LENGTHS),
                    help='use only the first N lengths (quick runs)')
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    specs = [parse_spec(s) for s in PAPER_SHAPERS]
    wall0 = time.monotonic()
    with Rig() as rig:
        t_start = time.monotonic()
        sim0 = rig.t_clock
        cpu0 = rig.cpu_seconds()
        rows = run_experiment(specs, list(PAPER_LENGTHS)[:args.lengths], args.trials, rig)
        sim = rig.t_clock - sim0
        frames = rig.frames_tracked
        refused = rig.refused_moves
        cpu = {k: v - cpu0[k] for k, v in rig.cpu_seconds().items()}
    wall_sweep = time.monotonic() - t_start
    wall = time.monotonic() - wall0
    moves = args.lengths * args.trials * (len(specs) + 1)
    print(f'full sweep: {moves} moves, wall {wall:.1f} s (sweep {wall_sweep:.1f} s, '
          f'start-up {wall - wall_sweep:.1f} s), {wall_sweep / moves:.3f} s per move')
    print(f'simulated {sim:.1f} s in {wall_sweep:.1f} s: {sim / wall_sweep:.1f}x real time')
    print(f'moves refused by the check against the plan (each run once more): {refused}')
    print(f'camera + tracker: {frames} frames (30 fps of sim time, in the fit windows) '
          f'tracked, {frames / wall_sweep:.0f} frames per wall second on average')
    total = sum(cpu.values())
    print(f'CPU time of the sweep: {total:.1f} s ({total / moves * 1000:.0f} ms per move; '
          + ', '.join(f'{k} {v:.1f} s' for k, v in cpu.items())
          + f'); on 2 idle cores the sweep needs at least {total / 2:.0f} s of wall time')
    load = os.getloadavg()[0] if hasattr(os, 'getloadavg') else float('nan')
    print(f'load average at the end: {load:.1f} (2 cores; other work slows the sweep)')
    print('max |measured - theoretical| (percentage points), every length:')
    for shaper, dev in max_deviation(rows).items():
        print(f'  {shaper:<48} {dev:5.2f}')
    with open(os.path.join(args.out, 'crane_experiment.json'), 'w') as f:
        json.dump(rows, f, indent=1)
    plot_results(rows, specs, os.path.join(args.out, 'crane_experiment.png'))
    # The paper's figure pairs: 12 (UM-ZV, UM-ZVD), 13 (UM-EI, 2-hump UM-EI), 14-17 (SI family).
    pairs = [('fig12', specs[0:2]), ('fig13', specs[2:4]), ('fig14_17', specs[4:8])]
    for name, group in pairs:
        plot_results([r for r in rows if r['shaper'] in {s.text for s in group}], group,
                     os.path.join(args.out, f'crane_experiment_{name}.png'))
    print(f'figures and rows in {args.out}/')
    return 0


if __name__ == '__main__':
    sys.exit(main())
