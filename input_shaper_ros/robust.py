"""Minimum-duration robust shapers: UM, SNA and SI families.

Designs are made in normalized units -- modeled frequency 1 Hz, times in
undamped periods -- and scaled by 1 / frequency_hz: V depends on w t only,
so a normalized design serves every frequency at the same damping ratio.

Three formulations, all with scipy:

* Specified insensitivity (SI, UM-SI, SNA-SI): minimise the last impulse
  time subject to V(w) <= Vtol on a frequency grid over the band (SLSQP with
  analytic gradients); the grid is refined where V peaks until the whole
  band holds on a dense check.
* Zero vibration (UM-ZV, UM-ZVD, SNA-ZV, SNA-ZVD): the same optimiser with
  V(w_m) = 0 (and dV/dw = 0) as equalities.
* Extra insensitive (UM-EI and multi-hump, damped positive EI): the hump
  equations -- V = Vtol with zero slope at each hump, zero vibration between
  humps -- solved as a root-finding problem.

Amplitude constraints (Section I, IV): positive (0 <= A_i, sum 1), unity
magnitude (A_i = +-1 alternating), specified negative amplitude (eqs. 4, 5:
odd impulses in (0, 1], even ones -A_max) with the running sums in [0, 1]
(eq. 6). SNA interior positive impulses are bounded below by A_max, so two
-A_max impulses can never merge into one of -2 A_max.
"""
from dataclasses import dataclass
from functools import lru_cache, wraps
import json
import math
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares, minimize

from .shapers import ShaperDesignError
from . import vibration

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
#: A negative amplitude this small designs as zero: the positive shaper.
NEGLIGIBLE_AMPLITUDE = 1e-9
_FAMILY_NAMES = {'positive': 'positive', 'um': 'unity-magnitude',
                 'sna': 'specified-negative-amplitude'}


