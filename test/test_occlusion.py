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

"""The payload measured while the hook block hides part of it: a marker board, a blob (no ROS)."""
from crane_sim.camera import PayloadRenderer, PinholeCamera
from crane_sim.marker_scene import (LAB_CAMERA, LAB_LENS_DISTORTION, LabCamera, marker_pose,
                                    MarkerRenderer)
from crane_sim.marker_tracker import (board_grid, board_object_points, marker_board,
                                      marker_dictionary, MarkerTracker)
from crane_sim.tracker import PayloadTracker
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

pytestmark = pytest.mark.opencv

SIZE, GAP = 0.08, 0.02
#: The harsh scene's hook block: radius, grey level, height above the payload.
HOOK_RADIUS, HOOK_LEVEL, HOOK_ABOVE = LabCamera.HOOK


def angle_error_mrad(xyz, truth):
    """Angle between two points seen from the camera centre, mrad."""
    a, b = np.asarray(xyz, float), np.asarray(truth, float)
    return 1e3 * np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1.0, 1.0))


def hook_over(point, sideways=(0.0, 0.0)):
    """Return the hook block HOOK_ABOVE up the ray to `point`, moved `sideways` (x, y, m)."""
    point = np.asarray(point, float)
    return point * (1.0 - HOOK_ABOVE / np.linalg.norm(point)) + np.array([*sideways, 0.0])


def test_the_renderer_draws_the_board_the_tracker_assumes():
    """Each marker's ink in the face texture where the board's geometry puts it, to 1/100 texel."""
    import cv2
    gap = 0.0137            # no whole number of texture pixels: placed by a sub-texel shift
    renderer = MarkerRenderer(LAB_CAMERA, SIZE, marker_id=5, board='3x2', board_gap_m=gap)
    board = MarkerTracker(LAB_CAMERA, SIZE, marker_id=5, board='3x2', board_gap_m=gap).board
    ink = 220.0 - renderer._texture             # the face's level less the texture's
    h, w = ink.shape
    side = 96                                   # texture pixels a marker (6 cells of 16)
    texel = SIZE / side
    for marker, corners in board_object_points(board).items():
        image = cv2.aruco.generateImageMarker(board.getDictionary(), marker, side, borderBits=1)
        want = np.where(image > 127, 0.0, 220.0 - 25.0)
        # Its top-left corner, in texture pixels from the texture's top-left edge.
        x0, y0 = 0.5 * w + corners[0, 0] / texel, 0.5 * h - corners[0, 1] / texel
        c0, r0 = int(x0) - 1, int(y0) - 1
        got = ink[r0:r0 + side + 3, c0:c0 + side + 3]
        assert got.sum() == pytest.approx(want.sum(), rel=1e-5)
        for axis, start, origin in ((0, r0, y0), (1, c0, x0)):
            centre = (np.arange(got.shape[axis]) + start + 0.5) @ got.sum(axis=1 - axis) \
                / got.sum()
            expect = origin + (np.arange(side) + 0.5) @ want.sum(axis=1 - axis) / want.sum()
            assert centre == pytest.approx(expect, abs=0.01), (marker, axis)
    # The face's centre is the board's: the texture's middle.
    np.testing.assert_allclose(renderer._face_corners.sum(axis=0), 0.0, atol=1e-15)


def test_the_board_s_centre_is_found_where_it_hangs():
    lens = LabCamera(LAB_CAMERA, LAB_LENS_DISTORTION).renderer_lens
    renderer = MarkerRenderer(LAB_CAMERA, SIZE, marker_id=2, seed=3, lens=lens,
                              floor_depth_m=2.5, board='2x2', board_gap_m=GAP)
    tracker = MarkerTracker(LAB_CAMERA, SIZE, marker_id=2, lens=lens, board='2x2',
                            board_gap_m=GAP)
    rng = np.random.default_rng(5)
    with_range, from_pose = [], []
    for length in (0.8, 1.2, 1.6):
        for _ in range(6):
            sx, sy = rng.uniform(-0.2, 0.2, 2)
            centre, rot = marker_pose(length, sx, sy, rng.uniform(-np.pi, np.pi))
            frame = renderer.render([(centre, rot)])
            res = tracker.locate(frame, range_m=length)
            assert res is not None, tracker.last_failure
            assert np.linalg.norm([res.x, res.y, res.z]) == pytest.approx(length, abs=1e-9)
            with_range.append(angle_error_mrad([res.x, res.y, res.z], centre))
            pose = tracker.locate(frame)
            from_pose.append(np.linalg.norm([pose.x, pose.y, pose.z] - centre) / length)
            # u, v: the board's centre in the (distorted) frame.
            (cu,), (cv,) = lens.from_pinhole(*LAB_CAMERA.project(centre).T)
            assert np.hypot(res.u - cu, res.v - cv) < 0.2
    # Measured: median 0.04, worst 0.12 mrad; the range from the pose 0.3 % at worst.
    assert max(with_range) < 0.3 and np.median(with_range) < 0.1, with_range
    assert max(from_pose) < 0.01, from_pose


