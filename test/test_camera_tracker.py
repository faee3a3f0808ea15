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

"""Camera model, payload renderer, tracker and residual-swing fit (no ROS)."""
from crane_sim.camera import payload_in_camera, PayloadRenderer, PinholeCamera, swing_from_payload
from crane_sim.tracker import FAILURE_REASONS, PayloadTracker, residual_amplitude
from hypothesis import given, settings, strategies as st
from input_shaper_ros.pendulum import natural_frequency_hz
import numpy as np
import pytest
from suite_size import size

CAM = PinholeCamera()


def pixel_error(result, truth, cam=CAM):
    """Tracker position error expressed in pixels at the payload's depth."""
    return np.hypot(result.x - truth[0], result.y - truth[1]) * cam.fx / truth[2]


# ---------------------------------------------------------------- geometry
def test_swing_geometry_round_trip_and_small_angle():
    rng = np.random.default_rng(0)
    length = rng.uniform(0.3, 2.0, 500)
    sx, sy = rng.uniform(-1.2, 1.2, (2, 500))
    p = payload_in_camera(length, sx, sy)
    np.testing.assert_allclose(np.linalg.norm(p, axis=-1), length, rtol=1e-12)
    back = swing_from_payload(p)
    np.testing.assert_allclose(back[0], length, rtol=1e-12)
    np.testing.assert_allclose(back[1], sx, atol=1e-12)
    np.testing.assert_allclose(back[2], sy, atol=1e-12)
    # x ~ L sx, y ~ L sy: second-order agreement for small swings.
    p = payload_in_camera(1.0, 0.01, -0.02)
    np.testing.assert_allclose(p, [0.01, -0.02, 1.0], atol=3e-4)
    assert payload_in_camera(1.0, 0.0, 0.0).tolist() == [0.0, 0.0, 1.0]


def test_projection_round_trip():
    rng = np.random.default_rng(1)
    u = rng.uniform(0, CAM.width - 1, 200)
    v = rng.uniform(0, CAM.height - 1, 200)
    depth = rng.uniform(0.3, 2.0, 200)
    pts = CAM.pixel_to_camera(u, v, depth)
    np.testing.assert_allclose(pts[:, 2], depth)
    np.testing.assert_allclose(CAM.project(pts), np.stack([u, v], 1), atol=1e-9)
    on_sphere = CAM.pixel_to_range(u, v, depth)
    np.testing.assert_allclose(np.linalg.norm(on_sphere, axis=1), depth, rtol=1e-12)
    np.testing.assert_allclose(CAM.project(on_sphere), np.stack([u, v], 1), atol=1e-9)
    # The optical axis goes through the principal point.
    np.testing.assert_allclose(CAM.project([[0.0, 0.0, 1.0]]), [[CAM.cx, CAM.cy]])


def test_camera_info_fields():
    f = CAM.camera_info_fields()
    assert (f['width'], f['height'], f['distortion_model']) == (160, 120, 'plumb_bob')
    assert f['d'] == [0.0] * 5 and len(f['k']) == 9 and len(f['r']) == 9
    k = np.reshape(f['k'], (3, 3))
    p = np.reshape(f['p'], (3, 4))
    np.testing.assert_array_equal(p[:, :3], k)
    np.testing.assert_array_equal(p[:, 3], 0.0)
    assert PinholeCamera.from_k(f['width'], f['height'], f['k']) == CAM


def test_default_field_of_view_holds_the_workspace():
    """|x|, |y| <= 0.25 m at depth >= 0.38 m keeps the 3 cm payload 4 px inside."""
    renderer = PayloadRenderer(CAM)
    for z in (0.38, 0.6, 1.0, 1.6):
        for x in (-0.25, 0.25):
            for y in (-0.25, 0.25):
                p = np.array([x, y, z])
                (u, v), = CAM.project(p)
                r = renderer.image_radius_px(p)
                assert min(u - r, v - r) >= 4.0
                assert u + r <= CAM.width - 1 - 4.0 and v + r <= CAM.height - 1 - 4.0
    assert np.degrees(2 * np.arctan(CAM.width / 2 / CAM.fx)) == pytest.approx(93.7, abs=0.05)
    assert np.degrees(2 * np.arctan(CAM.height / 2 / CAM.fy)) == pytest.approx(77.3, abs=0.05)