# --------------------------------------------------------------------------
# Amplitude structures. A design vector is x = [gaps (n - 1), free amps].
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class Amplitudes:
    """How a family's amplitudes are parameterised.

    kind is 'positive', 'um' or 'sna'; a_max the SNA negative amplitude.
    """

    kind: str
    a_max: float = 0.0

    def count_free(self, n):
        if self.kind == 'positive':
            return n
        if self.kind == 'sna':
            return (n + 1) // 2
        return 0

    def expand(self, n, free):
        """Full amplitude vector from the free ones."""
        if self.kind == 'positive':
            return np.asarray(free, dtype=float)
        amps = np.empty(n)
        if self.kind == 'um':
            amps[0::2] = 1.0
            amps[1::2] = -1.0
        else:
            amps[0::2] = free
            amps[1::2] = -self.a_max
        return amps

    def expand_jacobian(self, n):
        """d(full amplitudes) / d(free amplitudes), shape (n, free)."""
        if self.kind == 'positive':
            return np.eye(n)
        if self.kind == 'sna':
            jac = np.zeros((n, (n + 1) // 2))
            jac[0::2, :] = np.eye((n + 1) // 2)
            return jac
        return np.zeros((n, 0))

    def bounds(self, n):
        if self.kind == 'positive':
            return [(0.0, 1.0)] * n
        if self.kind == 'sna':
            return [(self.a_max, 1.0)] * ((n + 1) // 2)
        return []

    def linear_constraints(self, n):
        """SLSQP dicts: sum of amplitudes 1, running sums <= 1 (eq. 6)."""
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
                 'fun': lambda x, t=total, c=running_offset[-1]: np.array([t @ x[n - 1:] + c - 1.0]),
                 'jac': lambda x, t=total: np.concatenate([np.zeros(n - 1), t])[None, :]}]
        if self.kind == 'sna':
            rows = np.arange(0, n - 1, 2)  # after each odd impulse but the last
            if rows.size:
                r, c = running[rows], running_offset[rows]
                cons.append({'type': 'ineq',
                             'fun': lambda x, r=r, c=c: 1.0 - (r @ x[n - 1:] + c),
                             'jac': lambda x, r=r: np.hstack([np.zeros((len(r), n - 1)), -r])})
        return cons

    def valid_count(self, n):
        return n >= 2 if self.kind == 'positive' else (n >= 3 and n % 2 == 1)

    def step(self):
        return 1 if self.kind == 'positive' else 2


def _split(x, n, amps):
    gaps = x[:n - 1]
    times = np.concatenate([[0.0], np.cumsum(gaps)])
    return times, amps.expand(n, x[n - 1:])


# --------------------------------------------------------------------------
# V^2 and its gradient over a grid (eqs. 1-3 in normalized units)
# --------------------------------------------------------------------------
def _vibration_sq_and_grad(times, amplitudes, omega, zeta):
    """V^2 on `omega` and its gradient w.r.t. times and amplitudes."""
    root = math.sqrt(1.0 - zeta * zeta)
    w = omega[:, None]
    s = zeta * w + 1j * root * w
    # p_i = exp(z w (t_i - t_n)) exp(j w_d t_i)
    p = np.exp(zeta * w * (times - times[-1])) * np.exp(1j * root * w * times)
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
    """What the normalized shaper must satisfy.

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
            t, a = _split(x, n, amps)
            v_sq, _, _ = _vibration_sq_and_grad(t, a, omega, zeta)
            return scale * (limit - v_sq)

        def band_jac(x):
            t, a = _split(x, n, amps)
            _, d_t, d_a = _vibration_sq_and_grad(t, a, omega, zeta)
            return -scale * np.hstack([_times_to_gaps_jacobian(d_t), d_a @ expand])

        cons.append({'type': 'ineq', 'fun': band, 'jac': band_jac})
    else:
        s = (zeta + 1j * math.sqrt(1.0 - zeta * zeta)) * TWO_PI
        order = 1 if spec.kind == 'zv' else 2

        def zero(x):
            t, a = _split(x, n, amps)
            q = np.exp(s * t)
            rows = [a @ q] + ([a @ (t * q)] if order == 2 else [])
            return np.concatenate([[r.real, r.imag] for r in rows])

        def zero_jac(x):
            t, a = _split(x, n, amps)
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


def _excess(spec, t, a, dense):
    """V - vtol of impulses (t, a) on the dense grid and its refined humps, and V."""
    v = vibration.residual_vibration(a, t, TWO_PI * dense, spec.zeta)
    humps = _humps(dense, v)
    v_humps = vibration.residual_vibration(a, t, TWO_PI * humps, spec.zeta)
    return np.concatenate([v, v_humps]) - spec.vtol, v


def _feasible(spec, amps, x, n, dense=None):
    """Checked independently of the optimiser's own report."""
    if x is None:
        return False
    t, a = _split(x, n, amps)
    if np.any(x[:n - 1] < -1e-12) or abs(a.sum() - 1.0) > 1e-9:
        return False
    if amps.kind == 'sna':
        running = np.cumsum(a)
        if np.any(running < -1e-9) or np.any(running > 1.0 + 1e-9):
            return False
        if np.any(a[0::2] < amps.a_max - 1e-9):
            return False
    if amps.kind == 'positive' and np.any(a < -1e-9):
        return False
    if spec.kind == 'band':
        excess, _ = _band_excess(spec, amps, x, n, dense)
        return bool(np.max(excess) <= BAND_SLACK)
    v = vibration.residual_vibration(a, t, TWO_PI, spec.zeta)
    return bool(v < 1e-9)


def _tidy_checked(spec, amps, x, n, dense):
    """tidy() of a feasible x, or None if tidying broke the spec.

    Dropping a vanishing impulse at the end moves the instant V is measured
    from (eq. 1): with heavy damping a long shaper whose last impulse is tiny
    holds the band, but the same shaper without it does not.
    """
    times, amplitudes = tidy(*_split(x, n, amps))
    if spec.kind == 'band':
        held = np.max(_excess(spec, times, amplitudes, dense)[0]) <= BAND_SLACK
    else:
        held = vibration.residual_vibration(amplitudes, times, TWO_PI, spec.zeta) < 1e-9
    return (times, amplitudes) if held else None


def _humps(grid, v):
    """Frequencies of the local maxima of V: grid maxima, parabola-refined."""
    k = 1 + np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:]))
    left, mid, right = v[k - 1], v[k], v[k + 1]
    curvature = left - 2 * mid + right
    shift = np.where(curvature < 0, 0.5 * (left - right) / np.where(curvature < 0, curvature, 1),
                     0.0)
    return grid[k] + np.clip(shift, -0.5, 0.5) * (grid[1] - grid[0])