def test_one_marker_of_the_board_hidden_by_the_hook_block():
    """The harsh scene's hook block over each marker of a 2x2 board in turn: < 1 mrad."""
    lab = LabCamera(LAB_CAMERA, LAB_LENS_DISTORTION, seed=7, harsh=True, board='2x2',
                    board_gap_m=GAP)
    board = MarkerTracker(LAB_CAMERA, SIZE, marker_id=0, lens=lab.renderer_lens, board='2x2',
                          board_gap_m=GAP)
    single = MarkerTracker(LAB_CAMERA, SIZE, marker_id=0, lens=lab.renderer_lens)
    points = board_object_points(board.board)
    rng = np.random.default_rng(8)
    errors, single_found = [], 0
    for hidden in (0, 1, 2, 3, 0, 1, 2, 3):
        sx, sy = rng.uniform(-0.15, 0.15, 2)
        centre, rot = marker_pose(1.2, sx, sy, rng.uniform(-np.pi, np.pi))
        marker = centre + points[hidden].mean(axis=0) @ rot.T
        frame = lab.renderer.render([(centre, rot)],
                                    occluders=[(hook_over(marker), HOOK_RADIUS, HOOK_LEVEL)])
        _, ids, _ = board._detector.detectMarkers(frame)
        assert hidden not in ids.ravel()                # the hook does hide that marker
        res = board.locate(frame, range_m=1.2)
        assert res is not None, board.last_failure
        errors.append(angle_error_mrad([res.x, res.y, res.z], centre))
        single_found += single.locate(frame, range_m=1.2) is not None
    # Measured: 0.06-0.17 mrad.
    assert max(errors) < 1.0, errors
    # Marker 0 alone, as one marker: lost whenever the hook is over it.
    assert single_found == 6


def test_which_board_markers_are_taken():
    renderer = MarkerRenderer(LAB_CAMERA, SIZE, marker_id=4, noise_std=0.0, board='2x1')
    frame = renderer.render([marker_pose(1.0, 0.1, 0.0)])
    assert MarkerTracker(LAB_CAMERA, SIZE, marker_id=4, board='2x1').locate(frame) is not None
    other = MarkerTracker(LAB_CAMERA, SIZE, marker_id=10, board='2x1')
    assert other.locate(frame) is None and other.last_failure == 'other_ids'
    # Marker 4 twice (a second board beside the first): refused, not averaged.
    twin = renderer.render([marker_pose(1.0, -0.2, 0.0)])
    both = np.where(np.abs(twin.astype(int) - 60) > 3, twin, frame)
    tracker = MarkerTracker(LAB_CAMERA, SIZE, marker_id=4, board='2x1')
    assert tracker.locate(both) is None and tracker.last_failure == 'several_markers'
    blank = np.full((480, 640), 60, np.uint8)
    assert tracker.locate(blank) is None and tracker.last_failure == 'no_marker'


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.text(max_size=12), st.from_regex(r'\A[0-9]{1,3}[xX][0-9]{1,3}\Z'),
                 st.sampled_from(['', ' 2x2 ', '0x3', '3x0', '2x', 'x2', '2x2x2', '-2x2',
                                  '2.0x2', '２x2', '99999x1'])))
def test_property_board_strings_parse_or_are_refused_in_one_line(text):
    try:
        grid = board_grid(text)
    except ValueError as exc:
        assert '\n' not in str(exc) and 'marker_board' in str(exc)
        return
    if grid is None:
        assert text.strip() == ''
    else:
        cols, rows = text.strip().lower().split('x')
        assert set(cols + rows) <= set('0123456789')
        assert (int(cols), int(rows)) == grid and min(grid) >= 1


@settings(max_examples=100, deadline=None)
@given(board=st.sampled_from(['', '1x1', '2x2', '3x2', '8x8', '2y2']),
       first=st.integers(-3, 1100),
       dictionary=st.sampled_from(['DICT_4X4_50', 'DICT_APRILTAG_36h11', 'DICT_5X5_1000',
                                   'DICT_4X4_51']),
       gap=st.floats(allow_nan=True, allow_infinity=True, width=32))
