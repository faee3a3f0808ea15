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
Offline builder of the warm-start and reach tables, and the random-restart yardstick.

Not on the runtime path: the warm-start table
(:data:`~input_shaper_ros.starting_guesses.TABLE_PATH`) is rebuilt by hand,
by continuation over the widths plus random restarts; the reach table
(:data:`~input_shaper_ros.reach.REACH_PATH`) by continuation of the band
ratio to the widest the optimiser holds (CPU seconds to minutes per node;
at a damping ratio above zero the row is printed, not stored)::

    python -m input_shaper_ros.table_builder --build-table
    python -m input_shaper_ros.table_builder --build-reach --a-max 1 --vtol 0.05 0.01
    python -m input_shaper_ros.table_builder --build-reach --a-max 1 --vtol 0.05 --damping 0.1

:func:`random_restart_design` is the same optimiser from random starts and
no table: the benchmarks and tests measure the table's designs against it.

The warm-start table holds minimum-duration designs at A_max 0, 0.25, 0.5,
0.75, 1 x I 0.04..1.20, Vtol 5 %, zero damping; other Vtol and damping ratios
start from it too. Against 30 random restarts without it, every library
design is as short to 1e-4 periods, at milliseconds instead of seconds.

The reach table: per band family and Vtol node in :data:`REACH_VTOLS`, the
band ratio is widened step by step from the last design, each failed step
also trying the library's own starts, up to :data:`MAX_IMPULSES` impulses;
the widest design held is stored as the row's witness, row by row
(``--build-reach`` alone rebuilds every family at every node). On one core
of a 2-core machine the rows at Vtol 0.01-0.2 take minutes each (36 min
for 18 of them), those at 0.5-0.95 from 8 s (UM-SI at 0.5) to 9 min (SI at
0.95). Every witness holds its band on the library's check
(``test/test_reach.py``) and on a grid 5 times finer (worst excess 8.5e-8,
inside the check's 1e-7 slack).
"""
import argparse
import json
import math
import sys

import numpy as np

from .amplitude_families import family_for
from .band_optimiser import MAX_IMPULSES, optimise, Spec, tidy, WARM_FTOL
from .reach import REACH_PATH
from .robust_designs import optimise_band
from .starting_guesses import band_guesses, random_guesses, TABLE_A_MAX, TABLE_PATH, TABLE_WIDTHS

__all__ = ['build_table', 'polish_table', 'random_restart_design', 'band_reach_row',
           'REACH_VTOLS', 'main']

#: Vtol nodes of the reach table: a request is bounded by the node at or above
#: its Vtol, and designed from the witnesses at or below it.
REACH_VTOLS = (0.01, 0.05, 0.1, 0.2, 0.5, 0.8, 0.95)


def build_table(restarts=12, seed=1, progress=None, a_max_values=TABLE_A_MAX):
    """Minimum-duration designs over a_max_values x TABLE_WIDTHS (Vtol 5 %)."""
    rng = np.random.default_rng(seed)
    families = {}
    for a_max in a_max_values:
        amps = family_for('sna', a_max)
        rows, previous = [], None
        for width in TABLE_WIDTHS:
            band = (1.0 - width / 2.0, 1.0 + width / 2.0)
            guesses = band_guesses(amps, band) + list(random_guesses(amps, band, restarts, rng))
            if previous is not None:
                full, times = previous
                guesses.append((full, times * 1.02))
                guesses.append(_insert_impulses(amps, full, times))
            found = optimise(Spec('band', 0.0, 0.05, band), amps, guesses)
            if found is None:
                raise RuntimeError(f'table: no design for A_max {a_max}, I {width}')
            previous = found
            rows.append({'insensitivity': width, 'times': found[1].tolist(),
                         'amplitudes': found[0].tolist()})
            if progress:
                progress(f'A_max {a_max:.2f} I {width:.2f}: {len(found[1])} impulses, '
                         f'{found[1][-1]:.4f} periods')
        families[f'{a_max:g}'] = rows
    return polish_table({'vtol': 0.05, 'damping_ratio': 0.0, 'families': families})


def _degenerate(amplitudes, times):
    _, times = tidy(amplitudes, times)
    return len(times) > 1 and np.min(np.diff(times)) < 1e-6


def polish_table(table, tolerance=1e-5):
    """
    Replace degenerate rows (impulses that coincide without cancelling).

    Such optima have an equally short twin with fewer impulses; the twin is a
    better warm start. Each is re-solved from its non-degenerate neighbours
    and kept if it is no longer than the row by more than `tolerance`.
    """
    for key, rows in table['families'].items():
        amps = family_for('sna', float(key))
        clean = [r for r in rows if not _degenerate(r['amplitudes'], r['times'])]
        for row in rows:
            if not _degenerate(row['amplitudes'], row['times']):
                continue
            width = row['insensitivity']
            near = sorted(clean, key=lambda r: abs(r['insensitivity'] - width))[:2]
            band = (1.0 - width / 2.0, 1.0 + width / 2.0)
            found = optimise(Spec('band', 0.0, 0.05, band), amps,
                             [(np.array(r['amplitudes']), np.array(r['times'])) for r in near])
            if found is not None and found[1][-1] <= row['times'][-1] + tolerance \
                    and not _degenerate(*found):
                row['amplitudes'], row['times'] = found[0].tolist(), found[1].tolist()
    return table


def _insert_impulses(amps, full, times):
    """Return the design with one more impulse (pair) in its longest gap: (amplitudes, times)."""
    k = int(np.argmax(np.diff(times)))
    count = amps.step
    new_times = np.insert(times, k + 1, times[k] + np.diff(times)[k] * (np.arange(count) + 1)
                          / (count + 1))
    n = len(new_times)
    if amps.kind == 'positive':
        return np.insert(full, k + 1, 0.0), new_times
    return amps.guess_amplitudes(n), new_times


def random_restart_design(kind, a_max, band, vtol=0.05, zeta=0.0, restarts=40, seed=0):
    """Return the best of `restarts` random starts, no table: the yardstick for minimality."""
    amps = family_for(kind, a_max)
    rng = np.random.default_rng(seed)
    return optimise(Spec('band', zeta, vtol, band), amps,
                    list(random_guesses(amps, band, restarts, rng)))


def _geometric_band(ratio):
    """Return the band of this ratio centred (geometrically) on the modeled frequency."""
    return (1.0 / math.sqrt(ratio), math.sqrt(ratio))


def band_reach_row(amps, vtol, start_ratio=1.15, growth=1.1, resolution=1.02, zeta=0.0):
    """
    Widest band ratio the optimiser holds for family `amps` at `vtol` and `zeta`: a table row.

    Continuation: from a design at `start_ratio`, the band is widened by a
    factor (grown after a success, its square root after a failure, down to
    `resolution`), each time from the last design stretched to the new band,
    as it is and with one more impulse (pair), up to
    :data:`~input_shaper_ros.band_optimiser.MAX_IMPULSES`, and before a
    step is given up from the library's own starts too (so the reach is at
    least what a request designs). The row keeps the
    widest design: it holds V <= vtol over its band (checked by the optimiser).
    The table holds undamped rows only; a damped row is a measurement.
    """
    ratio = start_ratio
    found = optimise_band(amps, Spec('band', zeta, vtol, _geometric_band(ratio)))
    while found is None and ratio > 1.0005:
        ratio = 1.0 + (ratio - 1.0) / 3.0
        found = optimise_band(amps, Spec('band', zeta, vtol, _geometric_band(ratio)))
    if found is None:
        return {'vtol': vtol, 'ratio': 1.0, 'band': [1.0, 1.0], 'amplitudes': [1.0],
                'times': [0.0]}
    step = growth
    while step > resolution:
        wider = ratio * step
        amplitudes, times = found
        times = times * math.sqrt(wider / ratio)  # the band's low edge moves down by this
        guesses = [(amplitudes, times)]
        if len(times) + amps.step <= MAX_IMPULSES:
            guesses.append(_insert_impulses(amps, amplitudes, times))
        spec = Spec('band', zeta, vtol, _geometric_band(wider))
        widened = optimise(spec, amps, guesses, ftol=WARM_FTOL)
        if widened is None:
            widened = optimise_band(amps, spec)  # the library's own starts: another structure
        if widened is None:
            step = math.sqrt(step)
        else:
            ratio, found, step = wider, widened, min(step ** 1.5, 1.5)
    return {'vtol': vtol, 'ratio': ratio, 'band': list(_geometric_band(ratio)),
            'amplitudes': found[0].tolist(), 'times': found[1].tolist()}


def build_reach(a_max_values=TABLE_A_MAX, vtols=REACH_VTOLS, progress=None, dampings=(0.0,)):
    """
    Measure the band reach of these A_max at these Vtol nodes; write each row as it comes.

    Rows at a damping ratio above zero are reported through `progress` only.
    """
    for a_max in a_max_values:
        amps = family_for('sna', a_max)
        for vtol in vtols:
            for zeta in dampings:
                row = band_reach_row(amps, vtol, zeta=zeta)
                if progress:
                    progress(f'{amps!r} Vtol {vtol:g} damping {zeta:g}: ratio '
                             f'{row["ratio"]:.3f}, {len(row["times"])} impulses')
                if zeta == 0.0:
                    _write_band_row(f'{a_max:g}', row)  # row by row: a long build keeps its rows


def _write_band_row(key, row):
    """Add or replace one band row (family `key`, its Vtol) in the table on disk."""
    on_disk = json.loads(REACH_PATH.read_text()) if REACH_PATH.exists() else {'band': {}}
    rows = [r for r in on_disk['band'].get(key, []) if r['vtol'] != row['vtol']] + [row]
    on_disk['band'][key] = sorted(rows, key=lambda r: r['vtol'])
    on_disk['band'] = dict(sorted(on_disk['band'].items(), key=lambda kv: float(kv[0])))
    REACH_PATH.parent.mkdir(exist_ok=True)
    REACH_PATH.write_text(json.dumps(on_disk, indent=1))


def main(argv=None):
    """Rebuild the warm-start table (--build-table) or rows of the reach table (--build-reach)."""
    parser = argparse.ArgumentParser(description=main.__doc__)
    build = parser.add_mutually_exclusive_group(required=True)
    build.add_argument('--build-table', action='store_true')
    build.add_argument('--build-reach', action='store_true')
    parser.add_argument('--restarts', type=int, default=12)
    parser.add_argument('--a-max', type=float, nargs='+', default=list(TABLE_A_MAX),
                        help='rebuild only these families, keeping the others')
    parser.add_argument('--vtol', type=float, nargs='+', default=list(REACH_VTOLS),
                        help='band reach: only these Vtol nodes, in this order')
    parser.add_argument('--damping', type=float, nargs='+', default=[0.0],
                        help='band reach at these damping ratios; damped rows are printed, '
                             'not stored')
    args = parser.parse_args(argv)
    progress = lambda line: print(line, file=sys.stderr, flush=True)  # noqa: E731
    if args.build_reach:
        build_reach(args.a_max, args.vtol, progress, args.damping)
        return
    table = build_table(args.restarts, progress=progress, a_max_values=args.a_max)
    if TABLE_PATH.exists():
        kept = json.loads(TABLE_PATH.read_text())
        kept['families'].update(table['families'])
        table = kept
    table['families'] = dict(sorted(table['families'].items(), key=lambda kv: float(kv[0])))
    TABLE_PATH.parent.mkdir(exist_ok=True)
    TABLE_PATH.write_text(json.dumps(table, indent=1))


if __name__ == '__main__':
    main()