# ---------------------------------------------------------------- renderer
def test_renderer_frames_are_seeded_mono8_with_the_stated_noise():
    p = payload_in_camera(0.8, 0.05, -0.03)
    a = PayloadRenderer(CAM, seed=3).render(p)
    b = PayloadRenderer(CAM, seed=3).render(p)
    c = PayloadRenderer(CAM, seed=4).render(p)
    assert a.dtype == np.uint8 and a.shape == (120, 160)
    np.testing.assert_array_equal(a, b)
    assert np.any(a != c)
    empty = PayloadRenderer(CAM, seed=5, noise_std=2.0).render([0.0, 0.0, -1.0])
    assert abs(empty.mean() - 40.0) < 0.1
    assert empty.std() == pytest.approx(2.0, rel=0.05)


def test_rendered_disc_has_the_projected_radius_and_brightness():
    renderer = PayloadRenderer(CAM, noise_std=0.0)
    for length in (0.38, 1.0, 1.6):
        p = payload_in_camera(length, 0.02, 0.01)
        img = renderer.render(p).astype(float)
        r = renderer.image_radius_px(p)
        area = (img - 40.0).sum() / (220.0 - 40.0)
        # Rounding to grey levels costs at most 0.5 / 180 px per pixel.
        assert area == pytest.approx(np.pi * r * r, rel=0.01)
        (u, v), = CAM.project(p)
        assert img[int(round(v)), int(round(u))] > 200
    assert PayloadRenderer(CAM, payload_radius_m=0.03).image_radius_px([0, 0, 1.6]) == \
        pytest.approx(75 * 0.03 / np.sqrt(1.6 ** 2 - 0.03 ** 2))


# ---------------------------------------------------------------- tracker
def _workspace(rng, n, length):
    """Swings filling |x|, |y| <= 0.25 m (or 30 deg) at cable length `length`."""
    lim = min(0.25 / length, np.radians(30.0))
    return rng.uniform(-lim, lim, (n, 2))


def predicted_centroid_sigma_px(radius_px, noise_std, contrast=180.0, halo_px=2.5):
    """
    Centroid noise per axis: noise * sqrt(sum of du^2 over the window) / m00.

    The window is the blob dilated by ~2.5 px; grey-level rounding adds
    1/12 to the noise variance.
    """
    big = radius_px + halo_px
    noise = np.sqrt(noise_std ** 2 + 1.0 / 12.0)
    return noise * np.sqrt(np.pi * big ** 4 / 4.0) / (contrast * np.pi * radius_px ** 2)


@pytest.mark.parametrize('length', [0.38, 1.0, 1.6])
@pytest.mark.parametrize('noise', [0.0, 2.0])
@pytest.mark.opencv
def test_tracker_recovers_positions_over_the_workspace(length, noise):
    rng = np.random.default_rng(int(length * 100) + int(noise))
    renderer = PayloadRenderer(CAM, noise_std=noise, seed=7)
    tracker = PayloadTracker(CAM)
    errs, errs_m = [], []
    for sx, sy in _workspace(rng, 150, length):
        p = payload_in_camera(length, sx, sy)
        res = tracker.locate(renderer.render(p), range_m=length)
        assert res is not None, tracker.last_failure
        errs.append(pixel_error(res, p))
        errs_m.append(np.linalg.norm([res.x - p[0], res.y - p[1], res.z - p[2]]))
    # Systematic error (rendering model, centroid window): measured 0.007 px
    # at worst noise-free. Noise adds a 2-D Gaussian error: its 95th
    # percentile is 2.45 sigma, and 5 sigma is exceeded with p = 4e-6.
    bias = 0.008
    sigma = predicted_centroid_sigma_px(renderer.image_radius_px([0, 0, length]),
                                        np.hypot(noise, 0.0)) if noise else 0.0
    assert np.percentile(errs, 95) < bias + 3.0 * sigma
    assert max(errs) < bias + 5.0 * sigma
    # The same in metres (1 px = z / f): at 1.6 m with noise 2, sigma is
    # 0.024 px = 0.5 mm; 3D errors include the range along the ray only
    # through the pixel error, so they scale alike.
    assert max(errs_m) < (bias + 5.0 * sigma) * length / CAM.fx * 1.02


