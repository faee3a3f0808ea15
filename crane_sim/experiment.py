"""``crane-experiment``: the paper's bridge-crane experiment (Section VII) in simulation.

For each cable length, trial and shaper, the crane makes one move from rest
(a velocity step of the bridge, shaped live by the ``input_shaper`` node)
and the camera tracker measures the residual swing after the shaped command
has ended. Measured vibration is the residual swing amplitude in percent of
the unshaped move's at the same length (mean of the unshaped trials), next
to the theoretical V of the shaper at that length's frequency.

Everything is on topics, in separate processes, under simulated time::

    experiment --cmd_vel--> input_shaper --cmd_vel_shaped--> crane_sim
    crane_sim --camera/image_raw, joint_states (hoist)--> payload_tracker
    payload_tracker --payload/position--> experiment
    crane_sim --/clock--> all;  experiment --sim/schedule--> crane_sim

The crane steps time only as the experiment schedules it, ticking the clock
at the exact impulse times (read from the shaper's ``~/active_shaper``) and
waiting there for the shaper's new output (see :mod:`crane_sim.simclock`).
Between runs the shaper is retuned through its ``set_parameters`` service,
and the crane is put back at rest with its ``~/reset`` service.

The first half of this module is the pure core (specs, timeline, theory,
residual fit, aggregation, plotting), testable without ROS.
"""
from dataclasses import dataclass
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

from input_shaper_ros.design_cli import OneLineParser
from input_shaper_ros.shaper_params import request_from_values
from input_shaper_ros.shapers import ShaperDesignError, design, design_shaper
from input_shaper_ros.vibration import residual_vibration, sensitivity_curve

from .dynamics import GRAVITY, natural_frequency_hz

__all__ = ['DESIGN_FREQUENCY_HZ', 'PAPER_SHAPERS', 'PAPER_LENGTHS', 'ShaperSpec',
           'parse_spec', 'MovePlan', 'plan_move', 'theoretical_vibration',
           'measure_residual', 'aggregate', 'plot_results', 'Rig', 'run_experiment', 'main']

#: The paper's design point: 0.74 Hz, zero damping (L ~ 0.454 m).
DESIGN_FREQUENCY_HZ = 0.74

#: The eight shapers of the paper's figures 12-17 (SI family at I(5 %) = 0.5).
PAPER_SHAPERS = ('um_zv', 'um_zvd', 'um_ei', 'um_2hump_ei', 'um_si',
                 'sna_si:negative_amplitude=0.25,insensitivity=0.5',
                 'sna_si:negative_amplitude=0.5,insensitivity=0.5',
                 'sna_si:negative_amplitude=0.75,insensitivity=0.5')

#: Ten cable lengths over the paper's 0.38-1.57 m.
PAPER_LENGTHS = tuple(float(x) for x in np.round(np.linspace(0.38, 1.57, 10), 3))

#: Bridge velocity of every move, m/s: a 3-5 deg unshaped swing, linear range.
MOVE_VELOCITY = 0.15

_SPEC_KEYS = {'frequency_hz': float, 'damping_ratio': float, 'vtol': float,
              'insensitivity': float, 'negative_amplitude': float, 'band': None}


class ExperimentError(ValueError):
    """A bad request or a failed run; the message is one line."""


# ----------------------------------------------------------------------------
# Pure core
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class ShaperSpec:
    """A shaper as given on the command line, and its design."""

    text: str
    method: str
    params: dict
    shaper: object

    def node_parameters(self):
        """``shaper.*`` parameters for the shaper node (defaults for the rest)."""
        # Every design parameter is sent, so nothing is left over from the last spec
        # (insensitivity 0 = the method's own, as in the node).
        p = {'shaper.method': self.method,
             'shaper.frequency_hz': float(self.params.get('frequency_hz', DESIGN_FREQUENCY_HZ)),
             'shaper.damping_ratio': float(self.params.get('damping_ratio', 0.0)),
             'shaper.vtol': float(self.params.get('vtol', 0.05)),
             'shaper.negative_amplitude': float(self.params.get('negative_amplitude', 0.5))}
        p['shaper.insensitivity'] = float(self.params.get('insensitivity', 0.0))
        # An empty band means none (insensitivity applies).
        p['shaper.band'] = [float(b) for b in self.params.get('band', ())]
        return p


