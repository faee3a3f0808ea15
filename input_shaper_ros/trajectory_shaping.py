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
Shaping whole joint trajectories, as joint_trajectory_controller executes them.

No ROS here: :mod:`input_shaper_ros.trajectory_channel` reads messages
into :class:`Trajectory` and :mod:`input_shaper_ros.trajectory_cdr` writes
the shaped one; the node only passes them on.

The reference q(t) of a trajectory is what joint_trajectory_controller
(JTC) commands: between two points a line (positions only), a cubic
Hermite (with velocities) or a quintic (with accelerations); the first
point is held before its time and the last after it (velocity and
acceleration zero). The shaped output is::

    y(t) = sum_i A_i q(t - t_i)

for positions, velocities and accelerations, evaluated exactly at each
output time (the impulse times are not rounded to the sampling), on points
``sample_s`` apart. It lasts the input's duration plus the shaper's and
ends exactly on the input's last point with zero velocity and acceleration.

A trajectory that arrives while a shaped one still runs replaces it from
its start time, as JTC does: the reference as commanded is the old one up
to the new one's start, then the new one, led in from the old reference's
state at that instant to the new first point (JTC's interpolation from the
state before the trajectory). Each replacement's change of reference,
``Q_new - Q_old``, is shaped by the shaper active when it arrived, so a
retune between two trajectories is bumpless (as in
:mod:`input_shaper_ros.streaming`); with one shaper throughout this is the
shaper applied to the reference as commanded.
"""
from dataclasses import dataclass, field
import math

import numpy as np

__all__ = ['TrajectoryError', 'Trajectory', 'JointLimits', 'ShapedTrajectory',
           'TrajectoryShaper', 'check_trajectory', 'parse_joint_limits', 'sample',
           'MAX_OUTPUT_POINTS', 'MAX_TRAJECTORY_VALUE']

#: Most points a shaped trajectory may have (a long trajectory: raise sample_s).
MAX_OUTPUT_POINTS = 200_000
#: Largest |value| taken in a trajectory (as command_stream.MAX_COMMAND).
MAX_TRAJECTORY_VALUE = 1e9
_NS = 1_000_000_000
_SINGULAR = {'positions': 'position', 'velocities': 'velocity', 'accelerations': 'acceleration'}


class TrajectoryError(ValueError):
    """A trajectory refused (malformed, or its shaped form leaves the limits); one-line reason."""


@dataclass(frozen=True)
class Trajectory:
    """
    A validated joint trajectory (made by :func:`check_trajectory`).

    Attributes
    ----------
    names : tuple of str
        Joint names, unique.
    times : ndarray, shape (P,)
        Point times from the trajectory's start, s; >= 0, increasing.
    positions : ndarray, shape (P, J)
    velocities, accelerations : ndarray, shape (P, J), or None
        Given for every point or none; accelerations only with velocities.

    """

    names: tuple
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray = None
    accelerations: np.ndarray = None
    _coefficients: np.ndarray = field(default=None, repr=False, compare=False)
    _starts: np.ndarray = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        if self._coefficients is None:
            object.__setattr__(self, '_coefficients', _segment_coefficients(self))
            # Each piece's local time origin (the holds': the first and last point).
            object.__setattr__(self, '_starts', np.concatenate(
                [self.times[:1], self.times[:-1], self.times[-1:]]))

    @property
    def duration(self):
        """Time of the last point, s."""
        return float(self.times[-1])

    @property
    def fields(self):
        """Return the fields given: ``'positions'``, then ``'velocities'``, ``'accelerations'``."""
        return tuple(f for f in ('positions', 'velocities', 'accelerations')
                     if getattr(self, f) is not None)

    def reordered(self, names):
        """Return this trajectory with its joints in the order of `names` (the same set)."""
        order = [self.names.index(n) for n in names]
        return Trajectory(tuple(names), self.times, self.positions[:, order],
                          *(None if a is None else a[:, order]
                            for a in (self.velocities, self.accelerations)))

    def led_in(self, state):
        """
        Return this trajectory with a point at 0 holding `state` (p, v, a) before its first.

        JTC interpolates from the state before a trajectory to its first
        point; a first point at 0 has no lead-in (JTC jumps to it).
        """
        if self.times[0] <= 0.0:
            return self
        rows = [np.vstack([s[None, :], a]) for s, a in zip(state, (
            self.positions, self.velocities, self.accelerations)) if a is not None]
        return Trajectory(self.names, np.concatenate([[0.0], self.times]), *rows)


def _reason_values(values, what):
    """Return `values` as a float array (P, J); TrajectoryError unless finite and bounded."""
    a = np.asarray(values, dtype=float)
    bad = ~np.isfinite(a)
    if bad.any():
        k = int(np.argwhere(bad)[0][0])
        raise TrajectoryError(f'point {k} has a {what} that is not finite')
    if a.size and np.abs(a).max() > MAX_TRAJECTORY_VALUE:
        k = int(np.argwhere(np.abs(a) > MAX_TRAJECTORY_VALUE)[0][0])
        raise TrajectoryError(f'point {k} has a {what} beyond |{MAX_TRAJECTORY_VALUE:g}|')
    return a


def check_trajectory(names, times, positions, velocities=None, accelerations=None):
    """
    Validate a trajectory; return it as a :class:`Trajectory`.

    Parameters
    ----------
    names : sequence of str
        Joint names.
    times : sequence of float
        Each point's time from the start, s.
    positions, velocities, accelerations : sequence of sequences of float
        Per point, one value per joint; velocities and accelerations may be
        None, or empty for every point (not given).

    Raises
    ------
    TrajectoryError
        One line: no joints or points, a name empty or repeated, a point with
        the wrong number of values or a field some points lack, times
        negative, not increasing or not finite, values not finite.

    """
    names = tuple(names)
    if not names:
        raise TrajectoryError('the trajectory has no joint names')
    if not all(isinstance(n, str) and n for n in names):
        raise TrajectoryError('the trajectory has an empty joint name')
    if len(set(names)) != len(names):
        repeated = sorted({n for n in names if names.count(n) > 1})
        raise TrajectoryError(f'joint names are not unique: {", ".join(repeated)} repeated')
    n_points, n_joints = len(times), len(names)
    if n_points == 0:
        raise TrajectoryError('the trajectory has no points')
    arrays = {}
    for what, rows in (('positions', positions), ('velocities', velocities),
                       ('accelerations', accelerations)):
        rows = [] if rows is None else list(rows)
        if len(rows) not in (0, n_points):
            raise TrajectoryError(f'{len(rows)} rows of {what} for {n_points} points')
        sizes = [len(r) for r in rows]
        if not any(sizes):
            if what == 'positions':
                raise TrajectoryError('the trajectory has no positions')
            continue                                    # not given
        for k, size in enumerate(sizes):
            if size == 0:
                raise TrajectoryError(
                    f'point {k} has no {what} while others have: give them in every point '
                    'or in none')
            if size != n_joints:
                raise TrajectoryError(f'point {k} has {size} {what} for {n_joints} joints')
        arrays[what] = _reason_values(rows, _SINGULAR[what])
    if 'accelerations' in arrays and 'velocities' not in arrays:
        raise TrajectoryError('accelerations need velocities (JTC interpolates a quintic '
                              'only with both)')
    t = np.asarray(times, dtype=float)
    if not np.all(np.isfinite(t)):
        raise TrajectoryError(f'point {int(np.argmin(np.isfinite(t)))} has a time that is '
                              'not finite')
    if t[0] < 0.0:
        raise TrajectoryError(f'point 0 has a negative time_from_start ({t[0]:g} s)')
    steps = np.diff(t)
    if steps.size and steps.min() <= 0.0:
        k = int(np.argmax(steps <= 0.0)) + 1
        word = 'repeats' if steps[k - 1] == 0.0 else 'is before'
        raise TrajectoryError(f'point {k} time_from_start {t[k]:.9g} s {word} that of point '
                              f'{k - 1} ({t[k - 1]:.9g} s): times must increase')
    return Trajectory(names, t, arrays['positions'], arrays.get('velocities'),
                      arrays.get('accelerations'))


def _segment_coefficients(traj):
    """
    Return the polynomial coefficients of each piece: (degree + 1, P + 1, J).

    Piece 0 holds the first point (before its time), pieces 1..P-1 are the
    segments in their local time (from their first point), piece P holds
    the last point. Degree 1 (linear), 3 (cubic Hermite) or 5 (quintic).
    """
    p, v, a = traj.positions, traj.velocities, traj.accelerations
    degree = 1 if v is None else 3 if a is None else 5
    h = np.diff(traj.times)[:, None]                    # (S, 1)
    c = np.zeros((degree + 1, len(h) + 2, p.shape[1]))
    c[0, 0], c[0, -1] = p[0], p[-1]                     # the holds
    seg = c[:, 1:-1]
    p0, p1 = p[:-1], p[1:]
    seg[0] = p0
    if degree == 1:
        seg[1] = (p1 - p0) / h
    elif degree == 3:
        v0, v1 = v[:-1], v[1:]
        seg[1] = v0
        seg[2] = (3.0 * (p1 - p0) - (2.0 * v0 + v1) * h) / h**2
        seg[3] = (2.0 * (p0 - p1) + (v0 + v1) * h) / h**3
    else:
        v0, v1, a0, a1 = v[:-1], v[1:], a[:-1], a[1:]
        seg[1] = v0
        seg[2] = 0.5 * a0
        seg[3] = (20.0 * (p1 - p0) - (8.0 * v1 + 12.0 * v0) * h
                  - (3.0 * a0 - a1) * h**2) / (2.0 * h**3)
        seg[4] = (30.0 * (p0 - p1) + (14.0 * v1 + 16.0 * v0) * h
                  + (3.0 * a0 - 2.0 * a1) * h**2) / (2.0 * h**4)
        seg[5] = (12.0 * (p1 - p0) - 6.0 * (v1 + v0) * h - (a0 - a1) * h**2) / (2.0 * h**5)
    return c


def _derivatives(c, piece, x, orders):
    """
    Return [d^r q / dt^r for r in `orders`] of polynomials `piece` (M,) of c at x (M,).

    c is (degree + 1, P + 1, J): each piece's coefficients of x^0 .. x^degree.

    Horner's rule on each derivative's coefficients, q = c_0 + x (c_1 + x (...)),
    dq the same on k c_k, ddq on k (k - 1) c_k; each coefficient gathered
    once, contiguous (M, J).
    """
    degree = c.shape[0] - 1
    gathered = [ck.take(piece, axis=0) for ck in c]
    x = x[:, None]
    out = []
    for r in orders:
        if r > degree:
            out.append(np.zeros_like(gathered[0]))
            continue
        scale = [math.perm(k, r) for k in range(degree + 1)]   # d^r x^k = k!/(k-r)! x^(k-r)
        acc = gathered[degree] * scale[degree]
        for k in range(degree - 1, r - 1, -1):
            acc *= x
            acc += gathered[k] if scale[k] == 1 else gathered[k] * scale[k]
        out.append(acc)
    return out


def sample(traj, t, orders=(0, 1, 2)):
    """
    Return JTC's reference of `traj` at times `t` (s from its start): (q, dq, ddq), each (M, J).

    The first point's position is held before its time, the last's from its
    time on, with zero velocity and acceleration. `orders` picks the
    derivatives returned (``(0,)``: positions only).
    """
    t = np.asarray(t, dtype=float).ravel()
    piece = np.searchsorted(traj.times, t, side='right')    # 0 before, P after
    return _derivatives(traj._coefficients, piece, t - traj._starts.take(piece), orders)


# --------------------------------------------------------------------------
# The reference as commanded, and its shaping
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class _Piece:
    """One trajectory of a commanded reference, active from `start_ns` until the next one."""

    start_ns: int
    trajectory: Trajectory


def _chain_sample(chain, origin_ns, t, orders=(0, 1, 2)):
    """Return [q, dq, ddq][orders] of a commanded reference (tuple of pieces) at origin + `t`."""
    starts = np.array([(p.start_ns - origin_ns) / _NS for p in chain])
    if len(chain) == 1:
        return sample(chain[0].trajectory, t - starts[0], orders)
    k = np.maximum(np.searchsorted(starts, t, side='right') - 1, 0)
    n = len(chain[0].trajectory.names)
    out = [np.empty((t.size, n)) for _ in orders]
    for j in np.unique(k):
        mask = k == j
        for o, part in zip(out, sample(chain[j].trajectory, t[mask] - starts[j], orders)):
            o[mask] = part
    return out


def _chain_end_ns(chain):
    """Node time at which a commanded reference reaches its last point, ns."""
    last = chain[-1]
    return last.start_ns + math.ceil(last.trajectory.duration * _NS)


@dataclass(frozen=True)
class _Term:
    """``S[after - before]``: one shaper applied to a change of the commanded reference."""

    amplitudes: np.ndarray
    times: np.ndarray
    after: tuple                    # pieces
    before: tuple = None            # pieces; None = zero

    def end_ns(self):
        ends = [_chain_end_ns(c) for c in (self.after, self.before) if c is not None]
        return max(ends) + math.ceil(float(self.times[-1]) * _NS)

    def evaluate(self, origin_ns, t):
        """Return (y, dy, ddy) at origin + `t` (s), each (M, J)."""
        # Every impulse's delayed time at once: (N * M,) evaluations.
        delayed = (t[None, :] - self.times[:, None]).ravel()
        parts = _chain_sample(self.after, origin_ns, delayed)
        if self.before is not None:
            old = _chain_sample(self.before, origin_ns, delayed)
            parts = [a - b for a, b in zip(parts, old)]
        shape = (len(self.times), t.size, -1)
        return [np.tensordot(self.amplitudes, x.reshape(shape), axes=1) for x in parts]


def _same_shaper(term, amplitudes, times):
    return (len(term.times) == len(times) and np.array_equal(term.times, times)
            and np.array_equal(term.amplitudes, amplitudes))


class JointLimits:
    """
    Position limits by joint name: ``{name: (lower, upper)}``.

    Made by :func:`parse_joint_limits` from the node's ``joint_limits``
    parameter; joints not named are not limited.
    """

    def __init__(self, limits=None):
        self.limits = dict(limits or {})

    def __bool__(self):
        return bool(self.limits)

    def __eq__(self, other):
        return isinstance(other, JointLimits) and self.limits == other.limits

    def check(self, names, times, positions):
        """
        Raise :class:`TrajectoryError` naming the joint and amount if `positions` leave the limits.

        `positions` is (M, J) at `times` (s); the worst violation is named.
        """
        worst = None
        for j, name in enumerate(names):
            if name not in self.limits:
                continue
            lower, upper = self.limits[name]
            col = positions[:, j]
            for amount, k, side, bound in ((lower - col.min(), int(col.argmin()), 'below lower',
                                            lower),
                                           (col.max() - upper, int(col.argmax()), 'above upper',
                                            upper)):
                if amount > 0.0 and (worst is None or amount > worst[0]):
                    worst = (amount, name, col[k], side, bound, times[k])
        if worst is not None:
            amount, name, value, side, bound, t = worst
            raise TrajectoryError(
                f'the shaped trajectory leaves joint_limits: {name} reaches {value:.6g} at '
                f'{t:.3f} s, {amount:.6g} {side} limit {bound:.6g}')


def parse_joint_limits(entries):
    """
    Return :class:`JointLimits` of ``joint_limits`` entries, each ``'name lower upper'``.

    ``inf`` / ``-inf`` leave a side open. Raises ValueError with a one-line
    reason for a malformed entry, a joint named twice or lower > upper.
    """
    limits = {}
    for entry in entries:
        words = str(entry).split()
        try:
            if len(words) != 3:
                raise ValueError
            name, lower, upper = words[0], float(words[1]), float(words[2])
        except ValueError:
            raise ValueError(f"joint_limits entries are 'joint lower upper', got {entry!r}") \
                from None
        if math.isnan(lower) or math.isnan(upper) or lower > upper:
            raise ValueError(f'joint_limits of {name}: need lower <= upper, got {entry!r}')
        if name in limits:
            raise ValueError(f'joint_limits names {name} twice')
        limits[name] = (lower, upper)
    return JointLimits(limits)


@dataclass(frozen=True)
class ShapedTrajectory:
    """
    A shaped trajectory and its figures.

    Attributes
    ----------
    names : tuple of str
    start_ns : int
        Node time of its start (time 0 of `times`).
    times_ns : ndarray of int, shape (K,)
        Each point's time from the start, ns (the points are evaluated there).
    positions : ndarray, shape (K, J)
    velocities, accelerations : ndarray, shape (K, J), or None
        Present where the input had them.
    added_duration_s : float
        Output's duration minus the input's.
    deviation : ndarray, shape (J,)
        Largest |output - reference as commanded| of each joint at the points.
    replaced : bool
        It replaces a shaped trajectory that was still running.
    passthrough : bool
        Every shaper involved is the identity: the input itself is the output.

    """

    names: tuple
    start_ns: int
    times_ns: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    added_duration_s: float
    deviation: np.ndarray
    replaced: bool
    passthrough: bool

    def summary(self):
        """One line: points, duration, added duration and each joint's largest deviation."""
        devs = ', '.join(f'{n} {d:.4g}' for n, d in zip(self.names, self.deviation))
        how = ' (replaces the running one)' if self.replaced else ''
        return (f'{len(self.times_ns)} points over {self.times_ns[-1] / _NS:.3f} s{how}, '
                f'{self.added_duration_s:.3f} s added; largest deviation from the unshaped '
                f'path: {devs}')


