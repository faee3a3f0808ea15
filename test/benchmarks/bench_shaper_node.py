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
Benchmark the shaper node against its twin, with an A/A baseline in the same run.

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_shaper_node [--quick]
        [--pairs 6] [--phase-seconds 3] [--min-inputs 500] [--jitter-seconds 4]
        [--at-work-seconds 10] [--phases latency,jitter,at_work] [--no-redesign]
        [--redesign um_si|ei] [--no-hog] [--seed 0]

Three nodes under test run side by side, each in its own process: the
shaper node, and two twins (``harness`` role ``twin``: a plain rclpy relay
whose timer, at the same ``publish_rate_hz``, repeats the last input: the
shaper's structure without its work). A hog process keeps one of the
machine's cores busy throughout. Measured in phases, one node at a time,
interleaved: for every rate, --pairs rounds, each a phase of the shaper,
of twin A and of twin B in an order that rotates round to round, so the
three see the same machine:

* latency of the first impulse (send -> DDS reception of the output that
  carries the input) at 100 Hz, 500 Hz and 1 kHz input, the timers at
  100 Hz; a phase is --phase-seconds, and at least --min-inputs inputs;
* output-period jitter (|interval - period| between timer outputs) with
  the measured node's timer at 100 Hz, 500 Hz and 1 kHz (the two others'
  at 1 Hz meanwhile) and an input at 20 Hz, --jitter-seconds a phase;
  between publish instants (DDS source timestamps, the publisher's clock:
  the node's own timing) and between receptions (what a subscriber sees).

Per round, the p99 ratio shaper / twin A, and twin B / twin A (the same
statistic between identical nodes: what this machine's noise alone
gives). Per rate, the median of the rounds' ratios with a bootstrap 95 %
interval (seeded). Goals, for latency and jitter at every rate: median
<= 1.1 and the interval's upper end <= 1.25. Meanwhile a redesign (UM-SI
/ SNA-SI at 0.0001 Hz, --redesign ei for closed forms) is requested from
the shaper every second by a separate process.

How each output is matched to its input: a phase drives a pair of Twist
channels with (u, u^2) for u = 1, 2, 3, ..., and the shapers are designed
for 0.0001 Hz, so no impulse but the first is due within the run (UM-SI's
second impulse comes after 530 s). An input u = k arriving after u = j then
changes the pair by A_1 (k - j, k^2 - j^2), whatever A_1 the active shaper
has (1 for a twin), so k = dy / dx - j names the input exactly even when
inputs were lost on the way; timer outputs repeat the last value.

