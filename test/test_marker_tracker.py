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

"""A marker on the payload: rendered with OpenCV, found by ArucoDetector, placed (no ROS)."""
from crane_sim.camera import PinholeCamera, swing_from_payload
from crane_sim.lens import Lens
from crane_sim.marker_scene import marker_pose, MarkerRenderer
from crane_sim.marker_tracker import marker_dictionary, MARKER_FAILURES, MarkerTracker
import numpy as np
import pytest

pytestmark = pytest.mark.opencv

#: A 640x480 webcam, f = 500 px; an 80 mm marker.
WEBCAM = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5)
SIZE = 0.08


def angle_error_mrad(xyz, truth):
    """Angle between two points seen from the camera centre, mrad."""
    a, b = np.asarray(xyz, float), np.asarray(truth, float)
    return 1e3 * np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1.0, 1.0))


def test_marker_pose_hangs_at_the_rope_s_end_facing_up_it():
    for sx, sy, yaw in ((0.0, 0.0, 0.0), (0.2, -0.1, 1.0), (-0.3, 0.25, -2.0)):
        centre, rot = marker_pose(1.1, sx, sy, yaw)
        length, tx, ty = swing_from_payload(centre)
        assert (length, tx, ty) == pytest.approx((1.1, sx, sy), abs=1e-12)
        np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(rot) == pytest.approx(1.0)
        np.testing.assert_allclose(rot[:, 2], -centre / 1.1, atol=1e-12)   # up the rope
    # Hanging straight, unturned: the marker's x is the image's, its y up the image.
    _, rot = marker_pose(1.0, 0.0, 0.0)
    np.testing.assert_allclose(rot[:, 0], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(rot[:, 1], [0, -1, 0], atol=1e-12)


def test_the_marker_is_found_where_it_hangs_over_the_swing():
    rng = np.random.default_rng(4)
    renderer = MarkerRenderer(WEBCAM, SIZE, marker_id=3, seed=5)
    tracker = MarkerTracker(WEBCAM, SIZE, marker_id=3)
    with_range, from_pose = [], []
    for length in (0.6, 1.2, 1.6):
        for _ in range(12):
            sx, sy = rng.uniform(-0.2, 0.2, 2)
            centre, rot = marker_pose(length, sx, sy, rng.uniform(-np.pi, np.pi))
            frame = renderer.render([(centre, rot)])
            res = tracker.locate(frame, range_m=length)
            assert res is not None, (length, sx, sy, tracker.last_failure)
            with_range.append(angle_error_mrad([res.x, res.y, res.z], centre))
            assert np.linalg.norm([res.x, res.y, res.z]) == pytest.approx(length, abs=1e-9)
            pose = tracker.locate(frame)
            from_pose.append(np.linalg.norm([pose.x - centre[0], pose.y - centre[1],
                                             pose.z - centre[2]]) / length)
    # The goal on a lab scene is p99 <= 1 mrad (median 0.3). Measured
    # here: median 0.09, worst 0.46 mrad (a 25 px marker at 1.6 m).
    assert np.percentile(with_range, 99) < 0.6 and np.median(with_range) < 0.15, \
        (np.median(with_range), np.max(with_range))
    # From the pose alone the range is a 1 / size estimate: measured 0.6 %
    # median, 1.4 % at worst (the 25 px marker at 1.6 m).
    assert np.median(from_pose) < 0.01 and max(from_pose) < 0.02, max(from_pose)


def test_the_lens_is_taken_out_of_the_corners():
    lens = Lens.from_camera_info(640, 480, 'plumb_bob', [-0.25, 0.07, 0.0, 0.0, 0.0],
                                 WEBCAM.k.ravel(), np.eye(3).ravel(),
                                 WEBCAM.camera_info_fields()['p'])
    renderer = MarkerRenderer(WEBCAM, SIZE, lens=lens, seed=6)
    through, ignored = [], []
    for sx, sy in ((0.38, 0.0), (-0.25, 0.28), (0.0, -0.35)):     # 180-200 px off centre
        centre, rot = marker_pose(1.0, sx, sy, 0.4)
        frame = renderer.render([(centre, rot)])
        res = MarkerTracker(WEBCAM, SIZE, lens=lens).locate(frame, range_m=1.0)
        through.append(angle_error_mrad([res.x, res.y, res.z], centre))
        res = MarkerTracker(WEBCAM, SIZE).locate(frame, range_m=1.0)
        ignored.append(angle_error_mrad([res.x, res.y, res.z], centre))
    assert max(through) < 0.3 and min(ignored) > 3.0, (through, ignored)


def test_the_camera_beside_the_suspension_point():
    """The rope hangs 0.2 m beside the camera: the range is about the suspension point."""
    hang = np.array([0.2, -0.05, 0.1])
    renderer = MarkerRenderer(WEBCAM, SIZE, seed=7)
    tracker = MarkerTracker(WEBCAM, SIZE)
    for sx, sy in ((0.1, 0.05), (-0.15, -0.1)):
        centre, rot = marker_pose(1.1, sx, sy, 0.0, suspension_point=hang)
        res = tracker.locate(renderer.render([(centre, rot)]), range_m=1.1,
                             suspension_point=hang)
        p = np.array([res.x, res.y, res.z])
        assert np.linalg.norm(p - hang) == pytest.approx(1.1, abs=1e-9)
        _, tx, ty = swing_from_payload(p - hang)
        assert 1e3 * abs(tx - sx) < 0.5 and 1e3 * abs(ty - sy) < 0.5


def test_which_marker_is_taken():
    renderer = MarkerRenderer(WEBCAM, SIZE, marker_id=7, noise_std=0.0)
    other = MarkerRenderer(WEBCAM, SIZE, marker_id=2, noise_std=0.0)
    a = marker_pose(1.0, 0.1, 0.0)
    b = marker_pose(1.0, -0.1, 0.05, 0.5)
    one = renderer.render([a])
    second = other.render([b])
    both = np.where(np.abs(second.astype(int) - 60) > 3, second, one)
    assert MarkerTracker(WEBCAM, SIZE, marker_id=7).locate(both) is not None
    cases = [(MarkerTracker(WEBCAM, SIZE), both, 'several_markers'),
             (MarkerTracker(WEBCAM, SIZE, marker_id=3), one, 'other_ids'),
             (MarkerTracker(WEBCAM, SIZE), np.full((480, 640), 60, np.uint8), 'no_marker'),
             # The rope cannot reach a marker this far from the suspension point.
             (MarkerTracker(WEBCAM, SIZE), one, 'no_range')]
    for tracker, frame, reason in cases:
        assert reason in MARKER_FAILURES
        range_m = 0.2 if reason == 'no_range' else None
        hang = [0.0, 0.0, -1.0] if reason == 'no_range' else None
        assert tracker.locate(frame, range_m=range_m, suspension_point=hang) is None
        assert tracker.last_failure == reason


def test_dictionaries_by_name():
    assert marker_dictionary('DICT_APRILTAG_36h11').markerSize == 6
    tag = MarkerRenderer(WEBCAM, SIZE, marker_id=11, dictionary='DICT_APRILTAG_36h11', seed=1)
    centre, rot = marker_pose(0.9, 0.05, 0.02, 0.3)
    res = MarkerTracker(WEBCAM, SIZE, 'DICT_APRILTAG_36h11', 11).locate(
        tag.render([(centre, rot)]), range_m=0.9)
    assert angle_error_mrad([res.x, res.y, res.z], centre) < 0.3
    for bad in ('DICT_4X4_51', 'dict_4x4_50', '', 'CORNER_REFINE_SUBPIX'):
        with pytest.raises(ValueError, match='is not an OpenCV dictionary'):
            marker_dictionary(bad)


def test_motion_blur_over_the_exposure():
    """A 1/60 s exposure of a payload swinging at 0.3 m/s: a 2.5 px streak, still found."""
    renderer = MarkerRenderer(WEBCAM, SIZE, seed=8)
    tracker = MarkerTracker(WEBCAM, SIZE)
    errors = []
    for sy in (-0.1, 0.0, 0.12):
        # 0.3 m/s across 1.0 m of rope over 1/60 s: 5 mm, 2.5 px at f = 500.
        xs = np.linspace(-0.0025, 0.0025, 8)
        poses = [marker_pose(1.0, x, sy, 0.2) for x in xs]
        res = tracker.locate(renderer.render(poses), range_m=1.0)
        assert res is not None, tracker.last_failure
        mid = marker_pose(1.0, 0.0, sy, 0.2)[0]
        errors.append(angle_error_mrad([res.x, res.y, res.z], mid))
    assert max(errors) < 0.5, errors


def test_over_a_textured_floor_passing_under_the_trolley():
    renderer = MarkerRenderer(WEBCAM, SIZE, seed=9, floor_depth_m=2.5)
    # 0.1 m of bridge travel moves a floor 2.5 m down by 0.1 / 2.5 * 500 = 20 px.
    still, moved = renderer.floor((0.0, 0.0)), renderer.floor((0.1, 0.0))
    np.testing.assert_allclose(moved[:, :-20], still[:, 20:], atol=1e-3)
    assert still.std() > 10.0                   # a floor with something on it
    tracker = MarkerTracker(WEBCAM, SIZE)
    errors = []
    for k, (sx, sy) in enumerate(((0.1, 0.0), (-0.15, 0.1), (0.05, -0.12), (0.0, 0.0))):
        centre, rot = marker_pose(1.3, sx, sy, 0.7 * k)
        res = tracker.locate(renderer.render([(centre, rot)], (0.4 * k, -0.2 * k)), range_m=1.3)
        assert res is not None, tracker.last_failure
        errors.append(angle_error_mrad([res.x, res.y, res.z], centre))
    assert max(errors) < 0.3, errors


def harsh_run(frames, marker_id=0, seed=11):
    """Track `frames` of the harsh scene (a swinging payload at 1.2 m); return the counts."""
    from crane_sim.marker_scene import LAB_CAMERA, LAB_LENS_DISTORTION, LabCamera
    from input_shaper_ros.pendulum import GRAVITY
    lab = LabCamera(LAB_CAMERA, LAB_LENS_DISTORTION, seed=seed, harsh=True)
    tracker = MarkerTracker(LAB_CAMERA, SIZE, marker_id=marker_id, lens=lab.renderer_lens)
    w = np.sqrt(GRAVITY / 1.2)
    counts = {'dropped': 0, 'found': 0, 'wrong': 0, 'worst_mrad': 0.0}
    for k in range(frames):
        t = k / 30
        swing = (0.12 * np.cos(w * t), 0.06 * np.sin(w * t))
        # The truth: the marker's mean position over the exposure about to be rendered.
        truth = np.mean([c for c, _ in lab.poses(t, 1.2, *swing)], axis=0)
        img = lab.render(t, 1.2, *swing)
        if img is None:
            counts['dropped'] += 1
            continue
        res = tracker.locate(img, range_m=1.2)
        if res is None:
            counts[tracker.last_failure] = counts.get(tracker.last_failure, 0) + 1
            continue
        err = angle_error_mrad([res.x, res.y, res.z], truth)
        counts['found'] += 1
        counts['wrong'] += err > 5.0
        counts['worst_mrad'] = max(counts['worst_mrad'], err)
    return counts


@pytest.mark.slow          # 10 s of frames at 640x480
def test_the_harsh_scene_gives_no_wrong_point():
    """Light +-50 %, flicker, markers of other ids, the hook across, dropped frames."""
    counts = harsh_run(300)
    delivered = 300 - counts['dropped']
    assert 0 < counts['dropped'] < 20, counts
    assert counts['wrong'] == 0, counts                 # the goal: none off by 5 mrad
    assert counts['found'] >= 0.9 * delivered, counts   # and detection >= 90 %
    # The hook did hide it at times: then only the floor's other ids are seen.
    assert counts.get('other_ids', 0) > 0, counts
    # The floor's markers are in view: taking "the one marker" is refused.
    assert harsh_run(30, marker_id=-1).get('several_markers', 0) > 20
