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
``shaper-figures``: regenerate the paper's analysis figures from the library.

    shaper-figures --out figures/

Writes PNGs like the paper's Figs. 2-10: sensitivity curves (2-6), I(5 %)
against normalized duration for UM shapers and SNA-SI (7, 8), Efficiency of
Insensitivity (9) and average high-mode excitation (10). All shapers are
designed for 1 Hz and zero damping; the plots are normalized.
"""
import argparse
from pathlib import Path
import sys

import numpy as np

from . import vibration
from .shapers import design_shaper, ShaperDesignError

VTOL = 0.05
UM_POINTS = ('um_zv', 'um_zvd', 'um_ei', 'um_2hump_ei', 'um_3hump_ei')
NEGATIVE_AMPLITUDES = (0.0, 0.25, 0.5, 0.75, 1.0)


def _label(a_max):
    return {0.0: 'SI', 1.0: 'UM-SI'}.get(a_max, f'SNA({a_max:g})')


def _design(method, **kw):
    return design_shaper(method, frequency_hz=1.0, **kw)


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _curves(axis, shapers, grid):
    for label, s in shapers:
        axis.plot(grid, 100 * vibration.sensitivity_curve(s.amplitudes, s.times, 1.0, grid),
                  label=label)
    axis.axhline(100 * VTOL, color='k', ls='--', lw=0.8)
    axis.set_xlabel(r'normalized frequency $\omega/\omega_m$')
    axis.set_ylabel('residual vibration (%)')
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)


def sensitivity_figure(path, shapers, near=(0.0, 2.0), far=10.0, title=''):
    """Near the modeled frequency and up to `far` times it (Figs. 2-6)."""
    plt = _pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    _curves(a, shapers, np.linspace(near[0], near[1], 801))
    a.set_ylim(0, 100)
    _curves(b, shapers, np.linspace(0.0, far, 2001))
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def insensitivity_duration(a_max, widths):
    """
    (duration in periods, I(5 %)) of minimum-duration SNA-SI designs.

    The I is the design's requirement: the shortest shaper that holds it.
    (Its measured band can be wider where a design snaps to a structure.)
    """
    points = []
    for width in widths:
        s = _design('sna_si', insensitivity=width, negative_amplitude=a_max)
        points.append((vibration.duration_periods(s.times, 1.0), width))
    return np.array(points)


def duration_figures(out, widths):
    """Fig. 7 (UM-SI curve and UM points) and Fig. 8 (SNA-SI family)."""
    plt = _pyplot()
    fig, axis = plt.subplots(figsize=(6, 4.5))
    curve = insensitivity_duration(1.0, widths)
    axis.plot(curve[:, 0], curve[:, 1], 'k-', label='UM-SI')
    for method in UM_POINTS:
        s = _design(method)
        axis.plot(vibration.duration_periods(s.times, 1.0),
                  vibration.insensitivity(s.amplitudes, s.times, 1.0, VTOL), 'o',
                  label=method.upper().replace('_', '-'))
    axis.set_xlabel('shaper duration (damped periods)')
    axis.set_ylabel('I(5%)')
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / 'fig07_insensitivity_vs_duration_um.png', dpi=110)
    plt.close(fig)

    fig = plt.figure(figsize=(7, 5))
    axis = fig.add_subplot(projection='3d')
    for a_max in NEGATIVE_AMPLITUDES:
        curve = insensitivity_duration(a_max, widths)
        axis.plot(curve[:, 0], np.full(len(curve), a_max), curve[:, 1], label=_label(a_max))
    axis.set_xlabel('duration (periods)')
    axis.set_ylabel('max negative amplitude')
    axis.set_zlabel('I(5%)')
    axis.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / 'fig08_insensitivity_vs_duration_sna.png', dpi=110)
    plt.close(fig)


def bar_figures(out, width=0.65):
    """Fig. 9 (Efficiency of Insensitivity) and Fig. 10 (high-mode excitation)."""
    plt = _pyplot()
    shapers = [(m.upper().replace('_', '-'), _design(m)) for m in ('zv', 'zvd') + UM_POINTS]
    shapers += [(_label(a), _design('sna_si', insensitivity=width, negative_amplitude=a))
                for a in NEGATIVE_AMPLITUDES]
    labels = [label for label, _ in shapers]
    efficiency = [vibration.efficiency(s.amplitudes, s.times, 1.0, VTOL) for _, s in shapers]
    high_mode = [vibration.high_mode_excitation(s.amplitudes, s.times, 1.0) for _, s in shapers]
    for values, name, ylabel in ((efficiency, 'fig09_efficiency.png', 'I(5%) / duration'),
                                 (high_mode, 'fig10_high_mode_excitation.png',
                                  'mean V over 2-10 w_m (%)')):
        fig, axis = plt.subplots(figsize=(9, 4))
        axis.bar(labels, values, color=['C0'] * 7 + ['C1'] * len(NEGATIVE_AMPLITUDES))
        axis.axvline(6.5, color='k', lw=1)
        axis.set_ylabel(ylabel)
        axis.set_title(f'right of the line: SI family at I(5%) = {width:g}', fontsize=9)
        axis.tick_params(axis='x', rotation=45)
        if 'high_mode' in name:
            axis.axhline(100, color='k', ls='--', lw=0.8)
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)


def make_all(out, widths=np.round(np.arange(0.04, 1.0001, 0.02), 3)):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    named = {m: (m.upper().replace('_', '-'), _design(m)) for m in
             ('zv', 'mzv', 'zvd', 'um_zv', 'um_zvd', 'um_ei', 'um_2hump_ei', 'um_3hump_ei')}
    sensitivity_figure(out / 'fig02_zv_zvd_um.png',
                       [named[m] for m in ('zv', 'mzv', 'zvd', 'um_zv', 'um_zvd')],
                       far=7.0, title='(UM-)ZV, MZV and (UM-)ZVD (Figs. 2, 3)')
    sensitivity_figure(out / 'fig04_um_ei.png',
                       [named[m] for m in ('um_ei', 'um_2hump_ei', 'um_3hump_ei')],
                       title='UM-EI, two- and three-hump UM-EI (Fig. 4)')
    sensitivity_figure(out / 'fig05_um_si.png',
                       [(f'UM-SI I={w:g}', _design('um_si', insensitivity=w))
                        for w in (0.2, 0.4, 0.6, 0.8)], title='UM-SI shapers (Fig. 5)')
    sensitivity_figure(out / 'fig06_sna_si.png',
                       [(_label(a), _design('sna_si', insensitivity=0.5, negative_amplitude=a))
                        for a in NEGATIVE_AMPLITUDES],
                       title='SI, SNA-SI and UM-SI at I(5%) = 0.5 (Fig. 6)')
    duration_figures(out, widths)
    bar_figures(out)
    return sorted(p.name for p in out.glob('*.png'))


def main(argv=None):
    parser = argparse.ArgumentParser(prog='shaper-figures',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', default='figures', help='output folder (default ./figures)')
    args = parser.parse_args(argv)
    try:
        for name in make_all(args.out):
            print(Path(args.out) / name)
    except (ShaperDesignError, OSError) as error:
        print(f'shaper-figures: error: {error}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
