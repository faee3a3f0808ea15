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
Simulated trolley camera: pinhole model, swing geometry and a payload renderer.

The camera hangs on the trolley at the cable's suspension point and looks
straight down. Its optical frame (``payload_camera_optical``) has x along
world +x (bridge axis), y along world +y (trolley axis) and z down, so the
payload's depth is z. Pixel coordinates follow the ROS / OpenCV convention:
the centre of pixel (column u, row v) is at (u, v).

Geometry of the swing (shared with the crane node and the tracker): the
payload centre hangs at distance ``length`` from the suspension point, with
two Cardan swing angles::

    x = L sin(swing_x) cos(swing_y)
    y = L sin(swing_y)
    z = L cos(swing_x) cos(swing_y)

so x ~ L swing_x and y ~ L swing_y for small swings, and
``swing_from_payload`` inverts it exactly.

Nothing here imports rclpy; the crane node can embed the renderer in-process.
"""
from dataclasses import dataclass

import numpy as np
from scipy.special import erf

__all__ = ['PinholeCamera', 'PayloadRenderer', 'payload_in_camera',
           'payload_below_hook', 'swing_from_payload']

#: frame_id of the camera's optical frame, for sensor_msgs headers.
OPTICAL_FRAME = 'payload_camera_optical'


def payload_in_camera(length, swing_x, swing_y):
    """
    Payload centre in the camera frame from cable length and swing angles.

    Parameters
    ----------
    length : float or array_like
        Distance from the suspension point (camera centre) to the payload
        centre, metres.
    swing_x, swing_y : float or array_like
        Cardan swing angles, rad (see the module docstring).

    Returns
    -------
    ndarray, shape (..., 3)
        (x, y, z) in metres, camera optical frame.

    """
    length, sx, sy = np.broadcast_arrays(np.asarray(length, dtype=float),
                                         np.asarray(swing_x, dtype=float),
                                         np.asarray(swing_y, dtype=float))
    cy = np.cos(sy)
    return np.stack([length * np.sin(sx) * cy, length * np.sin(sy),
                     length * np.cos(sx) * cy], axis=-1)


def payload_below_hook(hook, rigging_length, swing_x, swing_y):
    """
    Return a double pendulum's payload in the camera frame, from its hook and its swing angles.

    The payload lies on the ray of its swing angles (seen from the
    suspension point, as ``joint_states`` reports them) at `rigging_length`
    from the `hook` (camera frame, m): the nearer root of
    ``|d u - hook| = rigging_length`` beyond the hook, u the ray's unit vector.
    """
    hook = np.asarray(hook, dtype=float)
    u = payload_in_camera(1.0, swing_x, swing_y)
    along = float(u @ hook)
    across2 = float(hook @ hook) - along * along
    return u * (along + np.sqrt(max(rigging_length ** 2 - across2, 0.0)))


def swing_from_payload(point):
    """
    Invert `payload_in_camera`: (x, y, z) -> (length, swing_x, swing_y).

    Parameters
    ----------
    point : array_like, shape (..., 3)
        Payload centre in the camera frame, metres (z > 0).

    Returns
    -------
    tuple of ndarray
        ``(length, swing_x, swing_y)``; length in metres, angles in rad.

    """
    p = np.asarray(point, dtype=float)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    length = np.sqrt(x * x + y * y + z * z)
    return length, np.arctan2(x, z), np.arcsin(np.clip(y / length, -1.0, 1.0))


@dataclass
class PinholeCamera:
    """
    Distortion-free pinhole camera (sensor_msgs/CameraInfo plumb_bob, d = 0).

    The defaults (160 x 120 px, f = 75 px, principal point at the image
    centre) give a field of view of 93.7 deg x 77.3 deg (bridge x trolley
    axis). A 3 cm payload at depth z >= 0.38 m stays wholly in view, with at
    least 4 px to spare, for |x| <= 0.25 m and |y| <= 0.25 m; as swing on a
    cable of length L, |swing_y| <= 33 deg (0.21 m) at L = 0.38 m and 36 deg
    at L = 1.6 m, |swing_x| <= 43 and 45 deg. The payload's image radius is
    5.9 px at 0.38 m and 1.4 px at 1.6 m; one pixel at the image centre is
    5.1 mm at 0.38 m and 21 mm at 1.6 m.
    """

    width: int = 160
    height: int = 120
    fx: float = 75.0
    fy: float = 75.0
    cx: float = 79.5
    cy: float = 59.5

    @property
    def k(self):
        """3 x 3 intrinsic matrix K."""
        return np.array([[self.fx, 0.0, self.cx],
                         [0.0, self.fy, self.cy],
                         [0.0, 0.0, 1.0]])

    @classmethod
    def from_k(cls, width, height, k):
        """Camera from a CameraInfo's width, height and row-major K (9)."""
        k = np.asarray(k, dtype=float).reshape(3, 3)
        return cls(int(width), int(height), float(k[0, 0]), float(k[1, 1]),
                   float(k[0, 2]), float(k[1, 2]))

    def project(self, points_cam):
        """Project camera-frame points (N, 3) to pixels (N, 2); z must be > 0."""
        p = np.atleast_2d(np.asarray(points_cam, dtype=float))
        z = p[:, 2]
        return np.stack([self.fx * p[:, 0] / z + self.cx,
                         self.fy * p[:, 1] / z + self.cy], axis=-1)

    def ray(self, u, v):
        """Return the un-normalised viewing ray through pixel (u, v): (x/z, y/z, 1)."""
        u, v = np.broadcast_arrays(np.asarray(u, dtype=float), np.asarray(v, dtype=float))
        return np.stack([(u - self.cx) / self.fx, (v - self.cy) / self.fy,
                         np.ones_like(u)], axis=-1)

    def pixel_to_camera(self, u, v, depth):
        """Back-project pixel (u, v) to the camera-frame point at depth z = `depth`."""
        return self.ray(u, v) * np.asarray(depth, dtype=float)[..., None]

    def pixel_to_range(self, u, v, distance, about=None):
        """
        Back-project pixel (u, v) to the point at `distance` from the camera centre.

        With the camera at the suspension point the payload centre lies on
        the sphere of radius = cable length, so this is exact where
        `pixel_to_camera` with depth = cable length is off by 1 / cos(swing).
        `about`: the sphere's centre (the suspension point, camera frame)
        when the camera sits beside it; the far crossing of the ray is
        taken (the payload below the suspension point), NaN if it misses or
        lies behind the camera.
        """
        r = self.ray(u, v)
        if about is None or not np.any(about):
            return r * (np.asarray(distance, dtype=float) / np.linalg.norm(r, axis=-1))[..., None]
        r = r / np.linalg.norm(r, axis=-1)[..., None]
        distance = np.asarray(distance, dtype=float)
        s = np.asarray(about, dtype=float)
        along = r @ s
        with np.errstate(invalid='ignore'):
            t = along + np.sqrt(along * along - s @ s + distance * distance)
        t = np.where(t > 0, t, np.nan)
        return r * t[..., None]

    def camera_info_fields(self):
        """Fields for a sensor_msgs/CameraInfo (plain lists, no ROS types)."""
        return {
            'width': int(self.width),
            'height': int(self.height),
            'distortion_model': 'plumb_bob',
            'd': [0.0] * 5,
            'k': [float(x) for x in self.k.ravel()],
            'r': [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            'p': [float(self.fx), 0.0, float(self.cx), 0.0,
                  0.0, float(self.fy), float(self.cy), 0.0,
                  0.0, 0.0, 1.0, 0.0],
        }


class PayloadRenderer:
    """
    Renders mono8 frames of a bright spherical payload on a dark floor (and the hook).

    The sphere is drawn as a disc centred on the projection of its centre,
    with the radius of its silhouette cone, blurred by a Gaussian lens PSF
    and integrated over each pixel (3 x 3 supersampling). The PSF is what
    makes moment centroids unbiased: without it a 1.4 px disc's centroid
    locks to the pixel grid by up to 0.02 px. (The slight elongation of an
    off-axis sphere's silhouette is not drawn; its centroid shift is a
    ~(R/z)^2 scale error, under 0.7 % of the offset here.)

    Parameters
    ----------
    camera : PinholeCamera
    payload_radius_m : float
        Radius of the payload sphere.
    noise_std : float
        Standard deviation of additive Gaussian pixel noise, grey levels.
    seed : int or None
        Seed of the noise generator (reproducible frames).
    background, payload_intensity : float
        Grey levels of the floor and of the payload.
    psf_sigma_px : float
        Standard deviation of the Gaussian lens blur, pixels.
    hook_radius_m, hook_intensity : float
        The hook block of a double pendulum (see :meth:`render`): a sphere
        darker than the floor (bare steel against a lit floor), drawn in front
        of the payload, which it hides where they overlap, as seen from above.

    """

    _SUPERSAMPLE = 3

    def __init__(self, camera, payload_radius_m=0.03, noise_std=2.0, seed=None,
                 background=40.0, payload_intensity=220.0, psf_sigma_px=0.5,
                 hook_radius_m=0.012, hook_intensity=5.0):
        self.camera = camera
        self.hook_radius_m = float(hook_radius_m)
        self.hook_intensity = float(hook_intensity)
        self.payload_radius_m = float(payload_radius_m)
        self.noise_std = float(noise_std)
        self.background = float(background)
        self.payload_intensity = float(payload_intensity)
        self.psf_sigma_px = float(psf_sigma_px)
        self._rng = np.random.default_rng(seed)
        n = self._SUPERSAMPLE
        self._offsets = (np.arange(n) + 0.5) / n - 0.5

    def image_radius_px(self, payload_in_camera, radius_m=None):
        """Radius (px, along x) of a sphere's image: f tan(asin(R / distance))."""
        dist = float(np.linalg.norm(payload_in_camera))
        r = self.payload_radius_m if radius_m is None else float(radius_m)
        return self.camera.fx * r / np.sqrt(max(dist * dist - r * r, 1e-12))

    def render(self, payload_in_camera, hook_in_camera=None):
        """
        Render one frame.

        Parameters
        ----------
        payload_in_camera : array_like, shape (3,)
            Payload centre (x, y, z) in metres, camera optical frame.
        hook_in_camera : array_like, shape (3,), optional
            Hook centre, for a double pendulum; drawn over the payload (it
            is nearer the camera): ``img = bg + (P - bg) c_p (1 - c_h) + (H - bg) c_h``
            with c_p, c_h the two discs' pixel coverages.

        Returns
        -------
        ndarray, uint8, shape (height, width)
            The mono8 frame. A payload behind or too close to the camera, or
            out of view, simply does not appear.

        """
        img = self.scene(payload_in_camera, hook_in_camera)
        if self.noise_std > 0:
            img += self._rng.standard_normal(img.shape, dtype=np.float32) * self.noise_std
        # +0.5 then truncate = round; plain truncation biases grey levels by -0.5.
        img += 0.5
        np.clip(img, 0.0, 255.0, out=img)
        return img.astype(np.uint8)

    def scene(self, payload_in_camera, hook_in_camera=None):
        """Return the noise-free, unquantised frame (float32 grey levels), as :meth:`render`."""
        cam = self.camera
        img = np.full((cam.height, cam.width), self.background, dtype=np.float32)
        self._draw_sphere(img, payload_in_camera, self.payload_radius_m,
                          self.payload_intensity)
        if hook_in_camera is not None:
            self._draw_sphere(img, hook_in_camera, self.hook_radius_m, self.hook_intensity)
        return img

    def _draw_sphere(self, img, centre, radius_m, intensity):
        """Draw a sphere's silhouette over `img` (what is behind shows where it is not)."""
        p = np.asarray(centre, dtype=float)
        if p[2] > radius_m:
            cam = self.camera
            cu, cv = cam.project(p)[0]
            rad = self.image_radius_px(p, radius_m)
            self._draw_disc(img, cu, cv, rad, rad * cam.fy / cam.fx, intensity)

    def _draw_disc(self, img, cu, cv, ru, rv, intensity):
        """Blend the PSF-blurred disc's pixel-integrated coverage c in: c I + (1 - c) img."""
        h, w = img.shape
        s = max(self.psf_sigma_px, 1e-3)
        pad_u, pad_v = ru + 3.0 * s + 1.0, rv + 3.0 * s + 1.0
        u0, u1 = max(int(np.floor(cu - pad_u)), 0), min(int(np.ceil(cu + pad_u)), w - 1)
        v0, v1 = max(int(np.floor(cv - pad_v)), 0), min(int(np.ceil(cv + pad_v)), h - 1)
        if u0 > u1 or v0 > v1:
            return  # out of view
        n = self._SUPERSAMPLE
        du = ((np.arange(u0, u1 + 1)[:, None] + self._offsets).ravel() - cu) / ru
        dv = ((np.arange(v0, v1 + 1)[:, None] + self._offsets).ravel() - cv) / rv
        # Distance outside the (elliptical, for fx != fy) edge, in pixels. The
        # erf edge sits at sqrt(r^2 - s^2) so that the blurred disc keeps the
        # area (and, to O(s^4), the second moments) of disc (x) Gaussian.
        edge = np.sqrt(max(1.0 - (s / ru) ** 2, 0.25))
        d = (np.sqrt(du[None, :] ** 2 + dv[:, None] ** 2) - edge) * ru
        cov = 0.5 - 0.5 * erf(d / (s * np.sqrt(2.0)))
        cov = cov.reshape(v1 - v0 + 1, n, u1 - u0 + 1, n).mean(axis=(1, 3))
        patch = img[v0:v1 + 1, u0:u1 + 1]
        patch += (cov * (intensity - patch)).astype(np.float32)
