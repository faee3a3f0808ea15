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

"""camera_info lens models: points OpenCV distorts come back; frames through a lens track."""
from crane_sim.camera import payload_in_camera, PayloadRenderer, PinholeCamera
from crane_sim.lens import Lens, UnusableCameraModel
from crane_sim.tracker import PayloadTracker
from driver_frames import distorted_frame
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from suite_size import size

pytestmark = pytest.mark.opencv

#: A 640x480 webcam, f = 500 px.
WEBCAM = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5)
IDENTITY = [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]
LENSES = {
    'plumb_bob': [-0.25, 0.08, 1e-3, -5e-4, -0.01],        # a common webcam
    'rational_polynomial': [0.3, -0.1, 1e-3, 2e-4, 0.02, 0.6, -0.05, 0.04],
    'equidistant': [-0.02, 0.01, -0.004, 0.001],            # a fisheye
}


def info(model, d, cam=WEBCAM, k=None, r=IDENTITY, p=None, rectified=False, **window):
    k = cam.k.ravel().tolist() if k is None else k
    p = cam.camera_info_fields()['p'] if p is None else p
    return Lens.from_camera_info(cam.width, cam.height, model, d, k, r, p, rectified, **window)


def distort(model, d, points, cam=WEBCAM):
    """Frame pixels of camera-frame `points` (N, 3), by OpenCV's own models."""
    import cv2
    if model == 'equidistant':
        xy = (points[:, :2] / points[:, 2:]).reshape(-1, 1, 2)
        return cv2.fisheye.distortPoints(xy, cam.k, np.array(d))[:, 0]
    uv, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), cam.k, np.array(d))
    return uv[:, 0]


def grid_points(cam=WEBCAM, margin=0.9):
    """Camera-frame points whose pinhole images fill `margin` of the frame."""
    lo, hi = (1 - margin) / 2, (1 + margin) / 2
    u, v = np.meshgrid(np.linspace(cam.width * lo, cam.width * hi, 9),
                       np.linspace(cam.height * lo, cam.height * hi, 7))
    return cam.pixel_to_range(u.ravel(), v.ravel(), 1.2)


@pytest.mark.parametrize('model', list(LENSES))
def test_points_distorted_by_opencv_come_back(model):
    lens = info(model, LENSES[model])
    assert lens.model == model
    points = grid_points()
    uv = distort(model, LENSES[model], points)
    ideal = WEBCAM.project(points)
    # The lens moves these points by up to tens of pixels...
    assert np.abs(uv - ideal).max() > 5.0
    # ... and the lens model takes them back to the pinhole's pixels.
    pu, pv = lens.to_pinhole(uv[:, 0], uv[:, 1])
    np.testing.assert_allclose(np.stack([pu, pv], -1), ideal, atol=1e-4)
    fu, fv = lens.from_pinhole(ideal[:, 0], ideal[:, 1])
    np.testing.assert_allclose(np.stack([fu, fv], -1), uv, atol=1e-6)


def test_a_webcam_lens_moves_a_point_200_px_off_centre_by_9_px():
    """k1 = -0.25 (the issue's webcam): a point seen 200 px out is 9.15 px farther out."""
    lens = info('plumb_bob', [-0.25, 0, 0, 0, 0], WEBCAM)
    # r_d = r (1 + k1 r^2) with r_d = 200 / 500, solved by fixed point.
    r = 0.4
    for _ in range(50):
        r = 0.4 + 0.25 * r ** 3
    pu, pv = lens.to_pinhole(WEBCAM.cx + 200.0, WEBCAM.cy)
    assert pu - (WEBCAM.cx + 200.0) == pytest.approx(500.0 * r - 200.0, abs=1e-4)
    assert 500.0 * r - 200.0 == pytest.approx(9.15, abs=0.01)
    assert pv == pytest.approx(WEBCAM.cy, abs=1e-9)


def test_zero_distortion_is_the_identity_and_costs_nothing():
    for d in ([0.0] * 5, [], [0.0] * 8):
        lens = info('plumb_bob' if len(d) != 8 else 'rational_polynomial', d)
        assert lens.model == 'none' and lens.pinhole == WEBCAM
        u, v = lens.to_pinhole(12.25, 400.5)
        assert (float(u), float(v)) == (12.25, 400.5)


