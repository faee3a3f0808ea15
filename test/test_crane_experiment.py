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

"""crane-experiment: pure core (specs, timeline, theory, fit, aggregation) and the CLI contract."""
import json
import os
import subprocess
import sys

from crane_sim.analysis import (aggregate, check_executed, ExperimentError, max_deviation,
                                measure_residual, PAPER_LENGTHS, PAPER_SHAPERS, parse_spec,
                                plan_move, planned_commands, theoretical_vibration)
from crane_sim.dynamics import DESIGN_LENGTH, double_pendulum_frequencies_hz, natural_frequency_hz
from crane_sim.experiment import main, plot_results
from input_shaper_ros.node_processes import child_processes, is_running
import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_specs_parse_and_design_at_074_hz():
    spec = parse_spec('sna_si:negative_amplitude=0.25,insensitivity=0.5')
    assert spec.method == 'sna_si' and spec.params == {'negative_amplitude': 0.25,
                                                       'insensitivity': 0.5}
    assert min(spec.shaper.amplitudes) == pytest.approx(-0.25, abs=1e-6)
    p = spec.node_parameters()
    assert p['shaper.frequency_hz'] == 0.74 and p['shaper.damping_ratio'] == 0.0
    assert p['shaper.insensitivity'] == 0.5 and p['shaper.band'] == []
    assert parse_spec('UM-ZV').method == 'um_zv'
    assert parse_spec('si:band=0.7/1.4').params['band'] == (0.7, 1.4)
    assert len(PAPER_SHAPERS) == 8 and len(PAPER_LENGTHS) == 10
    assert PAPER_LENGTHS[0] == 0.38 and PAPER_LENGTHS[-1] == 1.57


@pytest.mark.parametrize('bad', ['', 'nope', 'zv:frequency_hz', 'zv:speed=3',
                                 'sna_si:negative_amplitude=2', 'zv:frequency_hz=abc'])
def test_bad_specs_are_one_line_errors(bad):
    with pytest.raises(ExperimentError) as err:
        parse_spec(bad)
    assert '\n' not in str(err.value)


def test_theory_and_timeline():
    zv = parse_spec('zv').shaper
    nf, v = theoretical_vibration(zv, DESIGN_LENGTH)
    assert nf == pytest.approx(1.0, abs=1e-9) and v < 1e-6
    nf, v = theoretical_vibration(zv, 4 * DESIGN_LENGTH)     # half the frequency
    assert nf == pytest.approx(0.5) and v == pytest.approx(100 * np.cos(np.pi / 4), rel=1e-6)
    plan = plan_move(1.0, 1.0)
    assert plan.measure_start == pytest.approx(1.4)
    assert plan.window == pytest.approx(1.5 / natural_frequency_hz(1.0))


def test_residual_from_noisy_samples_recovers_the_amplitude():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 3.0, 1 / 30)
    f, amp = natural_frequency_hz(1.0), 0.040
    x = amp * np.cos(2 * np.pi * f * t + 0.3) + 0.002 + rng.normal(0, 3e-4, t.size)
    y = rng.normal(0, 3e-4, t.size)
    measured, fit = measure_residual(t, x, y, 0.5, 2.9)
    assert measured == pytest.approx(amp, rel=0.01)
    assert fit.frequency_hz == pytest.approx(f, rel=0.01)


def test_aggregate_and_plot(tmp_path):
    spec = parse_spec('um_zv')
    rows = [{'shaper': 'um_zv', 'method': 'um_zv', 'length_m': L, 'trial': k,
             'normalized_frequency': 0.9, 'measured_vibration': m,
             'theoretical_vibration': 10.0} for L in (0.4, 0.8) for k, m in
            enumerate((9.0, 10.0, 12.5), 1)]
    agg = aggregate(rows)
    assert len(agg) == 2 and agg[0]['mean'] == pytest.approx(31.5 / 3)
    assert agg[0]['min'] == 9.0 and agg[0]['max'] == 12.5 and agg[0]['trials'] == 3
    assert max_deviation(rows) == {'um_zv': pytest.approx(2.5)}
    out = tmp_path / 'fig.png'
    plot_results(rows, [spec], str(out))
    assert out.stat().st_size > 10_000


