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
Marker tracker: an ArUco or AprilTag marker on the payload, located in one frame.

`MarkerTracker.locate` finds the marker with OpenCV's ``ArucoDetector``,
refines its corners to sub-pixel where its four edges cross
(:func:`edge_fitted_corners`: straight lines fitted, through the lens, to
the dark-to-light edge between the black square and its quiet zone, the
stretches a rope or hook hides left out), takes its corners through the lens
(:class:`crane_sim.lens.Lens`) and returns its centre in the camera optical
frame: on the ray through the image of the centre (where the image
diagonals cross: a square's centre under any perspective) at a known
distance from the suspension point, or, without one, from the marker's pose
(``solvePnP`` with ``SOLVEPNP_IPPE_SQUARE``). With a board of markers
(:func:`marker_board`, a ``cv2.aruco.GridBoard``) the pose comes from the
corners of every board marker in view at once, and the point is the board's
centre: markers hidden by the hook or the rope leave the others to measure
it. Nothing here imports rclpy.
"""
import re

import numpy as np

from .tracker import TrackResult

__all__ = ['MarkerTracker', 'MARKER_FAILURES', 'board_grid', 'board_object_points',
           'edge_fitted_corners', 'marker_board', 'marker_dictionary', 'marker_corners_3d']

#: Reasons `MarkerTracker.last_failure` can hold after `locate` returns None.
MARKER_FAILURES = ('no_marker', 'other_ids', 'several_markers', 'no_range')


def marker_dictionary(name):
    """
    Return the OpenCV dictionary `name` (``DICT_4X4_50``, ``DICT_APRILTAG_36h11``, ...).

    Raises
    ------
    ValueError
        With the one-line reason, for a name OpenCV does not define.

    """
    import cv2
    code = getattr(cv2.aruco, str(name), None) if str(name).startswith('DICT_') else None
    if not isinstance(code, int):
        raise ValueError(f'marker_dictionary {name!r} is not an OpenCV dictionary '
                         f'(DICT_4X4_50, DICT_APRILTAG_36h11, ...)')
    return cv2.aruco.getPredefinedDictionary(code)


def marker_corners_3d(size_m):
    """
    Return a marker's corners in its own frame (4, 3): ArUco's order, z towards the viewer.

    Top-left, top-right, bottom-right, bottom-left of the black square of
    side `size_m`, as ``SOLVEPNP_IPPE_SQUARE`` takes them.
    """
    h = 0.5 * float(size_m)
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def board_grid(text):
    """
    Return the (columns, rows) of a board written ``'COLSxROWS'`` (``'2x2'``); None for ``''``.

    Raises
    ------
    ValueError
        With the one-line reason, for anything else.

    """
    text = str(text).strip()
    if not text:
        return None
    grid = re.fullmatch(r'([0-9]{1,4})[xX]([0-9]{1,4})', text)
    if grid is None or min(int(grid[1]), int(grid[2])) < 1:
        raise ValueError(f"marker_board {text!r} is not '' (one marker) or 'COLSxROWS' "
                         f"('2x2': columns x rows of markers, each at least 1)")
    return int(grid[1]), int(grid[2])


def marker_board(board, dictionary, marker_id, size_m, gap_m):
    """
    Return the ``cv2.aruco.GridBoard`` that `board` (``'COLSxROWS'``) names; None for ``''``.

    Its markers have side `size_m`, are `gap_m` apart, and take the ids
    from `marker_id` upward, row by row from the top left.

    Raises
    ------
    ValueError
        With the one-line reason: a bad `board` string, a `marker_id` below
        0, ids beyond the dictionary, a gap not above 0 (as OpenCV's boards
        need) or past 10 marker sides.

    """
    import cv2
    grid = board_grid(board)
    if grid is None:
        return None
    d = marker_dictionary(dictionary)
    n = grid[0] * grid[1]
    if int(marker_id) < 0:
        raise ValueError(f'marker_board {board!r} needs marker_id >= 0 (its first id), '
                         f'got {marker_id}')
    count = d.bytesList.shape[0]
    if int(marker_id) + n > count:
        raise ValueError(f'marker_board {board!r} from id {marker_id} needs ids up to '
                         f'{int(marker_id) + n - 1}; {dictionary} has 0-{count - 1}')
    if not (np.isfinite(gap_m) and 0.0 < float(gap_m) <= 10.0 * float(size_m)):
        raise ValueError(f'marker_board_gap_m must be above 0 and at most 10 marker sides, '
                         f'got {gap_m}')
    return cv2.aruco.GridBoard(grid, float(size_m), float(gap_m), d,
                               np.arange(int(marker_id), int(marker_id) + n))


def board_object_points(board):
    """
    Return the corners of each marker of `board`, {id: (4, 3)}, about the board's centre.

    In a marker's frame (x right, y up the board's top row, z towards the
    viewer) and ArUco's corner order, as :func:`marker_corners_3d`; the
    GridBoard's own points start at its top-left corner with y down.
    """
    cols, rows = board.getGridSize()
    size, gap = float(board.getMarkerLength()), float(board.getMarkerSeparation())
    width, height = cols * size + (cols - 1) * gap, rows * size + (rows - 1) * gap
    out = {}
    for marker, points in zip(board.getIds().ravel(), board.getObjPoints()):
        p = np.asarray(points, dtype=np.float64).reshape(4, 3)
        out[int(marker)] = np.stack([p[:, 0] - 0.5 * width, 0.5 * height - p[:, 1],
                                     np.zeros(4)], axis=-1)
    return out


def diagonal_crossing(corners):
    """Return where the diagonals of the quadrilateral `corners` (4, 2) cross, (2,)."""
    p0, p1, p2, p3 = np.asarray(corners, dtype=float)
    a, b = p2 - p0, p3 - p1
    den = a[0] * b[1] - a[1] * b[0]
    t = ((p1[0] - p0[0]) * b[1] - (p1[1] - p0[1]) * b[0]) / den
    return p0 + t * a


def _row_medians(values, mask):
    """Return the median of each row of `values` (k, m) over its `mask`ed entries, (k, 1)."""
    ordered = np.sort(np.where(mask, values, np.inf), axis=1)
    n = mask.sum(axis=1)[:, None]
    return 0.5 * (np.take_along_axis(ordered, (n - 1) // 2, axis=1)
                  + np.take_along_axis(ordered, n // 2, axis=1))


def _edge_lines(points, usable):
    """
    Fit a line to each side's points by total least squares, trimming outliers.

    Parameters
    ----------
    points : ndarray (4, m, 2)
        Edge points of the four sides.
    usable : ndarray of bool (4, m)
        Which of them to fit.

    Returns
    -------
    (ndarray (4, 2), ndarray (4, 2))
        A point on each line and its unit normal. Points farther from their
        line than three robust deviations (1.4826 MAD, at least 0.1 px) are
        left out and the lines refitted, until the kept sets settle.

    """
    keep = usable.copy()
    for _ in range(4):
        w = keep / keep.sum(axis=1, keepdims=True)
        centre = np.einsum('km,kmi->ki', w, points)
        d = points - centre[:, None, :]
        sxx = np.einsum('km,km->k', w, d[..., 0] ** 2)
        syy = np.einsum('km,km->k', w, d[..., 1] ** 2)
        sxy = np.einsum('km,km->k', w, d[..., 0] * d[..., 1])
        along = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)      # the principal axis
        normal = np.stack([-np.sin(along), np.cos(along)], axis=-1)
        r = np.einsum('kmi,ki->km', d, normal)
        centre_r = _row_medians(r, keep)
        spread = 1.4826 * _row_medians(np.abs(r - centre_r), keep)
        kept = usable & (np.abs(r - centre_r) <= np.maximum(3.0 * spread, 0.1))
        if np.any(kept.sum(axis=1) < 4) or np.array_equal(kept, keep):
            break
        keep = kept
    return centre, normal


def edge_fitted_corners(image, corners, cells, lens=None, reach=0.7, samples=15):
    """
    Refine a marker's corners to where lines fitted to its four edges cross.

    Along each side of the detected quadrilateral, profiles across the side
    (`reach` cells inside and out, `samples` points) find the edge between
    the black border and the light quiet zone to sub-pixel: where each
    profile crosses the midpoint of its dark and light ends. A profile whose
    ends are not the marker's dark and light (a rope, the hook or glare over
    the quiet zone) is left out. The edge points go through the lens to the
    ideal pinhole image, where the edges are straight; a line is fitted to
    each side (outliers trimmed, :func:`_edge_lines`) and adjacent lines
    intersected. Unlike a corner search, a corner is found from the whole
    length of its two edges: a thin line across the quiet zone near a corner
    costs a few profiles, not the corner.

    Parameters
    ----------
    image : ndarray, uint8
        Grey frame.
    corners : array_like (4, 2)
        The marker's corners in the frame, as the detector orders them,
        within about a pixel.
    cells : int
        Cells across the marker, its border included.
    lens : crane_sim.lens.Lens, optional
        The frame's lens (None: a pinhole frame).
    reach : float
        How far each profile reaches either side of the edge, cells.
    samples : int
        Points per profile.

    Returns
    -------
    ndarray (4, 2) or None
        The corners in the frame; None when a side has fewer than a quarter
        of its profiles (or four) usable.

    """
    import cv2
    quad = np.asarray(corners, dtype=np.float64).reshape(4, 2)
    ends = np.roll(quad, -1, axis=0)
    along = ends - quad
    length = np.hypot(along[:, 0], along[:, 1])
    if not np.all(length > 2.0):
        return None
    along /= length[:, None]
    normal = np.stack([-along[:, 1], along[:, 0]], axis=-1)
    outward = np.sign(np.einsum('ij,ij->i', normal, 0.5 * (quad + ends) - quad.mean(axis=0)))
    normal *= outward[:, None]
    cell = np.sqrt(abs(cv2.contourArea(quad.astype(np.float32)))) / cells
    m = max(8, int(0.7 * length.max()))
    t = np.linspace(0.15, 0.85, m)[None, :] * length[:, None]            # (4, m)
    offsets = np.linspace(-reach, reach, samples) * cell                  # (samples,)
    points = (quad[:, None, None, :] + t[:, :, None, None] * along[:, None, None, :]
              + offsets[None, None, :, None] * normal[:, None, None, :])  # (4, m, samples, 2)
    lo = np.maximum(np.floor(points.reshape(-1, 2).min(axis=0)).astype(int) - 1, 0)
    hi = np.ceil(points.reshape(-1, 2).max(axis=0)).astype(int) + 2
    crop = np.asarray(image[lo[1]:hi[1], lo[0]:hi[0]], dtype=np.float32)
    if crop.size == 0:
        return None
    shifted = (points - lo).astype(np.float32).reshape(4 * m, samples, 2)
    profile = cv2.remap(crop, shifted[..., 0], shifted[..., 1], cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_REPLICATE).astype(np.float64)
    dark, light = profile[:, :2].mean(axis=1), profile[:, -2:].mean(axis=1)
    contrast = light - dark
    typical = np.median(contrast)
    mid = 0.5 * (dark + light)
    above = profile >= mid[:, None]
    first = np.argmax(above, axis=1)
    usable = ((first > 0) & (contrast > 0.6 * typical)
              & (light > np.median(light) - 0.3 * typical)
              & (dark < np.median(dark) + 0.3 * typical))
    first = np.maximum(first, 1)
    rows = np.arange(4 * m)
    a, b = profile[rows, first - 1], profile[rows, first]
    crossing = offsets[first - 1] + np.clip((mid - a) / np.where(b > a, b - a, 1.0), 0.0, 1.0) \
        * (offsets[1] - offsets[0])
    edge = (quad[:, None, :] + t[:, :, None] * along[:, None, :]).reshape(-1, 2) \
        + crossing[:, None] * np.repeat(normal, m, axis=0)
    usable = usable.reshape(4, m)
    if np.any(usable.sum(axis=1) < max(4, m // 4)):
        return None
    if lens is not None:
        edge = np.stack(lens.to_pinhole(edge[:, 0], edge[:, 1]), axis=-1)
    centre, normal = _edge_lines(edge.reshape(4, m, 2), usable)
    # Corner k: where side k - 1 (ending at it) meets side k.
    n1, n2 = np.roll(normal, 1, axis=0), normal
    c1 = np.einsum('ki,ki->k', n1, np.roll(centre, 1, axis=0))
    c2 = np.einsum('ki,ki->k', n2, centre)
    det = n1[:, 0] * n2[:, 1] - n1[:, 1] * n2[:, 0]
    if np.any(np.abs(det) < 1e-6):
        return None
    ideal = np.stack([(c1 * n2[:, 1] - c2 * n1[:, 1]) / det,
                      (n1[:, 0] * c2 - n2[:, 0] * c1) / det], axis=-1)
    if lens is not None:
        ideal = np.stack(lens.from_pinhole(ideal[:, 0], ideal[:, 1]), axis=-1)
    if not np.all(np.isfinite(ideal)) or np.max(np.abs(ideal - quad)) > cell:
        return None
    return ideal


class MarkerTracker:
    """
    Locates one marker of a dictionary in frames of a camera.

    Parameters
    ----------
    camera : PinholeCamera
        The frame's camera (or, with `lens`, its ideal pinhole).
    size_m : float
        Side of the marker's black square.
    dictionary : str
        OpenCV dictionary name.
    marker_id : int
        The marker to track; -1: the one marker in view (several refused).
    lens : crane_sim.lens.Lens, optional
        The frame's lens.
    board : str
        ``''``: one marker; ``'COLSxROWS'``: a board of markers (see
        :func:`marker_board`; ids from `marker_id` upward) whose centre is
        tracked.
    board_gap_m : float
        Space between the board's markers.

    Raises
    ------
    ValueError
        A dictionary or a board that cannot be used, with the one-line reason.

    """

    #: The closing's structuring element, see :meth:`locate`.
    _ROPE_KERNEL = np.ones((3, 3), np.uint8)

    def __init__(self, camera, size_m, dictionary='DICT_4X4_50', marker_id=-1, lens=None,
                 board='', board_gap_m=0.02):
        import cv2
        self.camera = camera if lens is None else lens.pinhole
        self.lens = lens if lens is not None and lens.model != 'none' else None
        self.size_m = float(size_m)
        self.marker_id = int(marker_id)
        # Corners are refined by edge_fitted_corners, only the markers used.
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE
        self._detector = cv2.aruco.ArucoDetector(marker_dictionary(dictionary), params)
        self._cells = marker_dictionary(dictionary).markerSize + 2
        self._object = marker_corners_3d(self.size_m)
        self.board = marker_board(board, dictionary, marker_id, self.size_m, board_gap_m)
        if self.board is not None:
            self._board_ids = self.board.getIds().ravel()
            points = board_object_points(self.board)
            self._board_points = np.concatenate([points[int(i)] for i in self._board_ids])
        self.last_failure = None

    def locate(self, image, range_m=None, suspension_point=None):
        """
        Find the marker in one frame.

        Parameters
        ----------
        image : ndarray, uint8
            Grey frame.
        range_m : float, optional
            Distance of the marker's centre from the suspension point (the
            hoist length); without it, the distance comes from the pose.
        suspension_point : array_like (3,), optional
            Where the rope hangs from, camera frame (default: the camera centre).

        Returns
        -------
        TrackResult or None
            u, v: the marker's centre in the frame; radius_px: half its
            side, area_px: its area in the frame. With a board: its centre
            (where no marker need be), half a seen marker's mean side, and
            the seen markers' area. None when no marker is taken;
            `last_failure` then says why (one of `MARKER_FAILURES`; with a
            board, ``several_markers`` is a board id seen twice).

        """
        import cv2
        self.last_failure = None
        corners, ids, _ = self._detector.detectMarkers(image)
        if not self._seen(ids):
            # A thin dark line (the rope) across the quiet zone joins the marker's
            # border to the floor: a closing that removes lines under 3 px parts
            # them. It blunts the corners too: they are refined on the frame.
            closed = cv2.morphologyEx(image, cv2.MORPH_CLOSE, self._ROPE_KERNEL)
            corners, ids, _ = self._detector.detectMarkers(closed)
        if ids is None or len(ids) == 0:
            return self._fail('no_marker')
        ids = ids.ravel()
        if self.board is not None:
            return self._locate_board(image, corners, ids, range_m, suspension_point)
        if self.marker_id >= 0:
            mine = np.flatnonzero(ids == self.marker_id)
            if mine.size == 0:
                return self._fail('other_ids')
        else:
            mine = np.arange(ids.size)
        if mine.size > 1:
            return self._fail('several_markers')
        seen = self._refined(image, corners[int(mine[0])])
        ideal = np.stack(self._to_pinhole(seen[:, 0], seen[:, 1]), axis=-1)
        cam = self.camera
        u, v = diagonal_crossing(seen)
        if range_m is None:
            # The pose's translation: the range from the marker's size in the image.
            ok, _, tvec = cv2.solvePnP(self._object, ideal, cam.k, None,
                                       flags=cv2.SOLVEPNP_IPPE_SQUARE)
            if not ok:
                return self._fail('no_range')
            xyz = tvec.ravel()
        else:
            cu, cv_ = diagonal_crossing(ideal)
            xyz = cam.pixel_to_range(cu, cv_, float(range_m), about=suspension_point)
            if not np.all(np.isfinite(xyz)):
                return self._fail('no_range')
        d1, d2 = seen[2] - seen[0], seen[3] - seen[1]
        area = 0.5 * abs(d1[0] * d2[1] - d1[1] * d2[0])     # a quadrilateral's, by its diagonals
        return TrackResult(float(u), float(v), float(xyz[0]), float(xyz[1]), float(xyz[2]),
                           float(np.sqrt(area) / 2.0), float(area))

    def _locate_board(self, image, corners, ids, range_m, suspension_point):
        """Locate the board's centre from every board marker in view (see `locate`)."""
        import cv2
        slot = np.searchsorted(self._board_ids, ids)
        mine = np.flatnonzero((slot < self._board_ids.size)
                              & (self._board_ids[np.minimum(slot, self._board_ids.size - 1)]
                                 == ids))
        if mine.size == 0:
            return self._fail('other_ids')
        if np.unique(ids[mine]).size < mine.size:
            return self._fail('several_markers')      # a board id twice: which is the board's?
        seen = np.concatenate([self._refined(image, corners[int(i)]) for i in mine])
        rows = (4 * slot[mine][:, None] + np.arange(4)).ravel()
        obj = self._board_points[rows]
        ideal = np.stack(self._to_pinhole(seen[:, 0], seen[:, 1]), axis=-1)
        cam = self.camera
        # IPPE (any coplanar points) for the start, then the reprojection error's
        # minimum over every corner (Levenberg-Marquardt).
        ok, rvec, tvec = cv2.solvePnP(obj, ideal, cam.k, None, flags=cv2.SOLVEPNP_IPPE)
        if ok:
            ok, rvec, tvec = cv2.solvePnP(obj, ideal, cam.k, None, rvec, tvec,
                                          useExtrinsicGuess=True, flags=cv2.SOLVEPNP_ITERATIVE)
        tvec = tvec.ravel() if ok else np.full(3, np.nan)
        if not ok or not np.all(np.isfinite(tvec)) or tvec[2] <= 0.0:
            return self._fail('no_range')
        # The board's centre in the ideal image: its ray.
        cu, cv_ = cam.fx * tvec[0] / tvec[2] + cam.cx, cam.fy * tvec[1] / tvec[2] + cam.cy
        if range_m is None:
            xyz = tvec
        else:
            xyz = cam.pixel_to_range(cu, cv_, float(range_m), about=suspension_point)
            if not np.all(np.isfinite(xyz)):
                return self._fail('no_range')
        u, v = (cu, cv_) if self.lens is None else self.lens.from_pinhole(cu, cv_)
        quads = seen.reshape(-1, 4, 2)
        d1, d2 = quads[:, 2] - quads[:, 0], quads[:, 3] - quads[:, 1]
        areas = 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
        return TrackResult(float(u), float(v), float(xyz[0]), float(xyz[1]), float(xyz[2]),
                           float(np.sqrt(areas.mean()) / 2.0), float(areas.sum()))

    def _refined(self, image, corners):
        """
        Return a marker's detected `corners` refined to sub-pixel on `image`, (4, 2).

        Where its edges cross (:func:`edge_fitted_corners`); when a side is
        too hidden for that, by a corner search in a window of half a cell
        (OpenCV's default, 0.3 cell, left 1 mrad on a 25 px marker).
        """
        fitted = edge_fitted_corners(image, corners, self._cells, self.lens)
        if fitted is not None:
            # Again from the fitted corners: profiles centred on the edge whose
            # light end stays in the quiet zone, not the floor beyond it.
            again = edge_fitted_corners(image, fitted, self._cells, self.lens)
            if again is not None:
                return again
        import cv2
        c = np.ascontiguousarray(corners, np.float32).reshape(4, 1, 2)
        side = np.sqrt(cv2.contourArea(c))
        half = int(max(2, min(10, round(0.5 * side / self._cells))))
        cv2.cornerSubPix(image, c, (half, half), (-1, -1),
                         (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.1))
        return c.reshape(4, 2).astype(np.float64)

    def _seen(self, ids):
        """Whether `ids` (detectMarkers') hold the marker tracked (any one, with id -1)."""
        if ids is None or len(ids) == 0:
            return False
        if self.board is not None:
            return bool(np.any(np.isin(ids, self._board_ids)))
        return self.marker_id < 0 or bool(np.any(ids == self.marker_id))

    def _to_pinhole(self, u, v):
        return (u, v) if self.lens is None else self.lens.to_pinhole(u, v)

    def _fail(self, reason):
        self.last_failure = reason
        return None