def test_a_rectified_frame_uses_p_and_r():
    # image_proc's output: P is a new camera, R a rotation; K and D do not count.
    p = [450.0, 0, 300.0, 0, 0, 455.0, 250.0, 0, 0, 0, 1.0, 0]
    c, s = np.cos(0.05), np.sin(0.05)
    r = [c, 0, s, 0, 1, 0, -s, 0, c]
    lens = info('unknown_model', [9.0], k=[0.0] * 9, p=p, r=r, rectified=True)
    assert (lens.pinhole.fx, lens.pinhole.fy, lens.pinhole.cx, lens.pinhole.cy) == \
        (450.0, 455.0, 300.0, 250.0)
    # A camera-frame point X is seen in the rectified frame at R X, through P.
    rot = np.reshape(r, (3, 3))
    points = grid_points()
    rect = points @ rot.T
    uv = np.stack([450.0 * rect[:, 0] / rect[:, 2] + 300.0,
                   455.0 * rect[:, 1] / rect[:, 2] + 250.0], -1)
    pu, pv = lens.to_pinhole(uv[:, 0], uv[:, 1])
    np.testing.assert_allclose(np.stack([pu, pv], -1), lens.pinhole.project(points), atol=1e-9)
    # R all zeros (no calibration) or the identity: P alone.
    for r in ([0.0] * 9, IDENTITY):
        assert info('plumb_bob', [], p=p, r=r, rectified=True).model == 'none'


NAN = float('nan')


@pytest.mark.parametrize('kw, reason', [
    ({'k': [0.0] * 9}, 'K is all zeros: the camera is not calibrated'),
    ({'k': [500.0, 0, 320, 0, NAN, 240, 0, 0, 1]}, 'K is not finite'),
    ({'k': [500.0, 0, 320, 0, 500, 240]}, 'K has 6 values, not 9'),
    ({'k': [-500.0, 0, 320, 0, 500, 240, 0, 0, 1]}, 'K is not a camera matrix'),
    ({'k': [500.0, 0, 320, 0, 500, 240, 0, 0, 0]}, 'K is not a camera matrix'),
    ({'model': 'fisheye'}, "distortion_model 'fisheye' is not one of plumb_bob"),
    ({'model': ''}, "distortion_model '' is not one of"),
    ({'d': [0.1, 0.0, 0.0]}, 'D has 3 coefficients; plumb_bob takes 4 or 5'),
    ({'model': 'equidistant', 'd': [0.1] * 5}, 'equidistant takes 4'),
    ({'d': [NAN, 0, 0, 0, 0]}, 'D is not finite'),
    ({'rectified': True, 'p': [0.0] * 12}, 'P is all zeros'),
    ({'rectified': True, 'r': [1.0, 0, 0, 0, 1, 0, 0, 0, 2]}, 'R is not a rotation'),
    ({'cam': PinholeCamera(0, 480)}, 'size 0x480 has no pixels'),
    ({'roi': (600, 0, 41, 480)}, r'roi 41x480 at \(600, 0\) is not a window of the 640x480'),
    ({'roi': (0, 1, 640, 480)}, 'is not a window of the 640x480 calibrated frame'),
    ({'roi': (5, 5, 0, 0)}, r'roi 0x0 at \(5, 5\) is not a window'),
    ({'binning_x': 641}, 'binning 641x1 leaves no pixels of the 640x480 frame'),
    ({'binning_y': 2 ** 32 - 1, 'roi': (0, 0, 64, 48)}, 'leaves no pixels of the 64x48 frame'),
    ({'binning_x': -2}, 'must be whole numbers >= 0'),
    ({'binning_x': 1.5}, 'must be whole numbers >= 0'),
    ({'roi': (0, 0, 64)}, 'must be whole numbers >= 0'),
    ({'roi': (0, 0, NAN, 48)}, 'must be whole numbers >= 0'),
])
def test_unusable_models_are_refused_with_the_reason(kw, reason):
    kw = dict({'model': 'plumb_bob', 'd': [0.0] * 5}, **kw)
    with pytest.raises(UnusableCameraModel, match=reason):
        info(kw.pop('model'), kw.pop('d'), **kw)


@settings(max_examples=size(300, 50), deadline=None)
@given(model=st.sampled_from(list(LENSES) + ['', 'none']),
       d=st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), max_size=9),
       k=st.lists(st.sampled_from([0.0, 1.0, -1.0, 500.0, 320.0, NAN, float('inf')]),
                  min_size=9, max_size=9),
       rectified=st.booleans())
def test_fuzz_any_camera_model_is_usable_or_refused(model, d, k, rectified):
    try:
        lens = info(model, d, k=k, p=k + [0.0, 0.0, 0.0], rectified=rectified)
    except UnusableCameraModel as exc:
        assert str(exc) and '\n' not in str(exc)
        return
    with np.errstate(all='ignore'):
        u, v = lens.to_pinhole(np.array([0.0, 320.0]), np.array([0.0, 240.0]))
    assert np.shape(u) == (2,)


