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
Self-tuning on the simulated crane: the tuned ZV beside the paper's fixed shapers, one run.

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_self_tuning [OUT_DIR] [--moves 3]

One rig (shaper node, crane with camera, tracker, shaper_tuner; simulated
time), one set of unshaped references, then:

1. Unknown length: at each of the paper's ten lengths 0.38-1.57 m the ZV
   shaper starts at 0.74 Hz and makes ``--moves`` moves with the tuner
   (mode identify); beside it the fixed ZV, UM-SI and SNA-SI(0.25) (I(5 %)
   = 0.5, all at 0.74 Hz), one move each. Printed per length: the crane's
   frequency, move 1's estimate error, the frequency moves 2..N were shaped
   with, their residual, and the fixed shapers' residuals, all measured by
   the camera in percent of the unshaped move.
2. Hoisting during the move 0.5 -> 1.3 m: the scheduled ZV (mode both)
   against the fixed 0.74 Hz ZV, ``--moves`` moves each.
3. A damped crane (``swing_damping_ratio`` 0.05, a second rig) at 0.6 and
   1.2 m: the self-tuned ZV, which starts undamped at 0.74 Hz.

Writes ``self_tuning.json``, ``self_tuning.png`` (residual vs length) and
``self_tuning_hoist.png`` into OUT_DIR (default: the current directory).
"""
import argparse
import json
import os
import sys
import time


from crane_sim.analysis import PAPER_LENGTHS, parse_spec
from crane_sim.dynamics import natural_frequency_hz
from crane_sim.rig import Rig
from crane_sim.tuning_session import (measure_references, plot_session,
                                      run_session, TunerLink)
import numpy as np

FIXED = ('zv', 'um_si:insensitivity=0.5', 'sna_si:negative_amplitude=0.25,insensitivity=0.5')
DAMPING = 0.05
DAMPED_LENGTHS = (0.6, 1.2)


class DampedRig(Rig):
    """
    The rig with a damped crane: ``swing_damping_ratio`` is a start-up parameter.

    Every node of the rig gets the override; only the crane declares it (the
    others ignore an override they do not declare).
    """

    def _ros_args(self, *params):
        return super()._ros_args(*params, f'swing_damping_ratio:={DAMPING}')


def plot_hoist(rows, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.0))
    labels = [('zv self-tuned (scheduled)', True), ('zv fixed at 0.74 Hz', False)]
    width = 0.38
    for k, (label, auto) in enumerate(labels):
        sel = [r for r in rows if r['auto_tune'] == auto]
        x = np.array([r['move'] for r in sel]) + (k - 0.5) * width
        ax.bar(x, [r['measured_vibration'] for r in sel], width, label=label, color=f'C{k}')
        ax.plot(x, [r['theoretical_vibration'] for r in sel], 'k_', ms=14, mew=1.5)
    ax.axhline(5.0, color='0.5', ls=':', lw=0.8, label='5 %')
    ax.set_yscale('log')
    ax.set_xticks(sorted({r['move'] for r in rows}))
    ax.set_xlabel('move (each: coast while hoisting 0.5 -> 1.3 m, then stop)')
    ax.set_ylabel('residual swing at 1.3 m, % of unshaped')
    ax.set_title('Hoisting during the move; black: theory for the shaper used', fontsize=9)
    ax.grid(alpha=0.3, which='both', axis='y')
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('out', nargs='?', default='.')
    ap.add_argument('--moves', type=int, default=3)
    ap.add_argument('--lengths', type=float, nargs='+', default=list(PAPER_LENGTHS))
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    wall0 = time.monotonic()
    with Rig() as rig:
        tuner = TunerLink(rig)
        refs = measure_references(rig, tuner, args.lengths)
        tuned = run_session(rig, [(parse_spec('zv'), True)], args.lengths, args.moves,
                            tuner=tuner, references=refs)
        fixed = run_session(rig, [(parse_spec(s), False) for s in FIXED], args.lengths, 1,
                            tuner=tuner, references=refs)
        wall_lengths = time.monotonic() - wall0
        hoist_refs = measure_references(rig, tuner, [0.5], hoist_to=1.3)
        hoist = run_session(rig, [(parse_spec('zv'), True), (parse_spec('zv'), False)], [0.5],
                            args.moves, hoist_to=1.3, tuner=tuner, references=hoist_refs)
    with DampedRig() as rig:
        damped = run_session(rig, [(parse_spec('zv'), True)], list(DAMPED_LENGTHS), args.moves)
    rows = tuned + fixed
    with open(os.path.join(args.out, 'self_tuning.json'), 'w') as f:
        json.dump({'lengths': rows, 'hoist': hoist, 'damped': damped}, f, indent=1)
    plot_session(rows, os.path.join(args.out, 'self_tuning.png'))
    plot_hoist(hoist, os.path.join(args.out, 'self_tuning_hoist.png'))

    print(f'unknown length: {len(rows)} moves in {wall_lengths:.0f} s; '
          f'residual in % of the unshaped move, camera-measured\n')
    print(f"{'L (m)':>6} {'f (Hz)':>7} {'move-1 est err %':>16} {'moves 2..N f err %':>18} "
          f"{'tuned ZV % (max)':>16} {'fixed ZV %':>10} {'UM-SI %':>8} {'SNA-SI(.25) %':>13}")
    for length in args.lengths:
        f = natural_frequency_hz(length)
        mine = [r for r in tuned if r['length_m'] == length]
        first, later = mine[0], mine[1:]
        est = first['estimated_frequency_hz']
        est_err = 'refused' if est is None else f'{100 * (est / f - 1):+.3f}'
        f_err = max(abs(r['shaper_frequency_hz'] / f - 1) for r in later)
        res = max(r['measured_vibration'] for r in later)
        others = [next(r['measured_vibration'] for r in fixed
                       if r['length_m'] == length and r['shaper'] == s) for s in FIXED]
        print(f'{length:6.3f} {f:7.4f} {est_err:>16} {100 * f_err:18.3f} {res:16.2f} '
              f'{others[0]:10.2f} {others[1]:8.2f} {others[2]:13.2f}')
    print('\nhoisting 0.5 -> 1.3 m during the move (residual at 1.3 m, % of unshaped):')
    for auto in (True, False):
        sel = [r for r in hoist if r['auto_tune'] == auto]
        print(f"  {'scheduled ZV' if auto else 'fixed 0.74 Hz ZV':<18} "
              + '  '.join(f"move {r['move']}: {r['measured_vibration']:.2f} "
                          f"(shaped at {r['shaper_frequency_hz']:.4f} Hz, cable "
                          f"{r['length_at_move_m']:.4f} m)" for r in sel))
    print(f'\ndamped crane (swing_damping_ratio {DAMPING}), self-tuned ZV from 0.74 Hz, undamped:')
    for r in damped:
        z = r['estimated_damping_ratio']
        print(f"  L {r['length_m']:.2f} m move {r['move']}: shaped at "
              f"{r['shaper_frequency_hz']:.4f} Hz, damping {r['shaper_damping_ratio']:.4f}; "
              f"estimate {'refused' if z is None else f'damping {z:.4f}'}; residual "
              f"{r['measured_vibration']:.2f} % of unshaped")
    print(f'total {time.monotonic() - wall0:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