@pytest.mark.opencv
def test_tracked_swing_angles_match_ground_truth():
    rng = np.random.default_rng(5)
    renderer = PayloadRenderer(CAM, seed=9)
    tracker = PayloadTracker(CAM)
    worst = 0.0
    for length in (0.38, 0.8, 1.6):
        for sx, sy in _workspace(rng, 40, length):
            res = tracker.locate(renderer.render(payload_in_camera(length, sx, sy)),
                                 range_m=length)
            _, tx, ty = swing_from_payload([res.x, res.y, res.z])
            worst = max(worst, abs(tx - sx), abs(ty - sy))
    # 0.09 px at 1.6 m is 1.9 mm, 0.07 deg.
    assert np.degrees(worst) < 0.1


@pytest.mark.opencv
def test_tracker_depth_options():
    renderer = PayloadRenderer(CAM, noise_std=0.0)
    tracker = PayloadTracker(CAM)
    length, sx, sy = 0.9, 0.2, -0.15
    p = payload_in_camera(length, sx, sy)
    img = renderer.render(p)
    exact = tracker.locate(img, depth_m=p[2])
    np.testing.assert_allclose([exact.x, exact.y, exact.z], p, atol=1e-4)
    # depth = cable length overestimates by 1 / cos of the swing.
    naive = tracker.locate(img, depth_m=length)
    assert naive.z == pytest.approx(length)
    assert naive.x / p[0] == pytest.approx(length / p[2], rel=1e-3)
    # No depth: from the apparent radius, within 2 % up to 1 m.
    est = tracker.locate(img)
    assert np.linalg.norm([est.x, est.y, est.z]) == pytest.approx(length, rel=0.02)
    assert est.radius_px == pytest.approx(renderer.image_radius_px(p), rel=0.02)
    assert est.area_px > 0


@pytest.mark.opencv
def test_not_found_cases_return_none_with_a_reason():
    tracker = PayloadTracker(CAM)
    renderer = PayloadRenderer(CAM, seed=11)
    cases = {
        'not_found': [
            renderer.render([0.0, 0.0, -1.0]),            # behind the camera
            renderer.render([2.0, 0.0, 0.5]),             # far out of view
            np.zeros((120, 160), np.uint8),               # black
            np.full((120, 160), 255, np.uint8),           # saturated
            PayloadRenderer(CAM, seed=1, noise_std=20.0).render([0, 0, -1]),  # heavy noise
        ],
        'border': [
            renderer.render([0.39, 0.0, 0.38]),           # straddles the right edge
            renderer.render([0.0, -0.275, 0.38]),         # straddles the top edge
        ],
    }
    tiny = np.full((120, 160), 40, np.uint8)
    tiny[60, 80] = 250  # a hot pixel, not a payload
    cases['too_small'] = [tiny]
    for reason, images in cases.items():
        assert reason in FAILURE_REASONS
        for img in images:
            assert tracker.locate(img, range_m=1.0) is None
            assert tracker.last_failure == reason
    # A found payload clears the failure.
    assert tracker.locate(renderer.render([0.0, 0.0, 1.0])) is not None
    assert tracker.last_failure is None
    with pytest.raises(ValueError):
        tracker.locate(np.zeros((10, 10), np.uint8))


