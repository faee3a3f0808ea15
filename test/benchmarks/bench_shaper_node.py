#!/usr/bin/env python3
"""Benchmark the shaper node against a plain rclpy relay, in one run.

    .venv/bin/python test/benchmarks/bench_shaper_node.py [--seconds 6] [--redesign um_si]
        [--min-inputs 1200]

Measures, for the shaper node and for a plain relay node (SingleThreadedExecutor,
subscribe -> publish in the callback) under the same machine load:

* added latency of the first impulse (send -> receive of the output that
  carries the input), p50 / p99, at 100 Hz, 500 Hz and 1 kHz input;
* output period jitter (|interval - period| between timer outputs, p50 / p99)
  at publish_rate_hz 100 and 500, against a plain rclpy timer publisher;
* messages lost;

while a redesign (UM-SI / SNA-SI by default, --redesign to switch) is
requested from the shaper node every second by a separate process.

How each output is matched to its input: a phase drives a pair of Twist
channels with (u, u^2) for u = 1, 2, 3, ..., and the shapers are designed
for 0.001 Hz, so no impulse but the first is due within a phase (UM-SI's
second impulse comes after 53 s). An input u = k arriving after u = j then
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
"""
import argparse
import json
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]
FREQ = 0.001
REDESIGNS = {
    'um_si': [dict(method='um_si', insensitivity=0.5), dict(method='sna_si', insensitivity=0.5,
              negative_amplitude=0.5), dict(method='um_si', insensitivity=0.45),
              dict(method='sna_si', insensitivity=0.5, negative_amplitude=0.25)],
    'ei': [dict(method='ei'), dict(method='zvd'), dict(method='um_zv'), dict(method='um_ei')],
}
CHANNELS = ['linear.x', 'linear.y', 'linear.z', 'angular.x', 'angular.y', 'angular.z']