def _refine_band(spec, amps, x, n, base_points=13, rounds=6, ftol=1e-10):
    """Solve on a coarse grid plus the dense check's humps until the band holds.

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


def _optimise(spec, amps, guesses, ftol=1e-10):
    """Best feasible design over the initial guesses: (times, amplitudes)."""
    best = None
    dense = _check_grid(spec.band) if spec.kind == 'band' else None
    for times0, amps0 in guesses:
        n = len(times0)
        x0 = np.concatenate([np.diff(times0), _free_part(amps, amps0)])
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


def _optimise_screened(spec, amps, guesses, screen_iterations=40):
    """Warm starts for a band design: screen each briefly, refine the best.

    Every guess gets a short SLSQP run on the coarse grid; the shortest
    (fewest impulses on a tie) is refined to the dense check, the next ones
    only if that fails. One full refinement instead of one per guess.
    """
    dense = _check_grid(spec.band)
    if len(guesses) == 1:  # nothing to choose between
        return _optimise(spec, amps, guesses, ftol=WARM_FTOL)
    screened = []
    for times0, amps0 in guesses:
        n = len(times0)
        x0 = np.concatenate([np.diff(times0), _free_part(amps, amps0)])
        excess, v = _band_excess(spec, amps, x0, n, dense)
        if np.max(excess) <= 0.0:
            x = x0  # already holds the band (a table hit): refine from it as it is
        else:
            grid = np.union1d(np.linspace(spec.band[0], spec.band[1], 13), _humps(dense, v))
            x = _solve(spec, amps, x0, n, grid, maxiter=screen_iterations, ftol=WARM_FTOL)
        if x is not None:
            excess, _ = _band_excess(spec, amps, x, n, dense)
            near_feasible = bool(np.max(excess) <= SCREEN_EXCESS)
            times, _ = tidy(*_split(x, n, amps), time_tol=1e-5, amplitude_tol=1e-3)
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


def tidy(times, amplitudes, time_tol=1e-9, amplitude_tol=1e-9):
    """Drop what an optimum left degenerate, keeping the family's structure.

    Two impulses at one instant that cancel (a +A_max between -A_max ones
    sliding onto a neighbour) are removed together; coincident impulses of
    one sign are summed at the first instant; zero-amplitude impulses go.
    """
    times = list(np.asarray(times, dtype=float))
    amplitudes = list(np.asarray(amplitudes, dtype=float))
    k = 0
    while k < len(times) - 1:
        if times[k + 1] - times[k] <= time_tol:
            total = amplitudes[k] + amplitudes[k + 1]
            if abs(total) <= amplitude_tol:
                del times[k:k + 2], amplitudes[k:k + 2]
                k = max(k - 1, 0)
                continue
            if amplitudes[k] * amplitudes[k + 1] > 0:
                amplitudes[k] = total
                del times[k + 1], amplitudes[k + 1]
                continue
        k += 1
    keep = [i for i, a in enumerate(amplitudes) if abs(a) > 1e-12]
    times = np.array([times[i] for i in keep])
    return times - times[0], np.array([amplitudes[i] for i in keep])


def _free_part(amps, full):
    full = np.asarray(full, dtype=float)
    if amps.kind == 'positive':
        return full
    if amps.kind == 'sna':
        return np.clip(full[0::2], amps.a_max, 1.0)
    return np.zeros(0)


# --------------------------------------------------------------------------
# Initial guesses
# --------------------------------------------------------------------------
def _guess_amplitudes(amps, n):
    """EI-like bell-shaped amplitudes that satisfy the family's structure."""
    if amps.kind == 'um':
        return amps.expand(n, [])
    if amps.kind == 'positive':
        bell = np.array([math.comb(n - 1, i) for i in range(n)], dtype=float) ** 0.6
        return bell / bell.sum()
    odd = (n + 1) // 2
    # odd impulses share 1 + (n - 1) / 2 * A_max evenly: a flat start
    free = np.full(odd, (1.0 + (odd - 1) * amps.a_max) / odd)
    return amps.expand(n, np.clip(free, amps.a_max, 1.0))


def _even_guesses(amps, n_values, durations):
    for n in n_values:
        for duration in durations:
            yield np.linspace(0.0, duration, n), _guess_amplitudes(amps, n)


def _duration_estimate(amps, width):
    """Rough normalized duration for a band width (positive SI: ~0.5 + 1.2 I)."""
    positive = 0.45 + 1.25 * width
    shrink = 1.0 - 0.45 * (amps.a_max if amps.kind == 'sna' else
                           1.0 if amps.kind == 'um' else 0.0)
    return max(0.15, positive * shrink)


