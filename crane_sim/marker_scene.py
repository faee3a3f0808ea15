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
The payload's top face with a marker on it, as a camera sees it (no ROS).

The face is a light square, the marker's black square of side
``marker_size_m`` in its middle with a quiet zone of ``margin_cells``
marker cells around it. It hangs at the rope's end, perpendicular to the
rope (tilting with the swing) and turned by ``yaw`` about it
(:func:`marker_pose`). :class:`MarkerRenderer` draws it by a supersampled
perspective warp of the marker's image (OpenCV) over a floor (plain, or a
textured one with objects on it, passing under the travelling trolley),
the rope from the suspension point to the face's centre (a thin dark line
when the camera sits beside the suspension point),
blurs it by the lens PSF, takes it through the lens
(:class:`crane_sim.lens.Lens`, by remap) and adds noise: a real image for
the marker tracker to read. :class:`LabCamera` is the lab scene's camera
that the simulated camera nodes embed: frames of the crane's state.
"""
import numpy as np

from .camera import payload_in_camera, PinholeCamera
from .lens import Lens
from .marker_tracker import board_grid, board_object_points, marker_board, marker_dictionary

__all__ = ['LabCamera', 'MARKER_SCENES', 'MarkerRenderer', 'marker_pose']

#: The scenes :class:`LabCamera` draws (a marker on the payload); ``clean`` is not one.
MARKER_SCENES = ('lab', 'harsh')

#: Sub-frames an exposure is integrated from.
EXPOSURE_STEPS = 8

#: The lab scene's camera: a 640x480 webcam, f = 500 px, and its lens (plumb_bob D).
LAB_CAMERA = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5)
LAB_LENS_DISTORTION = (-0.25, 0.07, 0.0, 0.0, 0.0)

#: Size of a floor texture pixel, m; the texture covers 8 m x 8 m.
FLOOR_TEXEL_M = 0.004
_FLOOR_TEXELS = 2000


def _floor_texture(rng, level):
    """Return a floor (float32 grey levels around `level`): mottled, with boxes on it."""
    import cv2
    n = _FLOOR_TEXELS
    tex = np.zeros((n, n), np.float32)
    for scale, amplitude in ((200, 18.0), (40, 10.0), (8, 6.0)):
        coarse = rng.standard_normal((n // scale + 2,) * 2).astype(np.float32)
        tex += amplitude * cv2.resize(coarse, (n, n), interpolation=cv2.INTER_CUBIC)
    tex += level
    for _ in range(60):                 # boxes and sheets, lighter and darker than the floor
        w, h = rng.integers(40, 160, 2)
        x, y = rng.integers(0, n - 160, 2)
        tex[y:y + h, x:x + w] = rng.uniform(max(level - 40, 5), min(level + 80, 250))
    return np.clip(tex, 0.0, 255.0)


def face_side_m(marker_size_m, dictionary='DICT_4X4_50', margin_cells=1):
    """Return the side of the payload's face: the marker's black square and its quiet zone."""
    cells = marker_dictionary(dictionary).markerSize + 2     # the black border is one cell
    return float(marker_size_m) * (cells + 2 * int(margin_cells)) / cells


def _texel_span(centre_m, side_m, texels):
    """Return the texels [first, end) of a square's side centred `centre_m` off the middle."""
    first = int(round((centre_m - side_m / 2.0) / FLOOR_TEXEL_M + texels / 2.0))
    return max(first, 0), min(first + int(round(side_m / FLOOR_TEXEL_M)), texels)


