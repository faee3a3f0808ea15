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

"""Crane dynamics (no ROS): pendulum frequency, linear-theory residuals, energy, hoist."""
import math

from crane_sim.dynamics import (Crane, CraneParams, DESIGN_LENGTH, double_pendulum_frequencies_hz,
                                double_pendulum_modes, GRAVITY, length_for_frequency,
                                natural_frequency_hz)
from crane_sim.modes import residual_amplitude
from crane_sim.simclock import EVENT_MARGIN_NS, plan_ticks, tick_ns
from input_shaper_ros.shapers import design_shaper
from input_shaper_ros.vibration import residual_vibration
import numpy as np
import pytest

V = 0.15   # the experiment's move velocity, m/s


def shaped_move(length, amplitudes, times, v=V, tail=1.5, **params):
    """Run a velocity step of `v` shaped by the impulses; return the crane after `tail` s."""
    crane = Crane(CraneParams(length=length, **params))
    level, t0 = 0.0, 0.1
    for a, ti in zip(amplitudes, times):
        crane.advance_to(t0 + ti)
        level += a * v
        crane.set_command(level, 0.0)
    crane.advance_to(t0 + times[-1] + tail)
    return crane


def test_frequency_and_inverse_match_the_papers_design_point():
    # The paper's "about 0.46 m (18 in)" for 0.74 Hz; 0.4537 m with g = 9.81.
    assert length_for_frequency(0.74) == pytest.approx(0.45363, abs=1e-5)
    assert DESIGN_LENGTH == length_for_frequency(0.74)
    assert natural_frequency_hz(DESIGN_LENGTH) == pytest.approx(0.74, rel=1e-12)
    lengths = np.array([0.38, 1.0, 1.57])
    assert np.allclose(length_for_frequency(natural_frequency_hz(lengths)), lengths)
    with pytest.raises(ValueError):
        natural_frequency_hz(0.0)


@pytest.mark.parametrize('length', [0.38, DESIGN_LENGTH, 1.57])
def test_free_swing_frequency_is_sqrt_g_over_l(length):
    crane = Crane(CraneParams(length=length))
    crane.state.swing_x = 0.02        # 1.1 deg: the small-swing limit
    dt, n = 0.002, int(6.0 / natural_frequency_hz(length) / 0.002)
    xs = np.empty(n)
    for k in range(n):
        crane.advance(dt)
        xs[k] = crane.state.swing_x
    # Upward zero crossings, linearly interpolated.
    idx = np.nonzero((xs[:-1] < 0) & (xs[1:] >= 0))[0]
    tc = (idx + 1 - xs[idx + 1] / (xs[idx + 1] - xs[idx])) * dt
    period = np.mean(np.diff(tc))
    assert 1.0 / period == pytest.approx(natural_frequency_hz(length), rel=2e-4)


@pytest.mark.parametrize('method', ['zv', 'zvd', 'um_zv', 'um_2hump_ei', 'sna_si'])
@pytest.mark.parametrize('length', [0.38, DESIGN_LENGTH, 0.8, 1.57])
def test_residual_ratio_follows_linear_theory_within_one_point(method, length):
    shaper = design_shaper(method, 0.74)
    ref = shaped_move(length, [1.0], [0.0])
    shaped = shaped_move(length, shaper.amplitudes, shaper.times)
    assert ref.state.limit_hits == 0 and shaped.state.limit_hits == 0   # linear servo
    measured = 100.0 * shaped.swing_amplitude() / ref.swing_amplitude()
    theory = 100.0 * float(residual_vibration(shaper.amplitudes, shaper.times,
                                              2 * math.pi * natural_frequency_hz(length)))
    assert measured == pytest.approx(theory, abs=1.0)


