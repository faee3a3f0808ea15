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

"""The second mode without ROS: two-blob tracking, modal fit, SPEC*SPEC."""
from crane_sim.analysis import ExperimentError, parse_spec, planned_shaper, result_row
from crane_sim.camera import payload_in_camera, PayloadRenderer, PinholeCamera
from crane_sim.modes import measure_modes, mode_frequencies_hz
from crane_sim.tracker import PayloadTracker
from input_shaper_ros.shapers import design_shaper
from input_shaper_ros.vibration import residual_vibration
import numpy as np
import pytest
from two_mode_loop import two_mode_move

CAM = PinholeCamera()


@pytest.mark.opencv
def test_tracker_tells_the_hook_from_the_payload_it_hides():
    """Hook in front of the payload, random swings: both located to a small fraction of a pixel."""
    renderer, tracker = PayloadRenderer(CAM, seed=4), PayloadTracker(CAM)
    rng = np.random.default_rng(7)
    for length, rigging in ((0.4, 0.2), (0.3, 0.15)):
        err_hook, err_payload = [], []
        for _ in range(60):
            s1, s2 = rng.uniform(-0.06, 0.06, 2)
            hook = length * np.array([np.sin(s1), 0.0, np.cos(s1)])
            payload = hook + rigging * np.array([np.sin(s2), 0.0, np.cos(s2)])
            found, hook_found = tracker.locate_with_hook(
                renderer.render(payload, hook), range_m=np.linalg.norm(payload),
                hook_range_m=length)
            err_hook.append(hook_found.x - hook[0])
            err_payload.append(found.x - payload[0])
        # One pixel is 4-8 mm here; the noise alone moves a centroid by ~0.03 mm.
        assert np.max(np.abs(err_hook)) < 2e-4 and np.max(np.abs(err_payload)) < 2e-4
        assert abs(np.mean(err_hook)) < 2e-5 and abs(np.mean(err_payload)) < 2e-5


@pytest.mark.opencv
def test_a_payload_the_hook_almost_hides_is_still_found():
    """Cable 0.2 m, rigging 0.3 m: the hook's image is as large as the payload's."""
    renderer, tracker = PayloadRenderer(CAM, seed=6), PayloadTracker(CAM)
    for k in range(40):
        s1 = 0.002 * k
        hook = 0.2 * np.array([np.sin(s1), 0.0, np.cos(s1)])
        payload = hook + 0.3 * np.array([np.sin(1.2 * s1), 0.0, np.cos(1.2 * s1)])
        found, hook_found = tracker.locate_with_hook(renderer.render(payload, hook), 0.5, 0.2)
        assert found is not None and hook_found is not None, k
        assert abs(found.x - payload[0]) < 5e-4 and abs(hook_found.x - hook[0]) < 2e-4, k


@pytest.mark.opencv
def test_a_hook_hanging_straight_over_the_payload_is_fitted():
    """
    The hook's 1.5 px image wholly on the payload's: no pixel darker than the floor.

    Told a hook is there (a double pendulum), the tracker fits both from the
    payload's centre; the issue's L = 0.6 m, 0.3 m of rigging.
    """
    renderer, tracker = PayloadRenderer(CAM, seed=1), PayloadTracker(CAM)
    for hx, px in ((0.0, 0.0), (0.0, 0.01), (0.001, 0.003), (-0.0015, 0.01)):
        hook = payload_in_camera(0.6, hx / 0.6, 0.0)
        payload = hook + np.array([px, 0.0, 0.3])
        img = renderer.render(payload, hook)
        rng = np.linalg.norm(payload)
        res, seen = tracker.locate_with_hook(img, range_m=rng, hook_range_m=0.6,
                                             expect_hook=True)
        # Measured: 0.12 mm at worst for the hook, 0.18 mm for the payload.
        assert np.hypot(seen.x - hook[0], seen.y - hook[1]) < 0.3e-3
        assert np.hypot(res.x - payload[0], res.y - payload[1]) < 0.3e-3
    # Not told, a frame without a dark blob has no hook in it (as the first one).
    hook = payload_in_camera(0.6, 0.0, 0.0)
    img = renderer.render(hook + np.array([0.0, 0.0, 0.3]), hook)
    assert img.min() > 40 - 12                  # nothing as dark as the hook threshold
    assert tracker.locate_with_hook(img, range_m=0.9, hook_range_m=0.6)[1] is None


@pytest.mark.opencv
def test_no_hook_in_view_is_the_single_payload_path():
    renderer, tracker = PayloadRenderer(CAM, seed=2), PayloadTracker(CAM)
    img = renderer.render([0.02, -0.01, 0.6])
    found, hook = tracker.locate_with_hook(img, range_m=0.6, hook_range_m=0.4)
    assert hook is None and found == tracker.locate(img, range_m=0.6)