@pytest.mark.opencv
def test_hot_pixels_do_not_move_the_payload():
    renderer = PayloadRenderer(CAM, seed=2)
    tracker = PayloadTracker(CAM)
    p = payload_in_camera(1.2, 0.1, 0.05)
    img = renderer.render(p)
    img[5, 5] = img[100, 150] = 255
    res = tracker.locate(img, range_m=1.2)
    assert pixel_error(res, p) < 0.06


@settings(max_examples=size(150, 25), deadline=None)
@given(length=st.floats(0.38, 1.6), sx=st.floats(-0.3, 0.3), sy=st.floats(-0.3, 0.3),
       seed=st.integers(0, 2 ** 31))
@pytest.mark.opencv
def test_property_tracker_inverts_the_renderer(length, sx, sy, seed):
    p = payload_in_camera(length, sx, sy)
    (u, v), = CAM.project(p)
    r = PayloadRenderer(CAM).image_radius_px(p)
    res = PayloadTracker(CAM).locate(PayloadRenderer(CAM, seed=seed).render(p), range_m=length)
    if min(u - r, v - r, CAM.width - 1 - u - r, CAM.height - 1 - v - r) >= 4.0:
        assert res is not None
    if res is not None:
        # Never a bogus position: anything returned is accurate. 0.12 px is
        # six times the noise-limited standard deviation at 1.6 m.
        assert pixel_error(res, p) < 0.12
        assert np.hypot(res.u - u, res.v - v) < 0.12


# ---------------------------------------------------------------- residual fit
def test_residual_fit_recovers_a_known_sinusoid():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 10.0, 1 / 30)
    f, amp = 0.6, 1.5e-3
    x = amp * np.cos(2 * np.pi * f * (t - 2.0) + 0.7) + 2e-4
    noise = 5e-4  # per-sample noise a third of the amplitude
    fit = residual_amplitude(t, x + rng.normal(0, noise, t.size),
                             rng.normal(0, noise, t.size), start_time=2.0)
    # Standard error of the amplitude: noise * sqrt(2 / N) = 3.6e-5 m.
    assert fit.amplitude == pytest.approx(amp, abs=1.5e-4)
    assert fit.amplitude_x == pytest.approx(amp, abs=1.5e-4)
    assert fit.frequency_hz == pytest.approx(f, rel=5e-3)
    assert fit.offset_x == pytest.approx(2e-4, abs=1e-4)
    assert fit.rms_residual == pytest.approx(noise, rel=0.1)
    assert fit.n_samples == int(np.sum(t >= 2.0))
    # A known frequency and a fit window.
    fit2 = residual_amplitude(t, x, start_time=2.0, end_time=8.0, frequency_hz=f)
    assert fit2.amplitude == pytest.approx(amp, rel=1e-9)
    assert fit2.n_samples == int(np.sum((t >= 2.0) & (t <= 8.0)))


def test_residual_fit_semi_major_axis_gaps_and_damping():
    t = np.arange(0.0, 12.0, 1 / 30)
    w = 2 * np.pi * 0.5
    # Elliptical swing: semi-axes 3 and 1 mm, rotated 30 deg.
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    a, b = 3e-3 * np.cos(w * t), 1e-3 * np.sin(w * t)
    x, y = c * a - s * b, s * a + c * b
    x[50:80] = np.nan  # frames where the payload was lost
    fit = residual_amplitude(t, x, y)
    assert fit.amplitude == pytest.approx(3e-3, rel=1e-6)
    assert fit.n_samples == t.size - 30
    decay = 0.05
    xd = 2e-3 * np.exp(-decay * (t - 1.0)) * np.sin(w * t)
    fit = residual_amplitude(t, xd, start_time=1.0, damped=True)
    assert fit.decay_rate == pytest.approx(decay, rel=1e-3)
    assert fit.amplitude == pytest.approx(2e-3, rel=1e-4)  # envelope at start_time
    with pytest.raises(ValueError):
        residual_amplitude(t[:5], x[:5])


