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
Benchmark: the paper's Fig. 10 as a measurement, on a double-pendulum crane.

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_two_mode [OUT_DIR] [--trials N]

For ZV, UM-ZV, UM-ZVD, UM-SI and SNA-SI with A_max 0.25 / 0.5 / 0.75 (SI
ones at I(5 %) = 0.5), all designed at 0.74 Hz, on two hook-plus-payload
configurations (A: rigging 0.2 m, cable chosen so the first mode is the
design's 0.74 Hz; B: cable 0.45 m, rigging 0.1 m, first mode off design),
`crane-experiment --rigging-length` measures through the camera both modes'
residual swing in percent of the unshaped move's, next to eq. (1) at each
mode's frequency. Then the two-mode shaper ZVD * ZV at the second
mode, on the same rig where the shaper node takes a second factor
(``shaper.mode2.*``), else in the node-less loop of
``test/two_mode_loop.py`` (same crane model, camera, tracker and fit, the
shaped command applied at its impulse times), and says which.

Prints the wall time, per configuration and shaper the measured and
theoretical residuals of both modes and the high-mode excitation metric
(mean V over 2-10x the design frequency, input_shaper_ros.vibration);
writes ``two_mode.png`` (measured second-mode residual against the metric,
beside the first-mode residual) and ``two_mode.json`` into OUT_DIR
(default ``crane_figures``).
"""
import argparse
import json
import os
import sys
import time


from crane_sim.analysis import ExperimentError, parse_spec, result_row
from crane_sim.dynamics import double_pendulum_frequencies_hz
from crane_sim.experiment import run_experiment
from crane_sim.rig import Rig
from input_shaper_ros.shapers import design_shaper
from input_shaper_ros.vibration import high_mode_excitation
import numpy as np
from scipy.optimize import brentq
from two_mode_loop import two_mode_move

SHAPERS = ('zv', 'um_zv', 'um_zvd', 'um_si:insensitivity=0.5',
           'sna_si:negative_amplitude=0.25,insensitivity=0.5',
           'sna_si:negative_amplitude=0.5,insensitivity=0.5',
           'sna_si:negative_amplitude=0.75,insensitivity=0.5')
HOOK_MASS, PAYLOAD_MASS = 0.5, 1.0
TWO_MODE_FIRST = 'zvd'


def configurations():
    """{name: (cable m, rigging m)}: A with its first mode at 0.74 Hz, B off design."""
    rigging = 0.2
    cable = brentq(lambda L: double_pendulum_frequencies_hz(L, rigging, HOOK_MASS,
                                                            PAYLOAD_MASS)[0] - 0.74, 0.2, 1.0)
    return {'A': (round(float(cable), 4), rigging), 'B': (0.45, 0.1)}


def two_mode_rows(spec, cable, rigging, trials, rig):
    """Return the two-mode shaper's rows through the node, or (None, reason) if it refuses it."""
    try:
        return run_experiment([spec], [cable], trials, rig, progress=False), None
    except ExperimentError as exc:
        return None, str(exc)


def offline_rows(spec, cable, rigging, trials):
    """Return the two-mode shaper's rows from the node-less loop (camera, tracker, modal fit)."""
    unshaped = design_shaper('zv', frequency_hz=50.0)
    refs = [two_mode_move(unshaped, cable, rigging, HOOK_MASS, PAYLOAD_MASS, seed=k)[0]
            for k in range(trials)]
    ref1 = np.mean([r.amplitudes[0] for r in refs])
    ref2 = np.mean([r.amplitudes[1] for r in refs])
    rows = []
    for k in range(trials):
        fit = two_mode_move(spec.shaper, cable, rigging, HOOK_MASS, PAYLOAD_MASS,
                            seed=100 + k)[0]
        rows.append(result_row(spec, cable, k + 1, fit.amplitudes[0], ref1,
                               fit.frequencies_hz, (fit.amplitudes[1], ref2)))
    return rows


def plot(rows_by_config, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(12.0, 4.4))
    markers = {'A': 'o', 'B': 's'}
    for name, rows in rows_by_config.items():
        by = {}
        for r in rows:
            by.setdefault(r['shaper'], []).append(r)
        for text, rs in by.items():
            metric = rs[0]['high_mode_excitation']
            m2 = [r['measured_second_mode_vibration'] for r in rs]
            m1 = [r['measured_vibration'] for r in rs]
            two = '*' in text
            color = 'tab:green' if two else 'tab:blue'
            axes[0].errorbar(metric, np.mean(m2), yerr=[[np.mean(m2) - min(m2)],
                                                        [max(m2) - np.mean(m2)]],
                             fmt=markers[name], color=color, ms=6, capsize=3)
            axes[0].plot(metric, rs[0]['theoretical_second_mode_vibration'], 'k+', ms=9)
            label = rs[0]['method'].upper().replace('_', '-') + (
                f"({rs[0]['shaper'].split('negative_amplitude=')[1].split(',')[0]})"
                if rs[0]['method'] == 'sna_si' else '')
            axes[0].annotate(f'{label} {name}', (metric, np.mean(m2)), fontsize=7,
                             xytext=(4, 3), textcoords='offset points')
            axes[1].errorbar(rs[0]['theoretical_vibration'], np.mean(m1),
                             yerr=[[np.mean(m1) - min(m1)], [max(m1) - np.mean(m1)]],
                             fmt=markers[name], color=color, ms=6, capsize=3)
            axes[1].annotate(f'{label} {name}', (rs[0]['theoretical_vibration'], np.mean(m1)),
                             fontsize=7, xytext=(4, 3), textcoords='offset points')
    axes[0].set_xlabel('high-mode excitation metric: mean V over 2-10 $\\omega_m$ (%)')
    axes[0].set_ylabel('measured second-mode residual (% of unshaped)')
    offline = any('path' in r for rows in rows_by_config.values() for r in rows)
    axes[0].set_title('second mode (camera); + = eq. (1) at the second mode; o = config A, '
                      's = B; green = two-mode shaper' + (' (node-less loop)' if offline else ''),
                      fontsize=8)
    lim = max(axes[1].get_xlim()[1], axes[1].get_ylim()[1])
    axes[1].plot([0, lim], [0, lim], 'k-', lw=0.8)
    axes[1].set_xlabel('eq. (1) at the first mode (%)')
    axes[1].set_ylabel('measured first-mode residual (%)')
    axes[1].set_title('first mode (camera) against theory', fontsize=9)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('out', nargs='?', default='crane_figures')
    ap.add_argument('--trials', type=int, default=2)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    specs = [parse_spec(s) for s in SHAPERS]
    wall0 = time.monotonic()
    rows_by_config = {}
    for name, (cable, rigging) in configurations().items():
        f1, f2 = double_pendulum_frequencies_hz(cable, rigging, HOOK_MASS, PAYLOAD_MASS)
        print(f'configuration {name}: cable {cable} m, rigging {rigging} m, hook {HOOK_MASS} kg, '
              f'payload {PAYLOAD_MASS} kg: modes {f1:.4f} Hz and {f2:.4f} Hz')
        two = parse_spec(f'{TWO_MODE_FIRST}*zv:frequency_hz={f2:.4f}')
        with Rig(rigging_length=rigging, hook_mass=HOOK_MASS, payload_mass=PAYLOAD_MASS) as rig:
            t0 = time.monotonic()
            rows = run_experiment(specs, [cable], args.trials, rig, progress=False)
            print(f'  {len(specs)} shapers x {args.trials} trials + references: '
                  f'{time.monotonic() - t0:.1f} s wall')
            two_rows, why = two_mode_rows(two, cable, rigging, args.trials, rig)
        if two_rows is None:
            print(f'  two-mode shaper through the node refused ({why}); '
                  f'measured in the node-less loop instead')
            two_rows = offline_rows(two, cable, rigging, args.trials)
            for r in two_rows:
                r['path'] = 'node-less loop (test/two_mode_loop.py)'
        else:
            print('  two-mode shaper measured through the shaper node')
        rows += two_rows
        for r in rows:
            shaper = parse_spec(r['shaper']).shaper
            r['configuration'] = name
            r['high_mode_excitation'] = high_mode_excitation(shaper.amplitudes, shaper.times,
                                                             0.74)
        rows_by_config[name] = rows
        print(f"  {'shaper':<58} {'1st meas':>8} {'1st th':>7} {'2nd meas':>8} {'2nd th':>7} "
              f"{'metric':>6}")
        by = {}
        for r in rows:
            by.setdefault(r['shaper'], []).append(r)
        for text, rs in by.items():
            print(f"  {text:<58} {np.mean([r['measured_vibration'] for r in rs]):8.2f} "
                  f"{rs[0]['theoretical_vibration']:7.2f} "
                  f"{np.mean([r['measured_second_mode_vibration'] for r in rs]):8.2f} "
                  f"{rs[0]['theoretical_second_mode_vibration']:7.2f} "
                  f"{rs[0]['high_mode_excitation']:6.1f}")
    print(f'full two-mode sweep: wall {time.monotonic() - wall0:.1f} s')
    with open(os.path.join(args.out, 'two_mode.json'), 'w') as f:
        json.dump(rows_by_config, f, indent=1)
    plot(rows_by_config, os.path.join(args.out, 'two_mode.png'))
    print(f'figure and rows in {args.out}/')
    return 0


if __name__ == '__main__':
    sys.exit(main())
