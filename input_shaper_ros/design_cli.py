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
``shaper-design``: design one shaper, print it, optionally plot it.

    shaper-design sna_si --insensitivity 0.5 --negative-amplitude 0.25 --json

Exit status 0 on success; 2 with a one-line reason on stderr for a bad
request (argparse's usage errors too), never a traceback.
"""
import argparse
import json
import sys

import numpy as np

from . import vibration
from .shapers import (DAMPING_RATIO_MAX, DEFAULT_DAMPING_RATIO, DEFAULT_FREQUENCY_HZ,
                      DEFAULT_INSENSITIVITY, DEFAULT_NEGATIVE_AMPLITUDE, DEFAULT_VTOL,
                      design_shaper, METHODS, ShaperDesignError)
from .spec import is_spec, parse_spec


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr (exit 2)."""

    def error(self, message):
        self.exit(2, f'{self.prog}: error: {message}\n')


def build_parser():
    parser = OneLineParser(
        prog='shaper-design',
        description='Design an input shaper (Vaughan, Yano & Singhose) and report its '
                    'duration, insensitivity, efficiency and high-mode excitation.')
    parser.add_argument('method', metavar='METHOD',
                        help='one of: ' + ', '.join(METHODS) + '; or a SPEC '
                             'method:key=value,... or SPEC*SPEC (a two-mode shaper, the '
                             'convolution, e.g. '
                             'sna_si:negative_amplitude=0.25*zv:frequency_hz=2.1), '
                             'which carries its own parameters (0.74 Hz unless it says otherwise; '
                             'the design options below are for a plain METHOD) and is reported at '
                             "the first factor's mode")
    parser.add_argument('--frequency-hz', type=float, default=DEFAULT_FREQUENCY_HZ,
                        help=f'modeled natural frequency, Hz (default {DEFAULT_FREQUENCY_HZ:g})')
    parser.add_argument('--damping-ratio', type=float, default=DEFAULT_DAMPING_RATIO,
                        help=f'modeled damping ratio, 0 <= z <= {DAMPING_RATIO_MAX:g} '
                             f'(default {DEFAULT_DAMPING_RATIO:g})')
    parser.add_argument('--vtol', type=float, default=DEFAULT_VTOL,
                        help=f'tolerable vibration, fraction (default {DEFAULT_VTOL:g})')
    parser.add_argument('--insensitivity', type=float, default=None,
                        help='I(vtol) for the SI methods, symmetric band width / modeled '
                             f'frequency (default {DEFAULT_INSENSITIVITY:g})')
    parser.add_argument('--band', type=float, nargs=2, metavar=('LO', 'HI'), default=None,
                        help='unsymmetric band of normalized frequencies (overrides '
                             '--insensitivity)')
    parser.add_argument('--negative-amplitude', type=float, default=DEFAULT_NEGATIVE_AMPLITUDE,
                        help=f'A_max for the SNA methods, 0..1 '
                             f'(default {DEFAULT_NEGATIVE_AMPLITUDE:g})')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--plot', metavar='FILE.png', default=None,
                        help='write sensitivity curves (near w_m and up to 10 w_m)')
    return parser


def report(shaper, vtol, request):
    """Return the JSON object shaper-design prints for a designed shaper."""
    out = {
        'method': shaper.method,
        'frequency_hz': shaper.frequency_hz,
        'damping_ratio': shaper.damping_ratio,
        'vtol': vtol,
        'amplitudes': shaper.amplitudes.tolist(),
        'times': shaper.times.tolist(),
    }
    out.update(vibration.measures(shaper.amplitudes, shaper.times, shaper.frequency_hz,
                                  shaper.damping_ratio, vtol))
    out['requested'] = request
    return out


def format_table(info):
    lines = [f"{info['method']} shaper for {info['frequency_hz']:g} Hz, "
             f"damping {info['damping_ratio']:g}, Vtol {100 * info['vtol']:g} %",
             f"{'impulse':>8} {'time (s)':>12} {'amplitude':>12}"]
    for k, (t, a) in enumerate(zip(info['times'], info['amplitudes']), start=1):
        lines.append(f'{k:>8} {t:12.6f} {a:12.6f}')
    lines += [
        f"duration            {info['duration_s']:.6f} s = {info['duration_periods']:.4f} periods",
        f"insensitivity I     {info['insensitivity']:.4f} "
        f"(all humps {info['insensitivity_total']:.4f})",
        f"efficiency          {info['efficiency']:.4f}",
        f"high-mode excitation {info['high_mode_excitation']:.1f} % (mean V, 2-10 w_m)",
    ]
    return '\n'.join(lines)


def plot_sensitivity(shapers, path, vtol=0.05, title=None):
    """Sensitivity curves of (label, Shaper) pairs: near w_m and up to 10 w_m."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, (near, far) = plt.subplots(1, 2, figsize=(11, 4))
    for axis, grid in ((near, np.linspace(0.0, 2.0, 801)), (far, np.linspace(0.0, 10.0, 2001))):
        for label, shaper in shapers:
            v = vibration.sensitivity_curve(shaper.amplitudes, shaper.times,
                                            shaper.frequency_hz, grid, shaper.damping_ratio)
            axis.plot(grid, 100 * v, label=label)
        axis.axhline(100 * vtol, color='k', ls='--', lw=0.8, label='$V_{tol}$')
        axis.set_xlabel(r'normalized frequency $\omega/\omega_m$')
        axis.set_ylabel('residual vibration (%)')
        axis.grid(alpha=0.3)
    near.set_ylim(0, 100)
    near.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    request = {'insensitivity': args.insensitivity, 'band': args.band,
               'negative_amplitude': args.negative_amplitude}
    try:
        if is_spec(args.method):
            spec = parse_spec(args.method)
            shaper = spec.shaper
            first = spec.factors[0] if spec.factors else spec
            args.vtol = first.params.get('vtol', DEFAULT_VTOL)
            request = {'spec': spec.text}
        else:
            shaper = design_shaper(args.method, args.frequency_hz, args.damping_ratio,
                                   args.vtol, args.insensitivity, args.band,
                                   args.negative_amplitude)
    except ShaperDesignError as error:
        print(f'shaper-design: error: {error}', file=sys.stderr)
        return 2
    info = report(shaper, args.vtol, request)
    print(json.dumps(info) if args.json else format_table(info))
    if args.plot:
        try:
            plot_sensitivity([(shaper.method, shaper)], args.plot, args.vtol)
        except OSError as error:
            print(f'shaper-design: error: cannot write {args.plot}: {error.strerror}',
                  file=sys.stderr)
            return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