@pytest.mark.parametrize('length, amp, tol', [
    # Measured over 10 seeds: worst error 0.006 mm at 0.38 m, 0.07 mm at 1.6 m.
    (0.38, 0.5e-3, 0.02e-3), (1.6, 0.5e-3, 0.15e-3), (1.6, 3e-3, 0.15e-3), (1.0, 60e-3, 0.1e-3),
])
@pytest.mark.opencv
def test_residual_amplitude_from_rendered_frames(length, amp, tol):
    """Camera -> tracker -> fit recovers a sub-mm residual swing (10 s at 30 fps)."""
    renderer = PayloadRenderer(CAM, seed=int(amp * 1e5))
    tracker = PayloadTracker(CAM)
    f = natural_frequency_hz(length)
    t = np.arange(0.0, 10.0, 1 / 30)
    # Swing along a diagonal, so both image axes take part.
    disp = amp * np.cos(2 * np.pi * f * t + 1.0)
    sy = np.arcsin(disp * 0.6 / length)
    sx = np.arcsin(disp * 0.8 / (length * np.cos(sy)))
    pos = []
    for k in range(t.size):
        res = tracker.locate(renderer.render(payload_in_camera(length, sx[k], sy[k])),
                             range_m=length)
        pos.append((res.x, res.y))
    pos = np.array(pos)
    fit = residual_amplitude(t, pos[:, 0], pos[:, 1])
    assert fit.amplitude == pytest.approx(amp, abs=tol)
    assert fit.frequency_hz == pytest.approx(f, rel=0.02)


@pytest.mark.parametrize('length', [0.46, 1.57])
@pytest.mark.opencv
def test_camera_measured_vibration_matches_the_simulated_swing(length):
    """
    Crane dynamics -> frames -> tracker -> fit, against a fit of the true swing.

    The experiment's measure: ZV-shaped over unshaped residual swing, fitted
    over 1.5 swing periods at 30 fps. Measured over 10 seeds, the camera
    moves it by at most 0.21 pp (std 0.09 pp) at 1.57 m, 0.04 pp at 0.46 m.
    """
    from crane_sim.dynamics import Crane
    from crane_sim.analysis import MOVE_VELOCITY, plan_move

    def move(second_impulse_s, seed):
        crane = Crane()
        crane.reset(length=length)
        plan = plan_move(second_impulse_s, length, 1.5)
        crane.set_command(0.5 * MOVE_VELOCITY, 0.0)
        crane.advance_to(second_impulse_s)
        crane.set_command(MOVE_VELOCITY, 0.0)
        ts = np.arange(np.ceil(plan.measure_start * 30) / 30, plan.measure_end, 1 / 30)
        renderer, tracker = PayloadRenderer(CAM, seed=seed), PayloadTracker(CAM)
        truth, seen = [], []
        for t in ts:
            crane.advance_to(t)
            p = payload_in_camera(*crane.payload_swing())
            res = tracker.locate(renderer.render(p), range_m=length)
            truth.append(p[:2])
            seen.append((res.x, res.y))
        return [residual_amplitude(ts, *np.array(xy).T, f_range_hz=(0.2, 2.0)).amplitude
                for xy in (truth, seen)]

    for seed in (1, 2):
        ref_truth, ref_seen = move(0.01, seed)           # the experiment's near-unshaped
        zv_truth, zv_seen = move(0.5 / 0.74, 10 + seed)  # ZV for 0.74 Hz
        assert abs(100 * zv_seen / ref_seen - 100 * zv_truth / ref_truth) < 0.5
        assert abs(ref_seen - ref_truth) < 0.3e-3
