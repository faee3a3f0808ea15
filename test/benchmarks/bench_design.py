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
Design benchmark: time per design (cold caches) and what each design achieves.

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_design [--repeats 20] [--restarts 40]

Prints, per method, design time (median, p95, ms) and the result's duration
(periods), I(5 %) and high-mode excitation; then the SI family against a
naive multistart (random restarts, no warm-start table) measured in the same
run: its time and whether the library's design is as short. Last, refusals:
out-of-reach bands refused by the feasibility bound against the optimiser
giving up on its own (what every such refusal cost before the bound), bad
requests refused in validation, and damped EI past its limit (first request,
then again).
"""
import argparse
import time

from input_shaper_ros import vibration
from input_shaper_ros.amplitude_families import family_for
from input_shaper_ros.band_optimiser import Spec
from input_shaper_ros.robust_designs import clear_caches, optimise_band
from input_shaper_ros.shapers import design_shaper, ShaperDesignError
from input_shaper_ros.table_builder import random_restart_design
import numpy as np

FIXED = ['zv', 'zvd', 'zvdd', 'ei', '2hump_ei', '3hump_ei', 'um_zv', 'um_zvd', 'um_ei',
         'um_2hump_ei', 'um_3hump_ei', 'sna_zv', 'sna_zvd']
SI_CASES = [('si', 0.0), ('sna_si', 0.25), ('sna_si', 0.5), ('sna_si', 0.6), ('sna_si', 0.75),
            ('um_si', 1.0)]
WIDTHS = [0.2, 0.35, 0.5, 0.65]
#: Out of the optimiser's reach: (method, A_max, vtol, band).
OUT_OF_REACH = [('si', 0.0, 0.05, (0.05, 1.95)), ('um_si', 1.0, 0.05, (0.05, 1.95)),
                ('sna_si', 0.5, 0.05, (0.05, 1.95)), ('um_si', 1.0, 0.1, (0.03, 1.2))]
BAD_REQUESTS = [{'method': 'bogus'}, {'frequency_hz': 0.0}, {'frequency_hz': float('nan')},
                {'frequency_hz': 1e9}, {'damping_ratio': 1.0}, {'vtol': 0.0}, {'vtol': 1e-9},
                {'method': 'si', 'band': (0.0, 1.5)}, {'method': 'si', 'band': (1.0, 1.0)},
                {'method': 'si', 'band': (1.2, 0.8)}, {'method': 'um_si', 'band': 2.5},
                {'method': 'si', 'insensitivity': 2.0}, {'vtol': 'low'}, {'damping_ratio': None}]


def timed(method, repeats, **kw):
    times = []
    for _ in range(repeats):
        clear_caches()
        start = time.perf_counter()
        shaper = design_shaper(method, 0.74, **kw)
        times.append(time.perf_counter() - start)
    return shaper, 1e3 * np.median(times), 1e3 * np.percentile(times, 95)


def row(label, shaper, median, p95):
    m = vibration.measures(shaper.amplitudes, shaper.times, 0.74)
    print(f'{label:26s} {median:9.3f} {p95:9.3f} {len(shaper.times):4d} '
          f"{m['duration_periods']:9.4f} {m['insensitivity']:7.3f} "
          f"{m['high_mode_excitation']:8.1f}")


def refusal_ms(repeats, cold=True, **kw):
    """Median and p95 (ms) of refusing design_shaper(**kw); fails if it designs."""
    times = []
    for _ in range(repeats):
        if cold:
            clear_caches()
        start = time.perf_counter()
        try:
            design_shaper(**kw)
        except ShaperDesignError:
            times.append(time.perf_counter() - start)
        else:
            raise SystemExit(f'not refused: {kw}')
    return 1e3 * np.median(times), 1e3 * np.percentile(times, 95)


def refusals(repeats):
    print('\nrefusals (cold caches): the feasibility bound against the optimiser alone '
          '(as before the bound), same run:')
    print(f"{'request':34s} {'med ms':>9s} {'p95 ms':>9s} {'optimiser s':>12s}")
    for method, a_max, vtol, band in OUT_OF_REACH:
        median, p95 = refusal_ms(repeats, method=method, vtol=vtol, band=band,
                                 negative_amplitude=a_max)
        kind = 'positive' if a_max == 0 else 'um' if a_max == 1 else 'sna'
        start = time.perf_counter()
        found = optimise_band(family_for(kind, a_max), Spec('band', 0.0, vtol, band))
        alone = time.perf_counter() - start
        assert found is None, (method, band)
        print(f'{method}({a_max:g}) V<={vtol:g} {list(band)}'.ljust(34) +
              f' {median:9.3f} {p95:9.3f} {alone:12.2f}')
    samples = [refusal_ms(repeats, **kw)[0] for kw in BAD_REQUESTS]
    print(f'{len(BAD_REQUESTS)} bad requests (validation)'.ljust(34) +
          f' {np.median(samples):9.3f} {np.percentile(samples, 95):9.3f}')
    for method in ('ei', 'um_ei', '2hump_ei'):
        first, _ = refusal_ms(1, method=method, damping_ratio=0.9)
        again, p95 = refusal_ms(repeats, cold=False, method=method, damping_ratio=0.9)
        print(f'{method} damping 0.9: first {first:.0f} ms, again'.ljust(34) +
              f' {again:9.3f} {p95:9.3f}')


def main():
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--repeats', type=int, default=20)
    parser.add_argument('--restarts', type=int, default=40)
    parser.add_argument('--refusals-only', action='store_true',
                        help='only the refusal figures (a minute instead of many)')
    args = parser.parse_args()
    design_shaper('um_si', 0.74)  # import scipy once
    if args.refusals_only:
        refusals(args.repeats)
        return
    print(f"{'method':26s} {'med ms':>9s} {'p95 ms':>9s} {'n':>4s} {'periods':>9s} "
          f"{'I(5%)':>7s} {'HM %':>8s}")
    for method in FIXED:
        row(method, *timed(method, args.repeats))
    for method, a_max in SI_CASES:
        for width in WIDTHS:
            row(f'{method}({a_max:g}) I={width:g}',
                *timed(method, args.repeats, insensitivity=width, negative_amplitude=a_max))

    print('\nonline retuning: cold SNA-SI / UM-SI designs over A_max 0..1 (step 0.1) x '
          'I 0.10..0.65 (step 0.05), Vtol 5 %:')
    samples = []
    for a_max in np.round(np.arange(0.0, 1.0001, 0.1), 2):
        for width in np.round(np.arange(0.10, 0.6501, 0.05), 2):
            _, median, _ = timed('sna_si', 1, insensitivity=width, negative_amplitude=a_max)
            samples.append(median)
    samples = np.array(samples)
    print(f'  {len(samples)} designs: median {np.median(samples):.1f} ms, '
          f'p95 {np.percentile(samples, 95):.1f} ms, max {samples.max():.1f} ms, '
          f'{np.mean(samples < 50) * 100:.0f} % under 50 ms')

    print(f'\nminimality and speed against a naive multistart ({args.restarts} random '
          'restarts, no table), same run:')
    print(f"{'case':26s} {'library':>9s} {'multistart':>11s} {'ratio':>7s} {'lib ms':>8s} "
          f"{'naive s':>8s}")
    for method, a_max in SI_CASES:
        for width in (0.5, 0.65):
            band = (1 - width / 2, 1 + width / 2)
            shaper, median, _ = timed(method, 3, insensitivity=width, negative_amplitude=a_max)
            start = time.perf_counter()
            kind = 'positive' if a_max == 0 else 'um' if a_max == 1 else 'sna'
            found = random_restart_design(kind, a_max, band, restarts=args.restarts)
            naive = time.perf_counter() - start
            library = shaper.duration * 0.74
            best = found[1][-1] if found is not None else float('nan')
            print(f'{method}({a_max:g}) I={width:g}'.ljust(26) +
                  f' {library:9.4f} {best:11.4f} {library / best:7.4f} {median:8.2f} {naive:8.2f}')
    refusals(args.repeats)


if __name__ == '__main__':
    main()
