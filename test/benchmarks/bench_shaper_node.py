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
Benchmark the shaper node against a plain rclpy relay, in one run.

    .venv/bin/python test/benchmarks/bench_shaper_node.py [--seconds 6] [--redesign um_si]
        [--min-inputs 3000] [--jitter-seconds 20] [--at-work-seconds 10]
        [--phases latency,jitter,at_work] [--no-redesign] [--null [twin|relay]]

Measures, for the shaper node and for a plain relay node (SingleThreadedExecutor,
subscribe -> publish in the callback) under the same machine load:

* added latency of the first impulse (send -> receive of the output that
  carries the input), p50 / p99, at 100 Hz, 500 Hz and 1 kHz input;
* output period jitter (|interval - period| between timer outputs, p50 / p99)
  at publish_rate_hz 100 and 500, against a plain rclpy timer publisher run
  at the same time: between publish instants (DDS source timestamps, the
  publisher's clock when it published: the node's own timing) and between
  receptions (what a subscriber sees, the receiver's scheduling included);
* messages lost;
* at work (a fresh node, no redesign meanwhile): the paper's 0.74 Hz UM-SI
  and SNA-SI at 1 kHz input, held in steps of 30-60 ms; for every later
  impulse of every step, the lateness of the output that first carries it
  (received - sent - t_i), p50 / p99 / max, against one input period (an
  output answers every input) plus the relay's 1 kHz latency; the first
  impulse's latency; every output's value checked exact against the
  impulses named in it (see decode_at_work);

while (latency and jitter phases) a redesign (UM-SI / SNA-SI by default,
--redesign to switch) is requested from the shaper node every second by a
separate process.

How each output is matched to its input: a phase drives a pair of Twist
channels with (u, u^2) for u = 1, 2, 3, ..., and the shapers are designed
for 0.0001 Hz, so no impulse but the first is due within a phase (UM-SI's
second impulse comes after 530 s). An input u = k arriving after u = j then
changes the pair by A_1 (k - j, k^2 - j^2), whatever A_1 the active shaper
has, so k = dy / dx - j names the input exactly even when inputs were lost
on the way; timer outputs repeat the last value. The per-sample cost does
not depend on the design frequency (it is O(channels x impulses)).

Sender (one process for all phases, each phase starting once the node's
reader has acknowledged it), receiver, nodes and the redesigning client are
separate processes; relay and shaper phases alternate (--rounds per rate)
so both see the same load. A latency is the system clock at the publish
call in the sender to DDS's reception time of the output in the receiver
(so the receiver's own Python queueing is not counted). The jitter phases
run on a restarted shaper node, so no earlier input's later impulse falls
due in them. Raw latencies stay in the run's temporary directory (printed).

A/A runs (--null) put no shaper in the shaper's place, so the ratios show
what this machine's noise gives when both sides do the same work: 'twin' is
a plain relay on the shaper's topics whose timer (at the shaper's
publish_rate_hz) repeats the last input, the shaper's structure without its
work; 'relay' has no timer in the latency phases, a copy of the relay. No
redesigns, no at-work phase.
"""
import argparse
import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from input_shaper_ros.shaper_params import PARAMETERS  # noqa: E402

#: The node's default input_queue_depth: the relay's reader gets the same.
NODE_INPUT_DEPTH = next(p.default for p in PARAMETERS if p.name == 'input_queue_depth')
#: The sender's writers and the receiver's readers: no stall of the bench's
#: own loses a message (a KEEP_LAST writer drops what its reader has not
#: acknowledged; a reader, what its process has not taken).
DEEP = 10000
FREQ = 0.0001
REDESIGNS = {
    'um_si': [{'method': 'um_si', 'insensitivity': 0.5}, {'method': 'sna_si', 'insensitivity': 0.5,
              'negative_amplitude': 0.5}, {'method': 'um_si', 'insensitivity': 0.45},
              {'method': 'sna_si', 'insensitivity': 0.5, 'negative_amplitude': 0.25}],
    'ei': [{'method': 'ei'}, {'method': 'zvd'}, {'method': 'um_zv'}, {'method': 'um_ei'}],
}
CHANNELS = ['linear.x', 'linear.y', 'linear.z', 'angular.x', 'angular.y', 'angular.z']


# ------------------------------------------------------------------ roles
def role_baseline(args):
    """Plain rclpy: a relay and a timer publisher, SingleThreadedExecutor."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from geometry_msgs.msg import Twist
    rclpy.init()
    depth = getattr(args, 'relay_depth', NODE_INPUT_DEPTH)    # the node's input depth
    if getattr(args, 'null', False):
        # In the shaper's place (--null): its topics, one publisher, and the timer
        # repeats the last input as the shaper's does between inputs.
        node = rclpy.create_node('bench_null')
        pub = node.create_publisher(Twist, 'shaped_out', 10)
        last = [Twist()]

        def relay(msg):
            last[0] = msg
            pub.publish(msg)
        node.create_subscription(Twist, 'shaped_in', relay, depth)
        if args.rate:
            node.create_timer(1.0 / args.rate, lambda: pub.publish(last[0]))
    else:
        node = rclpy.create_node('bench_baseline')
        pub = node.create_publisher(Twist, 'relay_out', 10)
        node.create_subscription(Twist, 'relay_in', pub.publish, depth)
        tick = node.create_publisher(Twist, 'tick_out', 10)
        if args.rate:
            node.create_timer(1.0 / args.rate, lambda: tick.publish(Twist()))
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def role_sender(args):
    """
    One process for every phase: reads a phase per stdin line, answers on stdout.

    A phase publishes (u, u^2) for u = first.. on one channel pair at a rate;
    the answer is the send times. One long-lived sender keeps process
    start-up and DDS discovery out of the measured phases.
    """
    import rclpy
    from rclpy.duration import Duration
    from geometry_msgs.msg import Twist
    rclpy.init()
    node = rclpy.create_node('bench_sender')
    pubs = {topic: node.create_publisher(Twist, topic, DEEP)
            for topic in ('relay_in', 'shaped_in')}
    # SIGINT (stopped between phases) ends the loop and the node is destroyed
    # as usual: a process that just dies leaves its Fast DDS shared-memory
    # port files behind, and a later participant given the same port then
    # stalls about 0.33 s on the stale one (seen in both nodes measured).
    try:
        for line in sys.stdin:
            phase = json.loads(line)
            pub = pubs[phase['topic']]
            deadline = time.monotonic() + 10.0
            while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
                time.sleep(0.01)            # the node under test (a restarted one too)
            # Until the node's reader has matched us (acknowledged a sample), inputs
            # would be dropped or repaired late; the held value changes no output.
            held = make_input(phase['pair'], phase['first'] - 1)
            while time.monotonic() < deadline:
                pub.publish(held)
                if pub.wait_for_all_acked(Duration(seconds=0.2)):
                    break
            time.sleep(0.1)
            sent, stalls = [], 0
            period = 1.0 / phase['rate']
            hold = phase.get('hold', 1)
            target = time.monotonic() + 0.05
            for k in range(phase['first'], phase['first'] + phase['count']):
                delay = target - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                elif delay < -period:
                    # This process was descheduled: go on from now rather than send
                    # the backlog in a burst no real source makes.
                    stalls += 1
                    target = time.monotonic()
                target += period
                # A hold > 1 repeats each value `hold` times (steps), the last one to the end.
                step = min((k - phase['first']) // hold, phase.get('steps', math.inf) - 1)
                msg = make_input(phase['pair'], phase['first'] + step)
                sent.append(time.time_ns())     # the clock DDS stamps receptions with
                pub.publish(msg)
            time.sleep(0.3)                     # the last outputs reach the receiver
            print(json.dumps({'sent': sent, 'stalls': stalls}), flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def role_redesigner(args, designs=None, period=1.0, atomic=False, settle=None):
    """
    Ask the shaper node for a new design every `period` s; log each answer.

    `designs` (default: the --redesign family) are taken in turn. Each
    request waits for its answer; the next goes out `period` after the last
    one went (at once if the answer took longer). With `atomic` the
    parameters go through ``set_parameters_atomically`` (one design per
    request), else ``set_parameters`` (each parameter on its own). Logs
    (round trip s, accepted, reason, method) to --out. `settle(node)`, if
    given, is called once the node exists and returns a callable
    ``wait(accepted, stop)`` run after each answer, before the next request.
    """
    import rclpy
    from rclpy.parameter import Parameter
    from rcl_interfaces.srv import SetParameters, SetParametersAtomically
    designs = designs or REDESIGNS[args.redesign]
    rclpy.init()
    node = rclpy.create_node('bench_redesigner')
    srv = SetParametersAtomically if atomic else SetParameters
    cli = node.create_client(srv, '/input_shaper/set_parameters' + ('_atomically' * atomic))
    cli.wait_for_service(10.0)
    wait = settle(node) if settle else None
    stop = []
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.append(1))
    log, k = [], 0
    while not stop:
        t0, sent_ns = time.monotonic(), time.time_ns()
        req = srv.Request()
        design = dict(designs[k % len(designs)])
        req.parameters = [Parameter(f'shaper.{key}', value=v).to_parameter_msg()
                          for key, v in design.items()]
        fut = cli.call_async(req)
        while not fut.done() and not stop:
            rclpy.spin_once(node, timeout_sec=0.05)
        if fut.done():
            results = [fut.result().result] if atomic else fut.result().results
            log.append((time.monotonic() - t0, all(r.successful for r in results),
                        '; '.join(r.reason for r in results if not r.successful),
                        design['method'], sent_ns, time.time_ns()))
            if wait:
                wait(log[-1][1], stop)
        k += 1
        time.sleep(max(0.0, period - (time.monotonic() - t0)))
    json.dump(log, open(args.out, 'w'))
    node.destroy_node()
    rclpy.try_shutdown()


# --------------------------------------------------------------- receiver
class Receiver:
    def __init__(self):
        import rclpy
        from geometry_msgs.msg import Twist
        from rcl_interfaces.srv import SetParameters
        self.rclpy = rclpy
        rclpy.init()
        self.node = rclpy.create_node('bench_receiver')
        self.got = {'relay_out': [], 'shaped_out': [], 'tick_out': []}
        self.src = {topic: [] for topic in self.got}     # DDS source timestamps, beside
        self.seq = {topic: [] for topic in self.got}     # publication sequence numbers
        for topic, box in self.got.items():
            # DDS's reception time, so the receiver's own queueing is not counted.
            self.node.create_subscription(
                Twist, topic,
                lambda m, info, box=box, src=self.src[topic], seq=self.seq[topic]: (
                    box.append((info['received_timestamp'], m)),
                    src.append(info['source_timestamp']),
                    seq.append(info['publication_sequence_number'])), DEEP)
        from std_msgs.msg import Float64MultiArray
        from rclpy.qos import DurabilityPolicy, QoSProfile
        self.active = []            # the node's ~/active_shaper messages: (times, amplitudes)
        self.node.create_subscription(
            Float64MultiArray, '/input_shaper/active_shaper',
            lambda m: self.active.append((list(m.data[:len(m.data) // 2]),
                                          list(m.data[len(m.data) // 2:]))),
            QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.params = self.node.create_client(SetParameters, '/input_shaper/set_parameters')
        self.pair_state = {}       # (box, pair) -> (x, y, last input) seen in the output
        self.sender_stalls = 0

    def start_sender(self, env):
        import queue
        import threading
        self.sender = subprocess.Popen([sys.executable, __file__, 'sender'], env=env,
                                       stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self._answers = queue.Queue()
        threading.Thread(target=lambda: [self._answers.put(line) for line in self.sender.stdout],
                         daemon=True).start()
        return self.sender

    def run_sender(self, **phase):
        """One phase in the sender process, receiving meanwhile; its answer."""
        import queue
        self.sender.stdin.write(json.dumps(phase) + '\n')
        self.sender.stdin.flush()
        while True:
            self.rclpy.spin_once(self.node, timeout_sec=0.01)
            try:
                return json.loads(self._answers.get_nowait())
            except queue.Empty:
                if self.sender.poll() is not None:
                    raise RuntimeError('the sender exited') from None

    def spin_for(self, seconds, until=None):
        """Take what arrives for `seconds`, or until `until()` holds; whether it came to hold."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if until is not None and until():
                return True
            self.rclpy.spin_once(self.node, timeout_sec=0.01)
        return until is None or bool(until())

    def set_parameters(self, **values):
        from rclpy.parameter import Parameter
        from rcl_interfaces.srv import SetParameters
        req = SetParameters.Request()
        req.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:      # a node just (re)started may miss the first
            self.params.wait_for_service(10.0)
            fut = self.params.call_async(req)
            if self.spin_for(2.0, until=fut.done):
                assert all(r.successful for r in fut.result().results), fut.result()
                return
        raise RuntimeError('the shaper node does not answer set_parameters')


def pair(p):
    """Return the two Twist channels of pair `p` (0, 1 or 2)."""
    return 2 * p, 2 * p + 1


def make_input(p, k):
    """Return the Twist input number `k` on pair `p`: (k, k^2), other channels 0."""
    from geometry_msgs.msg import Twist
    msg = Twist()
    for ch, v in zip(pair(p), (k, k * k)):
        group, attr = CHANNELS[ch].split('.')
        setattr(getattr(msg, group), attr, float(v))
    return msg


def value(msg, channel):
    group, attr = CHANNELS[channel].split('.')
    return getattr(getattr(msg, group), attr)


def percentiles(xs):
    import numpy as np
    if not xs:
        return float('nan'), float('nan')
    return float(np.percentile(xs, 50)), float(np.percentile(xs, 99))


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
    rx.sender_stalls += record['stalls']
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


def run_at_work(rx, p, label, design, seconds, tmp):
    """One shaper at work: 1 kHz steps, every impulse of every step accounted for."""
    import numpy as np
    # Frequency first: each parameter is set (and designed) on its own, in order.
    values = {'shaper.frequency_hz': AT_WORK_FREQ}
    values.update({f'shaper.{k}': v for k, v in design.items()})
    rx.set_parameters(**values)
    deadline = time.monotonic() + 10.0
    sys.path.insert(0, str(ROOT))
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
    start, since = len(rx.got['shaped_out']), time.time_ns()
    record = rx.run_sender(topic='shaped_in', pair=p, rate=rate, count=steps * hold + tail,
                           first=1, hold=hold, steps=steps)
    rx.sender_stalls += record['stalls']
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


def stop(procs):
    """SIGINT, as a user's Ctrl-C; kill what does not stop in 15 s."""
    for p in reversed(procs):
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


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


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    ap.add_argument('role', nargs='?', default='main',
                    choices=['main', 'baseline', 'sender', 'redesigner'])
    ap.add_argument('--seconds', type=float, default=6.0, help='per latency phase')
    ap.add_argument('--min-inputs', type=int, default=3000,
                    help='inputs per node and rate at least (longer phases at 100 Hz)')
    ap.add_argument('--no-redesign', action='store_true',
                    help='diagnostic: no redesigning client, to tell what the redesigns cost')
    ap.add_argument('--redesign', default='um_si', choices=sorted(REDESIGNS),
                    help='um_si: UM-SI/SNA-SI designs; ei: closed-form ones')
    ap.add_argument('--null', nargs='?', const='twin', choices=['twin', 'relay'],
                    help="A/A run, no redesigns, no at-work phase: in the shaper's place a "
                         'plain relay whose timer repeats the last input (twin: the '
                         "shaper's structure without its work) or, in the latency phases, "
                         "with no timer (relay: the relay's own run-to-run noise)")
    ap.add_argument('--rate', type=float, default=0.0, help='(baseline) timer rate')
    ap.add_argument('--out', help='(redesigner) log file')
    ap.add_argument('--rounds', type=int, default=6, help='relay/shaper alternations per rate')
    ap.add_argument('--phases', default='latency,jitter,at_work',
                    help='comma-separated subset of latency, jitter, at_work')
    ap.add_argument('--jitter-seconds', type=float, default=20.0,
                    help='per jitter phase (rate); both within the 530 s the matching allows')
    ap.add_argument('--at-work-seconds', type=float, default=10.0,
                    help='seconds of steps per at-work shaper')
    args = ap.parse_args()
    if args.role != 'main':
        return {'baseline': role_baseline, 'sender': role_sender,
                'redesigner': role_redesigner}[args.role](args)

    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', '61')
    tmp = pathlib.Path(tempfile.mkdtemp(prefix='bench_shaper_'))
    os.environ.setdefault('ROS_LOG_DIR', str(tmp / 'ros_log'))
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    first = REDESIGNS[args.redesign][0]
    shaper_args = [f'shaper.{k}:={v}' for k, v in first.items()] + [
        f'shaper.frequency_hz:={FREQ}', 'input_timeout_s:=0.0', 'publish_rate_hz:=100.0',
        # retunes while 'moving' would add travel pulses: output changes that are not inputs
        'keep_travel:=false']
    cmd = [sys.executable, '-m', 'input_shaper_ros.shaper_node', '--ros-args',
           '-r', 'cmd_vel:=shaped_in', '-r', 'cmd_vel_shaped:=shaped_out']
    for a in shaper_args:
        cmd += ['-p', a]
    procs = []
    redesign_logs = []

    def start_shaper(redesign=True, rate=100.0):
        """
        Start a fresh shaper node and a redesigner asking it for a design every second.

        With --null, a plain relay (timer at `rate`, 0 for none) in its place instead.
        """
        rx.seq['shaped_out'].append(None)
        if args.null:           # a second plain relay in its place, timer at `rate`
            node = subprocess.Popen([sys.executable, __file__, 'baseline', '--null', args.null,
                                     '--rate', str(rate)], env=env)
            procs.append(node)
            # what the shaper's answered set_parameters would show: discovery is done
            if not rx.spin_for(30.0, until=lambda: rx.node.count_publishers('shaped_out')):
                raise RuntimeError('the null relay does not come up')
            rx.spin_for(0.5)
            return [node]
        node = subprocess.Popen(cmd, env=env, cwd=ROOT)
        rx.set_parameters(**{'shaper.frequency_hz': FREQ})  # the service answers: the node is up
        if not redesign or args.no_redesign:
            procs.append(node)
            return [node]
        log = tmp / f'redesign_{len(redesign_logs)}.json'
        redesign_logs.append(log)
        redesigner = subprocess.Popen([sys.executable, __file__, 'redesigner', '--redesign',
                                       args.redesign, '--out', str(log)], env=env)
        procs.extend([node, redesigner])
        return [node, redesigner]

    phases = set(args.phases.split(','))
    load = os.getloadavg()
    try:
        baseline = subprocess.Popen([sys.executable, __file__, 'baseline'], env=env)
        procs.append(baseline)
        rx = Receiver()
        procs.append(rx.start_sender(env))
        rows, jit, at_work = [], [], []
        if 'latency' in phases:
            shaper = start_shaper(rate=0.0 if args.null == 'relay' else 100.0)
            for p, rate in enumerate((100, 500, 1000)):
                # Relay and shaper alternate, so both see the same machine load.
                r_lat, s_lat, r_lost, s_lost, first = [], [], [], [], 1
                block_start = time.monotonic()
                for _ in range(args.rounds):
                    # At least --min-inputs per node and rate: a p99 of 600 would be the 6th worst.
                    sub = max(args.seconds, args.min_inputs / rate) / args.rounds
                    lat, lost, _, _ = run_phase(rx, 'relay_in', 'relay_out', p, rate, sub,
                                                first, tmp)
                    r_lat += lat
                    r_lost += lost
                    lat, lost, _, _ = run_phase(rx, 'shaped_in', 'shaped_out', p, rate,
                                                sub, first, tmp)
                    s_lat += lat
                    s_lost.append(lost)
                    first += int(rate * sub)
                rows.append((rate, r_lat, s_lat, len(r_lost), s_lost))
                if time.monotonic() - block_start > 450.0:
                    print(f'warning: the {rate} Hz phases took over 450 s; past 530 s the second '
                          'UM-SI impulse falls due and outputs can no longer be matched to inputs',
                          file=sys.stderr)
            stop(shaper)
        if 'jitter' in phases:
            rx.pair_state.clear()
            shaper = start_shaper()
            rx.spin_for(3.0)            # its design worker's start-up (importing scipy) is done
            for p, rate in enumerate((100, 500)):
                if args.null:
                    stop(shaper)
                    shaper = start_shaper(rate=rate)
                else:
                    rx.set_parameters(publish_rate_hz=float(rate))
                rx.seq['tick_out'].append(None)
                base = subprocess.Popen([sys.executable, __file__, 'baseline', '--rate',
                                         str(rate)], env=env)
                procs.append(base)
                rx.spin_for(1.0)
                rx.got['tick_out'].clear()
                rx.src['tick_out'].clear()
                start = len(rx.got['shaped_out'])
                _, lost, _, (t0, t1) = run_phase(rx, 'shaped_in', 'shaped_out', p, 20,
                                                 args.jitter_seconds, 1, tmp)
                stop([base])
                # From the first to the last measured input: the sender's sync
                # messages before them would pass for extra timer outputs.
                # Publish instants (DDS source timestamps) and receptions.
                views = {}
                for name, box, first in (('timer', 'tick_out', 0),
                                         ('shaper', 'shaped_out', start)):
                    kept = [(rns, sns, m) for (rns, m), sns in
                            zip(rx.got[box][first:], rx.src[box][first:]) if t0 <= rns <= t1]
                    views[name] = {'published': [(sns, m) for _, sns, m in kept],
                                   'received': [(rns, m) for rns, _, m in kept]}
                json.dump({name: {view: [(ns, value(m, pair(p)[0])) for ns, m in v]
                                  for view, v in views[name].items()}
                           for name in views}, open(tmp / f'jitter_{rate}.json', 'w'))
                jit.append((rate, {view: (jitter(views['timer'][view], rate),
                                          jitter(views['shaper'][view], rate, p))
                                   for view in ('published', 'received')}, len(lost)))
            stop(shaper)
        if 'at_work' in phases and not args.null:
            # At work: the paper's 0.74 Hz shapers, no redesign meanwhile (each
            # step's impulses must all be the latched shaper's).
            shaper = start_shaper(redesign=False)
            rx.set_parameters(publish_rate_hz=100.0)
            at_work = [run_at_work(rx, p, label, design, args.at_work_seconds, tmp)
                       for p, (label, design) in enumerate(AT_WORK)]
    finally:
        stop(procs)
    redesigns = [r for log in redesign_logs if log.exists() for r in json.load(open(log))]

    print(f'\nshaper node vs plain rclpy relay, at least {args.seconds:g} s and '
          f'{args.min_inputs} inputs per node and rate, '
          + (f'A/A (--null {args.null}): "shaper" is a second plain relay'
             + (' and timer' if args.null == 'twin' else '') + ', no redesigns'
             if args.null else 'no redesigns (--no-redesign)' if args.no_redesign else
             f'redesign every 1 s: {args.redesign} family') + f' at {FREQ} Hz; load average '
          f'{load[0]:.1f} at start, {os.getloadavg()[0]:.1f} at end ({os.cpu_count()} CPUs)')
    print(f'{"":28s} {"relay p50":>10s} {"relay p99":>10s} {"shaper p50":>10s} '
          f'{"shaper p99":>10s} {"p50 ratio":>9s} {"p99 ratio":>9s} {"lost r/s":>9s}')
    for rate, r, s, rl, sl in rows:
        r50, r99 = percentiles(r)
        s50, s99 = percentiles(s)
        name = f'latency @ {rate} Hz input (ms)'
        print(f'{name:28s} {r50:10.3f} {r99:10.3f} {s50:10.3f} {s99:10.3f} '
              f'{s50 / r50:9.2f} {s99 / r99:9.2f} {rl:>4d}/{sum(map(len, sl)):<4d}')
    for rate, _, _, _, sl in rows:
        for k, lost in enumerate(sl):
            if lost:
                print(f'  shaper lost @ {rate} Hz, round {k + 1}: inputs {describe_runs(lost)} '
                      f'of the phase (0-based)')
    print(f'\n{"":28s} {"timer p50":>10s} {"timer p99":>10s} {"shaper p50":>10s} '
          f'{"shaper p99":>10s} {"p50 ratio":>9s} {"p99 ratio":>9s} {"lost":>9s}')
    for rate, views, lost in jit:
        for view, (b, s) in views.items():
            b50, b99 = percentiles(b)
            s50, s99 = percentiles(s)
            print(f'{f"jitter @ {rate} Hz, {view} (ms)":28s} {b50:10.3f} {b99:10.3f} '
                  f'{s50:10.3f} {s99:10.3f} {s50 / b50 if b50 else float("nan"):9.2f} '
                  f'{s99 / b99 if b99 else float("nan"):9.2f} {lost:9d}')
    if jit:
        print("  published: between DDS source timestamps (the publisher's clock at "
              'publish); received: between receptions')
    relay_1k = percentiles(rows[-1][1]) if rows else (float('nan'), float('nan'))
    bound50, bound99 = (1.0 + r for r in relay_1k)     # one 1 kHz output period + relay
    print(f'\nat work: {AT_WORK_FREQ} Hz shapers, 1 kHz input in steps (every impulse of '
          'every step named), publish_rate_hz 100')
    print(f'{"":32s} {"events":>7s} {"p50":>8s} {"p99":>8s} {"max":>8s} {"bound p50":>9s} '
          f'{"bound p99":>9s} {"inexact":>7s} {"missing":>7s}')
    for w in at_work:
        f50, f99 = percentiles(w['first'])
        l50, l99 = percentiles(w['later'])
        print(f'{w["label"] + " first (ms)":32s} {len(w["first"]):7d} {f50:8.3f} {f99:8.3f} '
              f'{max(w["first"], default=float("nan")):8.3f} {relay_1k[0]:9.3f} '
              f'{relay_1k[1]:9.3f}')
        print(f'{w["label"] + " later (ms)":32s} {len(w["later"]):7d} {l50:8.3f} {l99:8.3f} '
              f'{max(w["later"], default=float("nan")):8.3f} {bound50:9.3f} {bound99:9.3f} '
              f'{w["mismatch"]:7d} {w["missing"]:7d}')
        print(f'  {w["steps"]} steps of {w["hold_ms"]:g} ms, {w["impulses"]} impulses each, '
              f'{w["outputs"]} outputs; {w["ambiguous"]} decoded two ways, {w["restamped"]} '
              'decoded over 20 ms (source timestamp late)')
    print('  later = received - sent - t_i; bound = one 1 kHz input period (an output '
          "follows every input) + the relay's latency at 1 kHz")
    print(f'\nraw latencies: {tmp}/latency_*.json')
    print(f'sender: {rx.sender_stalls} stalls of more than one input period '
          '(the schedule then went on from the late send)')
    # None marks a new writer (a restarted process numbers from 1 again)
    skipped = {topic: sum(b - a - 1 for a, b in zip(seq, seq[1:])
                          if None not in (a, b) and b > a + 1)
               for topic, seq in rx.seq.items()}
    print('receiver: outputs missed by publication sequence number (lost on the way out, '
          'not by the node): ' + ', '.join(f'{t} {n}' for t, n in skipped.items()))
    ok = [d for d, good, *_ in redesigns if good]
    if redesigns:
        print(f'\nredesigns: {len(redesigns)} requested, {len(ok)} accepted, '
              f'set_parameters round trip p50 {percentiles(ok)[0] * 1e3:.0f} ms, '
              f'max {max(ok) * 1e3 if ok else float("nan"):.0f} ms')
    return 0


if __name__ == '__main__':
    sys.exit(main())