def parse_spec(text):
    """Parse ``method[:key=value,...]`` and design it (0.74 Hz, zero damping by default).

    ``band`` takes two values separated by ``/``: ``si:band=0.7/1.4``.
    Raises :class:`ExperimentError` with a one-line reason.
    """
    if not isinstance(text, str) or not text.strip():
        raise ExperimentError('empty shaper spec')
    method, _, rest = text.strip().partition(':')
    params = {}
    for item in filter(None, (s.strip() for s in rest.split(','))):
        key, eq, value = item.partition('=')
        key = key.strip().replace('-', '_')
        if not eq or key not in _SPEC_KEYS:
            raise ExperimentError(f"bad item '{item}' in shaper spec '{text}'; use key=value "
                                  f"with key one of {', '.join(_SPEC_KEYS)}")
        try:
            if key == 'band':
                params[key] = tuple(float(v) for v in value.split('/'))
            else:
                params[key] = float(value)
        except ValueError:
            raise ExperimentError(f"bad value '{value}' for {key} in shaper spec '{text}'") \
                from None
    design = dict(params)
    design.setdefault('frequency_hz', DESIGN_FREQUENCY_HZ)
    try:
        shaper = design_shaper(method, **design)
    except ShaperDesignError as exc:
        raise ExperimentError(f"shaper spec '{text}': {exc}") from None
    except TypeError as exc:
        raise ExperimentError(f"shaper spec '{text}': {exc}") from None
    return ShaperSpec(text.strip(), shaper.method, params, shaper)


@dataclass(frozen=True)
class MovePlan:
    """Timeline of one move, seconds from the step's arrival at the shaper."""

    duration: float          # last impulse
    settle: float            # servo settling after the last impulse
    window: float            # residual-swing fit window

    @property
    def measure_start(self):
        return self.duration + self.settle

    @property
    def measure_end(self):
        return self.measure_start + self.window


def plan_move(shaper_duration, length, periods=1.5, settle=0.4, g=GRAVITY):
    """The move's timeline: shaped command, servo settling, `periods` swing periods."""
    period = 1.0 / natural_frequency_hz(length, g)
    return MovePlan(float(shaper_duration), float(settle), float(periods * period))


def theoretical_vibration(shaper, length, design_frequency_hz=DESIGN_FREQUENCY_HZ, g=GRAVITY):
    """(normalized frequency, V in percent) of `shaper` on a pendulum of `length`."""
    f = natural_frequency_hz(length, g)
    # The simulated crane is undamped, as the paper's design assumes.
    v = residual_vibration(shaper.amplitudes, shaper.times, 2.0 * math.pi * f, 0.0)
    return f / design_frequency_hz, 100.0 * float(v)


def measure_residual(times, x, y, start, end):
    """Residual swing amplitude (m) from tracker samples in [start, end].

    A sinusoid (frequency fitted too: camera data only) with an offset, per
    axis, by :func:`crane_sim.tracker.residual_amplitude`; returns the peak
    displacement (the fitted ellipse's semi-major axis).
    """
    from .tracker import residual_amplitude
    fit = residual_amplitude(times, x, y, start_time=start, end_time=end,
                             f_range_hz=(0.2, 2.0))
    return fit.amplitude, fit


def aggregate(rows):
    """Group rows by (shaper, length): mean, min, max of measured vibration."""
    groups = {}
    for r in rows:
        groups.setdefault((r['shaper'], r['length_m']), []).append(r)
    out = []
    for (shaper, length), rs in groups.items():
        m = np.array([r['measured_vibration'] for r in rs])
        out.append({'shaper': shaper, 'method': rs[0]['method'], 'length_m': length,
                    'normalized_frequency': rs[0]['normalized_frequency'],
                    'theoretical_vibration': rs[0]['theoretical_vibration'],
                    'mean': float(m.mean()), 'min': float(m.min()), 'max': float(m.max()),
                    'trials': len(rs)})
    return out


def max_deviation(rows):
    """{shaper: max |measured - theoretical|} in percentage points."""
    dev = {}
    for r in rows:
        d = abs(r['measured_vibration'] - r['theoretical_vibration'])
        dev[r['shaper']] = max(dev.get(r['shaper'], 0.0), d)
    return dev


