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
Amplitude families of the robust shapers, as small objects (Sections I and IV).

A design vector is x = [gaps (n - 1), free amplitudes]; a family says which
amplitudes are free, how they expand to the full vector, their bounds and
the linear constraints on them:

* positive: 0 <= A_i, sum 1 (every amplitude free);
* unity magnitude (UM): A_i = +-1 alternating (none free);
* specified negative amplitude (SNA), eqs. (4)-(6): odd impulses free in
  [A_max, 1], even ones -A_max, running sums in [0, 1]. Interior positive
  impulses are bounded below by A_max, so two -A_max impulses can never
  merge into one of -2 A_max.

:func:`family_for` picks the family of a (kind, A_max) pair: SNA(0) is the
positive family, SNA(1) the UM one.
"""
import math

import numpy as np

__all__ = ['PositiveFamily', 'UnityMagnitudeFamily', 'SnaFamily', 'family_for',
           'NEGLIGIBLE_AMPLITUDE']

#: A negative amplitude this small designs as zero: the positive shaper.
NEGLIGIBLE_AMPLITUDE = 1e-9


class _Family:
    """What every family shares: the equality sum(A) = 1 and the running-sum map."""

    kind = ''
    name = ''
    #: Impulses added or removed at a time (UM and SNA keep an odd count).
    step = 2
    a_max = 0.0

    def __eq__(self, other):
        return type(self) is type(other) and self.a_max == other.a_max

    def __hash__(self):
        return hash((self.kind, self.a_max))

    def __repr__(self):
        return f'{type(self).__name__}({self.a_max:g})'

    def linear_constraints(self, n):
        """SLSQP dicts: sum of amplitudes 1, and the family's running-sum rows."""
        free = self.count_free(n)
        if free == 0:
            return []
        expand = self.expand_jacobian(n)
        offset = self.expand(n, np.zeros(free))  # fixed (negative) part
        lower = np.tril(np.ones((n, n)))
        running = lower @ expand  # running sums as a linear map of free amps
        running_offset = lower @ offset
        total = running[-1]
        cons = [{'type': 'eq',
                 'fun': lambda x, t=total, c=running_offset[-1]:
                     np.array([t @ x[n - 1:] + c - 1.0]),
                 'jac': lambda x, t=total: np.concatenate([np.zeros(n - 1), t])[None, :]}]
        return cons + self._running_sum_constraints(n, running, running_offset)

    def _running_sum_constraints(self, n, running, running_offset):
        return []

    def valid_count(self, n):
        return n >= 3 and n % 2 == 1

    def amplitudes_hold(self, amplitudes):
        """Check the family's own amplitude rules, apart from the optimiser."""
        return True

    def free_part(self, full):
        """Return the free amplitudes of a full amplitude vector."""
        return np.zeros(0)

    def conform(self, full):
        """Return a full amplitude vector projected onto the family."""
        return self.expand(len(full), self.free_part(full))


class PositiveFamily(_Family):
    """0 <= A_i <= 1, sum 1: the SI, ZV and EI family."""

    kind = 'positive'
    name = 'positive'
    step = 1
    table_key = 0.0
    #: Scale of a positive design's duration (the others are shorter).
    duration_shrink = 1.0

    def count_free(self, n):
        return n

    def expand(self, n, free):
        return np.asarray(free, dtype=float)

    def expand_jacobian(self, n):
        return np.eye(n)

    def bounds(self, n):
        return [(0.0, 1.0)] * n

    def valid_count(self, n):
        return n >= 2

    def amplitudes_hold(self, amplitudes):
        return not np.any(amplitudes < -1e-9)

    def free_part(self, full):
        return np.asarray(full, dtype=float)

    def conform(self, full):
        return np.asarray(full, dtype=float)

    def guess_amplitudes(self, n):
        """EI-like bell-shaped amplitudes."""
        bell = np.array([math.comb(n - 1, i) for i in range(n)], dtype=float) ** 0.6
        return bell / bell.sum()

    def base_impulse_count(self, width):
        return 2 + int(width / 0.33)


class UnityMagnitudeFamily(_Family):
    """A_i = +1, -1, +1, ...: nothing free but the times."""

    kind = 'um'
    name = 'unity-magnitude'
    a_max = 1.0
    table_key = 1.0
    duration_shrink = 1.0 - 0.45

    def count_free(self, n):
        return 0

    def expand(self, n, free):
        amps = np.empty(n)
        amps[0::2] = 1.0
        amps[1::2] = -1.0
        return amps

    def expand_jacobian(self, n):
        return np.zeros((n, 0))

    def bounds(self, n):
        return []

    def guess_amplitudes(self, n):
        return self.expand(n, [])

    def base_impulse_count(self, width):
        return 3 + 2 * int(width / 0.3)


class SnaFamily(_Family):
    """Specified negative amplitude, eqs. (4)-(6): odd in [A_max, 1], even -A_max."""

    kind = 'sna'
    name = 'specified-negative-amplitude'

    def __init__(self, a_max):
        self.a_max = float(a_max)
        self.table_key = self.a_max
        self.duration_shrink = 1.0 - 0.45 * self.a_max

    def count_free(self, n):
        return (n + 1) // 2

    def expand(self, n, free):
        amps = np.empty(n)
        amps[0::2] = free
        amps[1::2] = -self.a_max  # eq. (5)
        return amps

    def expand_jacobian(self, n):
        jac = np.zeros((n, (n + 1) // 2))
        jac[0::2, :] = np.eye((n + 1) // 2)
        return jac

    def bounds(self, n):
        return [(self.a_max, 1.0)] * ((n + 1) // 2)  # eq. (4)

    def _running_sum_constraints(self, n, running, running_offset):
        """Constrain the running sums to <= 1 after each odd impulse but the last, eq. (6)."""
        rows = np.arange(0, n - 1, 2)
        if not rows.size:
            return []
        r, c = running[rows], running_offset[rows]
        return [{'type': 'ineq',
                 'fun': lambda x, r=r, c=c: 1.0 - (r @ x[n - 1:] + c),
                 'jac': lambda x, r=r: np.hstack([np.zeros((len(r), n - 1)), -r])}]

    def amplitudes_hold(self, amplitudes):
        running = np.cumsum(amplitudes)  # eq. (6)
        if np.any(running < -1e-9) or np.any(running > 1.0 + 1e-9):
            return False
        return not np.any(amplitudes[0::2] < self.a_max - 1e-9)

    def free_part(self, full):
        return np.clip(np.asarray(full, dtype=float)[0::2], self.a_max, 1.0)

    def guess_amplitudes(self, n):
        """Odd impulses share 1 + (n - 1) / 2 * A_max evenly: a flat start."""
        odd = (n + 1) // 2
        free = np.full(odd, (1.0 + (odd - 1) * self.a_max) / odd)
        return self.expand(n, np.clip(free, self.a_max, 1.0))

    def base_impulse_count(self, width):
        return 3 + 2 * int(width / 0.3)


def family_for(kind, a_max=0.0):
    """Return the family of `kind` ('positive', 'um', 'sna') with negative amplitude `a_max`."""
    if kind == 'positive' or (kind == 'sna' and a_max <= NEGLIGIBLE_AMPLITUDE):
        return PositiveFamily()  # SNA(0) is the positive family
    if kind == 'um' or (kind == 'sna' and a_max >= 1.0):
        return UnityMagnitudeFamily()
    if kind == 'sna':
        return SnaFamily(a_max)
    raise ValueError(f'unknown amplitude family {kind!r}')
