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
The band optimiser: minimum-duration shapers by SLSQP with constraint exchange.

Designs are made in normalized units -- modeled frequency 1 Hz, times in
undamped periods -- and scaled by 1 / frequency_hz by the caller: V depends
on w t only, so a normalized design serves every frequency at the same
damping ratio.

* Specified insensitivity (:class:`Spec` kind 'band'): minimise the last
  impulse time subject to V(w) <= Vtol on a frequency grid over the band
  (SLSQP with analytic gradients); the grid is refined where V peaks until
  the whole band holds on a dense check (a semi-infinite constraint handled
  by exchange).
* Zero vibration (kinds 'zv', 'zvd'): the same optimiser with V(w_m) = 0 (and
  dV/dw = 0) as equalities.

The amplitude structure is the family's
(:mod:`input_shaper_ros.amplitude_families`: positive, +-1 alternating, or
SNA's eqs. (4)-(5) with the running sums of eq. (6) in [0, 1]). SNA interior
positive impulses are bounded below by A_max: a free optimiser lets one
vanish between two -A_max impulses and "finds" a shorter shaper that breaks
the specification. The band holds when a dense check, independent of the
exchange grid, has V <= Vtol + :data:`BAND_SLACK` everywhere on it.

A request starts from its neighbours in the warm-start table (and, when
those miss, from the reach table's witnesses stretched onto its band:
:mod:`input_shaper_ros.starting_guesses`); each start is screened with a
short SLSQP run and only the best refined. A band the library cannot
reach is refused before this module runs (:mod:`input_shaper_ros.reach`).

Every result is checked independently of the optimiser's own report.
"""
from dataclasses import dataclass
import math

import numpy as np
from scipy.optimize import minimize

from . import vibration
from .design_types import merge_coincident

__all__ = ['Spec', 'optimise', 'optimise_screened', 'holds', 'tidy',
           'MAX_IMPULSES', 'WARM_FTOL']

TWO_PI = 2.0 * math.pi
#: V may exceed Vtol by at most this much on the dense check of the band.
BAND_SLACK = 1e-7
SOLVER_MARGIN = 2e-8
HUMP_SPREAD = 2e-4
#: A screened start this far above Vtol is refined only after the others.
SCREEN_EXCESS = 1e-3
#: SLSQP iterations per exchange round; a round that stops short still progresses.
REFINE_ITERATIONS = 300
#: SLSQP ftol from a warm start (durations to ~1e-6 periods); cold starts use 1e-10.
WARM_FTOL = 1e-8
MAX_IMPULSES = 15


def _split(x, n, amps):
    """(amplitudes, times) of design vector `x`."""
    times = np.concatenate([[0.0], np.cumsum(x[:n - 1])])
    return amps.expand(n, x[n - 1:]), times


# --------------------------------------------------------------------------
# V^2 and its gradient over a grid (eqs. 1-3 in normalized units)
# --------------------------------------------------------------------------
def _vibration_sq_and_grad(amplitudes, times, omega, zeta):
    """V^2 on `omega` and its gradient w.r.t. times and amplitudes."""
    root = math.sqrt(1.0 - zeta * zeta)
    w = omega[:, None]
    s = zeta * w + 1j * root * w
    p = vibration.impulse_phasors(times, omega, zeta)
    g = p @ amplitudes
    v_sq = np.abs(g) ** 2
    dg_dt = amplitudes * p * s
    dg_dt[:, -1] -= zeta * omega * g
    conj = np.conj(g)[:, None]
    d_times = 2.0 * np.real(conj * dg_dt)
    d_amps = 2.0 * np.real(conj * p)
    return v_sq, d_times, d_amps


def _times_to_gaps_jacobian(d_times):
    """Chain rule t_i = sum_{k<i} g_k: d/dg_k = sum_{i>k} d/dt_i."""
    return np.cumsum(d_times[:, ::-1], axis=1)[:, ::-1][:, 1:]


# --------------------------------------------------------------------------
# The minimum-duration optimiser
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class Spec:
    """
    What the normalized shaper must satisfy.

    kind 'band': V <= vtol over normalized [low, high];
    kind 'zv' / 'zvd': zero vibration (and slope) at the modeled frequency.
    """

    kind: str
    zeta: float = 0.0
    vtol: float = 0.05
    band: tuple = (1.0, 1.0)


def _solve(spec, amps, x0, n, grid=None, maxiter=300, ftol=1e-10):
    """One SLSQP run from x0; returns the design vector or None."""
    zeta = spec.zeta
    cons = list(amps.linear_constraints(n))
    expand = amps.expand_jacobian(n)
    if spec.kind == 'band':
        omega = TWO_PI * grid
        limit = (spec.vtol - SOLVER_MARGIN) ** 2  # SLSQP meets constraints to ~1e-9 only
        scale = 10.0  # well-conditioned QP steps for V^2 ~ Vtol^2

        def band(x):
            v_sq, _, _ = _vibration_sq_and_grad(*_split(x, n, amps), omega, zeta)
            return scale * (limit - v_sq)

        def band_jac(x):
            _, d_t, d_a = _vibration_sq_and_grad(*_split(x, n, amps), omega, zeta)
            return -scale * np.hstack([_times_to_gaps_jacobian(d_t), d_a @ expand])

        cons.append({'type': 'ineq', 'fun': band, 'jac': band_jac})
    else:
        s = (zeta + 1j * math.sqrt(1.0 - zeta * zeta)) * TWO_PI
        order = 1 if spec.kind == 'zv' else 2

        def zero(x):
            a, t = _split(x, n, amps)
            q = np.exp(s * t)
            rows = [a @ q] + ([a @ (t * q)] if order == 2 else [])
            return np.concatenate([[r.real, r.imag] for r in rows])

        def zero_jac(x):
            a, t = _split(x, n, amps)
            q = np.exp(s * t)
            rows = [(a * s * q, q)]
            if order == 2:
                rows.append((a * (1.0 + s * t) * q, t * q))
            out = []
            for d_t, d_a in rows:
                for part in (np.real, np.imag):
                    d_times = part(d_t)[None, :]
                    out.append(np.hstack([_times_to_gaps_jacobian(d_times),
                                          (part(d_a) @ expand)[None, :]]))
            return np.vstack(out)

        cons.append({'type': 'eq', 'fun': zero, 'jac': zero_jac})
    n_free = amps.count_free(n)
    objective = np.concatenate([np.ones(n - 1), np.zeros(n_free)])
    bounds = [(0.0, None)] * (n - 1) + amps.bounds(n)
    with np.errstate(over='ignore', invalid='ignore'):  # heavy damping: exp overflows
        result = minimize(lambda x: objective @ x, x0, jac=lambda x: objective,
                          bounds=bounds, constraints=cons, method='SLSQP',
                          options={'maxiter': maxiter, 'ftol': ftol})
    return result.x if np.all(np.isfinite(result.x)) else None


def _check_grid(band):
    """Dense grid for the independent band check (spacing <= 2.5e-4)."""
    return np.linspace(band[0], band[1], max(2001, int(4000 * (band[1] - band[0]))))


def _band_excess(spec, amps, x, n, dense):
    """V - vtol on the dense grid (its humps refined in place), and V."""
    return _excess(spec, *_split(x, n, amps), dense)


def _excess(spec, a, t, dense):
    """V - vtol of impulses (a, t) on the dense grid and its refined humps, and V."""
    v = vibration.residual_vibration(a, t, TWO_PI * dense, spec.zeta)
    humps = _humps(dense, v)
    v_humps = vibration.residual_vibration(a, t, TWO_PI * humps, spec.zeta)
    return np.concatenate([v, v_humps]) - spec.vtol, v


def _feasible(spec, amps, x, n, dense=None):
    """Check feasibility independently of the optimiser's own report."""
    if x is None:
        return False
    return _impulses_hold(spec, amps, *_split(x, n, amps), dense)


def holds(spec, amps, amplitudes, times):
    """Check impulses (amplitudes, times) against a band spec and family `amps`, as a design is."""
    return _impulses_hold(spec, amps, np.asarray(amplitudes, dtype=float),
                          np.asarray(times, dtype=float), _check_grid(spec.band))


def _impulses_hold(spec, amps, a, t, dense):
    """Check times in order, unit sum, the family's rules and the spec's V (band: on `dense`)."""
    if np.any(np.diff(t) < -1e-12) or abs(a.sum() - 1.0) > 1e-9:
        return False
    if not amps.amplitudes_hold(a):
        return False
    if spec.kind == 'band':
        return bool(np.max(_excess(spec, a, t, dense)[0]) <= BAND_SLACK)
    v = vibration.residual_vibration(a, t, TWO_PI, spec.zeta)
    return bool(v < 1e-9)


def _tidy_checked(spec, amps, x, n, dense):
    """
    tidy() of a feasible x, or None if tidying broke the spec.

    Dropping a vanishing impulse at the end moves the instant V is measured
    from (eq. 1): with heavy damping a long shaper whose last impulse is tiny
    holds the band, but the same shaper without it does not.
    """
    amplitudes, times = tidy(*_split(x, n, amps))
    if spec.kind == 'band':
        held = np.max(_excess(spec, amplitudes, times, dense)[0]) <= BAND_SLACK
    else:
        held = vibration.residual_vibration(amplitudes, times, TWO_PI, spec.zeta) < 1e-9
    return (amplitudes, times) if held else None


def _humps(grid, v):
    """Frequencies of the local maxima of V: grid maxima, parabola-refined."""
    k = 1 + np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:]))
    left, mid, right = v[k - 1], v[k], v[k + 1]
    curvature = left - 2 * mid + right
    shift = np.where(curvature < 0, 0.5 * (left - right) / np.where(curvature < 0, curvature, 1),
                     0.0)
    return grid[k] + np.clip(shift, -0.5, 0.5) * (grid[1] - grid[0])