def plot_results(rows, specs, path, design_frequency_hz=DESIGN_FREQUENCY_HZ):
    """Measured points (mean, min/max bars) over theoretical curves, a panel per shaper."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    agg = aggregate(rows)
    n = len(specs)
    cols = 2 if n > 1 else 1
    nrows = math.ceil(n / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(6.0 * cols, 3.6 * nrows), squeeze=False)
    nf = np.linspace(0.4, 1.6, 400)
    for ax, spec in zip(axes.ravel(), specs):
        v = 100.0 * sensitivity_curve(spec.shaper.amplitudes, spec.shaper.times,
                                      design_frequency_hz, nf)
        ax.plot(nf, v, 'k-', lw=1.2, label='theory')
        pts = sorted((a for a in agg if a['shaper'] == spec.text),
                     key=lambda a: a['normalized_frequency'])
        if pts:
            x = np.array([a['normalized_frequency'] for a in pts])
            m = np.array([a['mean'] for a in pts])
            lo = m - np.array([a['min'] for a in pts])
            hi = np.array([a['max'] for a in pts]) - m
            ax.errorbar(x, m, yerr=[lo, hi], fmt='o', color='tab:red', ms=4, capsize=3,
                        label='simulated crane (camera)')
        ax.axhline(5.0, color='0.5', ls='--', lw=0.8, label='$V_{tol}$ = 5 %')
        ax.set_title(spec.text, fontsize=10)
        ax.set_xlabel('normalized frequency $\\omega / \\omega_m$')
        ax.set_ylabel('residual vibration (%)')
        ax.set_xlim(nf[0], nf[-1])
        ax.set_ylim(0, max(30.0, float(v.max()) * 1.05 if v.max() < 60 else 60.0))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc='upper center')
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ----------------------------------------------------------------------------
# The ROS rig
# ----------------------------------------------------------------------------
_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _child_env():
    """Environment of the node processes: ours (LD_LIBRARY_PATH kept), package importable."""
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env['PYTHONPATH'] = _ROOT + (os.pathsep + env['PYTHONPATH'] if env.get('PYTHONPATH') else '')
    return env


class Rig:
    """Shaper node, crane (with camera) and tracker as processes, driven from here.

    Parameters
    ----------
    namespace : str
        Namespace of every node and topic (and of the clock), so that several
        rigs can share a ROS domain.
    camera_rate_hz : float
        Frames per second of simulated time.
    shaper_command : list of str or None
        Command line of the shaper node (``--ros-args`` are appended);
        default runs ``input_shaper_ros.shaper_node`` with this interpreter.
    log : callable
        Progress messages (stderr by default).
    chunk_frames : int
        Frames per measurement chunk (flow control: at most two chunks are in
        flight, well inside the camera publisher's reliable history of 200).
    record_truth : bool
        Also record ``joint_states`` (ground truth) and ``payload/swing``.
    camera_seed : int
        Seed of the camera noise (the sweep is repeatable).
    """

    def __init__(self, namespace=None, camera_rate_hz=30.0, shaper_command=None,
                 velocity=MOVE_VELOCITY, log=None, startup_timeout=30.0, chunk_frames=60,
                 record_truth=False, camera_seed=1):
        self.ns = namespace or f'/crane_experiment_{os.getpid()}'
        self.camera_rate_hz = float(camera_rate_hz)
        self.velocity = float(velocity)
        self.log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
        self.shaper_command = shaper_command or [sys.executable, '-m',
                                                 'input_shaper_ros.shaper_node']
        self.startup_timeout = startup_timeout
        self.chunk_frames = int(chunk_frames)
        self.record_truth = bool(record_truth)
        self.camera_seed = int(camera_seed)
        self.procs = []
        self.node = None
        self.level = 0.0          # bridge velocity command held now
        self._crane_set = {}      # crane parameters as last set
        self.frames_tracked = 0

    # ------------------------------------------------------------ lifecycle
    def _ros_args(self, *params):
        args = ['--ros-args', '-r', f'__ns:={self.ns}', '-r', f'/clock:={self.ns}/clock',
                '--log-level', 'warn']
        for p in params:
            args += ['-p', p]
        return args

    def start(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.parameter import Parameter
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from geometry_msgs.msg import PointStamped, Twist
        from rcl_interfaces.srv import SetParameters
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64MultiArray
        from std_srvs.srv import Trigger

        env = _child_env()
        devnull = subprocess.DEVNULL
        crane = [sys.executable, '-m', 'crane_sim.crane_node'] + self._ros_args(
            'publish_clock:=true', 'use_sim_time:=false', 'clock_rate_hz:=5.0',
            f'camera_rate_hz:={self.camera_rate_hz}',
            f'joint_state_rate_hz:={self.camera_rate_hz}', f'camera_seed:={self.camera_seed}',
            'max_step_s:=0.005', 'event_timeout_s:=1.0') + \
            ['-r', 'cmd_vel:=cmd_vel_shaped']
        tracker = [sys.executable, '-m', 'crane_sim.tracker_node'] + self._ros_args(
            'use_sim_time:=true')
        shaper = list(self.shaper_command) + self._ros_args(
            'use_sim_time:=true', 'publish_rate_hz:=1000.0', 'input_timeout_s:=1000.0',
            # retunes happen with the velocity held between runs; the crane samples the
            # command at impulse times only, so no smooth travel pulse may be added
            'keep_travel:=false')
        for cmd in (crane, tracker, shaper):
            self.procs.append(subprocess.Popen(cmd, env=env, cwd=_ROOT, stdin=devnull,
                                               stdout=devnull, stderr=None))

        if not rclpy.ok():
            rclpy.init(args=['--ros-args', '-r', f'/clock:={self.ns}/clock'])
            self._owns_rclpy = True
        else:
            self._owns_rclpy = False
        self._Parameter, self._Twist, self._F64 = Parameter, Twist, Float64MultiArray
        self._SetParameters, self._Trigger = SetParameters, Trigger
        node = Node('crane_experiment', namespace=self.ns,
                    parameter_overrides=[Parameter('use_sim_time', value=True)],
                    cli_args=['--ros-args', '-r', f'/clock:={self.ns}/clock'])
        self.node = node
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(node)
        self.t_clock = None
        self.shaped = []          # (wall arrival, (x, y, z)) of cmd_vel_shaped
        self._shaped_at_clock = -1
        self.samples = []         # (stamp s, x, y) from payload/position
        self.truth = []           # (stamp s, hoist m, swing_x, swing_y) if record_truth
        self.swings = []          # (stamp s, swing_x, swing_y, distance) if record_truth
        self.active = None        # (times, amplitudes) of the shaper node
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(Clock, 'clock', self._on_clock, 10)
        node.create_subscription(Twist, 'cmd_vel_shaped', self._on_shaped, 100)
        node.create_subscription(PointStamped, 'payload/position', self._on_position, reliable)
        if self.record_truth:
            from geometry_msgs.msg import Vector3Stamped
            from sensor_msgs.msg import JointState
            node.create_subscription(JointState, 'joint_states', self._on_truth, reliable)
            node.create_subscription(Vector3Stamped, 'payload/swing', self._on_swing, reliable)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(Float64MultiArray, 'input_shaper/active_shaper',
                                 self._on_active, latched)
        self.cmd_pub = node.create_publisher(Twist, 'cmd_vel', 10)
        self.sched_pub = node.create_publisher(Float64MultiArray, 'sim/schedule', 10)
        self.shaper_params = node.create_client(SetParameters, 'input_shaper/set_parameters')
        self.crane_params = node.create_client(SetParameters, 'crane_sim/set_parameters')
        self.crane_reset = node.create_client(Trigger, 'crane_sim/reset')
        deadline = time.monotonic() + self.startup_timeout
        for client in (self.shaper_params, self.crane_params, self.crane_reset):
            while not client.service_is_ready():
                self._check_procs()
                if time.monotonic() > deadline:
                    raise ExperimentError(f'timed out waiting for {client.srv_name}')
                self.executor.spin_once(timeout_sec=0.05)
        self._wait(lambda: (node.count_publishers('payload/position') > 0
                            and node.count_subscribers('camera/image_raw') > 0
                            and node.count_subscribers('cmd_vel') > 0
                            and node.count_publishers('cmd_vel_shaped') > 0),
                   'the tracker and shaper topics', self.startup_timeout)
        # The crane free-runs until its first schedule; hold it at its next tick.
        self._wait(lambda: self.t_clock is not None, 'the sim clock', self.startup_timeout)
        self.schedule(self.t_clock + 0.05)
        self._wait(lambda: self.active is not None, 'the shaper\'s active_shaper',
                   self.startup_timeout)
        self.run_to_end()
        self._probe_camera_path(time.monotonic() + self.startup_timeout)
        return self

    def _probe_camera_path(self, deadline):
        """Run the camera until a frame comes back tracked: crane -> tracker -> us matched.

        Graph discovery seen from this node says nothing of whether the crane's
        image writer has matched the tracker's reader (or the tracker's writer
        ours); frames sent before that are lost, so measure only once one came through.
        """
        while True:
            t0 = self.t_clock
            n0 = len(self.samples)
            self.run_observed(t0, t0 + 3.0 / self.camera_rate_hz)     # three frames
            if len(self.samples) > n0:
                del self.samples[:]
                self.frames_tracked = 0
                return
            self._check_procs()
            if time.monotonic() > deadline:
                raise ExperimentError('timed out waiting for the first tracked camera frame')

    def cpu_seconds(self):
        """CPU time (user + system, s) used so far by each node process and by this one."""
        out = {}
        tick = os.sysconf('SC_CLK_TCK') if hasattr(os, 'sysconf') else 100
        for name, p in zip(('crane_sim', 'payload_tracker', 'input_shaper'), self.procs):
            try:
                with open(f'/proc/{p.pid}/stat') as f:
                    fields = f.read().rsplit(')', 1)[1].split()
                out[name] = (int(fields[11]) + int(fields[12])) / tick
            except (OSError, IndexError, ValueError):
                out[name] = float('nan')
        t = os.times()
        out['experiment'] = t.user + t.system
        return out

    def close(self):
        import rclpy
        if self.node is not None:
            self.node.destroy_node()
            self.node = None
            if self._owns_rclpy:
                rclpy.try_shutdown()
        for p in self.procs:
            if p.poll() is None:
                p.terminate()
        for p in self.procs:
            try:
                p.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        self.procs = []

    def __enter__(self):
        try:
            return self.start()
        except BaseException:
            self.close()
            raise

    def __exit__(self, *exc):
        self.close()

    # ------------------------------------------------------------ callbacks
    def _on_clock(self, msg):
        self.t_clock = msg.clock.sec + msg.clock.nanosec * 1e-9
        self._shaped_at_clock = len(self.shaped)   # answers to this tick come after

    def _on_shaped(self, msg):
        self.shaped.append((time.monotonic(), (msg.linear.x, msg.linear.y, msg.linear.z)))

    def _on_position(self, msg):
        st = msg.header.stamp
        self.samples.append((st.sec + st.nanosec * 1e-9, msg.point.x, msg.point.y))
        self.frames_tracked += 1

    def _on_truth(self, msg):
        st = msg.header.stamp
        pos = dict(zip(msg.name, msg.position))
        self.truth.append((st.sec + st.nanosec * 1e-9, pos['hoist'], pos['payload_swing_x'],
                           pos['payload_swing_y']))

    def _on_swing(self, msg):
        st, v = msg.header.stamp, msg.vector
        self.swings.append((st.sec + st.nanosec * 1e-9, v.x, v.y, v.z))

    def _on_active(self, msg):
        data = list(msg.data)
        n = len(data) // 2
        self.active = (np.array(data[:n]), np.array(data[n:]))

    # -------------------------------------------------------------- helpers
    def _check_procs(self):
        for p in self.procs:
            if p.poll() is not None:
                raise ExperimentError(f"'{' '.join(p.args[:3])}' exited with status {p.returncode}")

    def _wait(self, cond, what, timeout=10.0):
        deadline = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > deadline:
                self._check_procs()
                raise ExperimentError(f'timed out waiting for {what}')
            self.executor.spin_once(timeout_sec=0.01)

    def _call(self, client, request, what, timeout=10.0):
        future = client.call_async(request)
        self._wait(future.done, what, timeout)
        return future.result()

    def set_parameters(self, client, values, what, timeout=60.0):
        req = self._SetParameters.Request()
        P = self._Parameter
        req.parameters = [(P(k, P.Type.DOUBLE_ARRAY, v) if isinstance(v, list)
                           else P(k, value=v)).to_parameter_msg() for k, v in values.items()]
        res = self._call(client, req, what, timeout)   # a design may take a while
        bad = [r.reason for r in res.results if not r.successful]
        if bad:
            raise ExperimentError(f'{what} refused: {bad[0]}')

    def schedule(self, run_until, camera_from=math.inf, events=()):
        self._run_until = float(run_until)
        msg = self._F64()
        msg.data = [float(run_until), float(camera_from)] + [float(e) for e in events]
        self.sched_pub.publish(msg)

    def run_to_end(self, timeout=60.0, answer=True):
        """Wait until the crane has ticked the schedule's last tick (and the shaper answered)."""
        target = self._run_until
        self._wait(lambda: self.t_clock is not None and self.t_clock >= target - 1e-6,
                   f'sim time {target:.3f} s', timeout)
        if not answer:
            return
        # The shaper's timer answers the last tick: after that it surely stamps
        # a new input with this time (bounded: it may have nothing due).
        deadline = time.monotonic() + 0.5
        while len(self.shaped) <= self._shaped_at_clock and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.005)
        # ... and a short quiet spell, so a late answer to an older tick was not it.
        quiet = time.monotonic() + 0.005
        while time.monotonic() < quiet:
            self.executor.spin_once(timeout_sec=0.002)

    def command(self, vx, expect):
        """Publish a bridge velocity step; wait for the shaper's pass-through, `expect`."""
        n0 = len(self.shaped)
        msg = self._Twist()
        msg.linear.x = float(vx)
        self.cmd_pub.publish(msg)
        self._wait(lambda: any(abs(m[1][0] - expect) < 1e-9 for m in self.shaped[n0:]),
                   'the shaper\'s pass-through output')

    def configure(self, shaper_params, length, seed=None):
        """Retune the shaper (if `shaper_params`), set the crane's length (and seed), reset it.

        Crane parameters are sent only when they change: trials at one length
        differ by the camera noise, whose stream runs on from move to move.
        """
        if shaper_params:
            # The node designs each parameter of a set in turn and publishes
            # each result; the schedule needs the final one, whenever it comes.
            expected = design(request_from_values(shaper_params)).times
            self.set_parameters(self.shaper_params, shaper_params, 'shaper retune')
            self._wait(lambda: self.active is not None and len(self.active[0]) == len(expected)
                       and np.allclose(self.active[0], expected, rtol=0.0, atol=1e-9),
                       'the retuned shaper on ~/active_shaper', 30.0)
        crane = {'cable_length_m': float(length)}
        if seed is not None:
            crane['camera_seed'] = int(seed)
        if crane != {k: self._crane_set.get(k) for k in crane}:
            self.set_parameters(self.crane_params, crane, 'crane settings')
            self._crane_set.update(crane)
        res = self._call(self.crane_reset, self._Trigger.Request(), 'crane reset')
        if not res.success:
            raise ExperimentError(f'crane reset failed: {res.message}')
        del self.shaped[:]
        self._shaped_at_clock = -1      # (the last answer was already seen)

    def move(self, length, periods=1.5, whole=False):
        """One move with the active shaper; returns (residual swing m, fit, samples).

        The camera runs over the fit window only, or from the step on if `whole`.

        Moves alternate between starting (0 -> v) and stopping (v -> 0) the
        bridge: after a reset the payload is at rest relative to the coasting
        trolley, so a stop is a start mirrored (the servo is linear) and no
        unobserved return move is needed.
        """
        times, amps = self.active
        t0 = self.t_clock
        plan = plan_move(times[-1], length, periods)
        old, new = self.level, (0.0 if self.level else self.velocity)
        self.command(new, old + amps[0] * (new - old))
        self.level = new
        # t0 itself is a barrier: the crane starts only once it holds the pass-through.
        events = [t0 + ti for ti in times]
        self.samples = []
        start, end = t0 + plan.measure_start, t0 + plan.measure_end
        self.run_observed(t0, end, camera_from=t0 if whole else start, events=events)
        data = np.array(self.samples) if self.samples else np.zeros((0, 3))
        expected = int(plan.window * self.camera_rate_hz)
        if len(data) < 0.8 * expected:
            raise ExperimentError(f'the tracker gave {len(data)} of ~{expected} frames')
        amp, fit = measure_residual(data[:, 0], data[:, 1], data[:, 2], start, end)
        # Let the shaper see the last tick before the next input (it stamps it so).
        self.run_to_end(answer=True)
        return amp, fit, len(data)

    def run_observed(self, start, end, camera_from=None, events=()):
        """Run the sim from `start` to `end`, camera on from `camera_from`, all frames tracked."""
        camera_from = start if camera_from is None else camera_from
        # Chunks of frames with one chunk in flight: flow control, so frames
        # never outrun the camera publisher's reliable history (200) while the
        # tracker catches up; it then loses none.
        step = self.chunk_frames / self.camera_rate_hz
        ends = list(np.arange(camera_from + step, end - 1e-9, step)) + [end]
        prev = -math.inf
        for k, t in enumerate(ends):
            # Each event once: the first chunk also takes the barrier at `start`.
            self.schedule(t, camera_from=camera_from,
                          events=[e for e in events if prev < e <= t])
            prev = t
            self.run_to_end(answer=False)
            if k > 0 and ends[k - 1] >= camera_from:
                self._wait_frames(ends[k - 1])
        self._wait_frames(end)

    def drive(self, vx=0.0, hoist_rate=0.0, duration=1.0):
        """Command (bridge, hoist) velocities through the shaper and run `duration` s observed."""
        n0 = len(self.shaped)
        msg = self._Twist()
        msg.linear.x, msg.linear.z = float(vx), float(hoist_rate)
        self.cmd_pub.publish(msg)
        self._wait(lambda: len(self.shaped) > n0, "the shaper's output")
        self.level = float(vx)
        t0 = self.t_clock
        times = self.active[0]
        self.run_observed(t0, t0 + duration, events=[t0 + ti for ti in times])
        self.run_to_end(answer=True)

    def _wait_frames(self, until, timeout=1.0):
        """Until the tracker has reported the last frame at or before sim time `until`.

        Bounded, as it may miss a frame: gives up after `timeout` s in which no
        frame came, however long a loaded machine keeps it catching up.
        """
        rate = self.camera_rate_hz
        last_frame = math.floor(until * rate + 1e-6) / rate
        deadline, seen = time.monotonic() + timeout, len(self.samples)
        while (not self.samples or self.samples[-1][0] < last_frame - 1e-6) \
                and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.005)
            if len(self.samples) > seen:
                deadline, seen = time.monotonic() + timeout, len(self.samples)