def _impulse_counts(amps, width):
    base = 2 + int(width / 0.33) if amps.kind == 'positive' else 3 + 2 * int(width / 0.3)
    step = amps.step()
    counts = [c for c in (base - step, base, base + step, base + 2 * step)
              if amps.valid_count(c) and c <= MAX_IMPULSES]
    return counts


def _band_guesses(amps, band):
    width = band[1] - band[0]
    estimate = _duration_estimate(amps, width)
    return list(_even_guesses(amps, _impulse_counts(amps, width),
                              (0.8 * estimate, estimate, 1.25 * estimate)))


def _random_guesses(amps, band, count, rng):
    """Random restarts: random impulse count, duration and times."""
    width = band[1] - band[0]
    counts = _impulse_counts(amps, width)
    estimate = _duration_estimate(amps, width)
    for _ in range(count):
        n = int(rng.choice(counts))
        times = np.sort(rng.uniform(0.0, estimate * rng.uniform(0.6, 1.6), n))
        yield times - times[0], _guess_amplitudes(amps, n)


# --------------------------------------------------------------------------
# Warm starts. A table of minimum-duration designs at the paper's Vtol = 5 %,
# zero damping, symmetric bands, built once offline by continuation plus
# random restarts (``python -m input_shaper_ros.robust --build-table``).
# A request starts from its neighbours in the table, so one or two SLSQP
# polishes replace a multistart: milliseconds instead of seconds.
# --------------------------------------------------------------------------
TABLE_PATH = Path(__file__).with_name('data') / 'si_table.json'
TABLE_A_MAX = (0.0, 0.25, 0.5, 0.75, 1.0)
TABLE_WIDTHS = tuple(round(0.04 * k, 2) for k in range(1, 31))


@lru_cache(maxsize=1)
def _table():
    if not TABLE_PATH.exists():
        return {}
    raw = json.loads(TABLE_PATH.read_text())
    return {float(a_max): [(row['insensitivity'],) + tidy(row['times'], row['amplitudes'])
                           for row in rows]
            for a_max, rows in raw['families'].items()}


def _table_key(amps):
    return 0.0 if amps.kind == 'positive' else 1.0 if amps.kind == 'um' else amps.a_max


def _table_guesses(amps, band):
    """Neighbouring table designs, rescaled to the band's centre and width."""
    table = _table()
    if not table:
        return []
    centre = 0.5 * (band[0] + band[1])
    width = (band[1] - band[0]) / centre
    key = _table_key(amps)
    # positive designs are no start for negative ones, nor the reverse
    usable = [k for k in table if (k == 0.0) == (key == 0.0)]
    keys = [key] if key in table else sorted(usable, key=lambda k: abs(k - key))[:2]
    per_key = []
    for k in keys:
        rows = table[k]
        widths = np.array([row[0] for row in rows])
        upper = int(np.clip(np.searchsorted(widths, width), 1, len(rows) - 1))
        (w0, t0, a0), (w1, t1, a1) = rows[upper - 1], rows[upper]
        near = [(t1, a1), (t0, a0)] if w1 - width < width - w0 else [(t0, a0), (t1, a1)]
        if len(t0) == len(t1):
            f = np.clip((width - w0) / (w1 - w0), 0.0, 1.0)
            near.insert(0, ((1 - f) * t0 + f * t1, (1 - f) * a0 + f * a1))
        per_key.append(near)
    guesses = []
    if len(keys) == 2 and len(per_key[0][0][0]) == len(per_key[1][0][0]):
        # between two tabulated A_max with the same structure: interpolate there too
        f = float(np.clip((key - keys[0]) / (keys[1] - keys[0]), 0.0, 1.0))  # no extrapolation
        (t0, a0), (t1, a1) = per_key[0][0], per_key[1][0]
        guesses.append(((1 - f) * t0 + f * t1, (1 - f) * a0 + f * a1))
    for near in per_key:
        guesses.extend(near)
    out, counts = [], set()
    for times, full in guesses:
        n = len(times)
        if amps.valid_count(n) and n not in counts:  # one start per impulse count
            counts.add(n)
            full = full if len(full) == n else _guess_amplitudes(amps, n)
            if amps.kind != 'positive':
                full = amps.expand(n, _free_part(amps, full))
            out.append((times / centre, full))
    return out


