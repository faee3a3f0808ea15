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
``crane-experiment``: the paper's bridge-crane experiment (Section VII) in simulation.

For each cable length, trial and shaper, the crane makes one move from rest
(a velocity step of the bridge, shaped live by the ``input_shaper`` node)
and the camera tracker measures the residual swing after the shaped command
has ended. Measured vibration is the residual swing amplitude in percent of
the unshaped move's at the same length (mean of the unshaped trials), next
to the theoretical V of the shaper at that length's frequency.

This module is the command line and the sweep; the pure analysis is
:mod:`crane_sim.analysis`, the processes and the node that drives them
:mod:`crane_sim.rig`.
"""
import json
import math
import os
import sys
import time

from input_shaper_ros.design_cli import OneLineParser
from input_shaper_ros.vibration import sensitivity_curve
import numpy as np

from .analysis import (aggregate, check_length, check_rigging, DESIGN_FREQUENCY_HZ,
                       ExperimentError, parse_spec, result_row, UNSHAPED_PARAMETERS)
from .dynamics import CraneParams
from .rig import add_rig_options, Rig

__all__ = ['run_experiment', 'plot_results', 'main']


def plot_results(rows, specs, path, design_frequency_hz=DESIGN_FREQUENCY_HZ):
    """
    Measured points (mean, min/max bars) over theoretical curves, a panel per shaper.

    Rows of a double pendulum get a second panel per shaper: the second
    mode's measured points over the theory around its frequency.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    agg = aggregate(rows)
    n = len(specs)
    double = any('second_mean' in a for a in agg)
    cols = 2 if n > 1 or double else 1
    nrows = n if double else math.ceil(n / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(6.0 * cols, 3.6 * nrows), squeeze=False)
    nf = np.linspace(0.4, 1.6, 400)
    if double:
        for ax, spec in zip(axes[:, 1], specs):
            _plot_second_mode(ax, spec, [a for a in agg if a['shaper'] == spec.text],
                              design_frequency_hz)
    for ax, spec in zip(axes[:, 0] if double else axes.ravel(), specs):
        v = 100.0 * sensitivity_curve(spec.shaper.amplitudes, spec.shaper.times,
                                      design_frequency_hz, nf)
        ax.plot(nf, v, 'k-', lw=1.2, label='theory')
        pts = sorted((a for a in agg if a['shaper'] == spec.text),
                     key=lambda a: a['normalized_frequency'])
        if pts:
            x = np.array([a['normalized_frequency'] for a in pts])
            m = np.array([a['mean'] for a in pts])
            lo = m - np.array([a['min'] for a in pts])
            hi = np.array([a['max'] for a in pts]) - m
            ax.errorbar(x, m, yerr=[lo, hi], fmt='o', color='tab:red', ms=4, capsize=3,
                        label='simulated crane (camera)')
        ax.axhline(5.0, color='0.5', ls='--', lw=0.8, label='$V_{tol}$ = 5 %')
        ax.set_title(spec.text, fontsize=10)
        ax.set_xlabel('normalized frequency $\\omega / \\omega_m$')
        ax.set_ylabel('residual vibration (%)')
        ax.set_xlim(nf[0], nf[-1])
        ax.set_ylim(0, max(30.0, float(v.max()) * 1.05 if v.max() < 60 else 60.0))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc='upper center')
    for ax in ([] if double else axes.ravel()[n:]):
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_second_mode(ax, spec, points, design_frequency_hz):
    """Plot the second mode's measured points (mean, min/max) over eq. (1) near its frequencies."""
    f2 = np.array([a['second_mode_frequency_hz'] for a in points]) / design_frequency_hz
    nf = np.linspace(0.7 * f2.min(), 1.3 * f2.max(), 400)
    v = 100.0 * sensitivity_curve(spec.shaper.amplitudes, spec.shaper.times,
                                  design_frequency_hz, nf)
    ax.plot(nf, v, 'k-', lw=1.2, label='theory')
    m = np.array([a['second_mean'] for a in points])
    ax.errorbar(f2, m, yerr=[m - np.array([a['second_min'] for a in points]),
                             np.array([a['second_max'] for a in points]) - m],
                fmt='s', color='tab:blue', ms=4, capsize=3, label='second mode (camera)')
    ax.set_title(f'{spec.text}: second mode', fontsize=10)
    ax.set_xlabel('normalized frequency $\\omega / \\omega_m$')
    ax.set_ylabel('residual vibration (%)')
    ax.set_ylim(0, max(30.0, 1.1 * float(max(v.max(), m.max()))))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc='upper center')