def test_measure_modes_separates_two_sinusoids_and_refuses_short_windows():
    t = np.arange(0.0, 2.5, 1 / 30)
    x = 0.03 * np.cos(2 * np.pi * 0.7 * t + 0.3) + 0.002 * np.sin(2 * np.pi * 2.3 * t) + 0.01
    fit = measure_modes(t, [x, 0.5 * x], (0.7, 2.3), 0.0, 2.5)
    assert fit.amplitudes[0] == pytest.approx(0.03 * np.hypot(1, 0.5), rel=1e-9)
    assert fit.amplitudes[1] == pytest.approx(0.002 * np.hypot(1, 0.5), rel=1e-9)
    with pytest.raises(ValueError, match='samples'):
        measure_modes(t[:5], [x[:5]], (0.7, 2.3), 0.0, 2.5)


@pytest.mark.slow
@pytest.mark.parametrize('length, rigging', [(0.4, 0.2), (0.45, 0.1)])
@pytest.mark.opencv
def test_camera_measured_modes_match_the_true_motion_and_eq_1(length, rigging):
    """Unshaped and UM-ZV moves: camera fit = true-state fit; their ratio per mode = eq. (1)."""
    unshaped = design_shaper('zv', frequency_hz=50.0)
    um_zv = design_shaper('um_zv', frequency_hz=0.74)
    ref_cam, ref_true, _, _ = two_mode_move(unshaped, length, rigging, seed=1)
    cam, true, seen, truth = two_mode_move(um_zv, length, rigging, seed=2)
    for a, b in ((ref_cam, ref_true), (cam, true)):
        for k in range(2):
            assert a.amplitudes[k] == pytest.approx(b.amplitudes[k], rel=0.02, abs=5e-5)
    assert np.max(np.abs(seen[:, 1:] - truth[:, 1:])) < 3e-4
    for k, f in enumerate(mode_frequencies_hz(length, rigging)):
        v = 100.0 * residual_vibration(um_zv.amplitudes, um_zv.times, 2 * np.pi * f, 0.0)
        measured = 100.0 * cam.amplitudes[k] / ref_cam.amplitudes[k]
        assert measured == pytest.approx(v, abs=max(5.0, 0.1 * v) if k else 3.0)


def test_spec_convolution_is_the_product_and_names_its_node_parameters():
    spec = parse_spec('sna_si:negative_amplitude=0.25,insensitivity=0.5*zv:frequency_hz=2.1')
    first = design_shaper('sna_si', frequency_hz=0.74, negative_amplitude=0.25,
                          insensitivity=0.5)
    product = first.convolve(design_shaper('zv', frequency_hz=2.1))
    assert spec.method == 'sna_si*zv'
    np.testing.assert_allclose(spec.shaper.times, product.times, atol=1e-12)
    np.testing.assert_allclose(spec.shaper.amplitudes, product.amplitudes, atol=1e-12)
    params = spec.node_parameters()
    assert params['shaper.method'] == 'sna_si' and params['shaper.mode2.method'] == 'zv'
    assert params['shaper.mode2.frequency_hz'] == 2.1
    again = planned_shaper(params)
    np.testing.assert_allclose(again.times, product.times, atol=1e-12)
    # Both modes: V = V1 * V2 at any frequency (eq. (1) of a convolution).
    w = 2 * np.pi * 2.1
    assert residual_vibration(spec.shaper.amplitudes, spec.shaper.times, w, 0.0) < 1e-9
    assert 'shaper.mode2.method' not in parse_spec('zv').node_parameters()


@pytest.mark.parametrize('text, words', [('zv*', 'empty factor'), ('zv*zv*zv', '3 factors'),
                                         ('zv*foo', "unknown method 'foo'"),
                                         ('zv*zv:frequency_hz=-1', 'frequency_hz')])
def test_bad_convolutions_are_refused_in_one_line(text, words):
    with pytest.raises(ExperimentError, match=words) as exc:
        parse_spec(text)
    assert '\n' not in str(exc.value)


def test_second_mode_row_fields():
    spec = parse_spec('um_zv')
    row = result_row(spec, 0.4, 1, 0.01, 0.05, (0.671, 2.267), (0.006, 0.003))
    assert row['second_mode_frequency_hz'] == 2.267
    assert row['measured_second_mode_vibration'] == pytest.approx(200.0)
    v2 = 100 * residual_vibration(spec.shaper.amplitudes, spec.shaper.times, 2 * np.pi * 2.267, 0)
    assert row['theoretical_second_mode_vibration'] == pytest.approx(v2)
    assert row['measured_vibration'] == pytest.approx(20.0)
    assert 'second_mode_frequency_hz' not in result_row(spec, 0.4, 1, 0.01, 0.05)


def test_payload_below_hook_from_joint_state_angles_is_the_crane_s_payload():
    """What payload_camera draws from joint_states is where the crane has the payload."""
    from crane_sim.camera import payload_below_hook, payload_in_camera
    from crane_sim.dynamics import Crane, CraneParams
    crane = Crane(CraneParams(length=0.4, rigging_length=0.2))
    crane.state.swing_x, crane.state.swing_y = 0.05, -0.02
    crane.state.rig_x, crane.state.rig_y = -0.08, 0.03
    _, psx, psy = crane.payload_swing()
    hook = payload_in_camera(0.4, crane.state.swing_x, crane.state.swing_y)
    np.testing.assert_allclose(hook, crane.hook_offset(), atol=1e-12)
    np.testing.assert_allclose(payload_below_hook(hook, 0.2, psx, psy), crane.payload_offset(),
                               atol=1e-12)
