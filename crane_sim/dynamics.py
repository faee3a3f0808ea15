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
Bridge-crane dynamics: velocity-servoed bridge and trolley, hoist, swinging payload.

No ROS here; :mod:`crane_sim.crane_node` is the adapter.

Model
-----
* **Axes.** Bridge (world x) and trolley (world y) are each a velocity servo,
  a PI loop on velocity acting on a stiff drive (the paper's PLC-driven
  servo motors)::

      a = clip(Kp (v_ref - v) + Ki * integral(v_ref - v), +-accel_limit)
      v_ref = clip(command, +-velocity_limit)

  with ``Kp = 2 zeta_s w_s`` and ``Ki = w_s**2`` (closed-loop poles at
  ``w_s = 2 pi servo_bandwidth_hz`` with damping ``zeta_s``). The payload's
  reaction on the drive is not modelled: the drives are stiff, as on the
  paper's rig. While neither limit is reached the axis is a *linear* system,
  so the residual swing of a shaped move over that of the unshaped move is
  exactly the impulse sequence's V (eqs. (1)-(3) of the paper), whatever the
  servo's own response. The defaults (2 Hz, zeta_s = 1, 10 m/s^2, 0.5 m/s)
  keep the experiment's 0.15 m/s moves well inside the limits, also for
  unity-magnitude shapers, whose +-1 impulses reverse the reference at full
  step size. :attr:`CraneState.limit_hits` counts the steps where a limit
  was active, so a caller can check the move stayed linear.
* **Hoist.** The cable length follows a rate command through a first-order
  lag with an acceleration limit, and stops at ``length_min`` / ``length_max``.
* **Payload.** A point mass on a massless cable from the suspension point:
  a spherical pendulum, full nonlinear equations with variable length,
  driven by the suspension point's acceleration. Angles are the Cardan
  swing angles of :mod:`crane_sim.camera` (z down)::

      n = (sin sx cos sy, sin sy, cos sx cos sy),   payload = S + L n

  Lagrange's equations for these coordinates (mass matrix ``diag(cos^2 sy, 1)``)::

      sx'' = -(cos sx ax + g sin sx) / (L cos sy) - 2 L' sx' / L + 2 tan sy sx' sy'
      sy'' = -(-sin sx sin sy ax + cos sy ay + g cos sx sin sy) / L
             - 2 L' sy' / L - sin sy cos sy sx'^2

  linearised: ``sx'' = -(ax + g sx) / L``, natural frequency ``sqrt(g / L)``.
  An optional viscous swing damping (``swing_damping_ratio``) adds
  ``-2 zeta sqrt(g/L) s'``.
* **Hook and payload** (``rigging_length > 0``): a double spherical pendulum,
  hook of mass ``hook_mass`` on the hoist cable, payload of ``payload_mass``
  a further ``rigging_length`` below, each link with its own Cardan angles.
  Solved from the general form ``M(q) q'' = -sum_k m_k J_k^T (a_k - g e_z)``
  (numpy; slower, for the second-mode studies).

