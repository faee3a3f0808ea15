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
from scipy.optimize import least_squares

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


def ei_damped(amplitudes, times, humps, positive, vtol, zeta_target):
    """Continue an undamped EI design to damping zeta_target (normalized): (amplitudes, times)."""
    zeros, peaks = _hump_structure(amplitudes, times, 0.0, vtol)
    fixed_zero = humps % 2 == 0
    fixed_peak = humps % 2 == 1
    zeros = [w for w in zeros if not (fixed_zero and abs(w - 1.0) < 1e-3)]
    peaks = [w for w in peaks if not (fixed_peak and abs(w - 1.0) < 1e-3)]
    n = len(times)
    n_amp = n - 1 if positive else 0

    def unpack(z):
        t = np.concatenate([[0.0], z[:n - 1]])
        if positive:
            a = np.concatenate([z[n - 1:n - 1 + n_amp], [0.0]])
            a[-1] = 1.0 - a[:-1].sum()
        else:
            a = np.asarray(amplitudes, dtype=float)
        rest = z[n - 1 + n_amp:]
        return a, t, rest[:len(zeros)], rest[len(zeros):]

    def terms(a, t, w, zeta):
        """C + jS of eqs. (2)-(3) at w, and its derivative w.r.t. w."""
        root = math.sqrt(1.0 - zeta * zeta)
        p = a * vibration.impulse_phasors(t, w, zeta)
        return p.sum(), (p * (zeta * (t - t[-1]) + 1j * root * t)).sum()

    def residual(z, zeta):
        a, t, w_zeros, w_peaks = unpack(z)
        out = []
        zero_freqs = list(w_zeros) + ([1.0] if fixed_zero else [])
        peak_freqs = list(w_peaks) + ([1.0] if fixed_peak else [])
        for r in zero_freqs:
            g, _ = terms(a, t, TWO_PI * r, zeta)
            out += [g.real, g.imag]
        for r in peak_freqs:
            g, dg = terms(a, t, TWO_PI * r, zeta)
            out += [abs(g) - vtol, (np.conj(g) * dg).real]
        return np.array(out)

    def solve(z, zeta):
        fit = least_squares(residual, z, args=(zeta,), xtol=1e-15, ftol=1e-15, gtol=1e-15)
        return fit.x if fit.cost <= 1e-20 else None

    name = _ei_name(humps, positive)
    z = np.concatenate([times[1:], amplitudes[:-1] if positive else [], zeros, peaks])
    solved = 0.0
    for zeta in np.linspace(0.0, zeta_target, int(math.ceil(zeta_target / 0.02)) + 1)[1:]:
        found = solve(z, zeta)
        if found is None:
            # bisect from the last solved step: the reason names how far they hold
            low, high = solved, zeta
            while high - low > 5e-3:  # the reason gives two decimals
                mid = 0.5 * (low + high)
                found = solve(z, mid)
                low, high, z = (mid, high, found) if found is not None else (low, mid, z)
            raise _ei_refusal(humps, positive, vtol, zeta_target, low)
        z, solved = found, zeta
    a, t, _, _ = unpack(z)
    if np.any(np.diff(t) < 0.0) or (positive and np.any(a < 0.0)):
        raise ShaperDesignError(f'{name} design breaks down at damping ratio {zeta_target:g} '
                                f'(vtol {vtol:g}): impulses out of order or negative')
    return a, t


def _ei_name(humps, positive):
    return f"{humps}-hump {'' if positive else 'UM-'}EI"


def _ei_refusal(humps, positive, vtol, zeta, limit):
    """
    Return the reason naming the request and the damping ratio the continuation reached.

    That limit depends a little on the path (the step size follows the
    requested damping), hence "about": within ~0.015 of the fold.
    """
    return ShaperDesignError(
        f'{_ei_name(humps, positive)} equations have no solution at damping ratio {zeta:g} '
        f'(vtol {vtol:g}): they are solved up to damping ratio about {limit:.2f} only')