def run_experiment(specs, lengths, trials=3, rig=None, log=None, progress=True):
    """Run the sweep on `rig` (a started :class:`Rig`); return the JSON rows."""
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    total = len(lengths) * trials * (len(specs) + 1)
    done = 0
    wall0 = time.monotonic()
    rows = []
    # Retuning designs a shaper (up to ~1 s for the robust ones), so each
    # shaper is set once for all its lengths and trials; the crane's length
    # and camera seed change with a reset, which is cheap.
    # A double pendulum's moves are measured per mode, first and second.
    double = getattr(rig, 'rigging_length', 0.0) > 0.0
    ref, ref2 = {}, {}
    for length in lengths:
        amps = []
        for trial in range(trials):
            rig.configure(UNSHAPED_PARAMETERS if not amps and length == lengths[0] else None,
                          length)
            amps.append(rig.move(length)[:2])
            done += 1
        ref[length] = float(np.mean([a for a, _ in amps]))
        if double:
            ref2[length] = float(np.mean([fit.amplitudes[1] for _, fit in amps]))
    if progress:
        log(f'crane-experiment: {done}/{total} moves (unshaped references) done, '
            f'{time.monotonic() - wall0:.0f} s elapsed')
    for spec in specs:
        first = True
        for length in lengths:
            for trial in range(trials):
                rig.configure(spec.node_parameters() if first else None, length)
                first = False
                amp, fit, _ = rig.move(length)
                if double:
                    rows.append(result_row(spec, length, trial + 1, amp, ref[length],
                                           fit.frequencies_hz,
                                           (fit.amplitudes[1], ref2[length])))
                else:
                    rows.append(result_row(spec, length, trial + 1, amp, ref[length]))
                done += 1
        if progress:
            el = time.monotonic() - wall0
            log(f'crane-experiment: {done}/{total} moves, {spec.text} done, '
                f'{el:.0f} s elapsed, ~{el / done * (total - done):.0f} s left')
    return rows


def _bag_path(folder):
    """Return the run's bag in `folder` (None: no recording)."""
    if not folder:
        return None
    return os.path.join(folder, time.strftime('crane_experiment_%Y%m%d_%H%M%S.mcap'))


def _parser():
    ap = OneLineParser(
        prog='crane-experiment',
        description="Reproduce the paper's bridge-crane experiment in simulation: residual "
                    'swing measured by the camera tracker, percent of the unshaped move.')
    ap.add_argument('--shaper', action='append', required=True, metavar='SPEC',
                    help='method[:key=value,...], e.g. um_zv or '
                         "'sna_si:negative_amplitude=0.25,insensitivity=0.5', or SPEC*SPEC "
                         "(two modes), e.g. 'sna_si:negative_amplitude=0.25*zv:frequency_hz=2.1'")
    ap.add_argument('--lengths', nargs='+', type=float, required=True, metavar='L',
                    help='cable lengths, m (the paper: 0.38 to 1.57)')
    ap.add_argument('--trials', type=int, default=3, help='trials per point (default 3)')
    ap.add_argument('--rigging-length', type=float, default=0.0, metavar='R',
                    help='double pendulum: rigging R m from the hook (at the cable length) '
                         'to the payload; rows gain the second mode (default 0: none)')
    ap.add_argument('--hook-mass', type=float, default=CraneParams.hook_mass, metavar='KG',
                    help=f'hook block mass, kg (default {CraneParams.hook_mass:g})')
    ap.add_argument('--payload-mass', type=float, default=CraneParams.payload_mass,
                    metavar='KG', help=f'payload mass, kg (default {CraneParams.payload_mass:g})')
    ap.add_argument('--json', action='store_true', help='print the rows as a JSON array')
    ap.add_argument('--record', metavar='DIR',
                    help='record every topic of the loop, one ROS 2 bag (MCAP) per run, '
                         'into DIR (crane_experiment_<date>_<time>.mcap)')
    ap.add_argument('--plot', metavar='FILE.png', help='write measured-vs-theory figure')
    ap.add_argument('--moves', type=int, default=1, metavar='N',
                    help='moves in a row at each length and trial (default 1)')
    ap.add_argument('--auto-tune', action='store_true',
                    help='run shaper_tuner: the shaper starts as designed and is retuned '
                         'from the swing identified after each move')
    ap.add_argument('--hoist', type=float, metavar='TO',
                    help='each move hoists the cable from the length to TO m while it travels; '
                         'the residual is measured at TO')
    add_rig_options(ap)
    return ap