At work (a fresh shaper node): the paper's 0.74 Hz UM-SI and SNA-SI at
1 kHz input, held in steps of 30-60 ms, while the node is retuned every
second (to 0.74 Hz x (1 + 1e-9) and back: the same amplitudes, times
within 2 ns, so every step's impulses stay the ones named). For every
later impulse of every step, the lateness of the output that first
carries it (received - sent - t_i); goal: p99 within one output period
(1 ms: an output answers every 1 kHz input) plus twin A's 1 kHz latency
p99 in this run; every output's value exact against the impulses named
in it (see decode_at_work).

Nothing lost: every input answered, and no output missed by DDS
publication sequence number. Exit status 0 if every goal is met. Raw
latencies stay in the run's temporary directory (printed).
"""
import argparse
import json
import pathlib
import sys
import tempfile
import time

from benchmarks.harness import (bench_env, bootstrap_median, Hog, machine_load, pair,
                                percentiles, publication_gaps, Receiver, role_command,
                                start, start_shaper_node, stop, value)

FREQ = 0.0001
REDESIGNS = {
    'um_si': [{'method': 'um_si', 'insensitivity': 0.5}, {'method': 'sna_si', 'insensitivity': 0.5,
              'negative_amplitude': 0.5}, {'method': 'um_si', 'insensitivity': 0.45},
              {'method': 'sna_si', 'insensitivity': 0.5, 'negative_amplitude': 0.25}],
    'ei': [{'method': 'ei'}, {'method': 'zvd'}, {'method': 'um_zv'}, {'method': 'um_ei'}],
}
RATES = (100, 500, 1000)
#: The nodes under test: name -> (input topic, output topic, parameter node).
NODES = {'shaper': ('shaped_in', 'shaped_out', '/input_shaper'),
         'twin_a': ('twin_a_in', 'twin_a_out', '/twin_a'),
         'twin_b': ('twin_b_in', 'twin_b_out', '/twin_b')}
LATENCY_TIMER_HZ = 100.0
IDLE_TIMER_HZ = 1.0          # the nodes not measured in a jitter phase
JITTER_INPUT_HZ = 20
MEDIAN_GOAL, UPPER_GOAL = 1.1, 1.25
OUTPUT_PERIOD_MS = 1.0       # at work: an output answers every 1 kHz input
FULL = {'pairs': 6, 'phase_seconds': 3.0, 'min_inputs': 500, 'jitter_seconds': 4.0,
        'at_work_seconds': 10.0}
QUICK = {'pairs': 2, 'phase_seconds': 0.5, 'min_inputs': 100, 'jitter_seconds': 1.0,
         'at_work_seconds': 2.0}


def first_impulses(received, p, state):
    """{k: recv_ns} of each input's first output on pair `p`; `state` = (x, y, j) carried on."""
    out = {}
    cx, cy = pair(p)
    x0, y0, j = state
    for ns, m in received:
        x, y = value(m, cx), value(m, cy)
        if abs(x - x0) > 1e-6:     # each input adds A_1 (k - j), A_1 >= 0.3; rounding ~1e-9
            k = int(round((y - y0) / (x - x0) - j))
            out.setdefault(k, ns)
            x0, y0, j = x, y, k
    return out, (x0, y0, j)


def run_phase(rx, topic_in, box, p, rate, seconds, first, tmp):
    """Send `rate * seconds` inputs k = first, first+1, ...; latencies (ms), lost inputs."""
    received = rx.got[box]
    start = len(received)
    record = rx.run_sender(topic=topic_in, pair=p, rate=rate, count=int(rate * seconds),
                           first=first)
    sent = record['sent']
    got = received[start:]
    key = (box, p)
    firsts, rx.pair_state[key] = first_impulses(got, p, rx.pair_state.get(key, (0.0, 0.0, 0)))
    lat, lost = [], []
    for i, t_sent in enumerate(sent):
        k = first + i
        if k in firsts:
            lat.append((firsts[k] - t_sent) * 1e-6)
        else:
            lost.append(i)
    json.dump({'lat_ms': lat, 'lost': lost, 'sent_ns': sent},
              open(tmp / f'latency_{topic_in}_{rate}_{first}.json', 'w'))
    return lat, lost, got, (sent[0], sent[-1])


def describe_runs(indices):
    """'3-9, 40' for [3, 4, ..., 9, 40]."""
    runs, start = [], indices[0]
    for a, b in zip(indices, indices[1:] + [None]):
        if b != a + 1:
            runs.append(f'{start}' if a == start else f'{start}-{a}')
            start = b
    return ', '.join(runs)


AT_WORK = [('UM-SI I=0.5', {'method': 'um_si', 'insensitivity': 0.5}),
           ('SNA-SI I=0.5 A=0.5', {'method': 'sna_si', 'insensitivity': 0.5,
                                   'negative_amplitude': 0.5})]
AT_WORK_FREQ = 0.74          # the paper's crane
SLACK_S = 1e-3               # node clock read -> DDS source timestamp, both ends


def step_hold(times, rate, lo=0.03, hi=0.06):
    """
    Return inputs per step so that no two impulses of different steps fall due together.

    Impulse i of step j falls due at j H + t_i: pick the H (in input periods)
    whose closest pair of such times, over steps, is furthest apart.
    """
    best = None
    for n in range(int(lo * rate), int(hi * rate) + 1):
        h = n / rate
        gap = min(min(abs(((a - b) + h / 2) % h - h / 2) for a in times for b in times
                      if a != b) if len(times) > 1 else h, h)
        if best is None or gap > best[0]:
            best = (gap, n)
    return best[1]


def decode_at_work(received, src, sent, p, hold, steps, amps, times):
    """
    Name every event (step j, impulse i) in the outputs; lateness and exactness.

    Step j (1..steps) moves pair `p` from (j-1, (j-1)^2) to (j, j^2), so its
    impulse i adds A_i (1, 2j - 1): the ratio names the step. An event is
    due at its step's arrival (the DDS source timestamp of the output that
    first carries the step) + t_i on the node's clock; those due by an
    output's source timestamp (within SLACK_S either way, where the values
    decide) must account for the output's change exactly.

    Returns
    -------
    dict with 'later' lateness (ms, impulses after the first), 'first'
    latency (ms), 'mismatch' (outputs no set of due events explains),
    'ambiguous', 'missing' (events never seen), 'restamped' (outputs whose
    source timestamp was more than SLACK_S late).

    """
    import itertools
    import numpy as np
    cx, cy = pair(p)
    amps, times = list(amps), list(times)
    slack = int(SLACK_S * 1e9)
    pending = []               # (due_ns estimate, j, i)
    nxt = 1                    # the next step whose first impulse is awaited
    total = np.zeros(2)        # the pair's output as decoded so far
    later, first, mismatch, ambiguous = [], [], 0, 0

    def explain(out, sns, slack):
        # The sets of events (due ones, plus any within `slack`) that give `out`.
        must = [e for e in pending if e[0] < sns - slack]
        may = [e for e in pending if sns - slack <= e[0] <= sns + slack]
        may += [(None, nxt, 0)] if nxt <= steps else []
        if len(may) > 12:
            return []
        fits = []
        for k in range(len(may) + 1):
            for extra in itertools.combinations(may, k):
                events = must + list(extra)
                sum_ = total + sum((amps[i] * np.array([1.0, 2.0 * j - 1.0])
                                    for _, j, i in events), np.zeros(2))
                if np.all(np.abs(sum_ - out) <= 1e-9 * (1.0 + np.abs(out))):
                    fits.append((events, sum_))
        return fits

    restamped = 0
    for (rns, m), sns in zip(received, src):
        out = np.array([value(m, cx), value(m, cy)])
        fits = explain(out, sns, slack)
        if not fits:
            # The node was held up between reading its clock and publishing:
            # the source timestamp is late; let the values decide over 20 ms.
            fits = explain(out, sns, 20 * slack)
            restamped += bool(fits)
        if not fits:
            mismatch += 1
            continue
        if len(fits) > 1 and len({tuple(sorted((j, i) for _, j, i in ev)) for ev, _ in fits}) > 1:
            ambiguous += 1
        events, total = fits[0]
        for e in events:
            _, j, i = e
            t_sent = sent[(j - 1) * hold]
            if i == 0:
                first.append((rns - t_sent) * 1e-6)
                pending += [(sns + int(round(times[q] * 1e9)), j, q)
                            for q in range(1, len(times))]
                nxt += 1
            else:
                pending.remove(e)
                later.append((rns - t_sent) * 1e-6 - times[i] * 1e3)
    missing = len(pending) + (steps - nxt + 1)
    return {'later': later, 'first': first, 'mismatch': mismatch, 'ambiguous': ambiguous,
            'missing': missing, 'outputs': len(received), 'restamped': restamped}


def run_at_work(rx, p, label, design, seconds, tmp, retune=None):
    """
    One shaper at work: 1 kHz steps, every impulse of every step accounted for.

    `retune()`, if given, is called once the design is latched and returns
    the processes retuning the node meanwhile (stopped at the phase's end).
    """
    import numpy as np
    # Frequency first: each parameter is set (and designed) on its own, in order.
    values = {'shaper.frequency_hz': AT_WORK_FREQ}
    values.update({f'shaper.{k}': v for k, v in design.items()})
    rx.set_parameters(**values)
    deadline = time.monotonic() + 10.0
    from input_shaper_ros import shapers
    from input_shaper_ros.shaper_params import request_from_values
    want = shapers.design(request_from_values(values))
    while not rx.active or not np.allclose(rx.active[-1][0], want.times, rtol=0, atol=1e-12):
        rx.rclpy.spin_once(rx.node, timeout_sec=0.05)       # the design latched
        if time.monotonic() > deadline:
            raise RuntimeError(f'the node did not latch {label}')
    times, amps = rx.active[-1]
    rate = 1000
    hold = step_hold(times, rate)
    steps = int(seconds * rate / hold)
    tail = int((times[-1] + 0.5) * rate)       # held on at 1 kHz until every impulse is out
    retuners = retune() if retune else []
    start, since = len(rx.got['shaped_out']), time.time_ns()
    try:
        record = rx.run_sender(topic='shaped_in', pair=p, rate=rate, count=steps * hold + tail,
                               first=1, hold=hold, steps=steps)
    finally:
        stop(retuners)
    # Only what arrived from now on: outputs of the node before (the jitter
    # phases') can still wait in the receiver's reader, taken only now.
    arrived = zip(rx.got['shaped_out'][start:], rx.src['shaped_out'][start:])
    kept = [(out, sns) for out, sns in arrived if out[0] >= since]
    got, src = [out for out, _ in kept], [sns for _, sns in kept]
    cx, cy = pair(p)
    json.dump({'outputs': [(rns, sns, value(m, cx), value(m, cy))
                           for (rns, m), sns in zip(got, src)],
               'sent': record['sent'], 'hold': hold, 'steps': steps, 'amplitudes': amps,
               'times': times}, open(tmp / f'at_work_raw_{p}.json', 'w'))
    res = decode_at_work(got, src, record['sent'], p, hold, steps, amps, times)
    res.update(label=label, steps=steps, hold_ms=hold * 1e3 / rate, impulses=len(times))
    json.dump(res, open(tmp / f'at_work_{p}.json', 'w'))
    return res


def jitter(received, rate, p=None):
    """|interval - period| (ms) between timer outputs (value unchanged ones)."""
    times, last = [], 0.0
    for ns, m in received:
        if p is not None:
            v = value(m, pair(p)[0])
            if abs(v - last) > 1e-6:   # an input's first impulse, not a timer output
                last = v
                continue
        times.append(ns)
    period = 1e3 / rate
    return [abs((b - a) * 1e-6 - period) for a, b in zip(times[:-1], times[1:])]


def order_of(round_):
    """Return the three nodes' order in round `round_`: each takes each place in turn."""
    names = list(NODES)
    k = round_ % len(names)
    return names[k:] + names[:k]


def ratios(p99s):
    """Per round, shaper / twin A and twin B / twin A of {node: [p99 per round]}."""
    a = p99s['twin_a']
    return ([s / t for s, t in zip(p99s['shaper'], a)],
            [b / t for b, t in zip(p99s['twin_b'], a)])


def verdict(stat):
    """Whether (median, low, high) meets the goals."""
    median, _, high = stat
    return median <= MEDIAN_GOAL and high <= UPPER_GOAL


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    ap.add_argument('--quick', action='store_true',
                    help='a check (a few minutes on a loaded 2-core machine): ' + ', '.join(
                        f'{k.replace("_", "-")} {v:g}' for k, v in QUICK.items()))
    ap.add_argument('--pairs', type=int, help=f'rounds per rate (default {FULL["pairs"]})')
    ap.add_argument('--phase-seconds', type=float,
                    help=f'per latency phase (default {FULL["phase_seconds"]:g})')
    ap.add_argument('--min-inputs', type=int,
                    help=f'inputs per latency phase at least (default {FULL["min_inputs"]})')
    ap.add_argument('--jitter-seconds', type=float,
                    help=f'per jitter phase (default {FULL["jitter_seconds"]:g})')
    ap.add_argument('--at-work-seconds', type=float,
                    help=f'seconds of steps per at-work shaper (default '
                         f'{FULL["at_work_seconds"]:g})')
    ap.add_argument('--phases', default='latency,jitter,at_work',
                    help='comma-separated subset of latency, jitter, at_work')
    ap.add_argument('--no-redesign', action='store_true',
                    help='diagnostic: no redesigning client, to tell what the redesigns cost')
    ap.add_argument('--redesign', default='um_si', choices=sorted(REDESIGNS),
                    help='um_si: UM-SI/SNA-SI designs; ei: closed-form ones')
    ap.add_argument('--no-hog', action='store_true', help='no process busy on the other core')
    ap.add_argument('--seed', type=int, default=0, help="the bootstrap's seed")
    ap.add_argument('--domain', type=int, default=101,
                    help='ROS_DOMAIN_ID unless one is set')
    args = ap.parse_args()
    for key, full in FULL.items():
        if getattr(args, key) is None:
            setattr(args, key, (QUICK if args.quick else FULL)[key])
    phases = set(args.phases.split(','))

    tmp = pathlib.Path(tempfile.mkdtemp(prefix='bench_shaper_'))
    env = bench_env(args.domain, tmp / 'ros_log')
    first = REDESIGNS[args.redesign][0]
    shaper_args = {
        'remaps': ['cmd_vel:=shaped_in', 'cmd_vel_shaped:=shaped_out'],
        'params': [f'shaper.{k}:={v}' for k, v in first.items()] + [
            f'shaper.frequency_hz:={FREQ}', 'input_timeout_s:=0.0',
            f'publish_rate_hz:={LATENCY_TIMER_HZ}',
            # retunes while 'moving' would add travel pulses: output changes that are not inputs
            'keep_travel:=false']}
    procs, redesign_logs, redesigners = [], [], []
    counters = {}                   # (node, pair) -> the next input number

    def redesigner(designs, period=1.0):
        log = tmp / f'redesign_{len(redesign_logs)}.json'
        redesign_logs.append(log)
        proc = start(role_command('benchmarks.harness', 'redesigner', '--designs',
                                  json.dumps(designs), '--period', period, '--out', log), env)
        procs.append(proc)
        return proc

    def start_shaper():
        rx.seq['shaped_out'].append(None)
        node = start_shaper_node(env, tmp / f'shaper_node_{len(counters)}.log', **shaper_args)
        procs.append(node)
        rx.set_parameters(publish_rate_hz=LATENCY_TIMER_HZ)  # the service answers: it is up
        for p in range(len(RATES)):
            counters[('shaper', p)] = 1
        return node

    timer_hz = dict.fromkeys(NODES, LATENCY_TIMER_HZ)

    def set_rates(rates):
        for name, rate in rates.items():
            if timer_hz[name] != rate:
                rx.set_parameters(NODES[name][2], publish_rate_hz=float(rate))
                timer_hz[name] = rate

    def phase(name, p, rate, seconds):
        topic_in, topic_out, _ = NODES[name]
        first_k = counters.get((name, p), 1)
        lat, lost, got, span = run_phase(rx, topic_in, topic_out, p, rate, seconds, first_k, tmp)
        counters[(name, p)] = first_k + int(rate * seconds)
        return lat, lost, got, span

    load0 = machine_load()
    t_start = time.monotonic()
    latency = {}            # rate -> {node: [p99 per round]}
    jitters = {}            # (rate, view) -> {node: [p99 per round]}
    lost = dict.fromkeys(NODES, 0)
    pooled = {name: {rate: [] for rate in RATES} for name in NODES}
    at_work = []
    with Hog(env, enabled=not args.no_hog) as hog:
        hog_cpu0 = None
        try:
            rx = Receiver([out for _, out, _ in NODES.values()])
            for name in ('twin_a', 'twin_b'):
                rx.seq[NODES[name][1]].append(None)
                procs.append(start(role_command('benchmarks.harness', 'twin', '--name', name,
                                                '--rate', LATENCY_TIMER_HZ), env))
            shaper = start_shaper()
            for name in ('twin_a', 'twin_b'):
                if not rx.wait_for_publisher(NODES[name][1]):
                    raise RuntimeError(f'{name} does not come up')
            procs.append(rx.start_sender(env, [inp for inp, _, _ in NODES.values()]))
            if not args.no_redesign:
                redesigners.append(redesigner(REDESIGNS[args.redesign]))
            rx.spin_for(3.0)        # the design worker's start-up (importing scipy) is done
            if hog.proc is not None:
                from benchmarks.harness import cpu_seconds
                hog_cpu0, hog_t0 = cpu_seconds(hog.proc.pid), time.monotonic()
            if 'latency' in phases:
                for p, rate in enumerate(RATES):
                    seconds = max(args.phase_seconds, args.min_inputs / rate)
                    latency[rate] = {name: [] for name in NODES}
                    for round_ in range(args.pairs):
                        for name in order_of(round_):
                            lat, missed, _, _ = phase(name, p, rate, seconds)
                            latency[rate][name].append(percentiles(lat)[1])
                            pooled[name][rate] += lat
                            lost[name] += len(missed)
            if 'jitter' in phases:
                for p, rate in enumerate(RATES):
                    for view in ('published', 'received'):
                        jitters[(rate, view)] = {name: [] for name in NODES}
                    for round_ in range(args.pairs):
                        for name in order_of(round_):
                            set_rates({n: rate if n == name else IDLE_TIMER_HZ for n in NODES})
                            rx.spin_for(0.2)
                            out = NODES[name][1]
                            start_at = len(rx.got[out])
                            _, missed, _, (t0, t1) = phase(name, p, JITTER_INPUT_HZ,
                                                           args.jitter_seconds)
                            lost[name] += len(missed)
                            # From the first to the last measured input: the sender's sync
                            # messages before them would pass for extra timer outputs.
                            kept = [(rns, sns, m) for (rns, m), sns in
                                    zip(rx.got[out][start_at:], rx.src[out][start_at:])
                                    if t0 <= rns <= t1]
                            views = {'published': [(sns, m) for _, sns, m in kept],
                                     'received': [(rns, m) for rns, _, m in kept]}
                            json.dump({v: [(ns, value(m, pair(p)[0])) for ns, m in x]
                                       for v, x in views.items()},
                                      open(tmp / f'jitter_{name}_{rate}_{round_}.json', 'w'))
                            for view, received in views.items():
                                jitters[(rate, view)][name].append(
                                    percentiles(jitter(received, rate, p))[1])
                set_rates({n: LATENCY_TIMER_HZ for n in NODES})
            if 'at_work' in phases:
                # A fresh node: at work, every step starts from a pair at rest at (0, 0).
                stop([shaper] + redesigners)
                shaper = start_shaper()
                timer_hz['shaper'] = LATENCY_TIMER_HZ

                def retune():
                    # The same shaper again and again: amplitudes equal, times within 2 ns.
                    return [redesigner([{'frequency_hz': AT_WORK_FREQ * (1.0 + 1e-9)},
                                        {'frequency_hz': AT_WORK_FREQ}])]
                at_work = [run_at_work(rx, p, label, design, args.at_work_seconds, tmp,
                                       retune=None if args.no_redesign else retune)
                           for p, (label, design) in enumerate(AT_WORK)]
            hog_share = (hog.cpu_share(hog_cpu0, hog_t0) if hog_cpu0 is not None
                         else float('nan'))
        finally:
            stop(procs)
    rx.close()
    redesigns = [r for log in redesign_logs if log.exists() for r in json.load(open(log))]
    gaps = {name: publication_gaps(rx.seq[NODES[name][1]]) for name in NODES}
    return report(args, latency, jitters, pooled, lost, gaps, at_work, redesigns, rx, tmp,
                  load0, hog_share, time.monotonic() - t_start)


def report(args, latency, jitters, pooled, lost, gaps, at_work, redesigns, rx, tmp, load0,
           hog_share, elapsed):
    """Print the per-round figures, the summary with a verdict per goal; exit status."""
    load1 = machine_load()
    print(f'\nshaper node vs its twin (A/A: twin B vs twin A), {args.pairs} rounds per rate, '
          + ('no redesigns (--no-redesign)' if args.no_redesign else
             f'a redesign every 1 s ({args.redesign} family at {FREQ} Hz)')
          + (', no hog' if args.no_hog else
             f', a hog on one core ({hog_share * 100:.0f} % of a core)')
          + f'; load average {load0[0]:.1f} at start, {load1[0]:.1f} at end '
          f'({load1[1]} CPUs); {elapsed:.0f} s')
    goals = []
    rows = [(f'latency {rate} Hz', latency[rate]) for rate in latency]
    rows += [(f'jitter {rate} Hz {view[:4]}', jitters[(rate, view)]) for rate, view in jitters]
    print('\np99 per round (ms): shaper / twin A / twin B, and the ratios shaper/A, B/A')
    for label, p99s in rows:
        ra, aa = ratios(p99s)
        cells = ' '.join(f'{s:.2f}/{a:.2f}/{b:.2f}'
                         for s, a, b in zip(p99s['shaper'], p99s['twin_a'], p99s['twin_b']))
        print(f'  {label:22s} {cells}')
        print(f'  {"":22s} shaper/A ' + ' '.join(f'{r:.2f}' for r in ra)
              + '; B/A ' + ' '.join(f'{r:.2f}' for r in aa))
    print("\nmedian of the rounds' p99 ratios [bootstrap 95 % interval]; goal: median <= "
          f'{MEDIAN_GOAL:g} and upper end <= {UPPER_GOAL:g}')
    print(f'  {"":22s} {"shaper / twin A":>24s} {"":5s} {"twin B / twin A (A/A)":>24s}')
    for label, p99s in rows:
        ra, aa = ratios(p99s)
        s = bootstrap_median(ra, seed=args.seed)
        a = bootstrap_median(aa, seed=args.seed)
        ok, ok_aa = verdict(s), verdict(a)
        goals.append((label, ok))
        print(f'  {label:22s} {s[0]:8.2f} [{s[1]:5.2f}, {s[2]:5.2f}] '
              f'{"pass" if ok else "FAIL":>5s} {a[0]:8.2f} [{a[1]:5.2f}, {a[2]:5.2f}] '
              f'{"meets" if ok_aa else "misses":>6s}')
    if rows:
        print('  (the A/A column: whether two identical nodes meet the same criterion here)')
    pooled_a = {rate: percentiles(pooled['twin_a'][rate]) for rate in RATES}
    if at_work:
        bound = OUTPUT_PERIOD_MS + pooled_a[1000][1]
        print(f'\nat work: {AT_WORK_FREQ} Hz shapers, 1 kHz input in steps, '
              + ('no retunes' if args.no_redesign else 'retuned every 1 s (same impulses)')
              + f"; bound p99 {OUTPUT_PERIOD_MS:g} ms + twin A's 1 kHz p99 "
              f'{pooled_a[1000][1]:.3f} ms = {bound:.3f} ms')
        print(f'  {"":28s} {"events":>7s} {"p50":>8s} {"p99":>8s} {"max":>8s} '
              f'{"inexact":>7s} {"missing":>7s}')
        for w in at_work:
            f50, f99 = percentiles(w['first'])
            l50, l99 = percentiles(w['later'])
            print(f'  {w["label"] + " first (ms)":28s} {len(w["first"]):7d} {f50:8.3f} '
                  f'{f99:8.3f} {max(w["first"], default=float("nan")):8.3f}')
            ok = l99 <= bound and w['mismatch'] == 0 and w['missing'] == 0
            goals.append((f'at work {w["label"]}', ok))
            print(f'  {w["label"] + " later (ms)":28s} {len(w["later"]):7d} {l50:8.3f} '
                  f'{l99:8.3f} {max(w["later"], default=float("nan")):8.3f} '
                  f'{w["mismatch"]:7d} {w["missing"]:7d} {"pass" if ok else "FAIL"}')
            print(f'    {w["steps"]} steps of {w["hold_ms"]:g} ms, {w["impulses"]} impulses '
                  f'each, {w["outputs"]} outputs; {w["ambiguous"]} decoded two ways, '
                  f'{w["restamped"]} decoded over 20 ms (source timestamp late)')
    nothing_lost = not any(lost.values()) and not any(gaps.values())
    goals.append(('nothing lost', nothing_lost))
    print('\nlost: inputs unanswered ' + ', '.join(f'{n} {k}' for n, k in lost.items())
          + '; outputs missed by publication sequence number '
          + ', '.join(f'{n} {k}' for n, k in gaps.items())
          + f' {"pass" if nothing_lost else "FAIL"}')
    print('pooled latency p50 / p99 (ms): ' + '; '.join(
        f'{rate} Hz ' + ', '.join(f'{n} {percentiles(pooled[n][rate])[0]:.2f} / '
                                  f'{percentiles(pooled[n][rate])[1]:.2f}' for n in NODES)
        for rate in RATES if pooled['twin_a'][rate]))
    print(f'sender: {rx.sender_stalls} stalls of more than one input period')
    ok = [d for d, good, *_ in redesigns if good]
    if redesigns:
        print(f'redesigns: {len(redesigns)} requested, {len(ok)} accepted, '
              f'set_parameters round trip p50 {percentiles(ok)[0] * 1e3:.0f} ms, '
              f'max {max(ok) * 1e3 if ok else float("nan"):.0f} ms')
    print(f'raw: {tmp}')
    print('\ngoals: ' + ', '.join(f'{label} {"pass" if g else "FAIL"}' for label, g in goals))
    return 0 if all(g for _, g in goals) else 1


if __name__ == '__main__':
    sys.exit(main())