# Near-identity design for the unshaped references: a ZV shaper at 50 Hz has
# its two half impulses 10 ms apart, which changes a 0.4-0.8 Hz swing by
# under 0.04 % (cos(pi f 0.01)), while keeping the same shaper node in the loop.
UNSHAPED_PARAMETERS = {'shaper.method': 'zv', 'shaper.frequency_hz': 50.0,
                       'shaper.damping_ratio': 0.0}


def run_experiment(specs, lengths, trials=3, rig=None, log=None, progress=True):
    """Run the sweep on `rig` (a started :class:`Rig`); return the JSON rows."""
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    total = len(lengths) * trials * (len(specs) + 1)
    done = 0
    wall0 = time.monotonic()
    rows = []
    # Retuning designs a shaper (up to ~1 s for the robust ones), so each
    # shaper is set once for all its lengths and trials; the crane's length
    # and camera seed change with a reset, which is cheap.
    ref = {}
    for length in lengths:
        amps = []
        for trial in range(trials):
            rig.configure(UNSHAPED_PARAMETERS if not amps and length == lengths[0] else None,
                          length)
            amps.append(rig.move(length)[0])
            done += 1
        ref[length] = float(np.mean(amps))
    if progress:
        log(f'crane-experiment: {done}/{total} moves (unshaped references) done, '
            f'{time.monotonic() - wall0:.0f} s elapsed')
    for spec in specs:
        first = True
        for length in lengths:
            nf, v_theory = theoretical_vibration(spec.shaper, length)
            for trial in range(trials):
                rig.configure(spec.node_parameters() if first else None, length)
                first = False
                amp = rig.move(length)[0]
                rows.append({'shaper': spec.text, 'method': spec.method,
                             'length_m': float(length), 'trial': trial + 1,
                             'normalized_frequency': float(nf),
                             'measured_vibration': 100.0 * amp / ref[length],
                             'theoretical_vibration': float(v_theory),
                             'residual_swing_mm': 1000.0 * amp,
                             'unshaped_swing_mm': 1000.0 * ref[length]})
                done += 1
        if progress:
            el = time.monotonic() - wall0
            log(f'crane-experiment: {done}/{total} moves, {spec.text} done, '
                f'{el:.0f} s elapsed, ~{el / done * (total - done):.0f} s left')
    return rows


