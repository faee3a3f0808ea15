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


def info(model, d, cam=WEBCAM, k=None, r=IDENTITY, p=None, rectified=False):
    k = cam.k.ravel().tolist() if k is None else k
    p = cam.camera_info_fields()['p'] if p is None else p
    return Lens.from_camera_info(cam.width, cam.height, model, d, k, r, p, rectified)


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