@pytest.mark.parametrize('argv, text', [
    (['--lengths', '0.5'], 'required'),
    (['--shaper', 'bogus', '--lengths', '0.5'], "unknown method 'bogus'"),
    (['--shaper', 'zv', '--lengths', '7'], 'outside'),
    (['--shaper', 'zv', '--lengths', '0.4', '--rigging-length', '-0.1'], 'rigging length'),
    (['--shaper', 'zv', '--lengths', '0.4', '--hook-mass', '0'], 'hook mass'),
    (['--shaper', 'zv*zv*zv', '--lengths', '0.4'], '3 factors'),
    (['--shaper', 'zv', '--lengths', '0.5', '--trials', '0'], 'trials'),
    (['--shaper', 'zv', '--lengths', 'x'], 'invalid float'),
    (['--shaper', 'zv', '--lengths', '0.5', '--plot', 'out.pdf'], '.png'),
    (['--shaper', 'zv', '--lengths', '0.4', '--rigging-length', '0.2', '--scene', 'lab'],
     'draws no hook'),
    (['--shaper', 'zv', '--lengths', '0.4', '--rigging-length', '0.2', '--scene', 'harsh'],
     '--scene harsh draws no hook'),
    (['--shaper', 'zv', '--lengths', '0.5', '--scene', 'foggy'], 'invalid choice'),
    (['--shaper', 'zv', '--lengths', '0.5', '--interface', 'ethercat'], 'invalid choice'),
    (['--shaper', 'zv', '--lengths', '0.5', '--interface', 'trajectory', '--moves', '2'],
     'runs single moves'),
])
def test_bad_input_gives_one_line_error_and_nonzero_exit(argv, text, capsys):
    assert main(argv) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and text in err[0]
    assert err[0].startswith('crane-experiment: error:')