def build_table(restarts=12, seed=1, progress=None, a_max_values=TABLE_A_MAX):
    """Minimum-duration designs over a_max_values x TABLE_WIDTHS (Vtol 5 %)."""
    rng = np.random.default_rng(seed)
    families = {}
    for a_max in a_max_values:
        amps = _amplitudes_for('sna', a_max)
        rows, previous = [], None
        for width in TABLE_WIDTHS:
            band = (1.0 - width / 2.0, 1.0 + width / 2.0)
            guesses = _band_guesses(amps, band) + list(_random_guesses(amps, band, restarts, rng))
            if previous is not None:
                times, full = previous
                guesses.append((times * 1.02, full))
                guesses.append(_insert_impulses(amps, times, full))
            found = _optimise(Spec('band', 0.0, 0.05, band), amps, guesses)
            if found is None:
                raise RuntimeError(f'table: no design for A_max {a_max}, I {width}')
            previous = found
            rows.append({'insensitivity': width, 'times': found[0].tolist(),
                         'amplitudes': found[1].tolist()})
            if progress:
                progress(f'A_max {a_max:.2f} I {width:.2f}: {len(found[0])} impulses, '
                         f'{found[0][-1]:.4f} periods')
        families[f'{a_max:g}'] = rows
    return polish_table({'vtol': 0.05, 'damping_ratio': 0.0, 'families': families})


def _degenerate(times, amplitudes):
    times, _ = tidy(times, amplitudes)
    return len(times) > 1 and np.min(np.diff(times)) < 1e-6


def polish_table(table, tolerance=1e-5):
    """Replace degenerate rows (impulses that coincide without cancelling).

    Such optima have an equally short twin with fewer impulses; the twin is a
    better warm start. Each is re-solved from its non-degenerate neighbours
    and kept if it is no longer than the row by more than `tolerance`.
    """
    for key, rows in table['families'].items():
        amps = _amplitudes_for('sna', float(key))
        clean = [r for r in rows if not _degenerate(r['times'], r['amplitudes'])]
        for row in rows:
            if not _degenerate(row['times'], row['amplitudes']):
                continue
            width = row['insensitivity']
            near = sorted(clean, key=lambda r: abs(r['insensitivity'] - width))[:2]
            band = (1.0 - width / 2.0, 1.0 + width / 2.0)
            found = _optimise(Spec('band', 0.0, 0.05, band), amps,
                              [(np.array(r['times']), np.array(r['amplitudes'])) for r in near])
            if found is not None and found[0][-1] <= row['times'][-1] + tolerance \
                    and not _degenerate(*found):
                row['times'], row['amplitudes'] = found[0].tolist(), found[1].tolist()
    return table


def _insert_impulses(amps, times, full):
    """The same design with one more impulse (pair) in its longest gap."""
    k = int(np.argmax(np.diff(times)))
    count = amps.step()
    new_times = np.insert(times, k + 1, times[k] + np.diff(times)[k] * (np.arange(count) + 1)
                          / (count + 1))
    n = len(new_times)
    if amps.kind == 'positive':
        new_full = np.insert(full, k + 1, 0.0)
    else:
        new_full = _guess_amplitudes(amps, n)
    return new_times, new_full


# --------------------------------------------------------------------------
# Family designs (normalized), cached
# --------------------------------------------------------------------------
def _cached(maxsize):
    """lru_cache that remembers refusals too: a refused request is refused again at once.

    The optimiser can take seconds to give up on a request; a node asked the
    same infeasible design twice (a retry, a parameter file reloaded) should
    not pay that again.
    """
    def decorate(function):
        @lru_cache(maxsize=maxsize)
        def outcome(*args):
            try:
                return True, function(*args)
            except ShaperDesignError as error:
                return False, str(error)

        @wraps(function)
        def cached(*args):
            designed, value = outcome(*args)
            if not designed:
                raise ShaperDesignError(value)
            return value
        cached.cache_clear = outcome.cache_clear
        return cached
    return decorate


def _amplitudes_for(kind, a_max):
    if kind == 'sna':
        if a_max <= NEGLIGIBLE_AMPLITUDE:  # SNA(0) is the positive family
            return Amplitudes('positive')
        if a_max >= 1.0:
            return Amplitudes('um')
    return Amplitudes(kind, a_max)