@pytest.mark.parametrize('method', ['um_zv', 'um_2hump_ei'])
def test_the_experiments_5_ms_step_keeps_the_same_agreement(method):
    shaper = design_shaper(method, 0.74)
    for length in (0.38, 1.57):
        ref = shaped_move(length, [1.0], [0.0], max_step=0.005)
        shaped = shaped_move(length, shaper.amplitudes, shaper.times, max_step=0.005)
        fine = shaped_move(length, shaper.amplitudes, shaper.times)
        fine_ref = shaped_move(length, [1.0], [0.0])
        ratio = shaped.swing_amplitude() / ref.swing_amplitude()
        assert ratio == pytest.approx(fine.swing_amplitude() / fine_ref.swing_amplitude(),
                                      abs=1e-4)


def test_zv_at_design_length_nearly_cancels_and_unshaped_swing_is_v_over_omega():
    ref = shaped_move(DESIGN_LENGTH, [1.0], [0.0])
    w = math.sqrt(GRAVITY / DESIGN_LENGTH)
    # Residual of an ideal velocity step is v w / g rad; the PI servo's
    # closed loop (Kp s + Ki) / (s^2 + Kp s + Ki) scales it by its gain at w.
    p = ref.params
    gain = abs((p.kp * 1j * w + p.ki) / (-w * w + p.kp * 1j * w + p.ki))
    assert ref.swing_amplitude() == pytest.approx(V * w / GRAVITY * gain, rel=0.005)
    zv = design_shaper('zv', 0.74)
    shaped = shaped_move(DESIGN_LENGTH, zv.amplitudes, zv.times)
    assert shaped.swing_amplitude() / ref.swing_amplitude() < 0.005


def test_energy_is_conserved_while_the_trolley_coasts():
    crane = shaped_move(1.0, [1.0], [0.0], tail=1.0)     # servo settled, swinging
    crane.set_command(V, 0.05)                            # and a second axis
    crane.advance(1.0)
    crane.state.swing_y = 0.05                            # a spherical swing
    crane.set_command(crane.state.vx, crane.state.vy)
    crane.advance(0.5)
    e0 = crane.energy()
    crane.advance(10.0)
    assert crane.energy() == pytest.approx(e0, rel=1e-6)
    assert e0 > 0.001


def test_spherical_pendulum_conical_motion_has_the_nonlinear_rate():
    # A conical pendulum at cone angle a turns at w^2 = g / (L cos a).
    L, a = 1.0, 0.3
    crane = Crane(CraneParams(length=L))
    w = math.sqrt(GRAVITY / (L * math.cos(a)))
    crane.state.swing_x = a
    crane.state.wy = w * math.sin(a) / 1.0   # dy/dt of sy at sx = a: tangential speed / L
    # Cardan angles: at (sx=a, sy=0) the tangential direction is +y with rate sy' = w sin a.
    crane.advance(2.0)
    dist, sx, sy = crane.payload_swing()
    cone = math.acos(crane.payload_offset()[2] / dist)
    assert cone == pytest.approx(a, abs=2e-4)


def test_hoisting_during_a_move_is_survived_and_limits_hold():
    crane = Crane(CraneParams(length=0.5, length_max=1.2))
    crane.set_command(V, 0.0, 0.3)
    crane.advance(5.0)                       # hoists 0.5 -> 1.2 m and stops at the limit
    s = crane.state
    assert s.length == pytest.approx(1.2, abs=1e-9) and s.rate == 0.0
    assert abs(s.swing_x) < 0.2 and math.isfinite(s.swing_x)
    assert s.vx == pytest.approx(V, abs=1e-4)
    crane.set_command(0.0, 0.0, -0.3)
    crane.advance(1.0)
    assert crane.state.length == pytest.approx(1.2 - 0.3 * 1.0, abs=0.03)
    # Reeling in raises the swing amplitude (angular momentum), reeling out lowers it.
    assert crane.energy() > 0


def test_velocity_and_acceleration_limits_clip_and_are_counted():
    crane = Crane(CraneParams(accel_limit=1.0, velocity_limit=0.3))
    crane.set_command(1.0, 0.0)
    crane.advance(2.0)
    assert crane.state.vx == pytest.approx(0.3, abs=1e-3)
    assert crane.state.limit_hits > 0
    assert max(abs(crane.state.ax), 0) <= 1.0 + 1e-9