class TrajectoryShaper:
    """
    Shapes trajectories as they arrive, each against the reference as commanded.

    Holds the terms of the shaped output still running (see the module
    docstring); :meth:`shape` changes them only for a trajectory it accepts.
    """

    def __init__(self):
        self._terms = []
        self._end_ns = None         # node time the running output settles at

    def running(self, now_ns):
        """Return True while a shaped trajectory's output still moves at `now_ns`."""
        return self._end_ns is not None and now_ns < self._end_ns

    def reset(self):
        """Forget the running output (a clock jump): the next trajectory starts fresh."""
        self._terms, self._end_ns = [], None

    def shape(self, traj, start_ns, amplitudes, times, sample_s, limits=None):
        """
        Shape `traj` starting at node time `start_ns` with the shaper (`amplitudes`, `times`).

        Parameters
        ----------
        traj : Trajectory
            The trajectory as received (validated).
        start_ns : int
            Node time of the trajectory's start (its stamp, or its arrival).
        amplitudes, times : array_like
            The active shaper (amplitudes sum to 1, times from 0, s).
        sample_s : float
            Output point spacing, s.
        limits : JointLimits, optional
            Position limits the output must keep.

        Returns
        -------
        ShapedTrajectory

        Raises
        ------
        TrajectoryError
            Too many output points, or the output leaves `limits`; nothing
            changes.

        """
        amplitudes = np.asarray(amplitudes, dtype=float)
        times = np.asarray(times, dtype=float)
        replaced = (self._terms and self.running(start_ns)
                    and set(self._terms[-1].after[0].trajectory.names) == set(traj.names))
        if replaced:
            old = self._terms[-1].after
            if old[0].trajectory.names != traj.names:
                old = tuple(_Piece(p.start_ns, p.trajectory.reordered(traj.names)) for p in old)
            state = [x[0] for x in _chain_sample(old, start_ns, np.zeros(1))]
            kept = tuple(p for p in old if p.start_ns < start_ns)
            chain = kept + (_Piece(start_ns, traj.led_in(state)),)
            terms = [t if t.after[0].trajectory.names == traj.names else _reordered(t, traj.names)
                     for t in self._terms]
            last = terms[-1]
            if _same_shaper(last, amplitudes, times):
                terms[-1] = _Term(amplitudes, times, chain, last.before)
            else:
                terms.append(_Term(amplitudes, times, chain, old))
            terms = _pruned(terms, start_ns)
        else:
            chain = (_Piece(start_ns, traj),)
            terms = [_Term(amplitudes, times, chain)]
        end_ns = max(t.end_ns() for t in terms)
        points_ns = _output_times(end_ns - start_ns, sample_s)
        t = points_ns / _NS
        y = [sum(parts) for parts in zip(*(term.evaluate(start_ns, t) for term in terms))]
        reference = _chain_sample(chain, start_ns, t, orders=(0,))[0]
        # The end, exactly: the last point held (the sums of A_i differ from 1 by rounding).
        y[0][-1], y[1][-1], y[2][-1] = chain[-1].trajectory.positions[-1], 0.0, 0.0
        if limits:
            limits.check(traj.names, t, y[0])
        identity = all(len(term.times) == 1 for term in terms)
        shaped = ShapedTrajectory(
            names=traj.names, start_ns=start_ns, times_ns=points_ns, positions=y[0],
            velocities=y[1] if traj.velocities is not None else None,
            accelerations=y[2] if traj.accelerations is not None else None,
            added_duration_s=(end_ns - start_ns) / _NS - traj.duration,
            deviation=np.abs(y[0] - reference).max(axis=0),
            replaced=bool(replaced), passthrough=identity)
        self._terms, self._end_ns = terms, end_ns
        return shaped


