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
What the node benchmarks share: process roles, command lines, stopping, statistics.

Run from the repository root with ``test`` on the path, as every benchmark::

    PYTHONPATH=test .venv/bin/python -m benchmarks.bench_shaper_node --quick

Roles, each a process of its own (``python -m benchmarks.harness ROLE``,
:func:`role_command`):

* ``relay``: a plain rclpy relay (``relay_in`` -> ``relay_out``,
  SingleThreadedExecutor, publish in the callback) and, with ``--rate``, a
  plain timer publisher on ``tick_out``;
* ``twin``: the shaper node's structure without its work: a relay on
  ``<name>_in`` -> ``<name>_out`` whose timer (the ``publish_rate_hz``
  parameter, settable as the shaper's) repeats the last input;
* ``sender``: one long-lived publisher of input phases (one JSON phase per
  stdin line, the send times back on stdout), driven by :class:`Receiver`;
* ``redesigner``: asks the shaper node for a design every period;
* ``hog``: a process busy on one core (:class:`Hog` starts it).

:class:`Receiver` is the measuring process's node: it subscribes to the
outputs (DDS reception time, source timestamp and publication sequence
number of each), drives the sender and sets parameters.
"""
import argparse
import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import time

from input_shaper_ros.node_processes import (child_env, cpu_seconds, REPO_ROOT, start_node,
                                             stop_nodes)
from input_shaper_ros.shaper_params import PARAMETERS

__all__ = ['TEST_DIR', 'DEEP', 'NODE_INPUT_DEPTH', 'bench_env', 'role_command', 'start',
           'start_shaper_node', 'stop', 'cpu_seconds', 'rss_kb', 'Hog', 'machine_load',
           'percentiles', 'bootstrap_median', 'publication_gaps', 'pair', 'make_input', 'value',
           'role_redesigner', 'Receiver']

TEST_DIR = pathlib.Path(REPO_ROOT) / 'test'
#: The sender's writers and the receiver's readers: no stall of the bench's
#: own loses a message (a KEEP_LAST writer drops what its reader has not
#: acknowledged; a reader, what its process has not taken).
DEEP = 10000
#: The shaper node's default input_queue_depth: the relays' readers get the same.
NODE_INPUT_DEPTH = next(p.default for p in PARAMETERS if p.name == 'input_queue_depth')
CHANNELS = ['linear.x', 'linear.y', 'linear.z', 'angular.x', 'angular.y', 'angular.z']


# ------------------------------------------------------- processes, commands
def bench_env(domain, log_dir=None):
    """
    Set this process's ROS environment and return the one for its children.

    Local discovery only, ROS_DOMAIN_ID `domain` and ROS_LOG_DIR `log_dir`
    unless set; the children import this checkout and the benchmarks.
    """
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(domain))
    if log_dir is not None:
        os.environ.setdefault('ROS_LOG_DIR', str(log_dir))
    path = [str(TEST_DIR)] + [p for p in [os.environ.get('PYTHONPATH')] if p]
    return child_env(PYTHONPATH=os.pathsep.join(path))


def role_command(module, role, *args):
    """Return the command line that runs `role` of benchmark `module` (``benchmarks.x``)."""
    return [sys.executable, '-m', module, role, *map(str, args)]


def start(cmd, env, **popen):
    """Start a role's `cmd` from the repository root with `env`."""
    return subprocess.Popen(cmd, env=env, cwd=REPO_ROOT, **popen)


def start_shaper_node(env, log, remaps=(), params=()):
    """Start the shaper node, ``-r`` each remap, ``-p`` each parameter; its output in `log`."""
    ros_args = [a for remap in remaps for a in ('-r', remap)]
    ros_args += [a for param in params for a in ('-p', param)]
    return start_node('input_shaper_ros.shaper_node', *ros_args, env=env, log=log)


def stop(procs):
    """SIGINT, as a user's Ctrl-C, the last started first; kill what does not stop in 15 s."""
    stop_nodes(list(reversed(procs)))


def rss_kb(pid):
    """Return the resident set size (VmRSS) of process `pid`, kB."""
    for line in open(f'/proc/{pid}/status'):
        if line.startswith('VmRSS:'):
            return int(line.split()[1])
    raise RuntimeError(f'no VmRSS for pid {pid}')


class Hog:
    """
    A process busy on one core for as long as the ``with`` block runs.

    The benchmarks measure under it, so that their nodes share the other
    core with each other and not with an idle machine's luck.
    """

    def __init__(self, env, enabled=True):
        self.env, self.enabled, self.proc = env, enabled, None

    def __enter__(self):
        if self.enabled:
            self.proc = start(role_command('benchmarks.harness', 'hog'), self.env)
        return self

    def __exit__(self, *exc):
        if self.proc is not None:
            stop([self.proc])

    def cpu_share(self, since_cpu, since_wall):
        """Return the hog's share of one core since (`since_cpu`, `since_wall`)."""
        if self.proc is None:
            return 0.0
        return (cpu_seconds(self.proc.pid) - since_cpu) / (time.monotonic() - since_wall)


def machine_load():
    """Return the 1-minute load average and the CPU count, for the report."""
    return os.getloadavg()[0], os.cpu_count()


# ---------------------------------------------------------------- statistics
def percentiles(xs):
    """(p50, p99) of `xs`; NaNs if empty."""
    import numpy as np
    if len(xs) == 0:
        return float('nan'), float('nan')
    return float(np.percentile(xs, 50)), float(np.percentile(xs, 99))


def bootstrap_median(values, resamples=10000, level=0.95, seed=0):
    """
    Return the median of `values` and its bootstrap interval (percentile method).

    Resamples `values` with replacement `resamples` times (numpy, seeded:
    the same values give the same interval) and returns (median, low, high),
    the interval holding `level` of the resampled medians.
    """
    import numpy as np
    x = np.asarray(values, float)
    if x.size == 0:
        return float('nan'), float('nan'), float('nan')
    rng = np.random.default_rng(seed)
    medians = np.median(x[rng.integers(0, x.size, size=(resamples, x.size))], axis=1)
    tail = 50.0 * (1.0 - level)
    low, high = np.percentile(medians, [tail, 100.0 - tail])
    return float(np.median(x)), float(low), float(high)


def publication_gaps(seq):
    """
    Count the outputs missed by DDS publication sequence number.

    `seq` lists each received sample's number per writer in arrival order;
    None marks a new writer (a restarted process numbers from 1 again).
    """
    return sum(b - a - 1 for a, b in zip(seq, seq[1:]) if None not in (a, b) and b > a + 1)


# ------------------------------------------------------------- Twist inputs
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
    """Channel `channel` (index into CHANNELS) of a Twist."""
    group, attr = CHANNELS[channel].split('.')
    return getattr(getattr(msg, group), attr)


# --------------------------------------------------------------------- roles
def _spin(node):
    import rclpy
    from rclpy.executors import ExternalShutdownException
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def role_relay(args):
    """Plain rclpy: a relay and, at --rate, a timer publisher; SingleThreadedExecutor."""
    import rclpy
    from geometry_msgs.msg import Twist
    rclpy.init()
    node = rclpy.create_node('bench_relay')
    pub = node.create_publisher(Twist, 'relay_out', 10)
    node.create_subscription(Twist, 'relay_in', pub.publish, args.relay_depth)
    tick = node.create_publisher(Twist, 'tick_out', 10)
    if args.rate:
        node.create_timer(1.0 / args.rate, lambda: tick.publish(Twist()))
    _spin(node)


def role_twin(args):
    """
    Run the shaper node's structure without its work: ``<name>_in`` -> ``<name>_out``.

    One publisher; its timer, at the ``publish_rate_hz`` parameter (set as
    the shaper's is, the timer made anew on a change; 0 = none), repeats
    the last input as the shaper's output does between inputs.
    """
    import rclpy
    from geometry_msgs.msg import Twist
    from rcl_interfaces.msg import SetParametersResult
    rclpy.init()
    node = rclpy.create_node(args.name)
    pub = node.create_publisher(Twist, f'{args.name}_out', 10)
    last = [Twist()]
    timer = [None]

    def relay(msg):
        last[0] = msg
        pub.publish(msg)

    def retime(rate):
        if timer[0] is not None:
            node.destroy_timer(timer[0])
            timer[0] = None
        if rate > 0.0:
            timer[0] = node.create_timer(1.0 / rate, lambda: pub.publish(last[0]))

    def on_set(params):
        for p in params:
            if p.name == 'publish_rate_hz':
                retime(float(p.value))
        return SetParametersResult(successful=True)

    node.declare_parameter('publish_rate_hz', float(args.rate))
    node.add_on_set_parameters_callback(on_set)
    retime(float(args.rate))
    node.create_subscription(Twist, f'{args.name}_in', relay, args.relay_depth)
    _spin(node)


def role_hog(args):
    """Busy on one core until SIGINT."""
    try:
        while True:
            pass
    except KeyboardInterrupt:
        pass


def role_sender(args):
    """
    One process for every phase: reads a phase per stdin line, answers on stdout.

    A phase publishes (u, u^2) for u = first.. on one channel pair of
    ``topic`` at a rate; the answer is the send times. One long-lived
    sender keeps process start-up and DDS discovery out of the measured
    phases. --topics names the topics it publishes to.
    """
    import rclpy
    from rclpy.duration import Duration
    from geometry_msgs.msg import Twist
    rclpy.init()
    node = rclpy.create_node('bench_sender')
    pubs = {topic: node.create_publisher(Twist, topic, DEEP) for topic in args.topics.split(',')}
    # SIGINT (stopped between phases) ends the loop and the node is destroyed
    # as usual: a process that just dies leaves its Fast DDS shared-memory
    # port files behind, and a later participant given the same port then
    # stalls about 0.33 s on the stale one.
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


def role_redesigner(args, designs=None, period=None, atomic=False, settle=None):
    """
    Ask the shaper node for a new design every `period` s; log each answer.

    `designs` (default: --designs, a JSON list of {parameter: value} without
    the ``shaper.`` prefix) are taken in turn, `period` (default --period).
    Each request waits for its answer; the next goes out `period` after the
    last one went (at once if the answer took longer). With `atomic` the
    parameters go through ``set_parameters_atomically`` (one design per
    request), else ``set_parameters`` (each parameter on its own). Logs
    (round trip s, accepted, reason, method, sent ns, answered ns) to --out.
    `settle(node)`, if given, is called once the node exists and returns a
    callable ``wait(accepted, stop)`` run after each answer.
    """
    import rclpy
    from rclpy.parameter import Parameter
    from rcl_interfaces.srv import SetParameters, SetParametersAtomically
    designs = designs or json.loads(args.designs)
    period = period or args.period
    rclpy.init()
    node = rclpy.create_node('bench_redesigner')
    srv = SetParametersAtomically if atomic else SetParameters
    cli = node.create_client(srv, '/input_shaper/set_parameters' + ('_atomically' * atomic))
    cli.wait_for_service(10.0)
    wait = settle(node) if settle else None
    stop_ = []
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop_.append(1))
    log, k = [], 0
    while not stop_:
        t0, sent_ns = time.monotonic(), time.time_ns()
        req = srv.Request()
        design = dict(designs[k % len(designs)])
        req.parameters = [Parameter(f'shaper.{key}', value=v).to_parameter_msg()
                          for key, v in design.items()]
        fut = cli.call_async(req)
        while not fut.done() and not stop_:
            rclpy.spin_once(node, timeout_sec=0.05)
        if fut.done():
            results = [fut.result().result] if atomic else fut.result().results
            log.append((time.monotonic() - t0, all(r.successful for r in results),
                        '; '.join(r.reason for r in results if not r.successful),
                        design.get('method', ''), sent_ns, time.time_ns()))
            if wait:
                wait(log[-1][1], stop_)
        k += 1
        time.sleep(max(0.0, period - (time.monotonic() - t0)))
    json.dump(log, open(args.out, 'w'))
    node.destroy_node()
    rclpy.try_shutdown()