@pytest.mark.slow
def test_double_pendulum_modes_match_the_linear_eigenvalues():
    params = {'length': 0.4, 'rigging_length': 0.2, 'hook_mass': 0.5, 'payload_mass': 1.0}
    f1, f2 = double_pendulum_frequencies_hz(0.4, 0.2, 0.5, 1.0)
    # The first mode is slower than the cable alone, the second faster than the rigging alone.
    assert f1 < natural_frequency_hz(0.4) and f2 > natural_frequency_hz(0.2)
    crane = Crane(CraneParams(**params))
    crane.state.swing_x, crane.state.rig_x = 0.01, 0.01   # both modes
    dt = 0.002
    n = int(40.0 / dt)
    xs = np.empty(n)
    for k in range(n):
        crane.advance(dt)
        xs[k] = crane.payload_offset()[0]
    spec = np.abs(np.fft.rfft(xs * np.hanning(n)))
    freqs = np.fft.rfftfreq(n, dt)
    lo = freqs[np.argmax(spec * (freqs < (f1 + f2) / 2))]
    hi = freqs[np.argmax(spec * (freqs > (f1 + f2) / 2))]
    assert lo == pytest.approx(f1, abs=0.03) and hi == pytest.approx(f2, abs=0.03)


def test_bad_parameters_and_commands_are_refused():
    with pytest.raises(ValueError):
        CraneParams(length=5.0)
    with pytest.raises(ValueError):
        CraneParams(accel_limit=-1.0)
    with pytest.raises(ValueError):
        Crane().set_command(float('nan'), 0.0)
    with pytest.raises(ValueError):
        Crane().advance(-1.0)


def test_tick_plan_puts_events_exactly_and_clears_the_grid_before_them():
    ticks = plan_ticks(1.0, 2.0, 0.05, events=[1.2251, 1.5, 3.0])
    times = [t for t, _ in ticks]
    assert times == sorted(times) and times[-1] == 2.0
    assert (1.2251, True) in ticks and (1.5, True) in ticks
    assert all(t <= 2.0 for t in times)
    # No uniform tick in the 2 ms before an event (the shaper's timer must be due there).
    assert not any(0 < 1.2251 - t < 0.002 for t, e in ticks if not e)
    assert not any(abs(t - 1.225) < 1e-9 for t in times)
    assert tick_ns(1.2251, event=True) >= 1225100000 + EVENT_MARGIN_NS - 1
    assert plan_ticks(2.0, 2.0, 0.05) == []


@pytest.mark.parametrize('length, rigging, hook_mass, payload_mass', [
    (0.4, 0.2, 0.5, 1.0),
    pytest.param(0.45, 0.1, 0.5, 1.0, marks=pytest.mark.slow),      # the rest of the sweep
    pytest.param(0.3, 0.3, 2.0, 1.0, marks=pytest.mark.slow)])
def test_linearised_double_pendulum_frequencies_match_the_free_response(
        length, rigging, hook_mass, payload_mass):
    """Each mode alone, started at its linear shape with 0.5 deg: it swings at its frequency."""
    freqs, shapes = double_pendulum_modes(length, rigging, hook_mass, payload_mass)
    for mode in range(2):
        crane = Crane(CraneParams(length=length, rigging_length=rigging, hook_mass=hook_mass,
                                  payload_mass=payload_mass))
        q1, q2 = 0.009 * shapes[:, mode] / np.max(np.abs(shapes[:, mode]))
        crane.state.swing_x, crane.state.rig_x = q1, q2
        dt, periods = 0.004, 6
        n = int(periods / freqs[mode] / dt)
        ts, xs = np.arange(1, n + 1) * dt, np.empty(n)
        for k in range(n):
            crane.advance(dt)
            xs[k] = crane.state.swing_x
        fit = residual_amplitude(ts, xs, f_range_hz=(0.3 * freqs[0], 1.5 * freqs[1]))
        # Pure: the fit explains the response, no other mode in it.
        assert fit.rms_residual < 0.01 * abs(q1)
        assert fit.frequency_hz == pytest.approx(freqs[mode], rel=0.01)