def marker_pose(length, swing_x, swing_y, yaw=0.0, suspension_point=None):
    """
    Return the marker's centre (3,) and rotation (3x3), camera frame, at the rope's end.

    The marker's z axis points up the rope (to the camera above), its x
    axis is the bridge axis turned by `yaw` about the rope.
    `suspension_point`: where the rope hangs from (default the camera centre).
    """
    centre = payload_in_camera(length, swing_x, swing_y)
    if suspension_point is not None:
        centre = centre + np.asarray(suspension_point, dtype=float)

    def rot(axis, a):
        c, s = np.cos(a), np.sin(a)
        i, j = [k for k in range(3) if k != axis]
        m = np.eye(3)
        m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
        return m if axis != 1 else m.T       # right-handed about y
    # Ry(sx) Rx(-sy) takes the optical axis onto the rope (payload_in_camera's
    # angles); Rx(pi) turns the marker's face up the rope.
    return centre, rot(1, swing_x) @ rot(0, -swing_y) @ rot(2, yaw) @ rot(0, np.pi)


class MarkerRenderer:
    """
    Renders grey frames of the payload's top face with its marker on a floor.

    Parameters
    ----------
    camera : PinholeCamera
        The ideal camera (with `lens`: its ``pinhole``).
    marker_size_m : float
        Side of the marker's black square.
    marker_id : int
    dictionary : str
        OpenCV dictionary name.
    margin_cells : int
        Light quiet zone around the marker, in marker cells (the face's edge).
    noise_std : float
        Gaussian pixel noise, grey levels.
    seed : int or None
    floor_level, face_level, ink_level : float
        Grey levels of the floor, the face and the marker's black.
    psf_sigma_px : float
        Gaussian lens blur.
    lens : crane_sim.lens.Lens, optional
        Frames are taken through it (distorted as the real lens would).
    floor_depth_m : float or None
        A textured floor this far below the camera (seeded by `seed`):
        mottled concrete with boxes on it; None: a plain floor.
    floor_markers : sequence of (id, x, y, side_m)
        Other markers of the dictionary lying on that floor (x, y: floor
        position under the camera, m).
    board : str
        ``''``: one marker; ``'COLSxROWS'``: a board of markers of side
        `marker_size_m`, ids from `marker_id` upward, the face's centre at
        the board's (as :class:`crane_sim.marker_tracker.MarkerTracker` takes it).
    board_gap_m : float
        Space between the board's markers.
    floor_patches : sequence of (x, y, side_m)
        Light squares of the face's grey level lying on that floor, centred
        at (x, y): distractors of the payload's colour.
    rope_diameter_m, rope_level : float
        The rope :meth:`scene` draws to the payload: its thickness (a lab
        crane's 1.5 mm wire rope) and grey.

    """

    _CELL_PX = 16           # texture pixels per marker cell
    _SUPERSAMPLE = 4

    def __init__(self, camera, marker_size_m=0.06, marker_id=0, dictionary='DICT_4X4_50',
                 margin_cells=1, noise_std=2.0, seed=None, floor_level=60.0,
                 face_level=220.0, ink_level=25.0, psf_sigma_px=0.5, lens=None,
                 floor_depth_m=None, floor_markers=(), floor_patches=(), board='',
                 board_gap_m=0.02, rope_diameter_m=0.0015, rope_level=30.0):
        import cv2
        self.camera = camera if lens is None else lens.pinhole
        self.rope_diameter_m, self.rope_level = float(rope_diameter_m), float(rope_level)
        self.marker_size_m = float(marker_size_m)
        self.noise_std = float(noise_std)
        self.floor_level = float(floor_level)
        self.psf_sigma_px = float(psf_sigma_px)
        self._rng = np.random.default_rng(seed)
        d = marker_dictionary(dictionary)
        cells = d.markerSize + 2                        # the black border is one cell
        side = cells * self._CELL_PX
        pad = int(margin_cells) * self._CELL_PX
        grid = marker_board(board, dictionary, marker_id, self.marker_size_m, board_gap_m)
        if grid is None:
            marker = cv2.aruco.generateImageMarker(d, int(marker_id), side, borderBits=1)
            tex = np.full((side + 2 * pad,) * 2, face_level, np.float32)
            tex[pad:pad + side, pad:pad + side] = np.where(marker > 127, face_level, ink_level)
            half = (0.5 * face_side_m(self.marker_size_m, dictionary, margin_cells),) * 2
        else:
            tex, half = self._board_texture(grid, side, pad, face_level, ink_level)
        self._texture = tex
        self._face_corners = np.array([[-half[0], half[1], 0.0], [half[0], half[1], 0.0],
                                       [half[0], -half[1], 0.0], [-half[0], -half[1], 0.0]])
        n_v, n = tex.shape
        self._texture_corners = np.float32([[-0.5, -0.5], [n - 0.5, -0.5],
                                            [n - 0.5, n_v - 0.5], [-0.5, n_v - 0.5]])
        self._floor = None
        if floor_depth_m is not None:
            tex = _floor_texture(self._rng, self.floor_level)
            for other, x, y, side in floor_markers:
                n = int(round(side / FLOOR_TEXEL_M))
                mark = cv2.aruco.generateImageMarker(d, int(other), n, borderBits=1)
                u0 = int(round(x / FLOOR_TEXEL_M + (tex.shape[1] - n) / 2.0))
                v0 = int(round(y / FLOOR_TEXEL_M + (tex.shape[0] - n) / 2.0))
                pad = n // 6            # its white quiet zone
                tex[v0 - pad:v0 + n + pad, u0 - pad:u0 + n + pad] = face_level
                tex[v0:v0 + n, u0:u0 + n] = np.where(mark > 127, face_level, ink_level)
            for x, y, side in floor_patches:
                (u0, u1), (v0, v1) = (_texel_span(c, side, n_texels)
                                      for c, n_texels in ((x, tex.shape[1]), (y, tex.shape[0])))
                tex[v0:v1, u0:u1] = face_level
            self._floor = (float(floor_depth_m), tex)
        self._maps = None
        if lens is not None and lens.model != 'none':
            # Each frame pixel shows what the ideal camera sees along its ray.
            cam = self.camera
            u, v = np.meshgrid(np.arange(cam.width, dtype=float),
                               np.arange(cam.height, dtype=float))
            pu, pv = lens.to_pinhole(u, v)
            self._maps = (np.nan_to_num(pu, nan=-1e4).astype(np.float32),
                          np.nan_to_num(pv, nan=-1e4).astype(np.float32))

    def _board_texture(self, grid, side, pad, face_level, ink_level):
        """
        Return the face texture of board `grid` and the face's half width and height, m.

        Each marker (`side` texels) is placed at its exact position by a
        sub-texel shift (linear interpolation: a cut texel takes the ink's
        share of its area), where ``GridBoard.generateImage`` rounds each
        marker to whole pixels; `pad` texels of face around the board and
        its fraction of a texel, split evenly, keep the board at the face's centre.
        """
        import cv2
        texel = self.marker_size_m / side
        points = board_object_points(grid)
        corners = np.concatenate(list(points.values()))
        extent = (corners[:, 0].max() - corners[:, 0].min()) / texel, \
            (corners[:, 1].max() - corners[:, 1].min()) / texel
        size = [int(np.ceil(e - 1e-9)) + 2 * pad for e in extent]       # texels: w, h
        tex = np.full((size[1], size[0]), face_level, np.float32)
        d = grid.getDictionary()
        for marker, corner in points.items():
            image = cv2.aruco.generateImageMarker(d, marker, side, borderBits=1)
            ink = np.where(image > 127, 0.0, ink_level - face_level).astype(np.float32)
            # Top-left corner (-x, +y) in texels from the texture's top-left edge.
            shift = np.array([[1.0, 0.0, 0.5 * size[0] + corner[0, 0] / texel],
                              [0.0, 1.0, 0.5 * size[1] - corner[0, 1] / texel]])
            tex += cv2.warpAffine(ink, shift, tuple(size), flags=cv2.INTER_LINEAR,
                                  borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)
        return tex, (0.5 * size[0] * texel, 0.5 * size[1] * texel)

    def face_corners(self, centre, rotation):
        """Return the face's corners (4, 3), camera frame, in the marker's corner order."""
        return np.asarray(centre, float) + self._face_corners @ np.asarray(rotation, float).T

    def floor(self, travel=(0.0, 0.0)):
        """Return the floor the camera sees with the crane at `travel` (bridge, trolley, m)."""
        import cv2
        cam = self.camera
        if self._floor is None:
            return np.full((cam.height, cam.width), self.floor_level, np.float32)
        depth, tex = self._floor
        # Texture pixel of frame pixel (u, v): floor point ((u - cx) / fx * depth + bridge, ...).
        scale_u, scale_v = depth / cam.fx / FLOOR_TEXEL_M, depth / cam.fy / FLOOR_TEXEL_M
        centre = (tex.shape[1] - 1) / 2.0, (tex.shape[0] - 1) / 2.0
        to_texture = np.array([
            [scale_u, 0.0, centre[0] + travel[0] / FLOOR_TEXEL_M - cam.cx * scale_u],
            [0.0, scale_v, centre[1] + travel[1] / FLOOR_TEXEL_M - cam.cy * scale_v]])
        return cv2.warpAffine(tex, to_texture, (cam.width, cam.height),
                              flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                              borderMode=cv2.BORDER_REFLECT)

    def scene(self, poses, travel=(0.0, 0.0), occluders=(), rope_from=None):
        """
        Return the noise-free frame (float32), the face at each of `poses` averaged.

        `poses` is a list of (centre, rotation): several, over an exposure,
        draw its motion blur. `travel`: the crane's (bridge, trolley)
        position, m, which moves the textured floor under the camera.
        `occluders`: (centre, radius_m, grey level) spheres nearer the
        camera than the face (a hook block), drawn over it.
        `rope_from`: the suspension point (camera frame); the rope is drawn
        from it to the face's centre, over the floor and the face.
        """
        import cv2
        cam = self.camera
        acc = np.zeros((cam.height, cam.width), np.float32)
        floor = self.floor(travel)
        for centre, rotation in poses:
            img = floor.copy()
            corners = self.face_corners(centre, rotation)
            if np.all(corners[:, 2] > 1e-3):
                self._draw_face(img, cam.project(corners))
            if rope_from is not None:
                self._draw_rope(img, np.asarray(rope_from, float), np.asarray(centre, float))
            for centre, radius, level in occluders:
                self._draw_ball(img, np.asarray(centre, float), radius, level)
            acc += img
        acc /= max(len(poses), 1)
        if self.psf_sigma_px > 0:
            acc = cv2.GaussianBlur(acc, (0, 0), self.psf_sigma_px)
        if self._maps is not None:
            acc = cv2.remap(acc, *self._maps, cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=self.floor_level)
        return acc

    def render(self, poses, travel=(0.0, 0.0), occluders=(), gain=1.0, rope_from=None):
        """Return one uint8 frame of `poses` (see :meth:`scene`), lit by `gain`, with noise."""
        img = self.scene(poses, travel, occluders, rope_from)
        if gain != 1.0:
            img *= gain
        if self.noise_std > 0:
            img += self._rng.standard_normal(img.shape, dtype=np.float32) * self.noise_std
        img += 0.5
        np.clip(img, 0.0, 255.0, out=img)
        return img.astype(np.uint8)

    def _draw_ball(self, img, centre, radius_m, level):
        """Draw a sphere's silhouette (pixel-area coverage) over `img`."""
        if centre[2] <= radius_m:
            return
        cam = self.camera
        (cu, cv), = cam.project(centre)
        r = cam.fx * radius_m / np.sqrt(centre @ centre - radius_m ** 2)
        h, w = img.shape
        u0, u1 = max(int(cu - r - 2), 0), min(int(cu + r + 3), w)
        v0, v1 = max(int(cv - r - 2), 0), min(int(cv + r + 3), h)
        if u0 >= u1 or v0 >= v1:
            return
        vs, us = np.mgrid[v0:v1, u0:u1]
        cover = np.clip(r + 0.5 - np.hypot(us - cu, vs - cv), 0.0, 1.0).astype(np.float32)
        patch = img[v0:v1, u0:u1]
        patch += cover * (level - patch)

    def rope_in_image(self, top, end, near_m=0.02):
        """
        Return the rope from `top` to `end` (camera frame) in the ideal image, or None.

        ((u0, v0), (u1, v1), 1 / z0, 1 / z1): its image from `end` up to
        where it leaves the frame (or comes within `near_m` of the camera
        plane), with the inverse depths there (linear along the image line).
        None if none of it is in view or it projects to a point (the camera
        on the rope).
        """
        cam = self.camera
        if end[2] <= near_m:
            return None
        if top[2] < near_m:         # only the part below near_m can be seen
            top = end + (top - end) * (end[2] - near_m) / (end[2] - top[2])
        (p0, p1) = cam.project(np.stack([end, top]))
        d = p1 - p0
        if np.hypot(*d) < 1e-6:
            return None
        # Liang-Barsky: the part within the frame (and a pixel around it).
        lo, hi = 0.0, 1.0
        for k, size in ((0, cam.width), (1, cam.height)):
            for q, dq in ((p0[k] + 1.0, -d[k]), (size - p0[k], d[k])):
                if abs(dq) < 1e-12:
                    if q < 0:
                        return None
                    continue
                t = q / dq
                if dq > 0:
                    hi = min(hi, t)
                else:
                    lo = max(lo, t)
        if lo >= hi:
            return None
        iz0, iz1 = 1.0 / end[2], 1.0 / top[2]
        return (p0 + lo * d, p0 + hi * d, iz0 + lo * (iz1 - iz0), iz0 + hi * (iz1 - iz0))

    def _draw_rope(self, img, top, end):
        """Draw the rope from `top` to `end` (camera frame) over `img`, pixel-area coverage."""
        line = self.rope_in_image(top, end)
        if line is None:
            return
        (a, b, iz_a, iz_b), cam = line, self.camera
        half = 0.5 * cam.fx * self.rope_diameter_m * max(iz_a, iz_b)    # widest, px
        h, w = img.shape
        u0, u1 = max(int(min(a[0], b[0]) - half - 2), 0), min(int(max(a[0], b[0]) + half + 3), w)
        v0, v1 = max(int(min(a[1], b[1]) - half - 2), 0), min(int(max(a[1], b[1]) + half + 3), h)
        if u0 >= u1 or v0 >= v1:
            return
        vs, us = np.mgrid[v0:v1, u0:u1].astype(np.float32)
        d = b - a
        t = np.clip(((us - a[0]) * d[0] + (vs - a[1]) * d[1]) / float(d @ d), 0.0, 1.0)
        dist = np.hypot(us - (a[0] + t * d[0]), vs - (a[1] + t * d[1]))
        # Its width there (perspective: 1 / z is linear along the image line);
        # a pixel's share of it is the overlap of the pixel's span with the width.
        r = 0.5 * cam.fx * self.rope_diameter_m * (iz_a + t * (iz_b - iz_a))
        cover = np.clip(np.minimum(dist + 0.5, r) - np.maximum(dist - 0.5, -r), 0.0, 1.0)
        patch = img[v0:v1, u0:u1]
        patch += cover.astype(np.float32) * (self.rope_level - patch)

    def _draw_face(self, img, corners_px):
        """Warp the face's texture onto `img` at `corners_px` (4, 2), supersampled."""
        import cv2
        h, w = img.shape
        u0 = max(int(np.floor(corners_px[:, 0].min())) - 1, 0)
        u1 = min(int(np.ceil(corners_px[:, 0].max())) + 2, w)
        v0 = max(int(np.floor(corners_px[:, 1].min())) - 1, 0)
        v1 = min(int(np.ceil(corners_px[:, 1].max())) + 2, h)
        if u0 >= u1 or v0 >= v1:
            return
        f = self._SUPERSAMPLE
        # Sub-pixel i of the window is at frame coordinate u0 - 0.5 + (i + 0.5) / f.
        to_window = np.array([[f, 0.0, (0.5 - u0) * f - 0.5],
                              [0.0, f, (0.5 - v0) * f - 0.5], [0.0, 0.0, 1.0]])
        homography = to_window @ cv2.getPerspectiveTransform(
            self._texture_corners, np.float32(corners_px))
        size = ((u1 - u0) * f, (v1 - v0) * f)
        face = cv2.warpPerspective(self._texture, homography, size, flags=cv2.INTER_LINEAR,
                                   borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)
        cover = cv2.warpPerspective(np.ones_like(self._texture), homography, size,
                                    flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                                    borderValue=0.0)
        face = cv2.resize(face, (u1 - u0, v1 - v0), interpolation=cv2.INTER_AREA)
        cover = cv2.resize(cover, (u1 - u0, v1 - v0), interpolation=cv2.INTER_AREA)
        patch = img[v0:v1, u0:u1]
        patch *= 1.0 - cover
        patch += face