def _refine_band(spec, amps, x, n, base_points=13, rounds=6, ftol=1e-10):
    """
    Solve on a coarse grid plus the dense check's humps until the band holds.

    A semi-infinite constraint handled by exchange: each round adds every
    local maximum of V on the dense grid, so few constraints stay in the QP.
    """
    dense = _check_grid(spec.band)
    _, v = _band_excess(spec, amps, x, n, dense)
    grid = np.union1d(np.linspace(spec.band[0], spec.band[1], base_points), _humps(dense, v))
    for _ in range(rounds):
        x = _solve(spec, amps, x, n, grid, maxiter=REFINE_ITERATIONS, ftol=ftol)
        if x is None:
            return None
        excess, v = _band_excess(spec, amps, x, n, dense)
        if np.max(excess) <= BAND_SLACK:
            return x
        # the humps move as the design moves: pin a small cluster round each
        humps = _humps(dense, v)
        grid = np.union1d(grid, np.concatenate([humps - HUMP_SPREAD, humps,
                                                humps + HUMP_SPREAD]))
        grid = grid[(grid >= spec.band[0]) & (grid <= spec.band[1])]
    return x if _feasible(spec, amps, x, n, dense) else None


def optimise(spec, amps, guesses, ftol=1e-10):
    """Best feasible design over the initial guesses (amplitudes, times): (amplitudes, times)."""
    best = None
    dense = _check_grid(spec.band) if spec.kind == 'band' else None
    for amps0, times0 in guesses:
        n = len(times0)
        x0 = np.concatenate([np.diff(times0), amps.free_part(amps0)])
        if spec.kind == 'band':
            x = _refine_band(spec, amps, x0, n, ftol=ftol)
        else:
            x = _solve(spec, amps, x0, n)
        if not _feasible(spec, amps, x, n, dense):
            continue
        found = _tidy_checked(spec, amps, x, n, dense)
        duration = float(np.sum(x[:n - 1]))
        if found is not None and (best is None or duration < best[0] - 1e-9):
            best = (duration, found)
    return None if best is None else best[1]


