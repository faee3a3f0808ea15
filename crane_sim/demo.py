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
``crane-demo``: shaper, crane, camera and tracker on topics; swing with and without shaping.

One command brings up the ``input_shaper`` node, the simulated crane (with its
camera) and the payload tracker under simulated time, makes the same bridge
move unshaped and with a few shapers, prints the residual swing the camera
measured (mm, and percent of the unshaped move's) and writes a figure of the
tracked swing against time.
"""
import sys

from input_shaper_ros.design_cli import OneLineParser
from input_shaper_ros.pendulum import natural_frequency_hz
import numpy as np

from .analysis import (check_length, DESIGN_FREQUENCY_HZ, ExperimentError, parse_spec,
                       theoretical_vibration, UNSHAPED_PARAMETERS)
from .dynamics import DESIGN_LENGTH
from .rig import add_rig_options, Rig

#: The demo's shapers: a positive one, a unity-magnitude one, a robust SNA-SI.
DEMO_SHAPERS = ('zv', 'um_zv', 'sna_si:negative_amplitude=0.5,insensitivity=0.5')


def run_demo(length, shapers, log, record=None, scene='clean', interface='cmd_vel'):
    """
    Run the moves on one rig; return [(label, spec or None, amplitude m, samples, t0)].

    With `record` (an ``.mcap`` path) every topic of the loop is recorded;
    `scene` is the camera's (see :class:`crane_sim.rig.Rig`); `interface`: how the
    moves reach the crane (:data:`crane_sim.rig.INTERFACES`).
    """
    results = []
    with Rig(log=log, record=record, scene=scene, interface=interface) as rig:
        for label, spec in [('unshaped', None)] + [(s, parse_spec(s)) for s in shapers]:
            log(f'crane-demo: {label} move at L = {length:.3f} m')
            rig.configure(UNSHAPED_PARAMETERS if spec is None else spec.node_parameters(),
                          length, seed=len(results) + 1)
            t0 = rig.t_clock
            # Moves alternate start / stop (see Rig.move); plot all as starts.
            sign = 1.0 if rig.level == 0.0 else -1.0
            amp, _, _ = rig.move(length, whole=True)
            samples = np.array(rig.samples)
            if len(samples):
                samples[:, 1:] *= sign
            results.append((label, spec, amp, samples, t0))
    return results


def plot_demo(results, length, path):
    """Tracked swing (mm) against time since the step, one trace per move."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.0, 4.6))
    ref = results[0][2]
    for label, _, amp, samples, t0 in results:
        if len(samples):
            ax.plot(samples[:, 0] - t0, 1000.0 * samples[:, 1], lw=1.2,
                    label=f'{label}: residual {1000 * amp:.1f} mm ({100 * amp / ref:.1f} %)')
    ax.set_xlabel('time since the move command (s)')
    ax.set_ylabel('payload swing seen by the camera, x (mm)')
    ax.set_title(f'Bridge move, cable {length:.3f} m ({natural_frequency_hz(length):.3f} Hz); '
                 f'shapers designed for {DESIGN_FREQUENCY_HZ} Hz', fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc='lower right')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    """Entry point; exits 0 on success, 1 with a one-line reason otherwise."""
    ap = OneLineParser(prog='crane-demo', description=__doc__.strip().splitlines()[0])
    ap.add_argument('--length', type=float, default=None,
                    help=f'cable length, m (default {DESIGN_LENGTH:.4f}: the 0.74 Hz design)')
    ap.add_argument('--shaper', action='append', metavar='SPEC',
                    help=f'shaper spec method[:key=value,...] or SPEC*SPEC (two modes), '
                         f"repeatable (default: {', '.join(DEMO_SHAPERS)})")
    ap.add_argument('--plot', default='crane_demo.png', metavar='FILE.png',
                    help='figure path (default crane_demo.png)')
    ap.add_argument('--quiet', action='store_true', help='no progress on stderr')
    ap.add_argument('--record', metavar='FILE.mcap',
                    help='record every topic of the loop to this ROS 2 bag (MCAP)')
    ap.add_argument('--auto-tune', action='store_true',
                    help='ZV from 0.74 Hz with shaper_tuner on: the loop converging over '
                         '--moves moves (default length 1.2 m)')
    ap.add_argument('--moves', type=int, default=4, help='moves with --auto-tune (default 4)')
    add_rig_options(ap)
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)

    def log(msg):
        if not args.quiet:
            print(msg, file=sys.stderr, flush=True)
    if args.record and not args.record.lower().endswith('.mcap'):
        print(f'crane-demo: error: --record needs a .mcap file name, got {args.record}',
              file=sys.stderr)
        return 2
    if args.auto_tune and args.interface != 'cmd_vel':
        print(f'crane-demo: error: --auto-tune runs on cmd_vel, not --interface '
              f'{args.interface}', file=sys.stderr)
        return 2
    if args.auto_tune:
        from .tuning_session import main_tuning_demo
        return main_tuning_demo(args, log)
    args.length = DESIGN_LENGTH if args.length is None else args.length
    try:
        check_length(args.length)
        shapers = args.shaper or list(DEMO_SHAPERS)
        for spec in shapers:
            parse_spec(spec)
        results = run_demo(args.length, shapers, log, record=args.record, scene=args.scene,
                           interface=args.interface)
    except ExperimentError as exc:
        print(f'crane-demo: error: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    ref = results[0][2]
    print(f'cable {args.length:.3f} m: swing frequency {natural_frequency_hz(args.length):.3f} Hz '
          f'(normalized {natural_frequency_hz(args.length) / DESIGN_FREQUENCY_HZ:.3f})')
    print(f"{'move':<48} {'residual (mm)':>13} {'% of unshaped':>14} {'theory %':>9}")
    for label, spec, amp, _, _ in results:
        theory = 100.0 if spec is None else theoretical_vibration(spec.shaper, args.length)[1]
        print(f'{label:<48} {1000 * amp:13.2f} {100 * amp / ref:14.2f} {theory:9.2f}')
    plot_demo(results, args.length, args.plot)
    print(f'figure: {args.plot}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
