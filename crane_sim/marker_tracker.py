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

`MarkerTracker.locate` finds the marker with OpenCV's ``ArucoDetector``
(corners refined to sub-pixel), takes its corners through the lens
(:class:`crane_sim.lens.Lens`) and returns its centre in the camera optical
frame: on the ray through the image of the centre (where the image
diagonals cross: a square's centre under any perspective) at a known
distance from the suspension point, or, without one, from the marker's pose
(``solvePnP`` with ``SOLVEPNP_IPPE_SQUARE``). Nothing here imports rclpy.
"""
import numpy as np

from .tracker import TrackResult

__all__ = ['MarkerTracker', 'MARKER_FAILURES', 'marker_dictionary', 'marker_corners_3d']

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


def diagonal_crossing(corners):
    """Return where the diagonals of the quadrilateral `corners` (4, 2) cross, (2,)."""
    p0, p1, p2, p3 = np.asarray(corners, dtype=float)
    a, b = p2 - p0, p3 - p1
    den = a[0] * b[1] - a[1] * b[0]
    t = ((p1[0] - p0[0]) * b[1] - (p1[1] - p0[1]) * b[0]) / den
    return p0 + t * a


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

    """

    def __init__(self, camera, size_m, dictionary='DICT_4X4_50', marker_id=-1, lens=None):
        import cv2
        self.camera = camera if lens is None else lens.pinhole
        self.lens = lens if lens is not None and lens.model != 'none' else None
        self.size_m = float(size_m)
        self.marker_id = int(marker_id)
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        # A window of half a cell: the default (5 px, 0.3 cell) left 1 mrad on a
        # 25 px marker; half a cell (up to 10 px) 0.46 mrad at worst.
        params.relativeCornerRefinmentWinSize = 0.5
        params.cornerRefinementWinSize = 10
        self._detector = cv2.aruco.ArucoDetector(marker_dictionary(dictionary), params)
        self._object = marker_corners_3d(self.size_m)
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
            side, area_px: its area in the frame. None when no marker is
            taken; `last_failure` then says why (one of `MARKER_FAILURES`).

        """
        import cv2
        self.last_failure = None
        corners, ids, _ = self._detector.detectMarkers(image)
        if ids is None or len(ids) == 0:
            return self._fail('no_marker')
        ids = ids.ravel()
        if self.marker_id >= 0:
            mine = np.flatnonzero(ids == self.marker_id)
            if mine.size == 0:
                return self._fail('other_ids')
        else:
            mine = np.arange(ids.size)
        if mine.size > 1:
            return self._fail('several_markers')
        seen = corners[int(mine[0])].reshape(4, 2).astype(np.float64)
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

    def _to_pinhole(self, u, v):
        return (u, v) if self.lens is None else self.lens.to_pinhole(u, v)

    def _fail(self, reason):
        self.last_failure = reason
        return None