@pytest.mark.slow          # a sweep: 2 shapers x 2 lengths x 2 trials through the rig's nodes
def test_cli_json_contract_on_a_small_sweep(tmp_path):
    plot = tmp_path / 'sweep.png'
    res = subprocess.run(
        [sys.executable, '-m', 'crane_sim.experiment', '--shaper', 'zv',
         '--shaper', 'sna_si:negative_amplitude=0.5,insensitivity=0.5',
         '--lengths', str(DESIGN_LENGTH), '1.0', '--trials', '2', '--json', '--plot', str(plot)],
        cwd=ROOT, capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stderr[-2000:]
    rows = json.loads(res.stdout)
    assert len(rows) == 2 * 2 * 2
    keys = {'shaper', 'method', 'length_m', 'normalized_frequency', 'measured_vibration',
            'theoretical_vibration'}
    assert all(keys <= set(r) for r in rows)
    assert {r['shaper'] for r in rows} == {'zv', 'sna_si:negative_amplitude=0.5,insensitivity=0.5'}
    for r in rows:
        # The camera-measured points follow theory (single mode: 2 points).
        assert abs(r['measured_vibration'] - r['theoretical_vibration']) < 2.0, r
    zv_long = [r for r in rows if r['shaper'] == 'zv' and r['length_m'] == 1.0]
    assert zv_long[0]['normalized_frequency'] == pytest.approx(0.6735, abs=1e-3)
    assert zv_long[0]['theoretical_vibration'] == pytest.approx(49.07, abs=0.05)
    assert plot.stat().st_size > 10_000
    assert 'moves' in res.stderr                    # progress on stderr


def _scene_rows(scene, *args, timeout):
    """Run the experiment CLI with `--scene scene`; return its rows, each checked to 2 points."""
    res = subprocess.run(
        [sys.executable, '-m', 'crane_sim.experiment', '--scene', scene, *args,
         '--trials', '1', '--json'], cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, res.stderr[-2000:]
    rows = json.loads(res.stdout)
    for r in rows:
        assert abs(r['measured_vibration'] - r['theoretical_vibration']) < 2.0, r
    return rows, res.stderr


@pytest.mark.slow          # the lab camera: 640x480 colour frames, a lens, the marker, the rope
def test_cli_lab_scene_measures_through_the_marker():
    rows, _ = _scene_rows('lab', '--shaper', 'zv', '--lengths', str(DESIGN_LENGTH), '1.2',
                          timeout=400)
    assert len(rows) == 2


@pytest.mark.slow          # the harsh camera: 2 shapers at 0.38 m (the gate's hardest), 640x480
def test_cli_harsh_scene_measures_through_the_marker_and_its_gate():
    """Changing light, distractors, the hook across, dropped frames: still 2 points of theory."""
    rows, stderr = _scene_rows('harsh', '--shaper', 'zv', '--shaper', 'um_zv',
                               '--lengths', '0.38', timeout=600)
    assert len(rows) == 2
    # The scene did drop frames and hide the marker: the tracker said so.
    assert 'not tracked' in stderr


@pytest.mark.slow
def test_the_two_mode_move_with_the_hook_over_the_payload_is_measured():
    """
    L = 0.6 m, 0.3 m of rigging, ZV*ZV on both modes: the hook hangs over the payload.

    Both modes within issue 9's goals: the first within 3 points, the
    second within 5 points or 10 % of eq. (1).
    """
    res = subprocess.run(
        [sys.executable, '-m', 'crane_sim.experiment', '--shaper',
         'zv:frequency_hz=0.5479*zv:frequency_hz=1.8509', '--lengths', '0.6',
         '--rigging-length', '0.3', '--trials', '1', '--json'],
        cwd=ROOT, capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stderr[-2000:]
    row, = json.loads(res.stdout)
    assert abs(row['measured_vibration'] - row['theoretical_vibration']) < 3.0, row
    v2 = row['theoretical_second_mode_vibration']
    assert abs(row['measured_second_mode_vibration'] - v2) < max(5.0, 0.1 * v2), row


@pytest.mark.slow
def test_cli_double_pendulum_rows_measure_both_modes(tmp_path):
    """--rigging-length: both modes camera-measured near eq. (1); UM-ZV excites the second."""
    plot = tmp_path / 'two_mode.png'
    res = subprocess.run(
        [sys.executable, '-m', 'crane_sim.experiment', '--shaper', 'zv', '--shaper', 'um_zv',
         '--lengths', '0.4', '--rigging-length', '0.2', '--hook-mass', '0.5',
         '--payload-mass', '1.0', '--trials', '1', '--json', '--plot', str(plot)],
        cwd=ROOT, capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stderr[-2000:]
    rows = {r['shaper']: r for r in json.loads(res.stdout)}
    assert set(rows) == {'zv', 'um_zv'}
    f1, f2 = double_pendulum_frequencies_hz(0.4, 0.2, 0.5, 1.0)
    for r in rows.values():
        assert r['second_mode_frequency_hz'] == pytest.approx(f2, rel=1e-9)
        assert r['normalized_frequency'] == pytest.approx(f1 / 0.74, rel=1e-9)
        v2 = r['theoretical_second_mode_vibration']
        assert abs(r['measured_second_mode_vibration'] - v2) < max(5.0, 0.1 * v2), r
        assert abs(r['measured_vibration'] - r['theoretical_vibration']) < 3.0, r
    assert rows['um_zv']['measured_second_mode_vibration'] > \
        2.0 * rows['zv']['measured_second_mode_vibration']
    assert plot.stat().st_size > 10_000


@pytest.mark.slow
def test_paper_sweep_one_trial_every_point_within_2_points_of_theory():
    from crane_sim.experiment import run_experiment
    from crane_sim.rig import Rig
    specs = [parse_spec(s) for s in PAPER_SHAPERS]
    log = []
    with Rig(log=log.append) as rig:
        rows = run_experiment(specs, list(PAPER_LENGTHS), 1, rig, progress=False)
    assert len(rows) == 8 * 10
    # Every move ran as planned the first time (the crane's report checked):
    # a refusal would be the rig's race back, even if the retry measured well.
    assert rig.refused_moves == 0, log
    dev = max_deviation(rows)
    assert set(dev) == set(PAPER_SHAPERS)
    assert max(dev.values()) < 2.0, dev
    # The sweep spans the paper's frequency range, both sides of the design.
    nf = sorted({r['normalized_frequency'] for r in rows})
    assert nf[0] < 0.55 and nf[-1] > 1.05


INTERFACE_SHAPERS = ('zv', 'um_zv', 'sna_si:negative_amplitude=0.5,insensitivity=0.5')


@pytest.mark.slow
@pytest.mark.parametrize('interface, lengths', [
    # Both ends of the paper's lengths and two between (the README's run has all ten).
    ('trajectory', PAPER_LENGTHS[::3]),
    ('commands', (PAPER_LENGTHS[0], PAPER_LENGTHS[-1]))])
def test_moves_through_a_controller_interface_are_within_2_points_of_theory(interface, lengths):
    """
    The paper's moves through forward_command_controller arrays or planned trajectories.

    trajectory: each move a trapezoidal point-to-point JointTrajectory,
    shaped whole by the node and followed by the crane; every point within
    2 points of theory, every move as planned the first time.
    """
    from crane_sim.experiment import run_experiment
    from crane_sim.rig import Rig
    specs = [parse_spec(s) for s in INTERFACE_SHAPERS]
    log = []
    with Rig(log=log.append, interface=interface) as rig:
        rows = run_experiment(specs, list(lengths), 1, rig, progress=False)
        if interface == 'trajectory':
            # Shaped whole: each output lasts the planned move plus its shaper.
            assert len(rig.trajectories) >= len(rows) + len(lengths)
    assert len(rows) == len(specs) * len(lengths)
    assert rig.refused_moves == 0, log
    dev = max_deviation(rows)
    assert set(dev) == set(INTERFACE_SHAPERS)
    assert max(dev.values()) < 2.0, dev


def test_a_planned_trajectory_is_a_trapezoid_through_its_corners():
    from crane_sim.moves import planned_trajectory
    times, x, v = planned_trajectory(0.5, 0.3, 0.15, 1.0)
    assert times == pytest.approx([0.0, 0.15, 2.0, 2.15])
    assert x == pytest.approx([0.5, 0.51125, 0.78875, 0.8])
    assert v == [0.0, 0.15, 0.15, 0.0]
    with pytest.raises(ExperimentError, match='shorter than its ramps'):
        planned_trajectory(0.0, 0.01, 0.15, 1.0)


@pytest.mark.slow          # every shaper of the demo (test_crane_node runs the demo with ZV)
def test_demo_reduces_the_swing_as_theory_says(tmp_path):
    # The README's main job: every shaped move within 2 points of theory.
    plot = tmp_path / 'demo.png'
    res = subprocess.run([sys.executable, '-m', 'crane_sim.demo', '--quiet', '--plot', str(plot)],
                         cwd=ROOT, capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stderr[-2000:]
    rows = {}
    for line in res.stdout.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[0] in ('unshaped', 'zv', 'um_zv') or \
                (parts and parts[0].startswith('sna_si')):
            rows[parts[0]] = [float(x) for x in parts[1:]]
    assert set(rows) == {'unshaped', 'zv', 'um_zv',
                         'sna_si:negative_amplitude=0.5,insensitivity=0.5'}, res.stdout
    for name, (mm, percent, theory) in rows.items():
        assert abs(percent - theory) < 2.0, (name, percent, theory)
    assert rows['unshaped'][0] > 20.0        # a real swing to remove
    assert plot.stat().st_size > 10_000


def test_planned_commands_are_the_step_through_the_impulse_train():
    spec = parse_spec('sna_si:negative_amplitude=0.75,insensitivity=0.5')
    amps, times = spec.shaper.amplitudes, spec.shaper.times
    plan = planned_commands(10.0, amps, times, 0.0, 0.15)
    assert [t for t, _ in plan] == pytest.approx(list(10.0 + np.asarray(times)), abs=1e-12)
    assert [v for _, v in plan] == pytest.approx(list(0.15 * np.cumsum(amps)), abs=1e-12)
    assert plan[-1][1] == pytest.approx(0.15, abs=1e-9)
    stop = planned_commands(0.0, amps, times, 0.15, 0.0)       # a stop mirrors the start
    assert [v for _, v in stop] == pytest.approx([0.15 - v for _, v in plan], abs=1e-12)
    # An impulse that leaves the level where it was is no change.
    assert planned_commands(0.0, [0.5, 0.0, 0.5], [0.0, 0.1, 0.2], 0.0, 1.0) == \
        [(0.0, 0.5), (0.2, 1.0)]


def test_a_move_that_did_not_run_as_planned_is_refused_with_a_one_line_reason():
    plan = planned_commands(5.0, [0.6, -0.4, 0.8], [0.0, 0.3, 0.7], 0.0, 0.15)
    events = [5.3, 5.7]
    ran = [(t, v, 0.0, 0.0) for t, v in plan]
    assert check_executed(plan, ran, events, events) == ''
    # Each way a move goes wrong: an impulse applied at a grid tick instead of
    # its time, one missing, a stray change, a wrong level, an event not ticked.
    early = [ran[0], (5.2, ran[1][1], 0.0, 0.0), ran[2]]
    stray = ran[:1] + [(5.1, 0.02, 0.0, 0.0)] + ran[1:]
    wrong = ran[:2] + [(5.7, 0.1500001, 0.0, 0.0)]
    trolley = ran[:2] + [(5.7, 0.15, 0.01, 0.0)]
    for applied, ticked, text in ((early, events, 'at t = 5.200000'),
                                  (ran[:2], events, 'applied 2 command changes, the plan has 3'),
                                  (stray, events, 'applied 4'), (wrong, events, '0.15 m/s at'),
                                  (trolley, events, 'at t = 5.700000'),
                                  (ran, events[:1], 'ticked events [5.3]')):
        why = check_executed(plan, applied, events, ticked, late=[5.3])
        assert text in why and 'late events [5.3]' in why and '\n' not in why, why


@pytest.mark.parametrize('victim, module', [
    pytest.param('payload_tracker', 'crane_sim.tracker_node', marks=pytest.mark.slow),
    pytest.param('crane_sim', 'crane_sim.crane_node', marks=pytest.mark.slow)])
def test_a_node_killed_mid_experiment_stops_it_with_a_one_line_error_naming_it(victim, module):
    # The camera renders inside crane_sim: killing it is the camera dying too.
    import selectors
    import signal
    import time
    proc = subprocess.Popen(
        [sys.executable, '-m', 'crane_sim.experiment', '--shaper', 'zv', '--shaper', 'um_zv',
         '--lengths', '0.5', '0.6', '--trials', '2', '--json'],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    nodes = {}
    try:
        sel = selectors.DefaultSelector()
        sel.register(proc.stderr, selectors.EVENT_READ)
        deadline, err = time.monotonic() + 120.0, []
        # Mid-experiment: the unshaped references are measured, the shaped moves to come.
        while not any('unshaped references' in line for line in err):
            assert time.monotonic() < deadline and proc.poll() is None, ''.join(err)
            if sel.select(timeout=0.5):
                err.append(proc.stderr.readline())
        nodes = child_processes(proc.pid)
        pid = next(k for k, cmd in nodes.items() if module in cmd)
        os.kill(pid, signal.SIGKILL)
        out, rest = proc.communicate(timeout=60)     # never hangs
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
            for k in nodes:                 # killed, it could not stop its nodes
                if is_running(k):
                    os.kill(k, signal.SIGKILL)
    lines = (''.join(err) + rest).strip().splitlines()
    assert proc.returncode == 1, lines
    assert lines[-1].startswith('crane-experiment: error:') and victim in lines[-1], lines
    assert 'exited with status -9' in lines[-1]
    assert out == ''                                  # no number it did not measure
    # The other nodes were stopped with it (gone, or dead and not yet reaped).
    for k in nodes:
        gone = time.monotonic() + 10.0
        while is_running(k):
            assert time.monotonic() < gone, f'{nodes[k]} outlived crane-experiment'
            time.sleep(0.05)