def _pruned(terms, start_ns):
    """
    Return `terms` with what the output from `start_ns` on cannot reach taken out.

    Every evaluation from then on is at or after ``start_ns - T`` (T the
    longest shaper): a piece whose successor starts by then is dropped, and
    an earlier term that has settled by `start_ns` is a constant (its
    change of reference), folded into one.
    """
    longest = max(float(t.times[-1]) for t in terms)
    horizon_ns = start_ns - math.ceil(longest * _NS)

    def prune(chain):
        if chain is None:
            return None
        k = 0
        while k + 1 < len(chain) and chain[k + 1].start_ns <= horizon_ns:
            k += 1
        return chain[k:]

    settled = [t for t in terms[:-1] if t.end_ns() <= start_ns]
    live = [t for t in terms[:-1] if t.end_ns() > start_ns] + [terms[-1]]
    out = [_Term(t.amplitudes, t.times, prune(t.after), prune(t.before)) for t in live]
    if settled:
        names = terms[-1].after[0].trajectory.names
        level = sum(t.after[-1].trajectory.positions[-1]
                    - (0.0 if t.before is None else t.before[-1].trajectory.positions[-1])
                    for t in settled)
        constant = Trajectory(names, np.zeros(1), np.asarray(level, float).reshape(1, -1))
        out.insert(0, _Term(np.ones(1), np.zeros(1), (_Piece(start_ns, constant),)))
    return out


def _reordered(term, names):
    def chain(c):
        return None if c is None else tuple(_Piece(p.start_ns, p.trajectory.reordered(names))
                                            for p in c)
    return _Term(term.amplitudes, term.times, chain(term.after), chain(term.before))


def _output_times(duration_ns, sample_s):
    """Point times from the start, ns: every `sample_s`, the last exactly at `duration_ns`."""
    step = max(int(round(sample_s * _NS)), 1)
    count = duration_ns // step + 1
    if count > MAX_OUTPUT_POINTS:
        raise TrajectoryError(
            f'the shaped trajectory would have {count} points ({duration_ns / _NS:g} s every '
            f'{sample_s:g} s), more than {MAX_OUTPUT_POINTS}: raise trajectory_sample_s')
    out = np.arange(count, dtype=np.int64) * step
    if out[-1] < duration_ns:
        # A last step shorter than a tenth of the spacing: moved to the end instead.
        if len(out) > 1 and duration_ns - out[-1] < step // 10:
            out[-1] = duration_ns
        else:
            out = np.append(out, duration_ns)
    return out
