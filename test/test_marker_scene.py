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

"""The lab scene's rope and the harsh scene's distractors, drawn where the model puts them."""
from crane_sim.camera import PinholeCamera
from crane_sim.marker_scene import (face_side_m, LAB_CAMERA, LAB_LENS_DISTORTION, LabCamera,
                                    marker_pose, MarkerRenderer)
from crane_sim.marker_tracker import edge_fitted_corners, MarkerTracker
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

pytestmark = pytest.mark.opencv

WEBCAM = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5)
SIZE = 0.08
LAB_LENS = LabCamera(LAB_CAMERA, LAB_LENS_DISTORTION, seed=0).renderer_lens


def _plain(**kwargs):
    """Return a renderer of the ideal camera (no lens, noise or blur) over a plain floor."""
    return MarkerRenderer(WEBCAM, SIZE, noise_std=0.0, psf_sigma_px=0.0, **kwargs)


#: A rope thick enough to be 2 px wide at the payload (the scene's own is 1.5 mm).
THICK = 0.004


def _distance_to_segment(points, a, b):
    d = b - a
    t = np.clip((points - a) @ d / (d @ d), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * d), axis=1)


def test_the_rope_runs_from_the_payload_to_the_suspension_point():
    top = np.array([-0.15, 0.05, 0.0])          # the camera 0.15 m beside the suspension point
    pose = marker_pose(1.1, 0.12, -0.08, 0.3, suspension_point=top)
    renderer = _plain(rope_diameter_m=THICK)
    without = renderer.scene([pose])
    with_rope = renderer.scene([pose], rope_from=top)
    darker = without - with_rope
    # Every changed pixel lies on the rope's image: the rope's points projected
    # (it darkens the floor and the face, and is a shade lighter than the ink).
    rope = top + np.linspace(0.0, 1.0, 2001)[:, None] * (pose[0] - top)
    rope = rope[rope[:, 2] > 0.05]
    line = WEBCAM.project(rope)
    vs, us = np.nonzero(np.abs(darker) > 1.0)
    assert us.size > 200
    pixels = np.stack([us, vs], 1).astype(float)
    on_rope = _distance_to_segment(pixels, line[0], line[-1])
    # Within its half width there (plus a pixel's reach): f d / z, z where it passes.
    a, b, iz_a, iz_b = renderer.rope_in_image(top, pose[0])
    np.testing.assert_allclose(a, line[-1], atol=1e-9)         # it starts at the payload
    assert _distance_to_segment(b[None], line[0], line[-1])[0] < 1e-6
    t = np.clip((pixels - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    half = 0.5 * WEBCAM.fx * renderer.rope_diameter_m * (iz_a + t * (iz_b - iz_a))
    assert np.all(on_rope < half + 1.0)
    assert iz_a == pytest.approx(1.0 / pose[0][2])
    # And the whole way across the frame, over the floor and the face, the
    # pixels on its centre line are mostly rope (it is about 2 px wide or more).
    inside = (line[:, 0] > 2) & (line[:, 0] < 637) & (line[:, 1] > 2) & (line[:, 1] < 477)
    u, v = np.round(line[inside][::50]).astype(int).T
    assert len(u) > 5
    level = renderer.rope_level
    assert np.all(np.abs(with_rope[v, u] - level) <= 0.35 * np.abs(without[v, u] - level) + 0.1)
    # Its width is the rope's diameter at its depth: over the plain floor, each
    # column it crosses holds f d / z / cos(slope) of rope (pixel-area coverage).
    step = np.sign(line[0, 0] - line[-1, 0])
    for du in (60, 90, 120):
        u = int(round(line[-1, 0] + step * du))
        k = np.argmin(np.abs(line[:, 0] - u))
        slope = (line[k + 1, 1] - line[k - 1, 1]) / (line[k + 1, 0] - line[k - 1, 0])
        expected = WEBCAM.fx * renderer.rope_diameter_m / rope[k, 2] * np.hypot(1.0, slope)
        cover = darker[:, u] / (without[:, u] - renderer.rope_level)
        assert cover.sum() == pytest.approx(expected, rel=0.02)


def test_a_camera_on_the_rope_sees_it_as_a_point_and_draws_nothing():
    renderer = _plain()
    pose = marker_pose(1.0, 0.1, 0.05)
    assert renderer.rope_in_image(np.zeros(3), pose[0]) is None
    np.testing.assert_array_equal(renderer.scene([pose], rope_from=np.zeros(3)),
                                  renderer.scene([pose]))


@settings(max_examples=60, deadline=None)
@given(top=st.tuples(*[st.floats(-2.0, 2.0)] * 2, st.floats(-1.0, 0.5)),
       end=st.tuples(*[st.floats(-3.0, 3.0)] * 2, st.floats(-1.0, 3.0)))
def test_any_rope_is_drawn_inside_the_frame_or_not_at_all(top, end):
    renderer = _plain()
    img = np.full((WEBCAM.height, WEBCAM.width), 100.0, np.float32)
    line = renderer.rope_in_image(np.array(top), np.array(end))
    if line is not None:
        a, b, iz_a, iz_b = line
        for p in (a, b):
            assert -1.0 - 1e-6 <= p[0] <= WEBCAM.width + 1e-6
            assert -1.0 - 1e-6 <= p[1] <= WEBCAM.height + 1e-6
        assert iz_a > 0 and iz_b > 0
    renderer._draw_rope(img, np.array(top), np.array(end))
    assert np.all(np.isfinite(img)) and img.min() >= renderer.rope_level - 1e-3
    assert img.max() <= 100.0 + 1e-3


def test_the_lab_camera_beside_the_suspension_point_draws_the_rope_and_reads_the_marker():
    """Lab frames of a swing with the rope drawn: the marker is still measured in each."""
    lab = LabCamera(LAB_CAMERA, LAB_LENS_DISTORTION, seed=5, camera_offset_m=0.1)
    straight = LabCamera(LAB_CAMERA, LAB_LENS_DISTORTION, seed=5)
    tracker = MarkerTracker(LAB_CAMERA, 0.08, marker_id=0, lens=lab.renderer_lens)
    errors = []
    for k in range(30):
        t = k / 30.0
        swing = (0.15 * np.cos(2.86 * t), 0.07 * np.sin(2.86 * t))
        truth = np.mean([c for c, _ in lab.poses(t, 1.2, *swing)], axis=0)
        img = lab.render(t, 1.2, *swing)
        if k == 0:      # the rope: a dark line from the payload to the frame's edge
            plain = straight.render(t, 1.2, *swing)
            assert np.sum(img.astype(int) < plain.astype(int) - 15) > 100
        res = tracker.locate(img, range_m=1.2, suspension_point=lab.suspension_point)
        assert res is not None, k
        seen = np.array([res.x, res.y, res.z])
        errors.append(1e3 * np.arccos(min(1.0, seen @ truth / np.linalg.norm(seen)
                                          / np.linalg.norm(truth))))
    # The corners come from the marker's edges, the stretches under the rope
    # left out: the rope costs nothing (a corner search: up to 2 mrad).
    assert np.median(errors) < 0.15 and max(errors) < 0.5, errors


def test_the_harsh_floor_carries_light_patches_of_the_face_s_grey_and_apparent_size():
    depth = 2.5
    lab = LabCamera(WEBCAM, (0.0,) * 5, noise_std=0.0, seed=2, floor_depth_m=depth, harsh=True)
    renderer = lab.renderer
    floor = renderer.floor()
    face = face_side_m(SIZE)
    assert len(LabCamera.DISTRACTORS) == 3
    for x, y, length in LabCamera.DISTRACTORS:
        # The patch's centre and its apparent side where the camera model puts them.
        (u, v), = WEBCAM.project([x, y, depth])
        side_px = WEBCAM.fx * face / length         # the face's, seen at `length`
        inner = floor[int(v - 0.4 * side_px):int(v + 0.4 * side_px),
                      int(u - 0.4 * side_px):int(u + 0.4 * side_px)]
        assert inner.size > 100 and np.all(np.abs(inner - 220.0) < 1.0)
        # ... and not beyond its edges (the floor around is darker).
        for du, dv in ((0.7, 0.0), (-0.7, 0.0), (0.0, 0.7), (0.0, -0.7)):
            uu, vv = int(u + du * side_px), int(v + dv * side_px)
            if 0 <= uu < WEBCAM.width and 0 <= vv < WEBCAM.height:
                assert floor[vv, uu] < 200.0
    # The lab floor has none: nothing of the face's grey over a patch's whole inside.
    plain = LabCamera(WEBCAM, (0.0,) * 5, noise_std=0.0, seed=2, floor_depth_m=depth)
    (u, v), = WEBCAM.project([*LabCamera.DISTRACTORS[1][:2], depth])
    assert not np.all(np.abs(plain.renderer.floor()[int(v) - 5:int(v) + 5,
                                                    int(u) - 5:int(u) + 5] - 220.0) < 1.0)


def test_a_brightness_threshold_would_take_a_distractor_the_marker_tracker_does_not():
    lab = LabCamera(LAB_CAMERA, LAB_LENS_DISTORTION, seed=3, harsh=True)
    tracker = MarkerTracker(LAB_CAMERA, 0.08, marker_id=0, lens=lab.renderer_lens)
    t = 1.0                     # no hook across the payload then
    img = lab.render(t, 1.0, 0.1, -0.05)
    while img is None:          # (a dropped frame)
        t += 1.0 / 30.0
        img = lab.render(t, 1.0, 0.1, -0.05)
    import cv2
    bright = (img > 0.8 * img.max()).astype(np.uint8)
    count, _, stats, _ = cv2.connectedComponentsWithStats(bright)
    face_px = (LAB_CAMERA.fx * face_side_m(0.08) / 1.0) ** 2
    # Blobs as big as the face (within a factor of 3) besides the face itself.
    similar = [a for a in stats[1:, cv2.CC_STAT_AREA] if face_px / 3 < a < 3 * face_px]
    assert len(similar) >= 2, stats
    res = tracker.locate(img, range_m=1.0)
    centre = np.mean([c for c, _ in lab.poses(t, 1.0, 0.1, -0.05)], axis=0)
    assert res is not None
    assert np.linalg.norm(np.array([res.x, res.y, res.z]) - centre) < 0.005


@settings(max_examples=200, deadline=None)
@given(corners=st.lists(st.tuples(st.floats(-50.0, 700.0), st.floats(-50.0, 530.0)),
                        min_size=4, max_size=4),
       level=st.integers(0, 255), seed=st.integers(0, 2**32 - 1),
       lens=st.booleans())
def test_edge_fitted_corners_answer_any_quadrilateral_on_any_frame(corners, level, seed, lens):
    """Degenerate, crossed, off-frame or featureless: the corners or None, never a raise."""
    rng = np.random.default_rng(seed)
    img = np.clip(level + rng.normal(0.0, 40.0, (480, 640)), 0, 255).astype(np.uint8)
    out = edge_fitted_corners(img, np.array(corners), 6, LAB_LENS if lens else None)
    if out is not None:
        assert out.shape == (4, 2) and np.all(np.isfinite(out))