#: Polynomial degree of the reach bound: twice the optimiser's largest impulse
#: count. Measured, n impulses at free times reach what a degree ~1.3 n
#: polynomial reaches (7-impulse SI: ratio 4.33 at Vtol 5 %, 19 at 50 %).
REACH_DEGREE = 2 * MAX_IMPULSES


def band_reachable(zeta, vtol, band):
    """False if no shaper the optimiser can build holds V <= vtol over `band`.

    A feasibility bound, checked before the optimiser so that a hopeless
    request is refused in microseconds instead of seconds. Undamped, V
    depends on w t only, so what matters is the band's ratio r = high / low.
    Put on a time grid tau, an impulse sequence is a polynomial P(z),
    z = exp(j w tau), with P(1) = 1 (eq. 1 at w = 0); the band is an arc of
    the unit circle that, at best, leaves an angle 2 pi / (r + 1) either side
    of z = 1. Of degree D, max |P| over that arc is at least
    1 / T_D(1 / cos(pi / (r + 1))) (Chebyshev). With D = :data:`REACH_DEGREE`,
    above what any 15-impulse design has reached, a request below that floor
    is out of reach. Damping lets V decay after the last impulse, so damped
    requests always go to the optimiser.
    """
    if zeta > 0.0:
        return True
    ratio = band[1] / band[0]
    floor = 1.0 / math.cosh(REACH_DEGREE * math.acosh(1.0 / math.cos(math.pi / (ratio + 1.0))))
    return vtol >= floor


def _band_refusal(amps, vtol, band):
    return ShaperDesignError(
        f'no {_FAMILY_NAMES[amps.kind]} shaper with at most {MAX_IMPULSES} impulses holds V <= '
        f'{vtol:g} over normalized band [{band[0]:g}, {band[1]:g}]')


@_cached(maxsize=512)
def _normalized_band_design(kind, a_max, zeta, vtol, band):
    amps = _amplitudes_for(kind, a_max)
    if not band_reachable(zeta, vtol, band):
        raise _band_refusal(amps, vtol, band)
    found = optimise_band(amps, Spec('band', zeta, vtol, band))
    if found is None:
        raise _band_refusal(amps, vtol, band)
    return found


def optimise_band(amps, spec):
    """The optimiser alone, no feasibility bound: (times, amplitudes) or None.

    Table starts first; outside the table's reach, the slower generic starts.
    """
    found = _optimise_screened(spec, amps, _table_guesses(amps, spec.band))
    if found is None:
        found = _optimise(spec, amps, _band_guesses(amps, spec.band))
    return found


#: Undamped 5-impulse SNA-ZVD designs (periods; odd amplitudes) at A_max 0
#: (ZVD with empty negative slots), 0.5 and 1 (UM-ZVD), found by multistart;
#: other A_max start from their interpolation and need one polish.
SNA_ZVD_SEEDS = {
    0.0: ((0.0, 0.25, 0.5, 0.75, 1.0), (0.25, 0.5, 0.25)),
    0.5: ((0.0, 0.1342, 0.4037, 0.6731, 0.8073), (0.5822, 0.8356, 0.5822)),
    1.0: ((0.0, 0.0895, 0.3662, 0.6430, 0.7325), (1.0, 1.0, 1.0)),
}


def _sna_zvd_seed(amps):
    """Interpolated SNA_ZVD_SEEDS start for this A_max (UM is A_max 1)."""
    a_max = amps.a_max if amps.kind == 'sna' else 1.0
    low = max(k for k in SNA_ZVD_SEEDS if k <= a_max)
    high = min(k for k in SNA_ZVD_SEEDS if k >= a_max)
    f = 0.0 if high == low else (a_max - low) / (high - low)
    (t_low, a_low), (t_high, a_high) = SNA_ZVD_SEEDS[low], SNA_ZVD_SEEDS[high]
    times = (1 - f) * np.array(t_low) + f * np.array(t_high)
    odd = (1 - f) * np.array(a_low) + f * np.array(a_high)
    free = np.clip(odd, a_max, 1.0) if amps.kind == 'sna' else []
    return times, amps.expand(5, free)