class LabCamera:
    """
    The lab scene's camera: a marker on the payload, a real lens, a floor, motion blur, noise.

    Frames come from the crane's state (:meth:`render`), one per call; the
    motion over the exposure is the swing interpolated from the state of
    the previous frame, and the frame shows the exposure that ends at `t`.

    Parameters
    ----------
    camera : PinholeCamera
    lens_distortion : sequence of 5 floats
        plumb_bob D (k1 k2 p1 p2 k3), published in :attr:`info_fields`.
    marker_size_m, marker_id, dictionary, noise_std, seed, floor_depth_m
        As :class:`MarkerRenderer` (``floor_depth_m`` 0: a plain floor).
    exposure_s : float
        Exposure time; 0 for none.
    turn_rate : float
        The payload turns about the rope at this rate, rad/s.
    camera_offset_m : float
        The camera this far beside the suspension point, along +x: the rope
        is then seen, a line from the frame's edge to the payload (0: a point).
    payload_offset_m : float
        The marker's distance beyond the hoist length.
    board, board_gap_m
        A board of markers on the payload, as :class:`MarkerRenderer`.
    harsh : bool
        The harsh scene: light changing by +-50 % over seconds and
        flickering, two markers of other ids (past the board's) and three
        light patches of the face's grey and apparent size (:attr:`DISTRACTORS`)
        on the floor, a hook block
        passing over the payload now and then, 2 % of frames dropped
        (:meth:`render` returns None) and stamps jittered (:meth:`stamp_jitter_s`).

    Raises
    ------
    ValueError
        A lens or a dictionary that cannot be used, with the one-line reason.

    """

    def __init__(self, camera, lens_distortion, marker_size_m=0.08, marker_id=0,
                 dictionary='DICT_4X4_50', noise_std=2.0, seed=None, floor_depth_m=2.5,
                 exposure_s=1.0 / 60.0, turn_rate=0.2, camera_offset_m=0.0,
                 payload_offset_m=0.0, harsh=False, board='', board_gap_m=0.02):
        info = camera.camera_info_fields()
        info['d'] = [float(x) for x in lens_distortion]
        self.info_fields = info
        lens = Lens.from_camera_info(info['width'], info['height'], info['distortion_model'],
                                     info['d'], info['k'], info['r'], info['p'])
        grid = board_grid(board) or (1, 1)
        first = marker_id + grid[0] * grid[1]       # the floor's ids are none of the payload's
        others = ((first, 0.35, 0.25, 0.2), (first + 1, -0.45, -0.2, 0.2)) if harsh else ()
        patches = ()
        if harsh and floor_depth_m:
            # As big in the image as the face at 0.5, 1 and 1.5 m (the paper's
            # lengths span 0.38-1.57 m): a brightness blob of the payload's size.
            face = face_side_m(marker_size_m, dictionary)
            patches = tuple((x, y, face * floor_depth_m / length)
                            for x, y, length in self.DISTRACTORS)
        self.renderer_lens = lens
        self.renderer = MarkerRenderer(camera, marker_size_m, marker_id, dictionary,
                                       noise_std=noise_std, seed=seed, lens=lens,
                                       floor_depth_m=floor_depth_m or None,
                                       floor_markers=others, floor_patches=patches,
                                       board=board, board_gap_m=board_gap_m)
        self.harsh = bool(harsh)
        self._rng = np.random.default_rng(None if seed is None else seed + 1)
        self.suspension_point = np.array([-float(camera_offset_m), 0.0, 0.0])
        self.exposure_s = float(exposure_s)
        self.turn_rate = float(turn_rate)
        self.payload_offset_m = float(payload_offset_m)
        self._previous = None       # (t, hoist, swing_x, swing_y) of the last frame

    def poses(self, t, hoist, swing_x, swing_y):
        """Return the marker's poses over the exposure that ends at `t` (s)."""
        now = np.array([hoist, swing_x, swing_y], dtype=float)
        rate = np.zeros(3)
        if self.exposure_s > 0 and self._previous is not None and t > self._previous[0]:
            rate = (now - np.array(self._previous[1:])) / (t - self._previous[0])
        steps = EXPOSURE_STEPS if rate.any() else 1
        out = []
        for i in range(steps):
            back = self.exposure_s * (1.0 - (i + 0.5) / steps) if steps > 1 else 0.0
            length, x, y = now - rate * back
            out.append(marker_pose(length + self.payload_offset_m, x, y,
                                   self.turn_rate * (t - back), self.suspension_point))
        return out

    #: The harsh scene's distractors on the floor: (x, y) under the camera, m,
    #: and the cable length at which the face looks as big.
    DISTRACTORS = ((0.9, -0.6, 0.5), (-0.85, 0.6, 1.0), (0.15, -0.75, 1.5))

    #: The harsh scene's hook block: radius, grey level, how far above the
    #: payload, and how often (s) it sweeps across it, taking HOOK_PASS_S.
    HOOK = (0.04, 15.0, 0.3)
    HOOK_EVERY_S, HOOK_PASS_S = 4.0, 0.6

    def render(self, t, hoist, swing_x, swing_y, travel=(0.0, 0.0)):
        """
        Return the grey frame (uint8) of the exposure ending at `t`, the crane at `travel`.

        None for a frame the harsh scene drops.
        """
        poses = self.poses(t, hoist, swing_x, swing_y)
        self._previous = (float(t), float(hoist), float(swing_x), float(swing_y))
        if not self.harsh:
            return self.renderer.render(poses, travel, rope_from=self.suspension_point)
        if self._rng.random() < 0.02:
            return None
        # Light: +-50 % over 7 s, and a 5 % flicker from frame to frame.
        gain = (1.0 + 0.5 * np.sin(2.0 * np.pi * t / 7.0)) * \
            (1.0 + 0.05 * self._rng.standard_normal())
        occluders = []
        phase = t % self.HOOK_EVERY_S
        if phase < self.HOOK_PASS_S:    # the hook block sweeps across, 0.3 m above the payload
            radius, level, above = self.HOOK
            centre = poses[-1][0]
            sweep = 0.4 * (phase / self.HOOK_PASS_S - 0.5)
            occluders.append((centre * (1.0 - above / np.linalg.norm(centre))
                              + np.array([sweep, 0.02, 0.0]), radius, level))
        return self.renderer.render(poses, travel, occluders, gain, self.suspension_point)

    def stamp_jitter_s(self):
        """Return how far the stamp of the next frame is off its exposure's end: 0 unless harsh."""
        return float(self._rng.normal(0.0, 0.002)) if self.harsh else 0.0