def _parser():
    ap = OneLineParser(
        prog='crane-experiment',
        description="Reproduce the paper's bridge-crane experiment in simulation: residual "
                    'swing measured by the camera tracker, percent of the unshaped move.')
    ap.add_argument('--shaper', action='append', required=True, metavar='SPEC',
                    help="method[:key=value,...], e.g. um_zv or "
                         "'sna_si:negative_amplitude=0.25,insensitivity=0.5'")
    ap.add_argument('--lengths', nargs='+', type=float, required=True, metavar='L',
                    help='cable lengths, m (the paper: 0.38 to 1.57)')
    ap.add_argument('--trials', type=int, default=3, help='trials per point (default 3)')
    ap.add_argument('--json', action='store_true', help='print the rows as a JSON array')
    ap.add_argument('--plot', metavar='FILE.png', help='write measured-vs-theory figure')
    ap.add_argument('--moves', type=int, default=1, metavar='N',
                    help='moves in a row at each length and trial (default 1)')
    ap.add_argument('--auto-tune', action='store_true',
                    help='run shaper_tuner: the shaper starts as designed and is retuned '
                         'from the swing identified after each move')
    ap.add_argument('--hoist', type=float, metavar='TO',
                    help='each move hoists the cable from the length to TO m while it travels; '
                         'the residual is measured at TO')
    return ap