# ------------------------------------------------------------------ receiver
class Receiver:
    """
    The measuring node: subscribes to `topics` (Twist), drives the sender, sets parameters.

    For each topic it keeps ``got`` (DDS reception ns, message), ``src``
    (source timestamps) and ``seq`` (publication sequence numbers, None
    where a new writer starts); ``active`` collects ``~/active_shaper``.
    """

    def __init__(self, topics):
        import rclpy
        from geometry_msgs.msg import Twist
        from rclpy.qos import DurabilityPolicy, QoSProfile
        from std_msgs.msg import Float64MultiArray
        self.rclpy = rclpy
        rclpy.init()
        self.node = rclpy.create_node('bench_receiver')
        self.got = {topic: [] for topic in topics}
        self.src = {topic: [] for topic in topics}
        self.seq = {topic: [] for topic in topics}
        for topic, box in self.got.items():
            # DDS's reception time, so the receiver's own queueing is not counted.
            self.node.create_subscription(
                Twist, topic,
                lambda m, info, box=box, src=self.src[topic], seq=self.seq[topic]: (
                    box.append((info['received_timestamp'], m)),
                    src.append(info['source_timestamp']),
                    seq.append(info['publication_sequence_number'])), DEEP)
        self.active = []            # the node's ~/active_shaper messages: (times, amplitudes)
        self.node.create_subscription(
            Float64MultiArray, '/input_shaper/active_shaper',
            lambda m: self.active.append((list(m.data[:len(m.data) // 2]),
                                          list(m.data[len(m.data) // 2:]))),
            QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self._params = {}
        self.pair_state = {}       # (topic, pair) -> (x, y, last input) seen in the output
        self.sender_stalls = 0

    def start_sender(self, env, topics):
        """Start the sender role publishing to `topics`; its process."""
        import queue
        import threading
        self.sender = start(role_command('benchmarks.harness', 'sender', '--topics',
                                         ','.join(topics)), env,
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
                answer = json.loads(self._answers.get_nowait())
                self.sender_stalls += answer['stalls']
                return answer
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

    def wait_for_publisher(self, topic, seconds=30.0):
        """Whether `topic` has a publisher within `seconds`."""
        return self.spin_for(seconds, until=lambda: self.node.count_publishers(topic))

    def set_parameters(self, node='/input_shaper', **values):
        """Set parameters of `node` (each must be accepted); retried while it comes up."""
        from rclpy.parameter import Parameter
        from rcl_interfaces.srv import SetParameters
        if node not in self._params:
            self._params[node] = self.node.create_client(SetParameters,
                                                         f'{node}/set_parameters')
        client = self._params[node]
        req = SetParameters.Request()
        req.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:      # a node just (re)started may miss the first
            client.wait_for_service(10.0)
            fut = client.call_async(req)
            if self.spin_for(2.0, until=fut.done):
                assert all(r.successful for r in fut.result().results), fut.result()
                return
        raise RuntimeError(f'{node} does not answer set_parameters')

    def close(self):
        """Destroy the node and shut rclpy down."""
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def main():
    """Run one role: ``python -m benchmarks.harness ROLE [options]``."""
    ap = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    ap.add_argument('role', choices=['relay', 'twin', 'sender', 'redesigner', 'hog'])
    ap.add_argument('--rate', type=float, default=0.0,
                    help='(relay) timer rate; (twin) publish_rate_hz at start')
    ap.add_argument('--name', default='twin', help="(twin) node name, its topics' prefix")
    ap.add_argument('--relay-depth', type=int, default=NODE_INPUT_DEPTH,
                    help="(relay, twin) the input reader's depth")
    ap.add_argument('--topics', default='relay_in', help='(sender) comma-separated')
    ap.add_argument('--designs', default='[]', help='(redesigner) JSON list of designs')
    ap.add_argument('--period', type=float, default=1.0, help='(redesigner) seconds')
    ap.add_argument('--out', help='(redesigner) log file')
    args = ap.parse_args()
    return {'relay': role_relay, 'twin': role_twin, 'sender': role_sender,
            'redesigner': role_redesigner, 'hog': role_hog}[args.role](args)


if __name__ == '__main__':
    sys.exit(main())
