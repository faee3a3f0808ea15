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
Identification benchmark: time per move and accuracy, against a residual-sinusoid fit.

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_identification [--seeds 3]

Records are simulated moves seen by the camera (crane dynamics, renderer,
tracker; test/swing_records.py) at four cable lengths, undamped and with
swing damping 0.05, unshaped, shaped by ZV and UM-ZV designed for
0.74 Hz, and by UM-ZV at the crane's own frequency (almost no residual).
Each record is identified by
:func:`input_shaper_ros.identification.identify_swing` (grey box, whole
move, 1 s lead-in) and, as the baseline in the same run, by the
free-residual sinusoid fit the experiment uses to measure vibration
(:func:`crane_sim.tracker.residual_amplitude`, damped, over the record after
the shaped command): time per move (median, p95, ms) and frequency error.
"""
import argparse
import sys
import time


from crane_sim.dynamics import natural_frequency_hz
from crane_sim.tracker import residual_amplitude
from input_shaper_ros.identification import IdentificationError, identify_swing
from input_shaper_ros.shapers import design_shaper
import numpy as np
from swing_records import simulate_move

LENGTHS = (0.38, 0.6, 1.0, 1.57)
SHAPERS = {'unshaped': None, 'zv': design_shaper('zv', 0.74),
           'um_zv': design_shaper('um_zv', 0.74),
           'um_zv_tuned': 'tuned'}     # UM-ZV at the crane's own frequency: ~no residual


def timed(fn, repeats):
    """Return the result and (wall s, CPU s) of each of `repeats` calls."""
    spent = []
    out = None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        spent.append((time.perf_counter() - t0, time.process_time() - c0))
    return out, spent


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--seeds', type=int, default=3)
    ap.add_argument('--repeats', type=int, default=3, help='timings per record')
    args = ap.parse_args(argv)
    rows = []
    for length in LENGTHS:
        for damping in (0.0, 0.05):
            for name, shaper in SHAPERS.items():
                if shaper == 'tuned':
                    shaper = design_shaper('um_zv', natural_frequency_hz(length))
                for seed in range(args.seeds):
                    rec = simulate_move(length, shaper, damping, seed=100 + seed)
                    duration = 0.0 if shaper is None else shaper.duration
                    late = rec.frame_times >= rec.move_start + duration + 0.4

                    def grey_box():
                        try:
                            return identify_swing(rec.frame_times, rec.displacement,
                                                  rec.axis_times, rec.axis_positions,
                                                  rec.cable_lengths)
                        except IdentificationError:
                            return None

                    def sinusoid():
                        return residual_amplitude(rec.frame_times[late], *rec.displacement[late].T,
                                                  damped=True, f_range_hz=(0.2, 2.0))

                    def grey_box_guessed():
                        # As the tuner runs it: a length-model guess, here 10 % off.
                        try:
                            return identify_swing(rec.frame_times, rec.displacement,
                                                  rec.axis_times, rec.axis_positions,
                                                  rec.cable_lengths,
                                                  frequency_guess_hz=1.1 * rec.true_frequency_hz)
                        except IdentificationError:
                            return None

                    est, t_grey = timed(grey_box, args.repeats)
                    est_g, t_guess = timed(grey_box_guessed, args.repeats)
                    fit, t_sin = timed(sinusoid, args.repeats)
                    f = rec.true_frequency_hz
                    rows.append({'length': length, 'damping': damping, 'shaper': name,
                                 't_grey': t_grey, 't_guess': t_guess, 't_sin': t_sin,
                                 'err_guess': None if est_g is None else
                                 est_g.frequency_hz / f - 1,
                                 'err_grey': None if est is None else est.frequency_hz / f - 1,
                                 'err_sin': fit.frequency_hz / f - 1,
                                 'zerr_grey': (None if est is None
                                               else est.damping_ratio - damping)})
    print(f'{len(rows)} records, {args.repeats} timings each\n')
    print(f"{'method':<34} {'wall median':>11} {'p95':>6} {'CPU median':>10} {'p95':>6} "
          f"{'max |df/f| %':>13} {'refused':>8}")
    for label, key, err in (('grey box, whole move (this)', 't_grey', 'err_grey'),
                            ('grey box, length-model guess', 't_guess', 'err_guess'),
                            ('residual sinusoid fit (baseline)', 't_sin', 'err_sin')):
        spent = 1e3 * np.concatenate([r[key] for r in rows])
        wall, cpu = spent[:, 0], spent[:, 1]
        errs = [abs(r[err]) for r in rows if r[err] is not None]
        print(f'{label:<34} {np.median(wall):11.2f} {np.percentile(wall, 95):6.2f} '
              f'{np.median(cpu):10.2f} {np.percentile(cpu, 95):6.2f} '
              f'{100 * max(errs):13.3f} {sum(r[err] is None for r in rows):8d}')
    print('(ms per move; wall time includes the other work on the machine)')
    print('\nmax |df/f| (%) by shaper, grey box / sinusoid; max |dz| grey box:')
    for name in SHAPERS:
        sel = [r for r in rows if r['shaper'] == name]
        g = [abs(r['err_grey']) for r in sel if r['err_grey'] is not None]
        s = [abs(r['err_sin']) for r in sel]
        z = [abs(r['zerr_grey']) for r in sel if r['zerr_grey'] is not None]
        print(f'  {name:<12} {100 * max(g) if g else float("nan"):7.3f} / {100 * max(s):7.3f}'
              f'   dz {max(z) if z else float("nan"):.4f}   refused {len(sel) - len(g)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
