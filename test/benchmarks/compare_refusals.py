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
No new refusals: what the reach table refuses, sent to an older checkout of the library.

    PYTHONPATH=test .venv/bin/python -m benchmarks.compare_refusals OLD_CHECKOUT [--quick]
        [--vtol V ...]

Over a grid (families x Vtol x band ratios just past the tabulated bound)
every request this checkout refuses by its table is designed by
OLD_CHECKOUT (a checkout from before the table, e.g. a worktree of the
main branch), in a subprocess of its own. Prints every request the old
library designs and this one refuses (a new false refusal), and the count.
Takes CPU minutes: the old library gives up on each request slowly.
"""
import argparse
import json
import sys

from benchmarks.checkouts import run_in_checkout
from input_shaper_ros import reach
from input_shaper_ros.amplitude_families import family_for
from input_shaper_ros.shapers import design_shaper, ShaperDesignError

BAND_FAMILIES = [('si', 0.0), ('sna_si', 0.1), ('sna_si', 0.25), ('sna_si', 0.4),
                 ('sna_si', 0.5), ('sna_si', 0.75), ('sna_si', 0.9), ('um_si', 1.0)]
VTOLS = [1e-4, 0.001, 0.01, 0.03, 0.05, 0.08, 0.2, 0.35, 0.5, 0.65, 0.8, 0.9, 0.95]
PAST = [1.001, 1.1]

#: Run in the old checkout: one request (JSON on argv) -> 'designed' or 'refused'.
OLD_SIDE = """
import json, sys
from input_shaper_ros.shapers import design_shaper, ShaperDesignError
kw = json.loads(sys.argv[1])
try:
    design_shaper(**kw)
    print('designed')
except ShaperDesignError:
    print('refused')
"""


def requests(quick, vtols=VTOLS):
    for method, a_max in BAND_FAMILIES[::3] if quick else BAND_FAMILIES:
        for vtol in vtols[::3] if quick else vtols:
            bounded = reach.band_reach(family_for('sna', a_max), 0.0, vtol)
            if bounded is None:  # not tabulated: decided as before
                continue
            for factor in PAST:
                ratio = bounded.bound * factor
                yield {'method': method, 'frequency_hz': 1.0, 'vtol': vtol,
                       'negative_amplitude': a_max,
                       'band': [ratio ** -0.5, ratio ** 0.5]}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('old_checkout')
    parser.add_argument('--quick', action='store_true', help='a third of the grid')
    parser.add_argument('--vtol', type=float, nargs='+', default=VTOLS, help='only these Vtol')
    args = parser.parse_args()
    refused = new_refusals = 0
    for kw in requests(args.quick, args.vtol):
        try:
            design_shaper(**kw)
            continue  # designed here: nothing to compare
        except ShaperDesignError as error:
            reason = str(error)
        refused += 1
        old = run_in_checkout(args.old_checkout, ['-c', OLD_SIDE, json.dumps(kw)],
                              cwd=args.old_checkout).strip()
        if old != 'refused':
            new_refusals += 1
            print(f'NEW REFUSAL {kw}: old {old}; here: {reason}', flush=True)
    print(f'{refused} requests refused here; {new_refusals} of them designed by the old '
          'checkout')
    return 1 if new_refusals else 0


if __name__ == '__main__':
    sys.exit(main())