def test_property_boards_are_made_or_refused_in_one_line(board, first, dictionary, gap):
    """The tracker and the renderer take the same boards and refuse the same ones, alike."""
    def made(cls):
        try:
            return cls(LAB_CAMERA, SIZE, dictionary=dictionary, marker_id=first, board=board,
                       board_gap_m=gap), None
        except ValueError as exc:
            assert '\n' not in str(exc)
            return None, str(exc)
    tracker, why = made(MarkerTracker)
    if board == '' and dictionary != 'DICT_4X4_51':
        assert why is None          # one marker: no board to refuse
        return
    renderer, why_too = made(MarkerRenderer)
    assert why == why_too
    if why is None:
        count = tracker.board.getDictionary().bytesList.shape[0]
        assert 0 <= first and first + len(tracker.board.getIds()) <= count and 0.0 <= gap
        frame = renderer.render([marker_pose(1.5, 0.02, -0.03, 0.3)])
        res = tracker.locate(frame, range_m=1.5)        # a result or a reason, never a raise
        assert res is not None or tracker.last_failure is not None
    else:                   # the same reason as the board's own function gives
        with pytest.raises(ValueError) as refused:
            marker_dictionary(dictionary)
            marker_board(board, dictionary, first, SIZE, gap)
        assert str(refused.value) == why


#: The blob on a 640x480 webcam at 1.2 m: a 30 mm payload, 12.5 px in radius, 2.4 mm a pixel.
WEBCAM = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5)


def blob_frames(rng, n, sideways=0.045):
    """Yield (frame, payload, frame without the hook): the hook block over a third of the blob."""
    renderer = PayloadRenderer(WEBCAM, seed=int(rng.integers(1 << 30)),
                               hook_radius_m=HOOK_RADIUS, hook_intensity=HOOK_LEVEL)
    for _ in range(n):
        sx, sy = rng.uniform(-0.15, 0.15, 2)
        payload = 1.2 * np.array([np.sin(sx), np.sin(sy), 1.0])
        payload *= 1.2 / np.linalg.norm(payload)
        way = rng.uniform(0.0, 2.0 * np.pi)
        hook = hook_over(payload, sideways * np.array([np.cos(way), np.sin(way)]))
        yield renderer.render(payload, hook), payload, renderer.render(payload)


def test_a_blob_a_third_hidden_is_measured_from_its_visible_part(monkeypatch):
    tracker = PayloadTracker(WEBCAM, hook_level=HOOK_LEVEL)
    centroid = PayloadTracker(WEBCAM, hook_level=HOOK_LEVEL)
    monkeypatch.setattr(centroid, '_visible_circle', lambda *args: None)    # as before
    fit, biased = [], []
    for frame, payload, whole in blob_frames(np.random.default_rng(3), 12):
        hidden = 1.0 - np.sum(frame > 130) / np.sum(whole > 130)
        assert 0.25 < hidden < 0.4, hidden
        for who, errs in ((tracker, fit), (centroid, biased)):
            res = who.locate(frame, range_m=1.2)
            errs.append(1e3 * np.hypot(res.x - payload[0], res.y - payload[1]))
        # The single pendulum's path in the node: the same visible part.
        res, hook = tracker.locate_with_hook(frame, range_m=1.2, hook_range_m=1.2,
                                             fit_pair=False)
        assert hook is not None
        assert 1e3 * np.hypot(res.x - payload[0], res.y - payload[1]) < 0.2
    # Measured: 0.05 mm at worst, against 8.0-8.4 mm for the centroid (a third of
    # a pixel is 0.8 mm here).
    assert max(fit) < 0.2 and min(biased) > 5.0, (fit, biased)


def test_an_unhidden_blob_keeps_the_centroid(monkeypatch):
    """No pixel darker than the floor beside the blob: no circle fit, today's centroid."""
    tracker = PayloadTracker(WEBCAM, hook_level=HOOK_LEVEL)

    def never(*args):
        raise AssertionError('fitted a circle to a blob nothing hides')
    monkeypatch.setattr(tracker, '_visible_circle', never)
    for _, payload, whole in blob_frames(np.random.default_rng(4), 6):
        res = tracker.locate(whole, range_m=1.2)
        assert 1e3 * np.hypot(res.x - payload[0], res.y - payload[1]) < 0.1
    # Most of it hidden: too little of the circle to fit; the centroid stays.
    monkeypatch.undo()
    centroid = PayloadTracker(WEBCAM, hook_level=HOOK_LEVEL)
    monkeypatch.setattr(centroid, '_visible_circle', lambda *args: None)
    for frame, _, _ in blob_frames(np.random.default_rng(5), 3, sideways=0.03):
        assert tracker.locate(frame, range_m=1.2) == centroid.locate(frame, range_m=1.2)