def main(argv=None):
    """Entry point; bad input gives a one-line error and exit status 2."""
    ap = _parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        specs = [parse_spec(s) for s in args.shaper]
        if args.trials < 1:
            raise ExperimentError(f'--trials must be >= 1, got {args.trials}')
        for length in args.lengths:
            if not (math.isfinite(length) and 0.2 <= length <= 2.0):
                raise ExperimentError(f'cable length {length:g} m is outside 0.2-2.0 m')
        if args.plot and not args.plot.lower().endswith('.png'):
            raise ExperimentError(f'--plot needs a .png file name, got {args.plot}')
        if args.moves < 1:
            raise ExperimentError(f'--moves must be >= 1, got {args.moves}')
        if args.hoist is not None and not (math.isfinite(args.hoist)
                                           and 0.2 <= args.hoist <= 2.0):
            raise ExperimentError(f'--hoist length {args.hoist:g} m is outside 0.2-2.0 m')
    except ExperimentError as exc:
        print(f'crane-experiment: error: {exc}', file=sys.stderr)
        return 2
    session = args.auto_tune or args.moves > 1 or args.hoist is not None
    try:
        with Rig() as rig:
            if session:     # moves in a row, the tuner, hoisting: crane_sim.tuning_session
                from .tuning_session import run_session
                rows = run_session(rig, [(s, args.auto_tune) for s in specs], args.lengths,
                                   args.moves, args.trials, args.hoist)
            else:
                rows = run_experiment(specs, args.lengths, args.trials, rig)
    except ExperimentError as exc:
        print(f'crane-experiment: error: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print('crane-experiment: interrupted', file=sys.stderr)
        return 130
    if session:
        from .tuning_session import plot_session, print_session
        if args.plot:
            plot_session(rows, args.plot)
        if args.json:
            print(json.dumps(rows, indent=1))
        else:
            print_session(rows)
        return 0
    if args.plot:
        plot_results(rows, specs, args.plot)
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        print(f"{'shaper':<48} {'L (m)':>6} {'w/wm':>5} {'meas %':>7} {'theory %':>8}")
        for a in sorted(aggregate(rows), key=lambda a: (a['shaper'], a['length_m'])):
            print(f"{a['shaper']:<48} {a['length_m']:6.3f} {a['normalized_frequency']:5.2f} "
                  f"{a['mean']:7.2f} {a['theoretical_vibration']:8.2f}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