# ------------------------------------------------------------------ roles
def role_baseline(args):
    """Plain rclpy: a relay and a timer publisher, SingleThreadedExecutor."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from geometry_msgs.msg import Twist
    rclpy.init()
    node = rclpy.create_node('bench_baseline')
    pub = node.create_publisher(Twist, 'relay_out', 10)
    node.create_subscription(Twist, 'relay_in', pub.publish, 10)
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
    """One process for every phase: reads a phase per stdin line, answers on stdout.

    A phase publishes (u, u^2) for u = first.. on one channel pair at a rate;
    the answer is the send times. One long-lived sender keeps process
    start-up and DDS discovery out of the measured phases.
    """
    import rclpy
    from rclpy.duration import Duration
    from geometry_msgs.msg import Twist
    rclpy.init()
    node = rclpy.create_node('bench_sender')
    pubs = {topic: node.create_publisher(Twist, topic, 10) for topic in ('relay_in', 'shaped_in')}
    signal.signal(signal.SIGINT, signal.SIG_DFL)     # stopped between phases: no traceback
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
        target = time.monotonic() + 0.05
        for k in range(phase['first'], phase['first'] + phase['count']):
            delay = target - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -period:
                # This process was descheduled: go on from now rather than send
                # the backlog in a burst no real source makes (and depth 10 drops).
                stalls += 1
                target = time.monotonic()
            target += period
            msg = make_input(phase['pair'], k)
            sent.append(time.time_ns())     # the clock DDS stamps receptions with
            pub.publish(msg)
        time.sleep(0.3)                     # the last outputs reach the receiver
        print(json.dumps({'sent': sent, 'stalls': stalls}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def role_redesigner(args):
    """Ask the shaper node for a new design every second; log the call times."""
    import rclpy
    from rclpy.parameter import Parameter
    from rcl_interfaces.srv import SetParameters
    rclpy.init()
    node = rclpy.create_node('bench_redesigner')
    cli = node.create_client(SetParameters, '/input_shaper/set_parameters')
    cli.wait_for_service(10.0)
    stop = []
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.append(1))
    log, k = [], 0
    while not stop:
        t0 = time.monotonic()
        req = SetParameters.Request()
        design = dict(REDESIGNS[args.redesign][k % 4])
        req.parameters = [Parameter(f'shaper.{key}', value=v).to_parameter_msg()
                          for key, v in design.items()]
        fut = cli.call_async(req)
        while not fut.done() and not stop:
            rclpy.spin_once(node, timeout_sec=0.05)
        if fut.done():
            ok = all(r.successful for r in fut.result().results)
            log.append((time.monotonic() - t0, ok))
        k += 1
        time.sleep(max(0.0, 1.0 - (time.monotonic() - t0)))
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
        for topic, box in self.got.items():
            # DDS's reception time, so the receiver's own queueing is not counted.
            self.node.create_subscription(
                Twist, topic,
                lambda m, info, box=box: box.append((info['received_timestamp'], m)), 100)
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

    def set(self, **values):
        from rclpy.parameter import Parameter
        from rcl_interfaces.srv import SetParameters
        req = SetParameters.Request()
        req.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:      # a node just (re)started may miss the first
            self.params.wait_for_service(10.0)
            fut = self.params.call_async(req)
            answer = time.monotonic() + 2.0
            while not fut.done() and time.monotonic() < answer:
                self.rclpy.spin_once(self.node, timeout_sec=0.05)
            if fut.done():
                assert all(r.successful for r in fut.result().results), fut.result()
                return
        raise RuntimeError('the shaper node does not answer set_parameters')


def pair(p):
    """The two Twist channels of pair `p` (0, 1 or 2)."""
    return 2 * p, 2 * p + 1


def make_input(p, k):
    """The Twist input number `k` on pair `p`: (k, k^2), other channels 0."""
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
    json.dump({'lat_ms': lat, 'lost': lost},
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
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('role', nargs='?', default='main',
                    choices=['main', 'baseline', 'sender', 'redesigner'])
    ap.add_argument('--seconds', type=float, default=6.0, help='per latency phase')
    ap.add_argument('--min-inputs', type=int, default=1200,
                    help='inputs per node and rate at least (longer phases at 100 Hz)')
    ap.add_argument('--redesign', default='um_si', choices=sorted(REDESIGNS),
                    help='um_si: UM-SI/SNA-SI designs; ei: closed-form ones')
    ap.add_argument('--rate', type=float, default=0.0, help='(baseline) timer rate')
    ap.add_argument('--out', help='(redesigner) log file')
    ap.add_argument('--rounds', type=int, default=6, help='relay/shaper alternations per rate')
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

    def start_shaper():
        """A fresh shaper node and a redesigner asking it for a design every second."""
        node = subprocess.Popen(cmd, env=env, cwd=ROOT)
        rx.set(**{'shaper.frequency_hz': FREQ})       # the service answers: the node is up
        log = tmp / f'redesign_{len(redesign_logs)}.json'
        redesign_logs.append(log)
        redesigner = subprocess.Popen([sys.executable, __file__, 'redesigner', '--redesign',
                                       args.redesign, '--out', str(log)], env=env)
        procs.extend([node, redesigner])
        return [node, redesigner]

    load = os.getloadavg()
    try:
        baseline = subprocess.Popen([sys.executable, __file__, 'baseline'], env=env)
        procs.append(baseline)
        rx = Receiver()
        procs.append(rx.start_sender(env))
        shaper = start_shaper()
        rows = []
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
            if time.monotonic() - block_start > 45.0:
                print(f'warning: the {rate} Hz phases took over 45 s; past 53 s the second '
                      'UM-SI impulse falls due and outputs can no longer be matched to inputs',
                      file=sys.stderr)
        stop(shaper)
        rx.pair_state.clear()
        shaper = start_shaper()
        time.sleep(3.0)             # its design worker's start-up (importing scipy) is done
        jit = []
        for p, rate in enumerate((100, 500)):
            rx.set(publish_rate_hz=float(rate))
            base = subprocess.Popen([sys.executable, __file__, 'baseline', '--rate',
                                     str(rate)], env=env)
            procs.append(base)
            time.sleep(1.0)
            rx.got['tick_out'].clear()
            _, lost, got, (t0, t1) = run_phase(rx, 'shaped_in', 'shaped_out', p, 20,
                                               args.seconds, 1, tmp)
            ticks = list(rx.got['tick_out'])
            stop([base])
            # From the first to the last measured input: the sender's sync
            # messages before them would pass for extra timer outputs.
            ticks, got = ([(ns, m) for ns, m in xs if t0 <= ns <= t1] for xs in (ticks, got))
            jit.append((rate, jitter(ticks, rate), jitter(got, rate, p), len(lost)))
    finally:
        stop(procs)
    redesigns = [r for log in redesign_logs if log.exists() for r in json.load(open(log))]

    print(f'\nshaper node vs plain rclpy relay, at least {args.seconds:g} s and '
          f'{args.min_inputs} inputs per node and rate, '
          f'redesign every 1 s: {args.redesign} family at {FREQ} Hz; load average '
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
    for rate, b, s, lost in jit:
        b50, b99 = percentiles(b)
        s50, s99 = percentiles(s)
        print(f'{f"period jitter @ {rate} Hz (ms)":28s} {b50:10.3f} {b99:10.3f} {s50:10.3f} '
              f'{s99:10.3f} {s50 / b50 if b50 else float("nan"):9.2f} '
              f'{s99 / b99 if b99 else float("nan"):9.2f} {lost:9d}')
    print(f'\nraw latencies: {tmp}/latency_*.json')
    print(f'sender: {rx.sender_stalls} stalls of more than one input period '
          '(the schedule then went on from the late send)')
    ok = [d for d, good in redesigns if good]
    if redesigns:
        print(f'\nredesigns: {len(redesigns)} requested, {len(ok)} accepted, '
              f'set_parameters round trip p50 {percentiles(ok)[0] * 1e3:.0f} ms, '
              f'max {max(ok) * 1e3 if ok else float("nan"):.0f} ms')
    return 0


if __name__ == '__main__':
    sys.exit(main())
