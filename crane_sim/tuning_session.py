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
Moves in a row, the self-tuner, hoisting moves: ``crane-experiment --moves/--auto-tune/--hoist``.

Runs on a started :class:`crane_sim.rig.Rig` (shaper node, crane with
camera, tracker), adding the ``shaper_tuner`` node as one more process
(:class:`crane_sim.tuner_link.TunerLink`)::

    payload_tracker --payload/position--> shaper_tuner <--joint_states-- crane_sim
    shaper_tuner --set_parameters_atomically--> input_shaper

At every length (and trial) the shaper starts as its SPEC designs it;
``moves`` moves follow, each from the payload at rest (the crane is reset
between moves, as between the paper's trials) with the camera running from
a lead-in before the move until the tuner has closed its record, so the
tuner sees the whole move. With the tuner on (``auto_tune``), a move's
estimate retunes the shaper before the next move; every row records the
frequency the move was shaped with and the estimate (None when refused).

A hoisting move (``hoist_to``): the bridge coasts while the cable is
hoisted at a constant rate from the length L to ``hoist_to``; once there
it stops (one shaped velocity change, at the new length), and the residual
is measured at ``hoist_to`` against the unshaped move with the same
profile. The tuner (mode ``both``) schedules the shaper from its length
model while the cable moves; a fixed shaper keeps its frequency.

Rows are ``crane-experiment``'s plus ``auto_tune``, ``move``,
``shaper_frequency_hz`` and ``shaper_damping_ratio`` (the shaper the move
was shaped with), ``estimated_frequency_hz`` and ``estimated_damping_ratio``
(None when refused or without the tuner; ``refusal`` says why), and for
hoisting moves ``hoist_to_m`` and ``length_at_move_m``. The theoretical V
is the shaper used at the crane's frequency at the move, undamped.

The tuner runs in mode ``identify`` for moves at a fixed length (so that
every length starts from the SPEC's design, not from the length model) and
``off`` for the unshaped references and the fixed shapers.
"""
from dataclasses import dataclass
import math
import sys
import time

from input_shaper_ros.pendulum import natural_frequency_hz
from input_shaper_ros.vibration import residual_vibration
import numpy as np

from .analysis import check_length, ExperimentError, UNSHAPED_PARAMETERS
from .tuner_link import run_chunk, TunerLink

__all__ = ['HOIST_RATE', 'TunerLink', 'MoveResult', 'measure_references', 'run_session',
           'print_session', 'plot_session', 'run_tuning_demo', 'plot_tuning_demo']

#: Hoist rate of a hoisting move, m/s (within the crane's 0.3 m/s).
HOIST_RATE = 0.2

#: Camera time before a move (the tuner's lead-in is 1 s), s of sim time.
LEAD_IN_S = 1.2

#: Coast after the hoist, before the stop, s: the tuner's record of the stop
#: (1 s lead-in) then holds one cable length.
HOIST_COAST_S = 1.6


def _mean_delay(rig):
    """Mean delay sum A_i t_i of the shaper active on the rig, s."""
    times, amplitudes = rig.active
    return float(np.dot(times, amplitudes))


def _hoist(rig, tuner, length, hoist_to, rate=HOIST_RATE):
    """
    Hoist from `length` to `hoist_to` at `rate` while the bridge coasts.

    The hoist command goes through the shaper like every axis, and each of
    its two changes lags by the mean delay of the shaper active then; a
    scheduled retune between them changes the length hoisted. So the stop
    is timed with the shaper active near the end, and a slow correction
    follows if the cable still ended more than 3 mm off.
    """
    for _ in range(3):
        if abs(hoist_to - length) <= 0.003:
            return
        planned = abs(hoist_to - length) / rate
        t0, delay0 = rig.t_clock, _mean_delay(rig)
        rig.drive(vx=rig.level, hoist_rate=math.copysign(rate, hoist_to - length),
                  duration=max(planned - 0.5, 0.05))
        remaining = planned - (rig.t_clock - t0) - (_mean_delay(rig) - delay0)
        if remaining > 1e-6:
            run_chunk(rig, remaining)
        rig.drive(vx=rig.level, hoist_rate=0.0, duration=HOIST_COAST_S)
        length, rate = tuner.length_now(), 0.05


@dataclass
class MoveResult:
    """One move of a session."""

    residual_m: float          # camera-measured residual swing amplitude
    times: np.ndarray          # impulses of the shaper that shaped it
    amplitudes: np.ndarray
    frequency_hz: float        # the shaper node's shaper.frequency_hz then
    length_m: float            # cable length at the move (hoist_to as hoisted)
    estimate_hz: object        # the tuner's estimate from the move, or None
    estimate_damping: object   # and its damping ratio
    damping_ratio: float       # the shaper node's shaper.damping_ratio then
    refusal: str               # why the tuner refused, or ''
    t0: float                  # sim time of the move command
    samples: np.ndarray        # tracked (t, x, y) from the move command on
    direction: float           # +1 a start, -1 a stop (its swing is a start's, mirrored)


def _one_move(rig, length, hoist_to, tuner, mode='off'):
    """
    One move from rest at `length`, as a :class:`MoveResult`.

    With the tuner in `mode` (not 'off'), the camera runs until the tuner
    has closed the move's record and its retune has landed.
    """
    tuned = mode != 'off'
    if tuned:
        tuner.wait_seeing()
    if hoist_to is not None:
        if rig.level == 0.0:
            # A hoisting move ends in a stop: start coasting first, out of the tuner's sight.
            tuner.set_mode('off')
            rig.drive(vx=rig.velocity, duration=rig.active[0][-1] + 0.1)   # all of it out
            rig.configure(None, length)
            tuner.set_mode(mode)
        _hoist(rig, tuner, length, hoist_to)
        if tuned:
            tuner.run_until_quiet()
        at = tuner.length_now()
    else:
        run_chunk(rig, LEAD_IN_S)
        at = length
    records = tuner.count('records')
    times, amplitudes = (np.array(a) for a in rig.active)
    f_used, t0 = tuner.frequency_hz(), rig.t_clock
    z_used = float(tuner.shaper.get('shaper.damping_ratio', 0.0))
    direction = 1.0 if rig.level == 0.0 else -1.0
    amp = rig.move(at, whole=True)[0]
    estimate, reason, z_est = None, '', None
    if tuned:
        estimate, reason = tuner.run_until_record(records)
        z_est = None if estimate is None else float(tuner.status['last_damping_ratio'])
        tuner.settle()
    samples = np.array(rig.samples).reshape(-1, 3)
    return MoveResult(amp, times, amplitudes, f_used, at, estimate, z_est, z_used, reason, t0,
                      samples, direction)


def measure_references(rig, tuner, lengths, trials=1, hoist_to=None):
    """{length: mean residual swing (m)} of the unshaped move (same profile), tuner off."""
    tuner.set_mode('off')
    ref = {}
    for i, length in enumerate(lengths):
        amps = []
        for trial in range(trials):
            rig.configure(UNSHAPED_PARAMETERS if i == 0 and trial == 0 else None, length)
            amps.append(_one_move(rig, length, hoist_to, tuner).residual_m)
        ref[length] = float(np.mean(amps))
    return ref


def run_session(rig, entries, lengths, moves=1, trials=1, hoist_to=None, tuner=None, log=None,
                references=None, on_move=None):
    """
    Run the moves in a row per (entry, length, trial); return the JSON rows.

    Parameters
    ----------
    rig : crane_sim.rig.Rig
        Started.
    entries : list of (ShaperSpec, bool)
        Each shaper and whether the tuner runs for it.
    lengths : list of float
        Cable lengths (hoisting moves start there).
    moves, trials : int
        Moves per trial; trials per length (each trial starts from the SPEC's design).
    hoist_to : float or None
        Hoisting moves to this length (see the module docstring).
    tuner : TunerLink or None
        Started here if None.
    log : callable, optional
        Called with each progress line (default: print to stderr).
    references : dict or None
        {length: unshaped residual, m} from :func:`measure_references` (the
        same rig, so that several sessions share them); measured if None.
    on_move : callable, optional
        Called with each shaped move's :class:`MoveResult`.

    """
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    tuner = tuner or TunerLink(rig)
    wall0 = time.monotonic()
    ref = references or measure_references(rig, tuner, lengths, trials, hoist_to)
    log(f'crane-experiment: unshaped references done, {time.monotonic() - wall0:.0f} s')
    rows = []
    for spec, auto in entries:
        params = spec.node_parameters()
        mode = ('both' if hoist_to is not None else 'identify') if auto else 'off'
        for length in lengths:
            for trial in range(trials):
                tuner.set_mode('off')        # the SPEC's design, as the user set it
                rig.configure(params, length)
                tuner.settle()
                tuner.set_mode(mode)
                for move in range(1, moves + 1):
                    if move > 1:
                        rig.configure(None, length)
                    res = _one_move(rig, length, hoist_to, tuner, mode)
                    amp, f_used, at, estimate = (res.residual_m, res.frequency_hz, res.length_m,
                                                 res.estimate_hz)
                    f_crane = natural_frequency_hz(at)
                    v = residual_vibration(res.amplitudes, res.times, 2 * math.pi * f_crane, 0.0)
                    if on_move is not None:
                        on_move(res)
                    row = {'shaper': spec.text, 'method': spec.method, 'auto_tune': bool(auto),
                           'length_m': float(length), 'trial': trial + 1, 'move': move,
                           'shaper_frequency_hz': float(f_used),
                           'estimated_frequency_hz': estimate,
                           'shaper_damping_ratio': res.damping_ratio,
                           'estimated_damping_ratio': res.estimate_damping,
                           'normalized_frequency': float(f_crane / f_used),
                           'measured_vibration': 100.0 * amp / ref[length],
                           'theoretical_vibration': 100.0 * float(v),
                           'residual_swing_mm': 1000.0 * amp,
                           'unshaped_swing_mm': 1000.0 * ref[length]}
                    if auto and estimate is None:
                        row['refusal'] = res.refusal
                    if hoist_to is not None:
                        row['hoist_to_m'] = float(hoist_to)
                        row['length_at_move_m'] = float(at)
                    rows.append(row)
            log(f'crane-experiment: {spec.text}{" (auto-tuned)" if auto else ""} at '
                f'{length:g} m done, {time.monotonic() - wall0:.0f} s')
    tuner.set_mode('off')
    return rows


def print_session(rows):
    """One line per move: shaper, length, move, frequency shaped at, estimate, vibration."""
    print(f"{'shaper':<40} {'tuned':>5} {'L (m)':>6} {'trial':>5} {'move':>4} {'f used':>7} "
          f"{'f est':>7} {'meas %':>7} {'theory %':>8}")
    for r in rows:
        est = r.get('estimated_frequency_hz')
        length = f"{r['length_m']:g}" + (f"->{r['hoist_to_m']:g}" if 'hoist_to_m' in r else '')
        print(f"{r['shaper']:<40} {'yes' if r['auto_tune'] else 'no':>5} {length:>6} "
              f"{r['trial']:5d} {r['move']:4d} {r['shaper_frequency_hz']:7.4f} "
              f"{'-' if est is None else f'{est:.4f}':>7} {r['measured_vibration']:7.2f} "
              f"{r['theoretical_vibration']:8.2f}")


def _label(row):
    return row['shaper'] + (' self-tuned' if row['auto_tune'] else ' fixed')


def plot_session(rows, path, last_moves_from=2):
    """
    Residual vibration against cable length, one line per shaper (self-tuned: moves >= 2).

    Measured points (mean over moves and trials, min/max bars) with the
    theoretical V of the shaper each move used, dashed.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    labels = list(dict.fromkeys(_label(r) for r in rows))
    hoist = 'hoist_to_m' in rows[0] if rows else False
    for k, label in enumerate(labels):
        sel = [r for r in rows if _label(r) == label
               and (not r['auto_tune'] or r['move'] >= last_moves_from or hoist)]
        lengths = sorted({r['length_m'] for r in sel})
        meas = [[r['measured_vibration'] for r in sel if r['length_m'] == x] for x in lengths]
        theory = [np.mean([r['theoretical_vibration'] for r in sel if r['length_m'] == x])
                  for x in lengths]
        m = np.array([np.mean(v) for v in meas])
        err = [m - [min(v) for v in meas], [max(v) for v in meas] - m]
        color = f'C{k}'
        ax.errorbar(lengths, m, yerr=err, fmt='o-', color=color, ms=4, capsize=3, lw=1.2,
                    label=f'{label}' + (' (moves 2..N)' if sel and sel[0]['auto_tune']
                                        and not hoist else ''))
        ax.plot(lengths, np.maximum(theory, 0.03), '--', color=color, lw=0.8)
    ax.axhline(5.0, color='0.5', ls=':', lw=0.8)
    ax.set_yscale('log')
    ax.set_ylim(0.03, 150.0)          # a perfect shaper's theory (~0) sits on the floor
    ax.set_xlabel('cable length at the start of the move (m)' if hoist else 'cable length (m)')
    ax.set_ylabel('residual swing, % of unshaped (camera)')
    title = ('hoisting %s -> %g m during the move' % ('L', rows[0]['hoist_to_m']) if hoist
             else 'shapers designed for 0.74 Hz; the self-tuned one retuned from the camera')
    ax.set_title(title + '; dashed: theory', fontsize=9)
    ax.grid(alpha=0.3, which='both')
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_tuning_demo(length, moves=4, log=None, record=None):
    """
    ``crane-demo --auto-tune``: ZV from 0.74 Hz with the tuner on; (rows, MoveResults).

    With `record` (an ``.mcap`` path) every topic of the loop is recorded.
    """
    from .analysis import parse_spec
    from .rig import Rig
    results = []
    with Rig(log=log, record=record) as rig:
        rows = run_session(rig, [(parse_spec('zv'), True)], [length], moves, log=log,
                           on_move=results.append)
    return rows, results


def plot_tuning_demo(rows, results, length, path):
    """Tracked swing against time since each move's command, one trace per move."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.0, 5.4))
    for row, res in zip(rows, results):
        if len(res.samples):
            est = row['estimated_frequency_hz']
            ax.plot(res.samples[:, 0] - res.t0, 1000.0 * res.direction * res.samples[:, 1],
                    lw=1.2, label=f"move {row['move']}: "
                                  f"ZV at {row['shaper_frequency_hz']:.4f} Hz, "
                                  f"residual {row['measured_vibration']:.2f} %; estimate "
                                  + ('refused' if est is None else f'{est:.4f} Hz'))
    ax.set_xlabel('time since the move command (s)')
    ax.set_ylabel('payload swing seen by the camera, x (mm)')
    ax.set_title(f'Self-tuning: cable {length:.3f} m ({natural_frequency_hz(length):.4f} Hz), '
                 'ZV starting at 0.74 Hz', fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7.5, loc='upper center', bbox_to_anchor=(0.5, -0.13), ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main_tuning_demo(args, log):
    """Run the ``crane-demo --auto-tune`` command: print the moves, write the figure."""
    length = 1.2 if args.length is None else args.length
    try:
        check_length(length)
        if args.moves < 2:
            raise ExperimentError(f'--moves must be >= 2 to show the loop, got {args.moves}')
        rows, results = run_tuning_demo(length, args.moves, log, record=args.record)
    except ExperimentError as exc:
        print(f'crane-demo: error: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    print(f'cable {length:.3f} m: swing frequency {natural_frequency_hz(length):.4f} Hz; '
          f'ZV starting at 0.74 Hz, shaper_tuner retuning it')
    print_session(rows)
    plot_tuning_demo(rows, results, length, args.plot)
    print(f'figure: {args.plot}')
    return 0
