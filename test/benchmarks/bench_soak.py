#!/usr/bin/env python3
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
Soak the shaper node: 1 kHz moves, a retune every 0.5 s, keep_travel on, a settle tail.

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_soak [--duration 600] [--tail-moves 4]
        [--input-rate 1000] [--travel-rtol 1e-9] [--rss-limit-mb 5] [--json FILE]

The real shaper node runs in its own process (0.74 Hz designs, keep_travel
on, the default; ``enable_stamped_cmd_vel``), beside a plain rclpy relay
(``benchmarks.harness``' relay role). One sender process publishes, 1000
times a second (--input-rate), a same-sign velocity profile on ``cmd_vel``
linear.x (moves: accelerate for 1 s, hold, stop in 1 s, rest; positive and
negative moves alternate), each TwistStamped stamped at its send and
numbered in ``header.frame_id``, and the input's number to the relay. A
retuner process asks the node for a new design every 0.5 s through
``set_parameters_atomically``, round the families (ZV, ZVD, EI, UM-ZV,
UM-ZVD, UM-EI, SI, SNA-SI and UM-SI at a few I and A_max), and after each
accepted one waits (5 s at most) until /diagnostics shows it. That is the
retune phase: --duration seconds, rounded up to whole 10.5 s moves. The
sender stops the retuner STOP_LEAD_S (2 s) before its end (a request in
flight still lands in the phase) and goes on with the same moves for
--tail-moves (4) more, the settle tail: a fixed count, from the profile,
so the sender knows when to end (each move pays up to max_delay_s x
speed = 0.4 m of debt, by its stop or its start; the phase leaves ~1.1 m
at most).

What the node shows makes its stream exact: each output is stamped with
the node time it was evaluated at and carries the last input's frame_id
(the first output carrying input j's number is j's answer, a repeat is a
timer output), and the shaper status on /diagnostics gives each retune's
activation time (``active_since``, the node's clock read under its stream
lock) with ``designs_accepted`` and the shaper (exact decimal floats,
checked against ``~/active_shaper``).

Checked and printed:

* lost: every output the node published reached the receiver (DDS
  publication sequence numbers 1..N without a gap), every input was
  answered, in order, and N = inputs + sync messages + timer outputs. The
  node's timer runs at 1 Hz and input_timeout_s is 0 (the input never
  pauses, so a stalled sender stops no move).
* envelope: every output of a positive move within [0, v], of a negative
  one within [-v, 0] (v the move's speed; 1e-9 v for rounding). Without a
  retune this holds for any shaper whose partial amplitude sums lie in
  [0, 1] (every one here), since each hold is longer than the longest
  shaper and each rest longer than a correction's tail.
* replay: the node's events (inputs at their answers' stamps, timer
  outputs, each retune between the outputs stamped before and after its
  activation) run through the library's CommandStream
  (``test/exact_travel.py``, one channel): every output the node published
  must equal the replay's at its stamp, to 1e-12 x speed (the node's
  seconds and the replay's differ by the rounding of the node's unknown
  epoch).
* travel, exactly: the replay's output integrated between events (between
  the breakpoints its keeper records, Gauss-Legendre where a dip is in
  play, as test/test_travel.py does) against the input's travel as the node
  held it (each input from its node time to the next). At every move
  boundary, output travel + the keeper's debt = input travel, and per move
  whose debt is zero at both ends, output travel = input travel, each to
  --travel-rtol (1e-9) of the move's travel. (Retunes every 0.5 s keep a
  2.5 s plateau from settling, so most moves end owing: the keeper's rule
  pays that in later moves.)