@_cached(maxsize=128)
def _normalized_zero_design(kind, a_max, zeta, order):
    """Minimum-duration ZV (order 1) or ZVD (order 2) shaper, normalized."""
    amps = _amplitudes_for(kind, a_max)
    spec = Spec('zv' if order == 1 else 'zvd', zeta)
    if zeta > 0.0:  # continue from the undamped design: one polish
        found = _optimise(spec, amps, [_normalized_zero_design(kind, a_max, 0.0, order)])
        if found is not None:
            return found
    elif order == 2 and amps.kind != 'positive':
        found = _optimise(spec, amps, [_sna_zvd_seed(amps)])
        if found is not None:
            return found
    n_min = {1: 2 if amps.kind == 'positive' else 3, 2: 3 if amps.kind == 'positive' else 5}[order]
    rng = np.random.default_rng(7)
    guesses = []
    n = n_min  # the family's own count: UM-ZV is three impulses, UM-ZVD five
    for duration in np.linspace(0.2, 1.2, 6) * order:
        guesses.append((np.linspace(0.0, duration, n), _guess_amplitudes(amps, n)))
        times = np.sort(rng.uniform(0.0, duration, n))
        guesses.append((times - times[0], _guess_amplitudes(amps, n)))
    found = _optimise(spec, amps, guesses)
    if found is None:
        raise ShaperDesignError(
            f"no {_FAMILY_NAMES[amps.kind]} {'ZV' if order == 1 else 'ZVD'} shaper found for "
            f'damping ratio {zeta:g}' + (f' (A_max {a_max:g})' if amps.kind == 'sna' else ''))
    return found


def _scaled(found, req):
    times, amplitudes = found
    return np.array(amplitudes, dtype=float), np.array(times, dtype=float) / req.frequency_hz


def _band_of(req):
    return tuple(round(b, 12) for b in req.design_band)


def si(req):
    """Specified Insensitivity: positive, minimum duration over the band."""
    return _scaled(_normalized_band_design('positive', 0.0, req.damping_ratio, req.vtol,
                                           _band_of(req)), req)


def um_si(req):
    """UM-SI: unity magnitude, minimum duration over the band (Fig. 5)."""
    return _scaled(_normalized_band_design('um', 1.0, req.damping_ratio, req.vtol,
                                           _band_of(req)), req)


def sna_si(req):
    """SNA-SI (Section IV): SNA amplitudes, eq. (6), minimum duration over the band."""
    return _scaled(_normalized_band_design('sna', req.negative_amplitude, req.damping_ratio,
                                           req.vtol, _band_of(req)), req)


def um_zv(req):
    """UM-ZV; undamped it is 0, T/6, T/3 with amplitudes 1, -1, 1."""
    if req.damping_ratio == 0.0:
        return np.array([1.0, -1.0, 1.0]), np.array([0.0, 1 / 6, 1 / 3]) / req.frequency_hz
    return _scaled(_normalized_zero_design('um', 1.0, req.damping_ratio, 1), req)


def um_zvd(req):
    return _scaled(_normalized_zero_design('um', 1.0, req.damping_ratio, 2), req)


def sna_zv(req):
    """SNA-ZV; undamped, t3 = 2 acos(A / (1 + A)) / w, amplitudes (1+A)/2, -A, (1+A)/2."""
    a_max = req.negative_amplitude
    if req.damping_ratio == 0.0 and a_max > NEGLIGIBLE_AMPLITUDE:
        t3 = 2.0 * math.acos(a_max / (1.0 + a_max)) / TWO_PI
        return (np.array([(1 + a_max) / 2, -a_max, (1 + a_max) / 2]),
                np.array([0.0, t3 / 2, t3]) / req.frequency_hz)
    return _scaled(_normalized_zero_design('sna', a_max, req.damping_ratio, 1), req)


def sna_zvd(req):
    return _scaled(_normalized_zero_design('sna', req.negative_amplitude, req.damping_ratio, 2),
                   req)



# --------------------------------------------------------------------------
# Extra-insensitive family: the hump equations (Section III-B)
# --------------------------------------------------------------------------
def _symmetric_um_response(tau, omega):
    """R(w) of a time-symmetric UM shaper about its centre; V = |R| undamped.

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
    """Hump equations of a symmetric UM-EI shaper (zero damping).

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
    return (times, amps), fit.x


def _um_ei_undamped(humps, vtol):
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
            if found is not None and (best is None or found[0][-1] < best[0][-1] - 1e-9):
                best = found
    return best


def _ei_shape_ok(amps, times, humps, vtol, zeta):
    """The V <= vtol band round w_m holds `humps` humps touching vtol."""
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


