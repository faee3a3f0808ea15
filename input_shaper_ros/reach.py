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
The library's measured reach: the widest SI band per family and Vtol.

Measured once offline (:mod:`input_shaper_ros.table_builder`,
``--build-reach``) and checked before any optimiser runs, so that a request
past the edge is refused in microseconds instead of seconds. Band designs,
undamped: per amplitude family (A_max 0, 0.25, 0.5, 0.75, 1) and Vtol node,
the widest band ratio high / low a continuation of the optimiser reaches
with at most 15 impulses, and the design that holds it (the witness).
Undamped, V depends on w t only, so the witness rescaled in time holds every
band of that ratio or less; a larger Vtol is easier, so a node's witness
holds at every larger Vtol, and a node's reach (with a margin) bounds every
smaller Vtol. Families and nodes not in the table are decided by the
optimiser, as without it.

A request wider than :data:`REACH_MARGIN` times the widest ratio measured at
the Vtol node at or above its own is refused in one line, e.g. ``um_si``
over [0.44, 2.3] at Vtol 0.05: "... (ratio 5.227): the widest band this
library reaches at Vtol 0.05 is ratio 4.761". Inside the bound, a request
the usual starts miss is designed from a witness stretched in time onto its
band, then shortened. The widest band ratios (``data/reach_table.json``)::

    Vtol                 0.01    0.05    0.1     0.2     0.5     0.8     0.95
    SI (A_max 0)         7.425  11.022  13.798  19.042  238.8   2312    13777
    SNA-SI, A_max 0.25   3.490   5.198   6.452   8.656  24.06   462.2   637.0
    SNA-SI, A_max 0.5    3.490   5.088   6.452   8.473  19.06   78.31   1576
    SNA-SI, A_max 0.75   3.403   4.945   6.212   8.235  23.44   36.96   108.0
    UM-SI (A_max 1)      3.297   4.761   5.905   8.003  13.98   27.01   58.85

The rows above Vtol 0.2 show the continuation's limits as much as the
families': the SNA-SI rows do not fall with A_max there, and two end with
fewer than 15 impulses. An analytic bound (a degree-30 polynomial in
exp(j w tau) and Chebyshev) is much weaker than this: 15 impulses at free
times hold V <= 0.5 over ratio 238.8, where such a bound refuses from 71.

Damped requests have no bound before the optimiser: damping lets V decay
after the last impulse and extends the reach (UM-SI at damping 0.02 and
ratio 5.0, past the undamped 4.761, is designed), and damped rows are no
help either: the same continuation reaches ratio 6.87 at damping 0.02, 5.90
at 0.1 and 17.7 at 0.3 (UM-SI, Vtol 0.05), not monotonic in damping, so a
row at one damping says nothing of those between. Above Vtol 0.95 and for
damped band requests the optimiser decides, and near the edge can give up
slowly (UM-SI at damping 0.02 past ratio 6: 8 s; SI at damping 0.02 and
ratio 10.5: 27 s).
"""
from dataclasses import dataclass
from functools import lru_cache
import json
from pathlib import Path

import numpy as np

__all__ = ['REACH_PATH', 'BandReach', 'band_reach', 'load_reach', 'REACH_MARGIN']

REACH_PATH = Path(__file__).with_name('data') / 'reach_table.json'
#: A band this much wider than the widest measured at the Vtol node at or
#: above a request's is refused: the optimiser's own starts sometimes get a
#: little further than the measured continuation (0.2 % for UM-SI at Vtol 5 %).
REACH_MARGIN = 1.05


@dataclass(frozen=True)
class BandReach:
    """
    How wide a band the library designs: the bound it refuses past, and the designs it has.

    ``bound`` is :data:`REACH_MARGIN` times the widest ratio measured at the
    Vtol node at or above the request's (at A_max between two tabulated
    ones, the wider of the two): a larger Vtol reaches at least as far, so
    no request past the bound is designed. ``measured``, ``vtol_node`` and
    ``a_max_node`` name that node. ``witnesses`` are (band, amplitudes, times), normalized,
    each holding V <= the request's Vtol over its band: the widest designs
    at the nodes at or below the request's Vtol (for an A_max between two
    tabulated ones, those of its neighbours with negative impulses).
    """

    bound: float
    measured: float
    vtol_node: float
    a_max_node: float
    witnesses: tuple


@lru_cache(maxsize=1)
def load_reach():
    """Return the reach table as stored: {'band': {A_max: [rows by Vtol]}}; empty without it."""
    if not REACH_PATH.exists():
        return {'band': {}}
    return json.loads(REACH_PATH.read_text())


def _widest(rows):
    return max(rows, key=lambda row: row['ratio']) if rows else None


def band_reach(amps, zeta, vtol):
    """
    Return the :class:`BandReach` of family `amps` at (zeta, vtol), or None if not tabulated.

    Only undamped requests are tabulated (damped ones go to the optimiser),
    and only up to the largest Vtol node (above it nothing bounds the
    reach); an A_max outside the tabulated ones is not tabulated either.
    """
    families = {float(k): rows for k, rows in load_reach()['band'].items()}
    if zeta > 0.0 or not families:
        return None
    key = amps.table_key
    if key in families:
        keys = [key]
    else:
        lower = [k for k in families if k < key]
        upper = [k for k in families if k > key]
        if not lower or not upper:
            return None
        keys = [max(lower), min(upper)]
    above, witnesses = [], []
    for k in keys:
        rows = families[k]
        node = min((row for row in rows if row['vtol'] >= vtol * (1.0 - 1e-12)),
                   key=lambda row: row['vtol'], default=None)
        if node is None:
            return None
        above.append((_widest([row for row in rows if row['vtol'] <= node['vtol']]), k))
        below = _widest([row for row in rows if row['vtol'] <= vtol * (1.0 + 1e-12)])
        if below is not None and (k == 0.0) == (key == 0.0):
            witnesses.append((tuple(below['band']), np.array(below['amplitudes']),
                              np.array(below['times'])))
    widest, a_max = max(above, key=lambda pair: pair[0]['ratio'])
    return BandReach(REACH_MARGIN * widest['ratio'], widest['ratio'], widest['vtol'], a_max,
                     tuple(witnesses))