Integration is classic RK4 with a fixed step no longer than ``max_step``
(default 2 ms); :meth:`Crane.advance` steps exactly to the requested time, so
command changes (held between calls) fall on step boundaries. At 2 ms the
step is 1/125 of the servo's time constant and 1/600 of the shortest swing
period: the residual swing agrees with linear theory to well under 0.1 %.
"""
from dataclasses import dataclass
import math

from input_shaper_ros.pendulum import GRAVITY, length_for_frequency, natural_frequency_hz
import numpy as np

# GRAVITY and the pendulum's f(L) and L(f) are input_shaper_ros.pendulum's, also named here.
__all__ = ['GRAVITY', 'DESIGN_LENGTH', 'CraneParams', 'CraneState', 'Crane',
           'natural_frequency_hz', 'length_for_frequency', 'double_pendulum_modes',
           'double_pendulum_frequencies_hz']

#: Cable length of the paper's 0.74 Hz design point, g / (2 pi 0.74)^2 (m).
DESIGN_LENGTH = GRAVITY / (2.0 * math.pi * 0.74) ** 2


def double_pendulum_modes(cable_length, rigging_length, hook_mass, payload_mass, g=GRAVITY):
    """
    Linearised modes of the hook-plus-payload pendulum: (frequencies Hz, shapes).

    Small swings in one plane, cable angle q1 and rigging angle q2::

        [(m1 + m2) l1^2   m2 l1 l2] q''  +  [(m1 + m2) g l1      0    ] q  =  0
        [  m2 l1 l2       m2 l2^2 ]         [      0          m2 g l2 ]

    Returns the two frequencies, ascending, and a (2, 2) array whose columns
    are the mode shapes (q1, q2), each with q1 = 1.
    """
    l1, l2, m1, m2 = map(float, (cable_length, rigging_length, hook_mass, payload_mass))
    mass = np.array([[(m1 + m2) * l1 * l1, m2 * l1 * l2], [m2 * l1 * l2, m2 * l2 * l2]])
    stiff = np.diag([(m1 + m2) * g * l1, m2 * g * l2])
    w2, shapes = np.linalg.eig(np.linalg.solve(mass, stiff))
    order = np.argsort(w2.real)
    shapes = shapes.real[:, order]
    return np.sqrt(w2.real[order]) / (2.0 * math.pi), shapes / shapes[0]


def double_pendulum_frequencies_hz(cable_length, rigging_length, hook_mass, payload_mass,
                                   g=GRAVITY):
    """Small-swing mode frequencies (Hz, ascending) of the hook-plus-payload pendulum."""
    return double_pendulum_modes(cable_length, rigging_length, hook_mass, payload_mass, g)[0]


@dataclass(frozen=True)
class CraneParams:
    """Physical and servo parameters (SI units). See the module docstring."""

    length: float = DESIGN_LENGTH       # initial cable length: 0.74 Hz
    g: float = GRAVITY
    servo_bandwidth_hz: float = 2.0
    servo_damping: float = 1.0
    accel_limit: float = 10.0
    velocity_limit: float = 0.5
    hoist_rate_limit: float = 0.3
    hoist_accel_limit: float = 2.0
    hoist_time_constant: float = 0.05
    length_min: float = 0.2
    length_max: float = 2.0
    swing_damping_ratio: float = 0.0
    rigging_length: float = 0.0         # > 0: hook plus payload (double pendulum)
    hook_mass: float = 0.5
    payload_mass: float = 1.0
    max_step: float = 0.002

    def __post_init__(self):
        for name in ('length', 'g', 'servo_bandwidth_hz', 'servo_damping', 'accel_limit',
                     'velocity_limit', 'hoist_rate_limit', 'hoist_accel_limit',
                     'hoist_time_constant', 'length_min', 'length_max', 'hook_mass',
                     'payload_mass', 'max_step'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
        if not 0.0 <= self.swing_damping_ratio < 1.0:
            raise ValueError('swing_damping_ratio must be in [0, 1)')
        if not (math.isfinite(self.rigging_length) and self.rigging_length >= 0.0):
            raise ValueError('rigging_length must be >= 0')
        if not self.length_min <= self.length <= self.length_max:
            raise ValueError(f'length {self.length:g} m is outside '
                             f'[{self.length_min:g}, {self.length_max:g}] m')

    @property
    def kp(self):
        return 2.0 * self.servo_damping * 2.0 * math.pi * self.servo_bandwidth_hz

    @property
    def ki(self):
        return (2.0 * math.pi * self.servo_bandwidth_hz) ** 2

    @property
    def double(self):
        return self.rigging_length > 0.0


@dataclass
class CraneState:
    """
    Full state. Angles in rad, lengths in m, time in s.

    ``swing_x, swing_y`` are the cable's (hook's, for the double pendulum)
    Cardan angles; ``rig_x, rig_y`` the rigging's (double pendulum only).
    """

    t: float = 0.0
    x: float = 0.0
    vx: float = 0.0
    ix: float = 0.0           # servo integrator of the velocity error
    y: float = 0.0
    vy: float = 0.0
    iy: float = 0.0
    length: float = DESIGN_LENGTH
    rate: float = 0.0         # hoist rate, m/s
    swing_x: float = 0.0
    swing_y: float = 0.0
    wx: float = 0.0
    wy: float = 0.0
    rig_x: float = 0.0
    rig_y: float = 0.0
    rwx: float = 0.0
    rwy: float = 0.0
    limit_hits: int = 0
    ax: float = 0.0           # last axis accelerations (for reporting)
    ay: float = 0.0

    _FIELDS = ('x', 'vx', 'ix', 'y', 'vy', 'iy', 'length', 'rate',
               'swing_x', 'swing_y', 'wx', 'wy', 'rig_x', 'rig_y', 'rwx', 'rwy')

    def vector(self):
        return [getattr(self, f) for f in self._FIELDS]

    def set_vector(self, v):
        for f, value in zip(self._FIELDS, v):
            setattr(self, f, value)


def _n_and_derivatives(sx, sy):
    """Return the unit vector n(sx, sy), its Jacobian J (3x2) and the second derivatives."""
    cx, snx, cy, sny = math.cos(sx), math.sin(sx), math.cos(sy), math.sin(sy)
    n = np.array([snx * cy, sny, cx * cy])
    jac = np.array([[cx * cy, -snx * sny], [0.0, cy], [-snx * cy, -cx * sny]])
    hxx = np.array([-snx * cy, 0.0, -cx * cy])
    hxy = np.array([-cx * sny, 0.0, snx * sny])
    hyy = np.array([-snx * cy, -sny, -cx * cy])
    return n, jac, hxx, hxy, hyy


class Crane:
    """
    The crane: set a command, advance time, read the state.

    Parameters
    ----------
    params : CraneParams, optional

    """

    def __init__(self, params=None):
        self.params = params or CraneParams()
        self.reset()

    def reset(self, length=None, t=0.0, keep_motion=False):
        """
        Payload at rest below the trolley, cable `length` (default params.length).

        With `keep_motion` the axes keep their positions and move steadily at
        the held command (servo settled, hoist still), as if the payload had
        come to rest during a long coast: the start of a move that changes
        the velocity. Otherwise everything is at rest at the origin.
        """
        p = self.params
        length = p.length if length is None else float(length)
        if not p.length_min <= length <= p.length_max:
            raise ValueError(f'length {length:g} m is outside '
                             f'[{p.length_min:g}, {p.length_max:g}] m')
        old = getattr(self, 'state', None)
        self.state = CraneState(t=float(t), length=length)
        if keep_motion and old is not None:
            vx, vy, _ = self.command
            clip = lambda v: min(max(v, -p.velocity_limit), p.velocity_limit)  # noqa: E731
            self.state.x, self.state.y = old.x, old.y
            self.state.vx, self.state.vy = clip(vx), clip(vy)
            self.command = (vx, vy, 0.0)
        else:
            self.command = (0.0, 0.0, 0.0)

    def set_command(self, vx, vy, hoist_rate=0.0):
        """Hold this velocity reference (bridge, trolley m/s; hoist m/s) from now on."""
        values = (float(vx), float(vy), float(hoist_rate))
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f'command must be finite, got {values}')
        self.command = values

    # ------------------------------------------------------------- dynamics
    def _servo(self, v_cmd, v, integ):
        p = self.params
        ref = min(max(v_cmd, -p.velocity_limit), p.velocity_limit)
        err = ref - v
        a = p.kp * err + p.ki * integ
        limited = abs(ref) < abs(v_cmd)
        if a > p.accel_limit:
            a, limited = p.accel_limit, True
        elif a < -p.accel_limit:
            a, limited = -p.accel_limit, True
        return a, err, limited

    def _hoist(self, rate_cmd, length, rate):
        p = self.params
        ref = min(max(rate_cmd, -p.hoist_rate_limit), p.hoist_rate_limit)
        # At a length limit only motion away from it is allowed.
        if (length >= p.length_max and ref > 0) or (length <= p.length_min and ref < 0):
            ref = 0.0
        acc = (ref - rate) / p.hoist_time_constant
        return min(max(acc, -p.hoist_accel_limit), p.hoist_accel_limit)

    def _derivative(self, s):
        """d(state vector)/dt; also returns (ax, ay, limited)."""
        p = self.params
        (x, vx, ix, y, vy, iy, length, rate, sx, sy, wx, wy, rx, ry, rwx, rwy) = s
        cmd_x, cmd_y, cmd_h = self.command
        ax, ex, lim_x = self._servo(cmd_x, vx, ix)
        ay, ey, lim_y = self._servo(cmd_y, vy, iy)
        lacc = self._hoist(cmd_h, length, rate)
        g = p.g
        if not p.double:
            cx, snx, cy, sny = math.cos(sx), math.sin(sx), math.cos(sy), math.sin(sy)
            ddx = (-(cx * ax + g * snx) / (length * cy) - 2.0 * rate * wx / length
                   + 2.0 * (sny / cy) * wx * wy)
            ddy = (-(-snx * sny * ax + cy * ay + g * cx * sny) / length
                   - 2.0 * rate * wy / length - sny * cy * wx * wx)
            if p.swing_damping_ratio > 0.0:
                c = 2.0 * p.swing_damping_ratio * math.sqrt(g / length)
                ddx -= c * wx
                ddy -= c * wy
            dr = (0.0, 0.0, 0.0, 0.0)
        else:
            ddx, ddy, *dr = self._double_accel(ax, ay, length, rate, lacc, sx, sy, wx, wy,
                                               rx, ry, rwx, rwy)
            dr = (rwx, rwy, dr[0], dr[1])
        deriv = [vx, ax, ex, vy, ay, ey, rate, lacc, wx, wy, ddx, ddy, *dr]
        return deriv, ax, ay, (lim_x or lim_y)

    def _double_accel(self, ax, ay, length, rate, lacc, sx, sy, wx, wy, rx, ry, rwx, rwy):
        p = self.params
        n1, j1, h1xx, h1xy, h1yy = _n_and_derivatives(sx, sy)
        n2, j2, h2xx, h2xy, h2yy = _n_and_derivatives(rx, ry)
        l2 = p.rigging_length
        q1 = np.array([wx, wy])
        # Known parts of each mass's acceleration (all but the J q'' terms).
        base = np.array([ax, ay, -p.g]) + lacc * n1 + 2.0 * rate * (j1 @ q1) \
            + length * (h1xx * wx * wx + 2.0 * h1xy * wx * wy + h1yy * wy * wy)
        a1 = base
        a2 = base + l2 * (h2xx * rwx * rwx + 2.0 * h2xy * rwx * rwy + h2yy * rwy * rwy)
        big_j1 = np.hstack([length * j1, np.zeros((3, 2))])
        big_j2 = np.hstack([length * j1, l2 * j2])
        m1, m2 = p.hook_mass, p.payload_mass
        mass = m1 * big_j1.T @ big_j1 + m2 * big_j2.T @ big_j2
        rhs = -(m1 * big_j1.T @ a1 + m2 * big_j2.T @ a2)
        if p.swing_damping_ratio > 0.0:
            c = 2.0 * p.swing_damping_ratio * math.sqrt(p.g / (length + l2))
            rhs -= c * (mass @ np.array([wx, wy, rwx, rwy]))
        return np.linalg.solve(mass, rhs)

    def _rk4(self, h):
        s = self.state.vector()
        k1, ax, ay, lim = self._derivative(s)
        k2 = self._derivative([a + 0.5 * h * b for a, b in zip(s, k1)])[0]
        k3 = self._derivative([a + 0.5 * h * b for a, b in zip(s, k2)])[0]
        k4 = self._derivative([a + h * b for a, b in zip(s, k3)])[0]
        new = [a + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
               for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4)]
        p = self.params
        # The hoist's limit switch: the length never leaves its range.
        if new[6] > p.length_max or new[6] < p.length_min:
            new[6] = min(max(new[6], p.length_min), p.length_max)
            new[7] = 0.0
        self.state.set_vector(new)
        self.state.ax, self.state.ay = ax, ay
        if lim:
            self.state.limit_hits += 1

    def advance(self, dt):
        """Integrate `dt` seconds with the command held; lands exactly on t + dt."""
        dt = float(dt)
        if not dt >= 0.0:
            raise ValueError(f'dt must be >= 0, got {dt!r}')
        if dt == 0.0:
            return self.state
        steps = max(1, math.ceil(dt / self.params.max_step - 1e-9))
        h = dt / steps
        t0 = self.state.t
        for k in range(steps):
            self._rk4(h)
        self.state.t = t0 + dt
        return self.state

    def advance_to(self, t):
        """Integrate up to absolute time `t` (no-op if already there); lands on `t` exactly."""
        t = float(t)
        if t > self.state.t:
            self.advance(t - self.state.t)
            self.state.t = t
        return self.state

    # ------------------------------------------------------------ read-outs
    def hook_offset(self):
        """Position of the cable's end (a double pendulum's hook) from the suspension point, m."""
        s = self.state
        return s.length * _n_and_derivatives(s.swing_x, s.swing_y)[0]

    def payload_offset(self):
        """Payload position relative to the suspension point (x, y, z down), m."""
        s = self.state
        offset = self.hook_offset()
        if self.params.double:
            offset = offset + self.params.rigging_length * _n_and_derivatives(s.rig_x, s.rig_y)[0]
        return offset

    def payload_swing(self):
        """(distance, swing_x, swing_y) of the payload seen from the suspension point."""
        x, y, z = self.payload_offset()
        dist = math.sqrt(x * x + y * y + z * z)
        return dist, math.atan2(x, z), math.asin(max(-1.0, min(1.0, y / dist)))

    def energy(self):
        """
        Swing energy per unit payload mass in the trolley frame (J/kg), single pendulum.

        Kinetic energy relative to the suspension point plus potential energy
        above the lowest point; conserved when the trolley moves at constant
        velocity and the hoist is still.
        """
        s = self.state
        cy = math.cos(s.swing_y)
        kinetic = 0.5 * s.length ** 2 * (cy * cy * s.wx * s.wx + s.wy * s.wy)
        potential = self.params.g * s.length * (1.0 - math.cos(s.swing_x) * cy)
        return kinetic + potential

    def swing_amplitude(self):
        """Linear-theory swing amplitude (rad) of a free single pendulum from its state."""
        s = self.state
        w = math.sqrt(self.params.g / s.length)
        return math.hypot(math.hypot(s.swing_x, s.wx / w), math.hypot(s.swing_y, s.wy / w))