def _ei_damped(amplitudes, times, humps, positive, vtol, zeta_target):
    """Continue an undamped EI design to damping zeta_target (normalized)."""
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
        return t, a, rest[:len(zeros)], rest[len(zeros):]

    def terms(t, a, w, zeta):
        root = math.sqrt(1.0 - zeta * zeta)
        p = a * np.exp(zeta * w * (t - t[-1])) * np.exp(1j * root * w * t)
        g = p.sum()
        dg = (p * (zeta * (t - t[-1]) + 1j * root * t)).sum()
        return g, dg

    def residual(z, zeta):
        t, a, w_zeros, w_peaks = unpack(z)
        out = []
        zero_freqs = list(w_zeros) + ([1.0] if fixed_zero else [])
        peak_freqs = list(w_peaks) + ([1.0] if fixed_peak else [])
        for r in zero_freqs:
            g, _ = terms(t, a, TWO_PI * r, zeta)
            out += [g.real, g.imag]
        for r in peak_freqs:
            g, dg = terms(t, a, TWO_PI * r, zeta)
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
    t, a, _, _ = unpack(z)
    if np.any(np.diff(t) < 0.0) or (positive and np.any(a < 0.0)):
        raise ShaperDesignError(f'{name} design breaks down at damping ratio {zeta_target:g} '
                                f'(vtol {vtol:g}): impulses out of order or negative')
    return t, a


def _ei_name(humps, positive):
    return f"{humps}-hump {'' if positive else 'UM-'}EI"


def _ei_refusal(humps, positive, vtol, zeta, limit):
    """The reason naming the request and the damping ratio the continuation reached.

    That limit depends a little on the path (the step size follows the
    requested damping), hence "about": within ~0.015 of the fold.
    """
    return ShaperDesignError(
        f'{_ei_name(humps, positive)} equations have no solution at damping ratio {zeta:g} '
        f'(vtol {vtol:g}): they are solved up to damping ratio about {limit:.2f} only')


@_cached(maxsize=128)
def _normalized_ei(humps, positive, vtol, zeta):
    if zeta > 0.0:
        times0, amps0 = _normalized_ei(humps, positive, vtol, 0.0)
        return _ei_damped(amps0, times0, humps, positive, vtol, zeta)
    if positive:
        from .shapers import DesignRequest, _ei_family
        amps0, times0 = _ei_family(humps, DesignRequest('ei', 1.0, 0.0, vtol))
        return np.asarray(times0), np.asarray(amps0)
    return _um_ei_undamped(humps, vtol)


def ei_family(humps, positive, req):
    """EI (positive) or UM-EI shaper with 1, 2 or 3 humps."""
    return _scaled(_normalized_ei(humps, positive, req.vtol, req.damping_ratio), req)


def um_ei(req):
    return ei_family(1, False, req)


def um_2hump_ei(req):
    return ei_family(2, False, req)


def um_3hump_ei(req):
    return ei_family(3, False, req)


def clear_caches():
    """Forget cached designs (benchmarks time cold designs)."""
    for cached in (_normalized_band_design, _normalized_zero_design, _normalized_ei):
        cached.cache_clear()


def random_restart_design(kind, a_max, band, vtol=0.05, zeta=0.0, restarts=40, seed=0):
    """The best of `restarts` random starts, no table: the yardstick for minimality."""
    amps = _amplitudes_for(kind, a_max)
    rng = np.random.default_rng(seed)
    return _optimise(Spec('band', zeta, vtol, band), amps,
                     list(_random_guesses(amps, band, restarts, rng)))


def main(argv=None):
    """Rebuild the warm-start table: python -m input_shaper_ros.robust --build-table."""
    import argparse
    import sys
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument('--build-table', action='store_true', required=True)
    parser.add_argument('--restarts', type=int, default=12)
    parser.add_argument('--a-max', type=float, nargs='+', default=list(TABLE_A_MAX),
                        help='rebuild only these families, keeping the others')
    args = parser.parse_args(argv)
    table = build_table(args.restarts, progress=lambda line: print(line, file=sys.stderr),
                        a_max_values=args.a_max)
    if TABLE_PATH.exists():
        kept = json.loads(TABLE_PATH.read_text())
        kept['families'].update(table['families'])
        table = kept
    table['families'] = dict(sorted(table['families'].items(), key=lambda kv: float(kv[0])))
    TABLE_PATH.parent.mkdir(exist_ok=True)
    TABLE_PATH.write_text(json.dumps(table, indent=1))


if __name__ == '__main__':
    main()
