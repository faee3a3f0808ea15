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
The extra-insensitive family: the hump equations (Section III-B).

EI shapers hold V at Vtol with zero slope at each hump and V = 0 between
humps. Undamped UM-EI shapers are time-symmetric, so their equations are
those of the half-distances of the impulses from the centre
(:func:`um_ei_undamped`); a damped EI or UM-EI design is continued from the
undamped one in small damping steps (:func:`ei_damped`). All in normalized
units (modeled frequency 1 Hz); every result is ``(amplitudes, times)``.
"""
import math

import numpy as np
from scipy.optimize import least_squares, root

from . import vibration
from .design_types import ShaperDesignError

__all__ = ['um_ei_undamped', 'ei_damped', 'UM_EI_SEEDS']

TWO_PI = 2.0 * math.pi


def _symmetric_um_response(tau, omega):
    """
    R(w) of a time-symmetric UM shaper about its centre; V = |R| undamped.

    tau are the half-distances of the outer impulses from the centre,
    outermost first; amplitudes alternate from +1 outside, so the centre
    impulse is (-1)^m.
    """
    m = len(tau)
    signs = (-1.0) ** np.arange(m)
    cos = np.cos(np.multiply.outer(omega, tau))
    sin = np.sin(np.multiply.outer(omega, tau))
    value = (-1.0) ** m + 2.0 * cos @ signs
    slope = -2.0 * sin @ (signs * tau)
    return value, slope


#: Starting points for the UM-EI hump equations at Vtol = 5 %: half-distances
#: of the outer impulses from the centre (periods) and side-hump frequencies
#: (normalized). Found once by random multistart (``_um_ei_multistart``);
#: other Vtol are reached from here by continuation.
UM_EI_SEEDS = {
    1: ((0.36836613, 0.27429013), ()),
    2: ((0.59389247, 0.53393699, 0.19247531), (0.8352, 1.154)),
    3: ((0.8310655, 0.78802369, 0.40646548, 0.26694302), (0.687, 1.288)),
}
SEED_VTOL = 0.05


def _um_ei_residual(z, humps, vtol, sign):
    """
    Hump equations of a symmetric UM-EI shaper (zero damping).

    Unknowns z: the half-distances tau (humps + 1) and the side-hump
    frequencies (rad/s, normalized). At each hump V = vtol with zero slope;
    for an even hump count V(w_m) = 0. Humps alternate in the sign of R;
    `sign` is the sign of R at the lowest hump.
    """
    m = humps + 1
    tau, w_side = z[:m], z[m:]
    freqs = np.sort(np.concatenate([w_side, [TWO_PI]]))
    value, slope = _symmetric_um_response(tau, freqs)
    out = []
    hump_sign = sign
    for k, w in enumerate(freqs):
        if humps % 2 == 0 and w == TWO_PI:
            out.append(value[k])  # the zero between the two humps
            continue
        out += [value[k] - hump_sign * vtol, slope[k]]
        hump_sign = -hump_sign
    return np.array(out)


def _um_ei_from(z0, humps, vtol, sign):
    fit = least_squares(_um_ei_residual, z0, args=(humps, vtol, sign),
                        xtol=1e-15, ftol=1e-15, gtol=1e-15)
    m = humps + 1
    tau = fit.x[:m]
    if fit.cost > 1e-20 or np.any(np.diff(tau) >= -1e-9) or tau[-1] <= 1e-9:
        return None, fit.x
    times = np.concatenate([tau[0] - tau, [tau[0]], tau[0] + tau[::-1]])
    amps = (-1.0) ** np.arange(2 * m + 1)
    if not _ei_shape_ok(amps, times, humps, vtol, 0.0):
        return None, fit.x
    return (amps, times), fit.x


def um_ei_undamped(humps, vtol):
    """Symmetric UM-EI with `humps` humps of height vtol, zero damping."""
    tau, side = UM_EI_SEEDS[humps]
    z = np.concatenate([tau, TWO_PI * np.array(side)])
    freqs = np.sort(np.concatenate([z[humps + 1:], [TWO_PI]]))
    sign = float(np.sign(_symmetric_um_response(z[:humps + 1], freqs[:1])[0][0]))
    steps = max(1, int(math.ceil(abs(math.log(vtol / SEED_VTOL)) / 0.1)))
    found = None
    for level in np.geomspace(SEED_VTOL, vtol, steps + 1)[1:]:
        found, z = _um_ei_from(z, humps, level, sign)
        if found is None:
            break
    if found is None:
        found = _um_ei_multistart(humps, vtol)
    if found is None:
        raise ShaperDesignError(f'no {humps}-hump UM-EI shaper found for vtol {vtol:g}')
    return found


def _um_ei_multistart(humps, vtol, starts=60, seed=3):
    """Random restarts of the hump equations; the shortest valid design."""
    rng = np.random.default_rng(seed)
    m = humps + 1
    best = None
    for sign in (-1.0, 1.0):
        for _ in range(starts):
            half = rng.uniform(0.2, 0.45 * (humps + 1))
            tau0 = np.sort(rng.uniform(0.0, half, m))[::-1]
            tau0[0] = half
            w0 = TWO_PI * np.array([0.8, 1.2])[:humps - 1]
            found, _ = _um_ei_from(np.concatenate([tau0, w0]), humps, vtol, sign)
            if found is not None and (best is None or found[1][-1] < best[1][-1] - 1e-9):
                best = found
    return best


def _ei_shape_ok(amps, times, humps, vtol, zeta):
    """Check the V <= vtol band round w_m holds `humps` humps touching vtol."""
    grid = np.linspace(0.3, 1.9, 3201)
    v = vibration.residual_vibration(amps, times, TWO_PI * grid, zeta)
    inside = v <= vtol + 1e-7
    centre = int(np.argmin(np.abs(grid - 1.0)))
    if not inside[centre]:
        return False
    low = centre
    while low > 0 and inside[low - 1]:
        low -= 1
    high = centre
    while high < len(grid) - 1 and inside[high + 1]:
        high += 1
    segment = v[low:high + 1]
    peaks = np.flatnonzero((segment[1:-1] >= segment[:-2]) & (segment[1:-1] >= segment[2:])
                           & (segment[1:-1] > 0.5 * vtol))
    return len(peaks) == humps


def _hump_structure(amps, times, zeta, vtol):
    """Zeros and humps of V near w_m (normalized), from a dense scan."""
    grid = np.linspace(0.3, 1.9, 6401)
    v = vibration.residual_vibration(amps, times, TWO_PI * grid, zeta)
    interior = np.arange(1, len(grid) - 1)
    minima = interior[(v[1:-1] <= v[:-2]) & (v[1:-1] <= v[2:]) & (v[1:-1] < 0.2 * vtol)]
    maxima = interior[(v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:])
                      & (np.abs(v[1:-1] - vtol) < 0.2 * vtol)]
    return grid[minima], grid[maxima]


class _DampedHumps:
    """
    The damped hump equations of an EI design and their Jacobian, vectorized.

    Unknowns z: the times t_1..t_{n-1} (t_0 = 0), the free amplitudes
    (positive EI: all but the last, which makes the sum 1; UM: none) and the
    normalized frequencies of the free zeros and humps. Residuals: C and S of
    eqs. (2)-(3) at each zero; at each hump |C + jS| - vtol and the slope of
    |C + jS|^2 / 2 in w. For an even hump count a zero stays at the modeled
    frequency, for an odd one a hump does.
    """

    def __init__(self, amplitudes, n_zeros, n_peaks, humps, positive, vtol):
        self.amplitudes = np.asarray(amplitudes, dtype=float)
        self.n = len(self.amplitudes)
        self.n_amp = self.n - 1 if positive else 0
        self.n_zeros, self.n_peaks = n_zeros, n_peaks
        self.fixed_zero, self.fixed_peak = humps % 2 == 0, humps % 2 == 1
        self.vtol = vtol
        zero_rows = n_zeros + self.fixed_zero
        self._at_zero = np.arange(zero_rows + n_peaks + self.fixed_peak) < zero_rows
        # the rows of the free frequencies, in z's order: the zeros', then the humps'
        self._free_row = np.concatenate([np.arange(n_zeros), zero_rows + np.arange(n_peaks)])

    @classmethod
    def from_undamped(cls, amplitudes, times, humps, positive, vtol):
        """Return the equations of an undamped EI design and their unknowns z there."""
        zeros, peaks = _hump_structure(amplitudes, times, 0.0, vtol)
        if humps % 2 == 0:
            zeros = [w for w in zeros if abs(w - 1.0) >= 1e-3]
        else:
            peaks = [w for w in peaks if abs(w - 1.0) >= 1e-3]
        z = np.concatenate([times[1:], amplitudes[:-1] if positive else [], zeros, peaks])
        return cls(amplitudes, len(zeros), len(peaks), humps, positive, vtol), z

    def unpack(self, z):
        """Return (amplitudes, times, free zero and hump frequencies) of z."""
        n, n_amp = self.n, self.n_amp
        t = np.concatenate([[0.0], z[:n - 1]])
        if n_amp:
            a = np.append(z[n - 1:n - 1 + n_amp], 1.0 - z[n - 1:n - 1 + n_amp].sum())
        else:
            a = self.amplitudes
        return a, t, z[n - 1 + n_amp:]

    def _terms(self, z, zeta):
        a, t, free = self.unpack(z)
        zeros, peaks = free[:self.n_zeros], free[self.n_zeros:]
        r = np.concatenate([zeros, [1.0] if self.fixed_zero else [],
                            peaks, [1.0] if self.fixed_peak else []])
        w = TWO_PI * r
        phasors = vibration.impulse_phasors(t, w, zeta)               # p_i(w), eqs. (2)-(3)
        c = zeta * (t - t[-1]) + 1j * math.sqrt(1.0 - zeta * zeta) * t  # dp_i/dw = c_i p_i
        weighted = phasors * a
        g = weighted.sum(axis=1)                                     # C + jS
        dg = weighted @ c                                            # d(C + jS)/dw
        return a, t, w, c, phasors, weighted, g, dg

    def residual(self, z, zeta):
        """Return the hump equations' residuals at z."""
        *_, g, dg = self._terms(z, zeta)
        at_zero = self._at_zero
        zeros, peaks, slopes = g[at_zero], g[~at_zero], dg[~at_zero]
        return np.concatenate([np.column_stack([zeros.real, zeros.imag]).ravel(),
                               np.column_stack([np.abs(peaks) - self.vtol,
                                                (np.conj(peaks) * slopes).real]).ravel()])

    def jacobian(self, z, zeta):
        """Return d residual / dz, analytic: a solver step then costs one evaluation, not n."""
        a, t, w, c, phasors, weighted, g, dg = self._terms(z, zeta)
        n_amp = self.n_amp
        s = zeta + 1j * math.sqrt(1.0 - zeta * zeta)
        lever = weighted * (w[:, None] * c + 1.0)
        # d/dt_k, k = 1..n-1: t_k moves its own term; the last time also moves every decay
        dg_dt = w[:, None] * s * weighted[:, 1:]
        ddg_dt = s * lever[:, 1:]
        dg_dt[:, -1] -= zeta * w * g
        ddg_dt[:, -1] -= zeta * lever.sum(axis=1)
        columns_g, columns_dg = [dg_dt], [ddg_dt]
        if n_amp:  # the last amplitude is 1 - sum of the others
            columns_g.append(phasors[:, :-1] - phasors[:, -1:])
            columns_dg.append(phasors[:, :-1] * c[:-1] - (phasors[:, -1] * c[-1])[:, None])
        n_free = self.n_zeros + self.n_peaks
        rows = len(w)
        free_row = self._free_row
        dg_dr = np.zeros((rows, n_free), dtype=complex)
        ddg_dr = np.zeros((rows, n_free), dtype=complex)
        dg_dr[free_row, np.arange(n_free)] = TWO_PI * dg[free_row]
        ddg_dr[free_row, np.arange(n_free)] = TWO_PI * (weighted[free_row] @ (c * c))
        dgz = np.hstack(columns_g + [dg_dr])
        ddgz = np.hstack(columns_dg + [ddg_dr])
        at_zero = self._at_zero
        zero_rows = np.stack([dgz[at_zero].real, dgz[at_zero].imag], axis=1)
        peaks, slopes = g[~at_zero, None], dg[~at_zero, None]
        peak_rows = np.stack([(np.conj(peaks) * dgz[~at_zero]).real / np.abs(peaks),
                              (np.conj(dgz[~at_zero]) * slopes
                               + np.conj(peaks) * ddgz[~at_zero]).real], axis=1)
        return np.concatenate([zero_rows.reshape(-1, dgz.shape[1]),
                               peak_rows.reshape(-1, dgz.shape[1])])


