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
Refusal benchmark: requests just past the library's reach, refused cold.

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_refusals [--no-baseline]

Every request is timed in this process with every cache cleared first
(designs, refusals, the warm-start and reach tables): a first request.

* band: SI, SNA-SI (tabulated and untabulated A_max) and UM-SI, undamped,
  at Vtol on and between the reach table's nodes, bands of ratio 1.001 to 2
  times the reach bound (5 % past the widest measured at the node at or
  above the Vtol), placed low, centred and high;
* the baseline, same run: the optimiser alone (``optimise_band``, no
  feasibility bound and no table) on a subset of the same requests (ratio
  1.02 times the bound, centred, Vtol 0.05 and 0.2) -- what each refusal
  cost before the table;
* feasible requests just inside the edge (ratio 0.98 of the widest
  measured, at the nodes): they must still be designed, and their time;
* damped EI past its fold: every EI family at Vtol 0.01, 0.05 and 0.2 and
  damping 0.9, a first request each (the continuation runs to where it
  stops), with ``--ei-baseline OLD_CHECKOUT`` the same requests through an
  older checkout of the library in a subprocess, same run.
"""
import argparse
import json
import time

from benchmarks.checkouts import run_in_checkout
from input_shaper_ros import reach, robust_designs, starting_guesses
from input_shaper_ros.amplitude_families import family_for
from input_shaper_ros.band_optimiser import Spec
from input_shaper_ros.shapers import design_shaper, ShaperDesignError
import numpy as np

#: (method, A_max): 0.4 and 0.9 are between the tabulated A_max.
BAND_FAMILIES = [('si', 0.0), ('sna_si', 0.25), ('sna_si', 0.4), ('sna_si', 0.5),
                 ('sna_si', 0.75), ('sna_si', 0.9), ('um_si', 1.0)]
BAND_VTOLS = [1e-4, 0.003, 0.01, 0.03, 0.05, 0.07, 0.2, 0.35, 0.6, 0.9, 0.97]
#: Band ratios past the reach bound, as factors of it.
PAST = [1.001, 1.02, 1.1, 1.5, 2.0]


def cold():
    """Forget every cached design, refusal and table."""
    robust_designs.clear_caches()
    reach.load_reach.cache_clear()
    starting_guesses.load_table.cache_clear()


def placed(ratio, where):
    """Return a band of this ratio with 0 < low < 1 < high: low, centred or high round 1."""
    centre = {'low': 0.2, 'centre': 0.5, 'high': 0.8}[where]
    low = ratio ** -centre
    return (low, low * ratio)


def timed_refusal(call):
    """Seconds to a ShaperDesignError from `call`, cold; raises if it designs."""
    cold()
    start = time.perf_counter()
    try:
        call()
    except ShaperDesignError as error:
        elapsed = time.perf_counter() - start
        if '\n' in str(error) or not str(error):
            raise AssertionError(f'not a one-line reason: {error!r}') from None
        return elapsed
    raise AssertionError('designed a request past the reach')


def stats(label, seconds, baseline=None):
    ms = np.array(seconds) * 1e3
    line = (f'{label:<38} {len(ms):5d}  {np.median(ms):9.3f}  {np.percentile(ms, 99):9.3f}  '
            f'{ms.max():9.3f}')
    if baseline:
        base = np.array(baseline) * 1e3
        line += f'   | {len(base):3d}  {np.median(base):9.0f}  {base.max():9.0f}'
    print(line, flush=True)


def reach_of(a_max, vtol):
    return reach.band_reach(family_for('sna', a_max), 0.0, vtol)


def tabulated():
    """List (method, A_max, Vtol) of BAND_FAMILIES x BAND_VTOLS that the reach table bounds."""
    return [(method, a_max, vtol) for method, a_max in BAND_FAMILIES for vtol in BAND_VTOLS
            if reach_of(a_max, vtol) is not None]


def band_requests():
    for method, a_max, vtol in tabulated():
        edge = reach_of(a_max, vtol).bound
        for factor in PAST:
            for where in ('low', 'centre', 'high'):
                yield method, a_max, vtol, placed(edge * factor, where)


EI_METHODS = ['ei', 'um_ei', '2hump_ei', 'um_2hump_ei', '3hump_ei', 'um_3hump_ei']
EI_VTOLS = [0.01, 0.05, 0.2]


def ei_refusals():
    """Return {method: [(vtol, seconds, limit named)]}: damping 0.9, each request cold."""
    out = {}
    for method in EI_METHODS:
        for vtol in EI_VTOLS:
            robust_designs.clear_caches()
            design_shaper(method, 0.74, 0.0, vtol)  # the undamped design is not what is timed
            start = time.process_time()
            try:
                design_shaper(method, 0.74, 0.9, vtol)
                limit = 'designed'
            except ShaperDesignError as error:
                limit = str(error).rsplit('about ', 1)[-1].split()[0]
            out.setdefault(method, []).append((vtol, time.process_time() - start, limit))
    return out


def print_ei_refusals(old_checkout):
    print(f'\ndamped EI at damping 0.9, first request (CPU s; Vtol {EI_VTOLS}), '
          'the limit each names' + (f'; before: {old_checkout}' if old_checkout else ''))
    now = ei_refusals()
    before = None
    if old_checkout:
        before = json.loads(run_in_checkout(old_checkout, ['-m', __spec__.name, '--ei-json']))
    for method, rows in now.items():
        line = f'{method:<12} ' + '  '.join(f'{s:5.2f} ({limit})' for _, s, limit in rows)
        if before:
            line += '   | ' + '  '.join(f'{s:5.2f} ({limit})' for _, s, limit in before[method])
        print(line, flush=True)
    seconds = np.array([s for rows in now.values() for _, s, _ in rows])
    summary = f'all {len(seconds)}: median {np.median(seconds):.2f} s, max {seconds.max():.2f} s'
    if before:
        old = np.array([s for rows in before.values() for _, s, _ in rows])
        summary += (f'; before: median {np.median(old):.2f} s, max {old.max():.2f} s '
                    f'(median ratio {np.median(old / seconds):.1f}x)')
    print(summary)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--no-baseline', action='store_true',
                        help='skip the optimiser-alone baseline (seconds per request)')
    parser.add_argument('--ei-baseline', metavar='OLD_CHECKOUT',
                        help='time the damped-EI refusals in this older checkout too')
    parser.add_argument('--ei-only', action='store_true', help='only the damped-EI refusals')
    parser.add_argument('--ei-json', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.ei_json:  # the baseline's subprocess
        print(json.dumps(ei_refusals()))
        return
    if args.ei_only:
        print_ei_refusals(args.ei_baseline)
        return
    print(f'{"refused cold (ms)":<38} {"n":>5}  {"median":>9}  {"p99":>9}  {"max":>9}   '
          f'| before: optimiser alone (ms): n, median, max')
    band = list(band_requests())
    by_family = {}
    for method, a_max, vtol, rng in band:
        seconds = timed_refusal(lambda: design_shaper(method, 0.74, 0.0, vtol, band=rng,
                                                      negative_amplitude=a_max))
        by_family.setdefault((method, a_max), []).append(seconds)
    baseline = {}
    if not args.no_baseline:
        for method, a_max, vtol in tabulated():
            amps = family_for('sna', a_max)
            if vtol in (0.05, 0.2):
                rng = placed(reach_of(a_max, vtol).bound * 1.02, 'centre')
                cold()
                start = time.perf_counter()
                found = robust_designs.optimise_band(amps, Spec('band', 0.0, vtol, rng))
                baseline.setdefault((method, a_max), []).append(time.perf_counter() - start)
                if found is not None:
                    print(f'  note: the optimiser alone designs {method} A_max {a_max} '
                          f'Vtol {vtol} band {rng} (past the table)')
    untabulated = sorted({(m, a) for m, a in BAND_FAMILIES} - set(by_family))
    if untabulated:
        print(f'  not tabulated (the optimiser decides, as before): {untabulated}')
    for (method, a_max), seconds in by_family.items():
        stats(f'{method} A_max {a_max:g}, ratio x{PAST[0]}-x{PAST[-1]}', seconds,
              baseline.get((method, a_max)))
    stats('all band refusals', [s for v in by_family.values() for s in v],
          [s for v in baseline.values() for s in v])

    print(f'\n{"designed cold, ratio 0.98 of the widest":<38} {"ms":>9}  impulses')
    for method, a_max, vtol in tabulated():
        here = reach_of(a_max, vtol)
        if here.vtol_node == vtol and here.a_max_node == a_max:  # a tabulated node itself
            rng = placed(here.measured * 0.98, 'centre')
            cold()
            start = time.perf_counter()
            shaper = design_shaper(method, 0.74, 0.0, vtol, band=rng, negative_amplitude=a_max)
            elapsed = (time.perf_counter() - start) * 1e3
            print(f'{method} A_max {a_max:g} Vtol {vtol:g} ratio {rng[1] / rng[0]:.3f}'
                  f'{"":<4} {elapsed:9.1f}  {len(shaper.times)}', flush=True)
    print(f'\n{len(band)} band refusals, each a one-line ShaperDesignError')
    print_ei_refusals(args.ei_baseline)


if __name__ == '__main__':
    main()