def window_pixels(lens, model, d, points, rectified=False):
    """
    Pixels of `points` in the binned / cropped frame: the full frame's, moved and scaled.

    The full-resolution model projects them; image_geometry's reading of a
    window at (x0, y0) binned (bx, by) takes full pixel u to (u - x0) / bx.
    """
    full = WEBCAM.project(points) if rectified else distort(model, d, points)
    _, _, x0, y0, _, _, bx, by = lens.window
    return (full[:, 0] - x0) / bx, (full[:, 1] - y0) / by


def unit(rays):
    return rays / np.linalg.norm(rays, axis=-1, keepdims=True)


WINDOWS = [{'binning_x': 2, 'binning_y': 2},
           {'roi': (100, 60, 400, 300)},
           {'binning_x': 2, 'binning_y': 3, 'roi': (101, 33, 500, 421)},
           {'binning_x': 4, 'binning_y': 0, 'roi': (0, 0, 640, 480)}]


@pytest.mark.parametrize('window', WINDOWS)
@pytest.mark.parametrize('model', list(LENSES) + ['rectified'])
def test_a_binned_or_cropped_frame_sees_the_rays_of_the_full_frame(model, window):
    """Full-resolution pixels moved into the window come back to their rays within 1e-6."""
    rectified = model == 'rectified'
    d = [] if rectified else LENSES[model]
    lens = info('plumb_bob' if rectified else model, d, rectified=rectified, **window)
    full_w, full_h, x0, y0, w, h, bx, by = lens.window
    assert (lens.pinhole.width, lens.pinhole.height) == (w // bx, h // by)
    points = grid_points()
    u, v = window_pixels(lens, model, d, points, rectified)
    pu, pv = lens.to_pinhole(u, v)
    np.testing.assert_allclose(unit(lens.pinhole.ray(pu, pv)), unit(points), atol=1e-6)
    # And back: the renderer's direction, pinhole pixel -> window pixel.
    ideal = lens.pinhole.project(points)
    fu, fv = lens.from_pinhole(ideal[:, 0], ideal[:, 1])
    np.testing.assert_allclose(np.stack([fu, fv], -1), np.stack([u, v], -1), atol=1e-6)
    # Read without its window, the same frame pixels are other rays.
    plain = info('plumb_bob' if rectified else model, d, rectified=rectified)
    pu, pv = plain.to_pinhole(u, v)
    assert np.abs(unit(plain.pinhole.ray(pu, pv)) - unit(points)).max() > 1e-2


def test_the_whole_frame_unbinned_is_no_window_and_sizes_are_checked():
    for window in ({}, {'binning_x': 1, 'binning_y': 0}, {'roi': (0, 0, 640, 480)}):
        lens = info('plumb_bob', LENSES['plumb_bob'], **window)
        assert lens.window is None and lens.pinhole == WEBCAM
        assert lens.frame_refusal(640, 480) == ''
        assert lens.frame_refusal(320, 240) == 'a 320x240 frame under a 640x480 camera_info'
    lens = info('plumb_bob', [], binning_x=2, binning_y=2, roi=(0, 40, 640, 400))
    assert lens.frame_refusal(320, 200) == ''
    assert lens.frame_refusal(640, 400) == (
        'a 640x400 frame under a 320x200 camera_info (the 640x400 window at (0, 40) of '
        '640x480, binned 2x2)')


def _inside(size):
    """Draw an offset and a length that stay inside `size` pixels."""
    return st.integers(0, size - 1).flatmap(lambda at: st.tuples(st.just(at),
                                                                 st.integers(1, size - at)))


#: Windows inside the 640x480 frame, the whole frame, and any uint32 values at all.
ROIS = st.one_of(
    st.tuples(_inside(640), _inside(480)).map(lambda xy: [xy[0][0], xy[1][0], xy[0][1],
                                                          xy[1][1]]),
    st.just([0, 0, 0, 0]),
    st.lists(st.one_of(st.integers(0, 700), st.sampled_from([2 ** 31, 2 ** 32 - 1])),
             min_size=4, max_size=4))


@settings(max_examples=size(300, 60), deadline=None)
@given(binning=st.lists(st.one_of(st.integers(0, 8), st.integers(0, 8),
                                  st.integers(0, 2 ** 32 - 1)), min_size=2, max_size=2),
       roi=ROIS,
       model=st.sampled_from(['plumb_bob', 'equidistant', 'rectified']))
def test_fuzz_any_binning_and_roi_is_a_window_or_refused(binning, roi, model):
    """Zero, huge and out-of-frame values: a one-line refusal, or a window whose rays hold."""
    rectified = model == 'rectified'
    d = [] if rectified else LENSES[model]
    try:
        lens = info('plumb_bob' if rectified else model, d, rectified=rectified,
                    binning_x=binning[0], binning_y=binning[1], roi=tuple(roi))
    except UnusableCameraModel as exc:
        assert str(exc) and '\n' not in str(exc)
        x0, y0, w, h = roi
        bx, by = max(binning[0], 1), max(binning[1], 1)
        if roi == [0, 0, 0, 0]:
            w, h = 640, 480
        assert not (0 < w and 0 < h and x0 + w <= 640 and y0 + h <= 480
                    and w // bx > 0 and h // by > 0), (binning, roi, str(exc))
        return
    width, height = lens.pinhole.width, lens.pinhole.height
    assert width >= 1 and height >= 1 and lens.frame_refusal(width, height) == ''
    assert '\n' not in lens.frame_refusal(width + 1, height) != ''
    if lens.window is None:
        return
    points = grid_points(margin=0.5)
    u, v = window_pixels(lens, model, d, points, rectified)
    pu, pv = lens.to_pinhole(u, v)
    np.testing.assert_allclose(unit(lens.pinhole.ray(pu, pv)), unit(points), atol=1e-6)


@pytest.mark.parametrize('model', ['plumb_bob', 'equidistant'])
def test_the_tracker_takes_the_lens_out(model):
    """A payload 180 px off centre on a webcam's lens: through the lens within 0.5 mm."""
    renderer = PayloadRenderer(WEBCAM, noise_std=0.0)
    lens = info(model, LENSES[model])
    with_lens = PayloadTracker(WEBCAM, lens=lens)
    pinhole = PayloadTracker(WEBCAM)
    worst, naive = 0.0, 0.0
    for sx, sy in ((0.38, 0.0), (-0.25, 0.28), (0.0, -0.35)):     # 180-200 px off centre
        truth = payload_in_camera(1.2, sx, sy)
        frame = distorted_frame(model, LENSES[model], WEBCAM, renderer.render(truth))
        res = with_lens.locate(frame, range_m=1.2)
        worst = max(worst, np.linalg.norm([res.x, res.y, res.z] - truth))
        res = pinhole.locate(frame, range_m=1.2)
        naive = max(naive, np.linalg.norm([res.x, res.y, res.z] - truth))
    assert worst < 0.5e-3
    assert naive > 4e-3     # without the lens: millimetres off


def test_a_calibration_file_is_read_or_refused_with_the_reason(tmp_path):
    from crane_sim.lens import camera_info_from_yaml
    good = tmp_path / 'cam.yaml'
    good.write_text(
        'image_width: 640\nimage_height: 480\ncamera_name: webcam\n'
        'camera_matrix: {rows: 3, cols: 3, data: [500, 0, 319.5, 0, 500, 239.5, 0, 0, 1]}\n'
        'distortion_model: plumb_bob\n'
        'distortion_coefficients: {rows: 1, cols: 5, data: [-0.25, 0.07, 0, 0, 0]}\n'
        'rectification_matrix: {rows: 3, cols: 3, data: [1, 0, 0, 0, 1, 0, 0, 0, 1]}\n'
        'projection_matrix: {rows: 3, cols: 4, data: [500, 0, 319.5, 0, 0, 500, 239.5, 0, '
        '0, 0, 1, 0]}\n')
    for url in (f'file://{good}', str(good)):
        info = camera_info_from_yaml(url)
        assert (info['width'], info['height'], info['distortion_model']) == \
            (640, 480, 'plumb_bob')
        assert info['k'] == WEBCAM.k.ravel().tolist() and info['d'][0] == -0.25
        assert Lens.from_camera_info(**info).model == 'plumb_bob'
    short = tmp_path / 'short.yaml'
    short.write_text(good.read_text().replace('[500, 0, 319.5, 0, 500, 239.5, 0, 0, 1]',
                                              '[500, 0, 319.5]'))
    for url, reason in ((f'file://{tmp_path}/none.yaml', 'No such file'),
                        ('package://cam/cam.yaml', 'only file:// URLs are read'),
                        (f'file://{short}', 'camera_matrix has 3 values, not 9')):
        with pytest.raises(ValueError, match=reason):
            camera_info_from_yaml(url)