* settle tail: no retune activated in the tail (by the node's
  active_since against the tail's first input), and at the node's last
  output (the last move's rest over, the timer's last ticks) the total
  travel out equals the total travel in, to --travel-rtol of a move, with
  the keeper's debt zero (within 1e-12 m). Printed: how many tail moves the
  debt took to be paid (0 if the retune phase ended owing nothing) and the
  largest debt carried from a move into the next.
* RSS growth of the node process (VmRSS after the warm-up and at the end).
* first-impulse latency (send -> DDS reception of the input's answer)
  p50 / p99 / max beside the relay's, in the same run.

Exit status 0 if lost, envelope, replay, travel (--travel-rtol), the
settle tail and RSS (--rss-limit-mb) all pass, else 1. --json writes the figures.
"""
import argparse
import json
import math
import os
import pathlib
import signal
import sys
import tempfile
import time

from benchmarks.harness import (bench_env, cpu_seconds, DEEP, Hog, NODE_INPUT_DEPTH, percentiles,
                                role_command, role_redesigner, rss_kb, start,
                                start_shaper_node, stop)
from exact_travel import impulses, node_events, output_kinds, replay
from input_shaper_ros.stamps import NS_PER_S, set_stamp, stamp_ns

ME, HARNESS = 'benchmarks.bench_soak', 'benchmarks.harness'
SPEED = 0.4                    # m/s, the moves' plateau
RAMP_S, HOLD_S, REST_S = 1.0, 2.5, 6.0
# Longest shaper below is 1.7 s: the hold covers it; a correction ends
# 3 shaper durations after its retune, within the rest.
DESIGNS = [
    {'method': 'zv'}, {'method': 'zvd'}, {'method': 'ei'}, {'method': 'um_zv'},
    {'method': 'um_zvd'}, {'method': 'um_ei'}, {'method': 'si', 'insensitivity': 0.3},
    {'method': 'um_si', 'insensitivity': 0.3}, {'method': 'sna_si', 'insensitivity': 0.4,
                                                'negative_amplitude': 0.25},
    {'method': 'si', 'insensitivity': 0.5}, {'method': 'um_si', 'insensitivity': 0.5},
    {'method': 'sna_si', 'insensitivity': 0.5, 'negative_amplitude': 0.5},
]
NODE_NAME = 'input_shaper'
TIMER_HZ = 1.0
INPUT_TIMEOUT_S = 0.0            # never: a stalled sender must not stop a move
REPLAY_ATOL = 1e-12              # x SPEED: the node's and the replay's clocks differ by rounding
DEBT_FREE = 1e-12                # m: a debt this small is none
TAIL_S = 0.5                     # after the last send, only the timer publishes
MOVE_S = 2 * RAMP_S + HOLD_S + REST_S
#: Settle tail: moves after the retunes stop. Each move pays up to
#: max_delay_s x SPEED = 0.4 m of debt (its stop delayed along the debt, or
#: its start against it), and the retune phase has left at most ~1.1 m (in
#: 20 library runs of this profile): three moves, and one to spare.
TAIL_MOVES = 4
#: The node's debt per cmd_vel channel on /diagnostics (m). It reports on a change (a
#: retune), so in the tail the last report before a move's end can be from early in its
#: rest: one from its last 5.5 s counts (the stop's delay is planned before the rest).
DEBT_KEY, REST_SEEN_NS = 'travel_debt_cmd_vel', 5_500_000_000
STOP_LEAD_S = 2.0                # the retuner stops this long before the tail: its last lands


def profile(k, rate):
    """(move index, sign, velocity) of input `k` at `rate` inputs a second."""
    n_ramp, n_hold, n_rest = (int(round(s * rate)) for s in (RAMP_S, HOLD_S, REST_S))
    period = 2 * n_ramp + n_hold + n_rest
    move, i = divmod(k, period)
    sign = 1.0 if move % 2 == 0 else -1.0
    if i < n_ramp:
        v = SPEED * (i + 1) / n_ramp
    elif i < n_ramp + n_hold:
        v = SPEED
    elif i < 2 * n_ramp + n_hold:
        v = SPEED * (2 * n_ramp + n_hold - i - 1) / n_ramp
    else:
        v = 0.0
    return move, sign, sign * v


# ------------------------------------------------------------------ roles
def role_sender(args):
    """
    Publish the profile to the node and the input number to the relay.

    --retune-moves moves with the retuner running, then --tail-moves without:
    the retuner (--retuner-pid) gets SIGINT STOP_LEAD_S before the tail.
    """
    import rclpy
    from rclpy.duration import Duration
    from geometry_msgs.msg import Twist, TwistStamped
    rclpy.init()
    node = rclpy.create_node('soak_sender')
    depth = args.sender_depth
    shaped = node.create_publisher(TwistStamped, 'shaped_in', depth)
    relay = node.create_publisher(Twist, 'relay_in', depth)
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    deadline = time.monotonic() + 20.0
    stamped = TwistStamped()
    syncs = 0

    def to_node(ns):
        # Stamped now; its number, syncs first, names it (the node copies it to its outputs).
        set_stamp(stamped.header.stamp, ns)
        stamped.header.frame_id = str(syncs + k)
        shaped.publish(stamped)

    k = 0
    for pub in (shaped, relay):
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        while time.monotonic() < deadline:      # the reader has matched us
            if pub is shaped:
                to_node(time.time_ns())         # zero: held already, changes nothing
                syncs += 1
            else:
                pub.publish(Twist())
            if pub.wait_for_all_acked(Duration(seconds=0.2)):
                break
    time.sleep(0.1)
    per_move = int(round(MOVE_S * args.input_rate))
    count = (args.retune_moves + args.tail_moves) * per_move
    stop_retuner_at = max(0, args.retune_moves * per_move - int(STOP_LEAD_S * args.input_rate))
    sent, relay_sent, stalls = [], [], 0
    period = 1.0 / args.input_rate
    msg = Twist()
    target = time.monotonic() + 0.05
    for k in range(count):
        if k == stop_retuner_at and args.retuner_pid:
            os.kill(args.retuner_pid, signal.SIGINT)
        delay = target - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        elif delay < -period:
            stalls += 1                         # descheduled: no burst, go on from now
            target = time.monotonic()
        target += period
        stamped.twist.linear.x = profile(k, args.input_rate)[2]
        sent.append(time.time_ns())
        to_node(sent[-1])
        msg.linear.x = float(k + 1)             # the relay's input names itself
        relay_sent.append(time.time_ns())
        relay.publish(msg)
    json.dump({'sent': sent, 'relay_sent': relay_sent, 'syncs': syncs, 'stalls': stalls},
              open(args.out, 'w'))
    node.destroy_node()
    rclpy.try_shutdown()


def role_retuner(args):
    """Call set_parameters_atomically every 0.5 s, round DESIGNS (the harness' redesigner)."""
    full = [dict({'insensitivity': 0.0, 'negative_amplitude': 0.5, 'frequency_hz': 0.74}, **d)
            for d in DESIGNS]
    role_redesigner(args, designs=full, period=0.5, atomic=True, settle=shown_on_diagnostics)


def shown_on_diagnostics(node):
    """
    Return wait(accepted, stop): after an accepted retune, wait until /diagnostics shows it.

    The shaper status is a snapshot (about ten a second): one retune right
    after another could hide the first's ``active_since``, which the replay
    needs. Waiting for each (5 s at most) keeps every one in sight.
    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    shown, expected = [-1], [0]

    def on_diagnostics(msg):
        for values in shaper_status(msg):
            shown[0] = max(shown[0], int(values['designs_accepted']))

    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 100)

    def wait(accepted, stop):
        expected[0] += bool(accepted)
        deadline = time.monotonic() + 5.0
        while shown[0] < expected[0] and not stop and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
    return wait


def shaper_status(msg, stamped=False):
    """
    Yield the key-value dict of each shaper status of the node in a DiagnosticArray.

    With `stamped`, each also holds the array's stamp (node ns) as ``stamp_ns``
    and the inputs status's debt (DEBT_KEY), if the node reports it.
    """
    ns = stamp_ns(msg.header.stamp)
    inputs = {kv.key: kv.value for status in msg.status if status.name == f'{NODE_NAME}: inputs'
              for kv in status.values}
    for status in msg.status:
        if status.name == f'{NODE_NAME}: shaper':
            values = {kv.key: kv.value for kv in status.values}
            if stamped:
                values['stamp_ns'] = ns
                if DEBT_KEY in inputs:
                    values[DEBT_KEY] = inputs[DEBT_KEY]
            yield values


# --------------------------------------------------------------- analysis
def analyse(rec, outputs, relay_out, diagnostics, active, args):
    """Return the figures and pass/fail of one soak, from the recorded streams."""
    import numpy as np
    outputs = sorted(outputs, key=lambda o: o[2])           # by publication sequence
    syncs, sent = rec['syncs'], np.array(rec['sent'], dtype=np.int64)
    n_in, n_msgs = len(sent), rec['syncs'] + len(rec['sent'])
    # --- lost
    seqs = [o[2] for o in outputs]
    gaps = sum(1 for a, b in zip(seqs, seqs[1:]) if b != a + 1)
    starts_at_one = bool(seqs) and seqs[0] == 1
    # The first output carrying message j's number answers it; a repeat is a tick.
    kinds = output_kinds([o[5] for o in outputs])
    answer = {}
    for i, o in enumerate(outputs):
        if kinds[i] == 'input':
            answer.setdefault(int(o[5]), i)
    frames = [int(outputs[i][5]) for i, kind in enumerate(kinds) if kind == 'input']
    in_order = frames == list(range(n_msgs))
    lost = n_msgs - len(set(frames) & set(range(n_msgs)))
    ticks = kinds.count('tick')
    published = seqs[-1] if seqs else 0
    stamps = np.array([o[3] for o in outputs], dtype=np.int64)
    recv = np.array([o[1] for o in outputs], dtype=np.int64)
    y = np.array([o[4] for o in outputs])
    lat = [(recv[answer[syncs + k]] - sent[k]) * 1e-6 for k in range(n_in)
           if syncs + k in answer]
    # --- relay
    r_sent = np.array(rec['relay_sent'], dtype=np.int64)
    r_seen = {}
    for rns, value in relay_out:
        r_seen.setdefault(int(round(value)), rns)
    r_lat = [(r_seen[k + 1] - r_sent[k]) * 1e-6 for k in range(n_in) if k + 1 in r_seen]
    r_lost = n_in - len(r_lat)
    # --- moves, by the node's clock: from a move's first input as the node took it
    plan = [profile(k, args.input_rate) for k in range(n_in)]      # (move, sign, value)
    starts = [k for k in range(n_in) if k == 0 or plan[k][0] != plan[k - 1][0]]
    start_ns = [stamps[answer[syncs + k]] if syncs + k in answer else sent[k] for k in starts]
    worst_env = 0.0
    for m, k0 in enumerate(starts):
        sign = plan[k0][1]
        end = start_ns[m + 1] if m + 1 < len(starts) else np.iinfo(np.int64).max
        ys = sign * y[(stamps >= start_ns[m]) & (stamps < end)]
        if ys.size:
            worst_env = max(worst_env, float(np.max(-ys)) / SPEED,
                            float(np.max(ys - SPEED)) / SPEED)
    res = {
        'inputs': n_in, 'outputs': len(outputs), 'published': published, 'sequence_gaps': gaps,
        'first_sequence_is_1': starts_at_one, 'timer_outputs': ticks, 'lost': lost,
        'answered_in_order': in_order, 'sender_stalls': rec['stalls'], 'syncs': syncs,
        'envelope_worst_excess': worst_env, 'envelope_ok': worst_env <= 1e-9,
        'shaper_latency_ms': dict(zip(('p50', 'p99'), percentiles(lat))),
        'shaper_latency_max_ms': max(lat, default=float('nan')),
        'relay_latency_ms': dict(zip(('p50', 'p99'), percentiles(r_lat))),
        'relay_latency_max_ms': max(r_lat, default=float('nan')), 'relay_lost': r_lost,
        'travel_rtol': args.travel_rtol, 'rss_limit_mb': args.rss_limit_mb,
        'lost_ok': (lost == 0 and gaps == 0 and starts_at_one and in_order
                    and published == n_msgs + ticks),
    }
    res.update(replay_node(outputs, kinds, stamps, diagnostics, active, plan, starts, syncs, args)
               if res['lost_ok'] else {'replay_ok': False, 'travel_ok': False,
                                       'replay_skipped': 'messages lost'})
    return res


def activations(diagnostics, active):
    """
    Each retune the node made: [(active_since ns, shaper)] in order, and what is missing.

    From the shaper status (designs_accepted, active_since, amplitudes and
    times as Python prints them: exact), checked against ``~/active_shaper``.
    """
    seen = {}
    for values in diagnostics:
        n = int(values['designs_accepted'])
        sec, nanosec = values['active_since'].split('.')
        seen.setdefault(n, (int(sec) * NS_PER_S + int(nanosec),
                            json.loads(values['amplitudes']), json.loads(values['times'])))
    count = max(seen, default=0)
    problems = [f'activation {n} not seen on /diagnostics' for n in range(1, count + 1)
                if n not in seen]
    # ~/active_shaper: the start shaper, then each retune's (times, then amplitudes).
    if not active:
        return [], None, count, problems + ['no ~/active_shaper message']
    if len(active) != count + 1 or any(seen[n][2] + seen[n][1] != active[n]
                                       for n in seen if n <= count and len(active) > n):
        problems.append(f'{len(active)} ~/active_shaper messages for {count} retunes, or '
                        'not the shapers /diagnostics shows')
    times = [seen[n][0] for n in range(1, count + 1) if n in seen]
    if any(b <= a for a, b in zip(times, times[1:])):
        problems.append('activation times not increasing')
    n0 = len(active[0]) // 2
    start = impulses(active[0][n0:], active[0][:n0])
    return ([(seen[n][0], impulses(seen[n][1], seen[n][2])) for n in range(1, count + 1)
             if n in seen], start, count, problems)


def replay_node(outputs, kinds, stamps, diagnostics, active, plan, starts, syncs, args):
    """
    Replay the node's events through the library's CommandStream; the exact travel.

    Every output the node published must be the replay's output at its
    stamp; the replay's output, integrated exactly between events
    (``exact_travel``), plus the keeper's debt must equal the input's
    travel as the node held it at every move boundary; per move, where
    the debt is zero at both ends, the output's travel the input's; and at
    the node's last output, after the settle tail (no retune in it), the
    total travel out the total travel in, with no debt left.
    """
    import numpy as np
    retunes, start, count, problems = activations(diagnostics, [a[1] for a in active])
    if problems or start is None:
        return {'replay_ok': False, 'travel_ok': False, 'replay_skipped': '; '.join(problems)}
    frames = [int(o[5]) for o in outputs]

    def value(j):
        return 0.0 if j < syncs else plan[j - syncs][2]

    events, _, ties = node_events(stamps, frames, value, retunes)
    t = (stamps - stamps[0]) * 1e-9             # the node's seconds, up to its epoch's rounding
    answers = [i for i, kind in enumerate(kinds) if kind == 'input']
    boundary_idx = [answers[syncs + k] for k in starts[1:]]
    t_end = float(t[-1])                        # the node's last output: the last move's end
    clock = time.monotonic()
    ys, at_bounds = replay(start, events, timeout=INPUT_TIMEOUT_S, keep_travel=True,
                           boundaries=[float(t[i]) for i in boundary_idx] + [t_end])
    replay_s = time.monotonic() - clock
    errors = np.abs(ys - np.array([o[4] for o in outputs]))
    diff = float(np.max(errors))
    off_at = int(np.argmax(errors))
    # Where the node and the replay part: the output, its neighbours' kinds and the
    # nearest retune (a misplaced event shows here).
    nearest = min(((ns - int(stamps[off_at])) for ns, _ in retunes), key=abs, default=None)
    where = {'output': off_at, 'of': len(outputs), 'kind': kinds[off_at],
             'frame': frames[off_at], 'stamp_ns': int(stamps[off_at]),
             'node': outputs[off_at][4], 'replay': float(ys[off_at]),
             'kinds_around': ''.join(k[0] for k in kinds[max(0, off_at - 5):off_at + 6]),
             'stamp_steps_ns': [int(x) for x in np.diff(stamps[max(0, off_at - 3):off_at + 4])],
             'nearest_retune_ns': nearest,
             'outputs_off': int(np.sum(errors > REPLAY_ATOL * SPEED))}
    # The input as the node held it: each answer's value from its node time to the next.
    t_in = t[answers]
    u_in = np.array([value(frames[i]) for i in answers])
    cum_in = np.concatenate([[0.0], np.cumsum(u_in[:-1] * np.diff(t_in))])
    bounds_in = list(cum_in[[syncs + k for k in starts[1:]]])
    bounds_in.append(cum_in[-1] + u_in[-1] * (t_end - t_in[-1]))
    moves, prev = [], (0.0, 0.0, 0.0)
    for m, (tin, (tout, debt)) in enumerate(zip(bounds_in, at_bounds)):
        pin, pout, pdebt = prev
        scale = abs(tin - pin)
        per_move = (abs((tout - pout) - (tin - pin)) / scale
                    if max(abs(debt), abs(pdebt)) < DEBT_FREE else None)
        moves.append((m, plan[starts[m]][1], tin - pin, tout - pout, debt,
                      abs(tout + debt - tin) / scale, per_move))
        prev = (tin, tout, debt)
    worst = max((mv[5] for mv in moves), default=float('nan'))
    free = [mv[6] for mv in moves if mv[6] is not None]
    worst_free = max(free, default=float('nan'))
    tail = settle_tail(moves, bounds_in[-1], at_bounds[-1], retunes,
                       stamps[answers[syncs + starts[args.retune_moves]]], args)
    tail.update(node_debts(diagnostics, [int(stamps[i]) for i in boundary_idx],
                           [debt for _, debt in at_bounds], [abs(mv[2]) for mv in moves], args))
    return dict(tail, **{
        'replay_s': replay_s, 'replay_worst_abs': diff, 'replay_worst_at': where,
        'retunes_replayed': len(retunes),
        'designs_accepted': count, 'activation_ties': ties,
        'replay_ok': diff <= REPLAY_ATOL * SPEED and ties == 0,
        'travel': moves, 'travel_worst_rel': worst, 'travel_debt_free_moves': len(free),
        'travel_debt_free_worst_rel': worst_free,
        'travel_ok': bool(moves) and worst <= args.travel_rtol
        and not worst_free > args.travel_rtol,
    })


def debt_values(text):
    """Return the floats of a /diagnostics value: '[a, b, ...]' or 'a b ...'."""
    return [float(x) for x in text.strip('[]() ').replace(',', ' ').split()]


def node_debts(diagnostics, boundary_ns, replay_debts, travels, args):
    """
    Return the node's own debt (``travel_debt_cmd_vel``, linear.x) against the replay's.

    At each move boundary, the last shaper status stamped before it (in
    the rest before the next move: the debt is not changed there, a retune
    at rest owes nothing), and at the end the last one of all
    (the node idle since its last output). Each must equal the replay's
    debt to --travel-rtol of the move's travel, and the last be zero.
    """
    import bisect
    seen = sorted((values['stamp_ns'], debt_values(values[DEBT_KEY])[0])
                  for values in diagnostics if DEBT_KEY in values)
    if not seen:
        return {'node_debt_reported': False, 'node_debt_ok': None}
    times = [ns for ns, _ in seen]
    rows = []
    for b, replayed, travel in zip(list(boundary_ns) + [None], replay_debts, travels):
        i = len(seen) - 1 if b is None else bisect.bisect_left(times, b) - 1
        if i < 0 or (b is not None and b - times[i] > REST_SEEN_NS):
            rows.append((None, replayed, travel))
        else:
            rows.append((seen[i][1], replayed, travel))
    unseen = sum(1 for node, _, _ in rows if node is None)
    worst = max((abs(node - replayed) / travel for node, replayed, travel in rows
                 if node is not None), default=float('nan'))
    final = rows[-1][0]
    return {'node_debt_reported': True, 'node_debt_unseen': unseen,
            'node_debt_worst_rel': worst, 'node_final_debt': final,
            'node_debt_ok': bool(unseen == 0 and worst <= args.travel_rtol
                                 and final is not None and abs(final) <= DEBT_FREE)}


def settle_tail(moves, total_in, at_end, retunes, tail_start_ns, args):
    """
    Return the settle tail's figures: the moves after the retunes pay the debt, the travel is kept.

    `moves` as replay_node makes them (the last one ends at the node's last
    output), `total_in` the input's travel there, `at_end` the replay's
    (travel out, debt) there, `tail_start_ns` the node time the first tail
    move's first input was taken. The tail took as many moves as it took
    until the debt at every later move end is zero (within DEBT_FREE).
    """
    total_out, final_debt, total_in = float(at_end[0]), float(at_end[1]), float(total_in)
    scale = max(abs(mv[2]) for mv in moves)         # one move's travel
    owing = [mv[0] for mv in moves if abs(mv[4]) > DEBT_FREE]
    last_owing = owing[-1] if owing else -1
    taken = max(0, last_owing + 2 - args.retune_moves)
    in_tail = sum(1 for ns, _ in retunes if ns >= int(tail_start_ns))
    worst = max(moves, key=lambda mv: abs(mv[4]))
    end_err = abs(total_out - total_in) / scale
    return {
        'tail_moves': args.tail_moves, 'retune_moves': args.retune_moves,
        'tail_moves_taken': taken if last_owing < len(moves) - 1 else None,
        'retunes_in_tail': in_tail, 'max_debt': abs(worst[4]), 'max_debt_move': worst[0],
        'total_travel_in': total_in, 'total_travel_out': total_out, 'final_debt': final_debt,
        'end_travel_rel': float(end_err),
        'tail_ok': bool(in_tail == 0 and abs(final_debt) <= DEBT_FREE
                        and end_err <= args.travel_rtol),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    ap.add_argument('role', nargs='?', default='main',
                    choices=['main', 'sender', 'retuner'])
    ap.add_argument('--duration', type=float, default=600.0,
                    help=f'input seconds with retunes, rounded up to whole moves of {MOVE_S:g} s')
    ap.add_argument('--tail-moves', type=int, default=TAIL_MOVES,
                    help='moves after the retunes stop, for the keeper to pay its debt')
    ap.add_argument('--input-rate', type=float, default=1000.0, help='inputs a second')
    ap.add_argument('--warmup', type=float, default=None,
                    help='seconds before the first RSS reading (default: a tenth, 6-30 s)')
    ap.add_argument('--rss-limit-mb', type=float, default=5.0)
    ap.add_argument('--travel-rtol', type=float, default=1e-9,
                    help="relative travel error allowed (exact: the replay's integral)")
    ap.add_argument('--json', help='write the figures to this file')
    ap.add_argument('--sender-depth', type=int, default=DEEP,
                    help="history depth of the sender's publishers (and the receiver's readers)")
    ap.add_argument('--input-queue-depth', type=int, default=None,
                    help="the node's input_queue_depth, and the relay's reader's (default: "
                    f"ten seconds of input, at least the node's default {NODE_INPUT_DEPTH})")
    ap.add_argument('--hog', action='store_true', help='keep one core busy meanwhile')
    ap.add_argument('--domain', type=int, default=102, help='ROS_DOMAIN_ID unless one is set')
    ap.add_argument('--out', help=argparse.SUPPRESS)
    ap.add_argument('--retune-moves', type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument('--retuner-pid', type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.retune_moves is None:
        args.retune_moves = max(1, math.ceil(args.duration / MOVE_S - 1e-9))
    if args.role != 'main':
        return {'sender': role_sender, 'retuner': role_retuner}[args.role](args)
    warmup = args.warmup if args.warmup is not None else min(30.0, max(6.0, args.duration / 10))

    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist, TwistStamped
    from std_msgs.msg import Float64MultiArray
    tmp = pathlib.Path(tempfile.mkdtemp(prefix='bench_soak_'))
    env = bench_env(args.domain, tmp / 'ros_log')
    # On a 2-core machine at a load of 16-20 (two CPU hogs beside CI) the
    # node's share of a core is below the ~20 % it needs for 250 Hz: it
    # falls behind by up to ~1 s of input for seconds and catches up when
    # the load eases (one second of depth lost 1 input of 15000 there). Ten
    # seconds of input ride that out; the node's default suits a machine
    # that keeps up on average.
    input_depth = args.input_queue_depth or max(NODE_INPUT_DEPTH, int(10 * args.input_rate))
    shaper = {
        'remaps': ['cmd_vel:=shaped_in', 'cmd_vel_shaped:=shaped_out'],
        'params': ['shaper.method:=um_zv', 'shaper.frequency_hz:=0.74',
                   f'publish_rate_hz:={TIMER_HZ}', f'input_timeout_s:={INPUT_TIMEOUT_S}',
                   'keep_travel:=true', 'enable_stamped_cmd_vel:=true',
                   f'input_queue_depth:={input_depth}']}
    rclpy.init()
    rx = rclpy.create_node('soak_receiver')
    outputs, relay_out, active, diagnostics = [], [], [], []
    # Stamped with the node time the output was evaluated at; the frame names its input.
    rx.create_subscription(TwistStamped, 'shaped_out', lambda m, i: outputs.append(
        (i['source_timestamp'], i['received_timestamp'], i['publication_sequence_number'],
         stamp_ns(m.header.stamp), m.twist.linear.x,
         m.header.frame_id)), args.sender_depth)
    rx.create_subscription(DiagnosticArray, '/diagnostics',
                           lambda m: diagnostics.extend(shaper_status(m, stamped=True)),
                           args.sender_depth)
    rx.create_subscription(Twist, 'relay_out', lambda m, i: relay_out.append(
        (i['received_timestamp'], m.linear.x)), args.sender_depth)
    # Each shaper the node made active, stamped when it was (just after its set_shaper).
    rx.create_subscription(
        Float64MultiArray, '/input_shaper/active_shaper',
        lambda m, i: active.append((i['source_timestamp'], list(m.data))), QoSProfile(
            depth=args.sender_depth, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
    procs = []
    load = os.getloadavg()
    hog = Hog(env, enabled=args.hog).__enter__()
    try:
        procs.append(start(role_command(HARNESS, 'relay', '--relay-depth', input_depth), env))
        node = start_shaper_node(env, tmp / 'shaper_node.log', **shaper)
        procs.append(node)
        deadline = time.monotonic() + 30.0
        while (rx.count_publishers('shaped_out') < 1 or rx.count_publishers('relay_out') < 1):
            rclpy.spin_once(rx, timeout_sec=0.05)
            if time.monotonic() > deadline or node.poll() is not None:
                raise RuntimeError('the shaper node or the relay did not come up')
        retuner = start(role_command(ME, 'retuner', '--out', tmp / 'retunes.json'), env)
        procs.append(retuner)
        sender = start(role_command(ME, 'sender', '--retune-moves', args.retune_moves,
                                    '--tail-moves', args.tail_moves,
                                    '--retuner-pid', retuner.pid,
                                    '--input-rate', args.input_rate,
                                    '--sender-depth', args.sender_depth,
                                    '--out', tmp / 'sent.json'), env)
        procs.append(sender)
        t_start = time.monotonic()
        rss0 = None
        while sender.poll() is None:
            rclpy.spin_once(rx, timeout_sec=0.01)
            if rss0 is None and time.monotonic() - t_start > warmup:
                rss0, cpu0, t_cpu0 = rss_kb(node.pid), cpu_seconds(node.pid), time.monotonic()
        if sender.returncode != 0:
            raise RuntimeError('the sender failed')
        stop([retuner])                         # stopped by the sender before the tail
        # The node's last outputs, a tick after the input stops (the tick grid).
        end = time.monotonic() + TAIL_S + 1.5 / TIMER_HZ + 0.5
        while time.monotonic() < end:
            rclpy.spin_once(rx, timeout_sec=0.01)
        rss1, cpu1, t_cpu1 = rss_kb(node.pid), cpu_seconds(node.pid), time.monotonic()
    finally:
        stop(procs)
        hog.__exit__()
        rx.destroy_node()
        rclpy.try_shutdown()
    json.dump({'outputs': outputs, 'relay': relay_out, 'active': active,
               'diagnostics': diagnostics},
              open(tmp / 'received.json', 'w'))
    rec = json.load(open(tmp / 'sent.json'))
    retunes = json.load(open(tmp / 'retunes.json'))
    clock = time.monotonic()
    res = analyse(rec, outputs, relay_out, diagnostics, active, args)
    res['analysis_s'] = time.monotonic() - clock
    res.update(rss_start_kb=rss0, rss_end_kb=rss1,
               rss_growth_mb=None if rss0 is None else (rss1 - rss0) / 1024.0,
               duration_s=args.duration, retune_moves=args.retune_moves,
               tail_moves=args.tail_moves, warmup_s=warmup, input_rate=args.input_rate,
               node_cpu_percent=None if rss0 is None else
               100.0 * (cpu1 - cpu0) / (t_cpu1 - t_cpu0))
    res['rss_ok'] = res['rss_growth_mb'] is not None and res['rss_growth_mb'] < args.rss_limit_mb
    res['retunes'] = {'answered': len(retunes), 'accepted': sum(1 for r in retunes if r[1]),
                      'round_trip_p50_s': percentiles([r[0] for r in retunes])[0],
                      'round_trip_max_s': max((r[0] for r in retunes), default=float('nan')),
                      'refusals': sorted({r[2] for r in retunes if not r[1]})}
    res['ok'] = (res['lost_ok'] and res['envelope_ok'] and res['rss_ok'] and res['replay_ok']
                 and res['travel_ok'] and res.get('tail_ok', False)
                 and res.get('node_debt_ok') is not False)
    report(res, load, tmp)
    if args.json:
        json.dump(res, open(args.json, 'w'), indent=1)
    return 0 if res['ok'] else 1


def report(r, load, tmp):
    def verdict(ok):
        return 'ok' if ok else 'FAIL'
    print(f'\nsoak: {r["input_rate"]:g} Hz cmd_vel moves at {SPEED} m/s, {MOVE_S:g} s each: '
          f'{r["retune_moves"]} with a retune every 0.5 s round {len(DESIGNS)} designs, then '
          f'{r["tail_moves"]} without (the settle tail), keep_travel on; load average '
          f'{load[0]:.1f} at start, {os.getloadavg()[0]:.1f} at end ({os.cpu_count()} CPUs)')
    if 'replay_skipped' in r:
        replay_text, travel_text = f'not run: {r["replay_skipped"]}', 'not computed'
        tail_text = 'not computed'
    else:
        replay_text = (f'worst |node - replay| {r["replay_worst_abs"]:.3g} m/s over '
                       f'{r["outputs"]} outputs, {r["retunes_replayed"]} retunes '
                       f'(designs_accepted {r["designs_accepted"]}); {r["replay_s"]:.0f} s')
        travel_text = (f'worst {r["travel_worst_rel"]:.3g} at {len(r["travel"])} move ends; '
                       f'{r["travel_debt_free_moves"]} debt-free moves, worst '
                       f'{r["travel_debt_free_worst_rel"]:.3g} (limit {r["travel_rtol"]:g})')
        taken = r['tail_moves_taken']
        tail_text = (f'debt paid in {"NOT" if taken is None else taken} of {r["tail_moves"]} '
                     f'tail moves ({r["retunes_in_tail"]} retunes in them), largest debt carried '
                     f'{r["max_debt"]:.3f} m (end of move {r["max_debt_move"]}); at the end: out '
                     f'{r["total_travel_out"]:+.9f} m, in {r["total_travel_in"]:+.9f} m, '
                     f'|out - in| {r["end_travel_rel"]:.2g} of a move, debt '
                     f'{r["final_debt"]:.3g} m')
    if r.get('node_debt_reported'):
        final = r['node_final_debt']
        debt_text = (f'{DEBT_KEY} at {len(r["travel"])} move ends: worst |node - replay| '
                     f'{r["node_debt_worst_rel"]:.3g} of a move ({r["node_debt_unseen"]} not '
                     f'seen); at the end {"unseen" if final is None else f"{final:.3g} m"}')
    else:
        debt_text = f'not checked: {DEBT_KEY} not on /diagnostics'
    rows = [
        ('inputs / node outputs', f'{r["inputs"]} / {r["published"]} published, '
         f'{r["outputs"]} received', ''),
        ('lost (inputs unanswered)', f'{r["lost"]} (published = inputs + {r["syncs"]} sync + '
         f'{r["timer_outputs"]} timer; {r["sequence_gaps"]} sequence gaps)', r['lost_ok']),
        ('outside the envelope', f'worst excess {r["envelope_worst_excess"]:.3g} v',
         r['envelope_ok']),
        ('replay of the node', replay_text, r['replay_ok']),
        ('travel + debt, rel. error', travel_text, r['travel_ok']),
        ('settle tail', tail_text, r.get('tail_ok', False)),
        ('node debt vs replay', debt_text, r['node_debt_ok'] if r.get('node_debt_reported')
         else ''),
        ('node RSS growth', f'{r["rss_growth_mb"]:.2f} MB ({r["rss_start_kb"]} -> '
         f'{r["rss_end_kb"]} kB after {r["warmup_s"]:g} s warm-up; '
         f'limit {r["rss_limit_mb"]:g} MB)',
         r['rss_ok']),
    ]
    for name, text, ok in rows:
        print(f'  {name:26s} {text:70s} {verdict(ok) if ok != "" else ""}')
    s, rl = r['shaper_latency_ms'], r['relay_latency_ms']
    print(f'\n  {"first-impulse latency (ms)":26s} {"p50":>8s} {"p99":>8s} {"max":>8s} '
          f'{"lost":>6s}')
    print(f'  {"relay":26s} {rl["p50"]:8.3f} {rl["p99"]:8.3f} {r["relay_latency_max_ms"]:8.3f} '
          f'{r["relay_lost"]:6d}')
    print(f'  {"shaper":26s} {s["p50"]:8.3f} {s["p99"]:8.3f} {r["shaper_latency_max_ms"]:8.3f} '
          f'{r["lost"]:6d}')
    print(f'  {"ratio":26s} {s["p50"] / rl["p50"]:8.2f} {s["p99"] / rl["p99"]:8.2f}')
    t = r['retunes']
    print(f'\n  retunes: {t["answered"]} answered, {t["accepted"]} accepted, round trip p50 '
          f'{t["round_trip_p50_s"] * 1e3:.0f} ms, max {t["round_trip_max_s"] * 1e3:.0f} ms; '
          f'refusals: {t["refusals"] or "none"}')
    print(f'  sender: {r["sender_stalls"]} stalls of more than one input period; node CPU '
          f'{r["node_cpu_percent"]:.0f} % of a core after the warm-up; analysis '
          f'{r["analysis_s"]:.0f} s')
    if r.get('travel'):
        print('  per move (m, the replay integrated exactly): input travel, output travel, '
              'debt at its end, |out + debt - in| / move, |out - in| / move if debt-free')
        for m, sign, ti, to, debt, err, free in r['travel']:
            print(f'    move {m:3d} {"+" if sign > 0 else "-"} {ti:+.9f} {to:+.9f} {debt:+.3e} '
                  f'{err:.2e} {"" if free is None else f"{free:.2e}"}')
    print(f'  raw: {tmp}')
    print(f'\nsoak {"passed" if r["ok"] else "FAILED"}')


if __name__ == '__main__':
    sys.exit(main())