#: The continuation in damping: its step, and how finely it finds where it stops.
DAMPING_STEP = 0.02
DAMPING_RESOLUTION = 0.005

#: Evaluations Levenberg-Marquardt may take on a step: near the fold, where
#: the equations stop having a solution, it would otherwise run its default
#: 100 per unknown before giving up (seconds for a refusal).
STEP_MAX_NFEV = 200


def ei_damped(amplitudes, times, humps, positive, vtol, zeta_target):
    """Continue an undamped EI design to damping zeta_target (normalized): (amplitudes, times)."""
    equations, z = _DampedHumps.from_undamped(amplitudes, times, humps, positive, vtol)

    def exact(x, zeta):
        return x if 0.5 * np.sum(equations.residual(x, zeta) ** 2) <= 1e-20 else None

    @np.errstate(over='ignore', invalid='ignore')
    def solve(starts, zeta):
        # Powell's hybrid method converges in a few dozen evaluations away from
        # the fold; nearer it, where the Jacobian grows singular,
        # Levenberg-Marquardt still gets through from the last start
        for start in starts:  # far steps overflow exp(z w t): inf residuals, steps refused
            fit = root(equations.residual, start, jac=equations.jacobian, args=(zeta,),
                       method='hybr', options={'xtol': 1e-14})
            if exact(fit.x, zeta) is not None:
                return fit.x
        fit = least_squares(equations.residual, starts[-1], jac=equations.jacobian,
                            args=(zeta,), method='lm', xtol=1e-15, ftol=1e-15, gtol=1e-15,
                            max_nfev=STEP_MAX_NFEV)
        return exact(fit.x, zeta)

    name = _ei_name(humps, positive)
    solved, slope = 0.0, np.zeros_like(z)

    def step(zeta):
        # from the last solution moved along the path's secant, else (the path
        # turns near the fold) from the last solution itself
        return solve([z + slope * (zeta - solved), z] if slope.any() else [z], zeta)

    # Steps on one grid whatever the target, so that every request walks the
    # same path: a request below a refusal's limit is solved as the refusal was
    grid = DAMPING_STEP * np.arange(1, math.ceil(zeta_target / DAMPING_STEP - 1e-9))
    for zeta in [*grid, zeta_target]:
        found = step(zeta)
        if found is None:
            # bisect from the last solved step: the reason names how far they hold
            high = zeta
            while high - solved > DAMPING_RESOLUTION:
                mid = 0.5 * (solved + high)
                found = step(mid)
                if found is None:
                    high = mid
                else:
                    z, solved, slope = found, mid, (found - z) / (mid - solved)
            raise _ei_refusal(humps, positive, vtol, zeta_target, solved)
        z, solved, slope = found, zeta, (found - z) / (zeta - solved)
    a, t, _ = equations.unpack(z)
    if np.any(np.diff(t) < 0.0) or (positive and np.any(a < 0.0)):
        raise ShaperDesignError(f'{name} design breaks down at damping ratio {zeta_target:g} '
                                f'(vtol {vtol:g}): impulses out of order or negative')
    return a, t


def _ei_name(humps, positive):
    return f"{humps}-hump {'' if positive else 'UM-'}EI"


def _ei_refusal(humps, positive, vtol, zeta, limit):
    """
    Return the reason naming the request and how far the continuation got, rounded down.

    "About": the solvers stop converging a little before the fold, where the
    Jacobian grows singular.
    """
    return ShaperDesignError(
        f'{_ei_name(humps, positive)} equations have no solution at damping ratio {zeta:g} '
        f'(vtol {vtol:g}): they are solved up to damping ratio about '
        f'{math.floor(100.0 * limit + 1e-9) / 100.0:.2f} only')  # rounded down: solved there