def main(argv=None):
    """Entry point; bad input gives a one-line error and exit status 2."""
    ap = _parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        specs = [parse_spec(s) for s in args.shaper]
        if args.trials < 1:
            raise ExperimentError(f'--trials must be >= 1, got {args.trials}')
        for length in args.lengths:
            check_length(length)
        if args.plot and not args.plot.lower().endswith('.png'):
            raise ExperimentError(f'--plot needs a .png file name, got {args.plot}')
        check_rigging(args.rigging_length, args.hook_mass, args.payload_mass)
        if args.moves < 1:
            raise ExperimentError(f'--moves must be >= 1, got {args.moves}')
        if args.hoist is not None:
            check_length(args.hoist)
        if args.rigging_length > 0 and (args.auto_tune or args.moves > 1
                                        or args.hoist is not None):
            raise ExperimentError('--rigging-length runs single moves: it does not '
                                  'combine with --moves, --auto-tune or --hoist')
        if args.rigging_length > 0 and args.scene != 'clean':
            raise ExperimentError(f'--scene {args.scene} draws no hook: a double pendulum '
                                  'needs --scene clean')
        if args.interface != 'cmd_vel' and (args.auto_tune or args.moves > 1
                                            or args.hoist is not None):
            raise ExperimentError(f'--interface {args.interface} runs single moves: it does '
                                  'not combine with --moves, --auto-tune or --hoist')
    except ExperimentError as exc:
        print(f'crane-experiment: error: {exc}', file=sys.stderr)
        return 2
    session = args.auto_tune or args.moves > 1 or args.hoist is not None
    try:
        with Rig(rigging_length=args.rigging_length, hook_mass=args.hook_mass,
                 payload_mass=args.payload_mass, record=_bag_path(args.record),
                 scene=args.scene, interface=args.interface) as rig:
            if session:     # moves in a row, the tuner, hoisting: crane_sim.tuning_session
                from .tuning_session import run_session
                rows = run_session(rig, [(s, args.auto_tune) for s in specs], args.lengths,
                                   args.moves, args.trials, args.hoist)
            else:
                rows = run_experiment(specs, args.lengths, args.trials, rig)
    except ExperimentError as exc:
        print(f'crane-experiment: error: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print('crane-experiment: interrupted', file=sys.stderr)
        return 130
    if session:
        from .tuning_session import plot_session, print_session
        if args.plot:
            plot_session(rows, args.plot)
        if args.json:
            print(json.dumps(rows, indent=1))
        else:
            print_session(rows)
        return 0
    if args.plot:
        plot_results(rows, specs, args.plot)
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        print(f"{'shaper':<48} {'L (m)':>6} {'w/wm':>5} {'meas %':>7} {'theory %':>8}")
        for a in sorted(aggregate(rows), key=lambda a: (a['shaper'], a['length_m'])):
            print(f"{a['shaper']:<48} {a['length_m']:6.3f} {a['normalized_frequency']:5.2f} "
                  f"{a['mean']:7.2f} {a['theoretical_vibration']:8.2f}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