def optimise_screened(spec, amps, guesses, screen_iterations=40):
    """
    Warm starts for a band design: screen each briefly, refine the best.

    Every guess gets a short SLSQP run on the coarse grid; the shortest
    (fewest impulses on a tie) is refined to the dense check, the next ones
    only if that fails. One full refinement instead of one per guess.
    """
    dense = _check_grid(spec.band)
    if len(guesses) == 1:  # nothing to choose between
        return optimise(spec, amps, guesses, ftol=WARM_FTOL)
    screened = []
    for amps0, times0 in guesses:
        n = len(times0)
        x0 = np.concatenate([np.diff(times0), amps.free_part(amps0)])
        excess, v = _band_excess(spec, amps, x0, n, dense)
        if np.max(excess) <= 0.0:
            x = x0  # already holds the band (a table hit): refine from it as it is
        else:
            grid = np.union1d(np.linspace(spec.band[0], spec.band[1], 13), _humps(dense, v))
            x = _solve(spec, amps, x0, n, grid, maxiter=screen_iterations, ftol=WARM_FTOL)
        if x is not None:
            excess, _ = _band_excess(spec, amps, x, n, dense)
            near_feasible = bool(np.max(excess) <= SCREEN_EXCESS)
            _, times = tidy(*_split(x, n, amps), time_tol=1e-5, amplitude_tol=1e-3)
            # a start collapsing onto fewer impulses duplicates a shorter structure
            structure = len(times)
            screened.append((not near_feasible, round(float(np.sum(x[:n - 1])), 5), structure,
                             n, x))
    counts = {row[2] for row in screened if row[2] == row[3]}
    screened = [row for row in screened if row[2] == row[3] or row[2] not in counts]
    for *_, n, x in sorted(screened, key=lambda row: row[:4]):
        x = _refine_band(spec, amps, x, n, ftol=WARM_FTOL)
        if _feasible(spec, amps, x, n, dense):
            found = _tidy_checked(spec, amps, x, n, dense)
            if found is not None:
                return found
    return None


def tidy(amplitudes, times, time_tol=1e-9, amplitude_tol=1e-9):
    """
    Drop what an optimum left degenerate, keeping the family's structure.

    Two impulses at one instant that cancel (a +A_max between -A_max ones
    sliding onto a neighbour) are removed together; coincident impulses of
    one sign are summed at the first instant; zero-amplitude impulses go.
    Returns (amplitudes, times).
    """
    return merge_coincident(amplitudes, times, time_tol, amplitude_tol, keep_opposite=True)
