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
Payload tracker: find the payload in a mono8 frame and measure residual swing.

`PayloadTracker.locate` segments the bright payload (robust background and
noise estimate, threshold, largest 8-connected component), takes a
background-subtracted intensity-weighted centroid for sub-pixel accuracy and
back-projects it through the lens (:class:`crane_sim.lens.Lens`; the pinhole
model without one). A blob that something darker than the floor (the hook
block) partly hides is measured from its visible part: a circle fitted to
the edge it shares with the floor. `PayloadTracker.locate_with_hook`
also finds a double pendulum's hook, a sphere darker than the floor drawn in
front of the payload, and takes each centroid with the other one removed.
The fits of a tracked time series
(:func:`crane_sim.modes.residual_amplitude`, :func:`crane_sim.modes.measure_modes`)
are how the experiment measures residual vibration from camera data alone.
Nothing here imports rclpy.
"""
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .camera import PayloadRenderer, PinholeCamera
# The residual fits live with the modal fit; importable from here as before.
from .modes import residual_amplitude, ResidualFit  # noqa: F401

__all__ = ['TrackResult', 'PayloadTracker', 'ResidualFit', 'residual_amplitude']

#: Reasons `PayloadTracker.last_failure` can hold after `locate` returns None.
FAILURE_REASONS = ('not_found', 'too_small', 'border')


@dataclass
class TrackResult:
    """
    One located payload.

    Attributes
    ----------
    u, v : float
        Sub-pixel centroid (pixel centres at integers).
    x, y, z : float
        Payload centre in the camera optical frame, metres.
    radius_px : float
        Apparent radius from the blob's second moments (PSF removed).
    area_px : float
        Pixels above the segmentation threshold.

    """

    u: float
    v: float
    x: float
    y: float
    z: float
    radius_px: float
    area_px: float


class PayloadTracker:
    """
    Locates a bright spherical payload in frames of a `PinholeCamera`.

    Parameters
    ----------
    camera : PinholeCamera
    payload_radius_m : float
        Payload radius, used only to estimate range from the apparent radius.
    min_contrast : float
        Least brightness above background (grey levels) a payload pixel has.
    noise_sigmas : float
        The threshold is also at least this many noise standard deviations
        above background, so noise alone never forms a blob.
    min_area_px : int
        Smaller blobs are rejected as noise (``last_failure = 'too_small'``).
    pad_px : int
        Margin around the blob for the centroid window; it must hold the
        blurred edge, and a window that leaves the image is rejected
        (``'border'``) since a clipped blob's centroid is biased.
    psf_sigma_px : float
        Lens blur assumed when estimating the radius from second moments.
    payload_level, hook_level, hook_radius_m : float
        Grey levels of the payload and of the hook, and the hook's radius, as calibrated on the
        rig: a small payload's image half hidden by the hook never shows its
        own level (used by :meth:`locate_with_hook` only).
    lens : crane_sim.lens.Lens, optional
        The frame's lens (camera_info's model); `camera` is then its
        ``pinhole``. Centroids are found in the frame and their rays taken
        through the lens; without one the frame is `camera`'s.
    suspension_point : array_like (3,), optional
        Where the rope hangs from, camera frame: a known range is the
        distance from it (default: from the camera centre).

    """

    def __init__(self, camera, payload_radius_m=0.03, min_contrast=25.0,
                 noise_sigmas=6.0, min_area_px=3, pad_px=3, psf_sigma_px=0.5,
                 payload_level=220.0, hook_level=5.0, hook_radius_m=0.012, lens=None,
                 suspension_point=None):
        self.camera = camera if lens is None else lens.pinhole
        self.lens = lens if lens is not None and lens.model != 'none' else None
        self.suspension_point = suspension_point
        self.payload_radius_m = float(payload_radius_m)
        self.min_contrast = float(min_contrast)
        self.noise_sigmas = float(noise_sigmas)
        self.min_area_px = int(min_area_px)
        self.pad_px = int(pad_px)
        self.psf_sigma_px = float(psf_sigma_px)
        self.payload_level, self.hook_level = float(payload_level), float(hook_level)
        self.hook_radius_m = float(hook_radius_m)
        self.last_failure = None
        import cv2      # only the tracker needs OpenCV
        self._kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
        self._hook_kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (9, 9))

    def locate(self, image, depth_m=None, range_m=None, floor=None):
        """
        Find the payload in one frame.

        Parameters
        ----------
        image : ndarray, uint8, shape (height, width)
            mono8 frame.
        depth_m : float, optional
            Known depth z of the payload centre.
        range_m : float, optional
            Known distance of the payload centre from the camera centre: the
            cable length when the camera is at the suspension point. Exact,
            where depth_m = cable length is off by a factor 1 / cos(swing).
            Used in preference to `depth_m`. With neither, the range is
            estimated from the apparent radius (a few percent at 1.6 m).
        floor : (float, float), optional
            The floor's grey level and noise, if already measured on this frame.

        Returns
        -------
        TrackResult or None
            None when no payload is found; `last_failure` then says why
            (one of `FAILURE_REASONS`).

        """
        import cv2
        img = self._checked(image)
        self.last_failure = None
        bg, sigma = self._floor(img) if floor is None else floor
        thr = bg + max(self.noise_sigmas * sigma, self.min_contrast)
        if thr >= 255.0:
            return self._fail('not_found')
        mask = (img > thr).astype(np.uint8)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        if n < 2:
            return self._fail('not_found')
        best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        x0, y0, bw, bh, area = (int(s) for s in stats[best])
        if area < self.min_area_px:
            return self._fail('too_small')
        h, w = img.shape
        p = self.pad_px
        u0, v0, u1, v1 = x0 - p, y0 - p, x0 + bw + p, y0 + bh + p
        if u0 < 0 or v0 < 0 or u1 > w or v1 > h:
            return self._fail('border')
        roi = img[v0:v1, u0:u1].astype(np.float64)
        blob = (labels[v0:v1, u0:u1] == best).astype(np.uint8)
        # The dilated blob holds the blurred edge; the rest of the window is
        # the local background. Signed weights keep the centroid unbiased.
        near = cv2.dilate(blob, self._kernel).astype(bool)
        far = ~near
        bg_local = float(roi[far].mean()) if far.any() else bg
        wgt = np.where(near, roi - bg_local, 0.0)
        m00 = wgt.sum()
        if m00 <= 0.0:
            return self._fail('not_found')
        us = np.arange(u0, u1, dtype=np.float64)
        vs = np.arange(v0, v1, dtype=np.float64)
        wu, wv = wgt.sum(axis=0), wgt.sum(axis=1)
        u = float(wu @ us / m00)
        v = float(wv @ vs / m00)
        # Disc of radius r, blurred and pixel-integrated: var = r^2/4 + s^2 + 1/12.
        var = 0.5 * (wu @ (us - u) ** 2 + wv @ (vs - v) ** 2) / m00
        r2 = 4.0 * (var - self.psf_sigma_px ** 2 - 1.0 / 12.0)
        radius = float(np.sqrt(r2)) if r2 > 0 else float(np.sqrt(area / np.pi))
        hidden = near & (roi < self._dark_threshold(bg, sigma))
        if hidden.any():
            # Something darker than the floor borders the blob (the hook block in
            # front of it): the centroid of what is left is pulled away from it.
            circle = self._visible_circle(roi, blob, hidden, u0, v0)
            if circle is not None:
                u, v, radius = circle
        if range_m is None and depth_m is None:
            # Silhouette cone: r_px = f R / sqrt(d^2 - R^2).
            range_m = self.payload_radius_m * np.sqrt(1.0 + (self.camera.fx / radius) ** 2)
        xyz = self.point(u, v, range_m=range_m, depth_m=depth_m)
        return TrackResult(u, v, float(xyz[0]), float(xyz[1]), float(xyz[2]),
                           radius, float(area))

    def locate_with_hook(self, image, range_m=None, hook_range_m=None, expect_hook=False,
                         fit_pair=True):
        """
        Find the payload and, if in view, the hook (darker than the floor) in one frame.

        Seen from the trolley the hook hangs in front of the payload and
        hides part of it. Each is located with the other taken out of the
        frame: for the payload, the hook's pixels inside the payload's
        silhouette (the convex hull of its bright pixels) are given the
        payload's grey level, and the repaired frame goes through
        :meth:`locate`; the hook's centroid is weighted by its coverage of
        each pixel, ``(behind - I) / (behind - hook level)``, with behind the
        payload's level inside that hull and the floor's elsewhere.

        Parameters
        ----------
        image : ndarray, uint8
            The camera frame.
        range_m, hook_range_m : float, optional
            Distances of the payload and of the hook from the camera centre
            (as `range_m` of :meth:`locate`).
        expect_hook : bool
            A double pendulum's hook is there: when no pixel is darker than
            the floor (hanging straight, its small image lies wholly on the
            payload's and its blur never reaches the floor's threshold) both
            are fitted from the payload's centre (needs both ranges).
        fit_pair : bool
            The dark blob is a double pendulum's hook, of the calibrated size
            at `hook_range_m`: both are fitted together. False for what
            else may pass in front (a single pendulum's hook block): the
            payload is then measured from its visible part (:meth:`locate`).

        Returns
        -------
        (TrackResult or None, TrackResult or None)
            Payload and hook; the hook is None when no dark blob is in view,
            the payload None as :meth:`locate` (``last_failure`` says why).

        """
        import cv2
        img = self._checked(image)
        bg, sigma = self._floor(img)
        contrast = max(self.noise_sigmas * sigma, self.min_contrast)
        dark = (img < self._dark_threshold(bg, sigma)).astype(np.uint8)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(dark, connectivity=8)
        if n < 2:
            payload = self.locate(img, range_m=range_m, floor=(bg, sigma))
            if not expect_hook or payload is None or range_m is None or hook_range_m is None:
                return payload, None
            return self._hook_on_payload(img, payload, range_m, hook_range_m, bg)
        hook = (labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))).astype(np.uint8)
        # The hook's mask is its core (c > 0.9 over the payload): its blurred edge is
        # wider, and a window that cuts it locks the centroid to the pixel grid.
        near = cv2.dilate(hook, self._hook_kernel).astype(bool)
        hidden = cv2.dilate(hook, self._kernel).astype(bool)    # where the payload is hidden
        hook_level = self.hook_level
        bright = img > bg + contrast
        if not bright.any():            # all of the payload hidden (or out of view)
            return self._fail('not_found'), self._hook_centroid(
                img, near, np.full(img.shape, bg, np.float32), hook_level, hook_range_m)
        level = self.payload_level
        # First guesses: the hook's pixels inside the payload's silhouette at its level.
        hull = np.zeros(img.shape, np.uint8)
        cv2.fillConvexPoly(hull, cv2.convexHull(cv2.findNonZero(bright.astype(np.uint8))), 1)
        behind = np.where(hull.astype(bool), level, bg).astype(np.float32)
        hook_res = self._hook_centroid(img, near, behind, hook_level, hook_range_m)
        repaired = np.where(hidden & (behind > bg + 0.5), np.rint(behind), img)
        payload = self.locate(repaired.astype(np.uint8), range_m=range_m, floor=(bg, sigma))
        if payload is None or range_m is None or hook_range_m is None or not fit_pair:
            return payload, hook_res
        return self._refine_pair(img, payload, hook_res, range_m, hook_range_m, bg, near)

    def _dark_threshold(self, bg, sigma):
        """
        Return the grey level below which a pixel is the hook's (darker than the floor).

        The hook is less far below the floor than the payload is above it: its
        threshold is set by the noise (or a third of its contrast, without noise).
        """
        return bg - max(self.noise_sigmas * sigma, (bg - self.hook_level) / 3.0)

    def _visible_circle(self, roi, blob, hidden, u0, v0):
        """
        Fit a circle to the edge the blob shares with the floor: (u, v, radius) or None.

        The edge points are where the grey level crosses halfway from the
        floor to the payload between two neighbouring pixels (linear
        interpolation: sub-pixel), leaving out those within reach of the
        occluder's pixels `hidden`; an algebraic circle fit starts a
        geometric one (scipy's ``least_squares``). None when the points seen
        leave more than half the circle unseen (a fit that far from its data
        could land anywhere): the caller keeps the centroid.
        """
        import cv2
        inside = cv2.erode(blob, self._kernel).astype(bool)
        floor = ~cv2.dilate(blob, self._kernel).astype(bool) & ~hidden
        if not inside.any() or not floor.any():
            return None
        half = 0.5 * (float(np.median(roi[inside])) + float(np.median(roi[floor])))
        keep = ~cv2.dilate(hidden.astype(np.uint8), self._kernel).astype(bool)
        points = []
        for axis in (0, 1):     # between vertical, then horizontal, neighbours
            a, b = (roi[:-1], roi[1:]) if axis == 0 else (roi[:, :-1], roi[:, 1:])
            ka, kb = (keep[:-1], keep[1:]) if axis == 0 else (keep[:, :-1], keep[:, 1:])
            ba, bb = (blob[:-1], blob[1:]) if axis == 0 else (blob[:, :-1], blob[:, 1:])
            cross = ((a - half) * (b - half) < 0.0) & ka & kb & ((ba | bb) > 0)
            rows, cols = np.nonzero(cross)
            step = (half - a[rows, cols]) / (b[rows, cols] - a[rows, cols])
            if axis == 0:
                points.append(np.stack([cols, rows + step], axis=-1))
            else:
                points.append(np.stack([cols + step, rows], axis=-1))
        pts = np.concatenate(points)
        if len(pts) < 8:
            return None
        x, y = pts[:, 0], pts[:, 1]
        # Algebraic (Kasa): x^2 + y^2 + D x + E y + F = 0, linear in D, E, F.
        (d, e, f), *_ = np.linalg.lstsq(np.stack([x, y, np.ones_like(x)], axis=-1),
                                        -(x * x + y * y), rcond=None)
        cu, cv = -0.5 * d, -0.5 * e
        r2 = cu * cu + cv * cv - f
        if not r2 > 0.0:
            return None

        def off_circle(q):
            return np.hypot(x - q[0], y - q[1]) - q[2]
        cu, cv, r = least_squares(off_circle, [cu, cv, np.sqrt(r2)], max_nfev=50).x
        angles = np.sort(np.arctan2(y - cv, x - cu))
        gaps = np.diff(np.concatenate([angles, angles[:1] + 2.0 * np.pi]))
        if gaps.max() > np.pi or not r > 0.0:
            return None
        return float(cu + u0), float(cv + v0), float(r)

    def _hook_on_payload(self, img, payload, range_m, hook_range_m, bg):
        """Fit payload and hook, the hook starting on the payload's centre (no dark blob seen)."""
        h, w = img.shape
        vs, us = np.mgrid[0:h, 0:w]
        reach = self.camera.fx * self.hook_radius_m / hook_range_m + 2.0
        near = (us - payload.u) ** 2 + (vs - payload.v) ** 2 <= reach * reach
        xyz = self.point(payload.u, payload.v, range_m=hook_range_m)
        start = TrackResult(payload.u, payload.v, float(xyz[0]), float(xyz[1]), float(xyz[2]),
                            reach - 2.0, float(near.sum()))
        return self._refine_pair(img, payload, start, range_m, hook_range_m, bg, near)

    def _refine_pair(self, img, payload, hook, range_m, hook_range_m, bg, near):
        """
        Both centroids by least squares of the camera model's frame to `img`.

        Starting from the separate estimates, the four image coordinates are
        fitted (scipy's ``least_squares``) to the pixels around the two
        blobs: the hook's edge lies on the payload's, where neither separate
        estimate knows exactly what is behind it.
        """
        cam = self.camera
        vs, us = np.nonzero(near)
        pad = int(np.ceil(self.camera.fx * self.payload_radius_m / range_m)) + 3
        v0, v1 = max(vs.min() - pad, 0), min(vs.max() + pad + 1, img.shape[0])
        u0, u1 = max(us.min() - pad, 0), min(us.max() + pad + 1, img.shape[1])
        observed = img[v0:v1, u0:u1].astype(np.float64)
        # The model draws only that window: the same camera, cropped.
        window = PinholeCamera(u1 - u0, v1 - v0, cam.fx, cam.fy, cam.cx - u0, cam.cy - v0)
        model = PayloadRenderer(window, self.payload_radius_m, noise_std=0.0, background=bg,
                                payload_intensity=self.payload_level,
                                psf_sigma_px=self.psf_sigma_px,
                                hook_radius_m=self.hook_radius_m,
                                hook_intensity=self.hook_level)

        def points(q):
            return (cam.pixel_to_range(q[0], q[1], range_m),
                    cam.pixel_to_range(q[2], q[3], hook_range_m))

        def residual(q):
            p, h = points(q)
            return (model.scene(p, h) - observed).ravel()

        q0 = np.array([payload.u, payload.v, hook.u, hook.v])
        q = least_squares(residual, q0, diff_step=1e-4, x_scale=0.1, max_nfev=60).x
        # The fit is local, in the frame's pixels; the points take the lens.
        px, py, pz = self.point(q[0], q[1], range_m=range_m)
        hx, hy, hz = self.point(q[2], q[3], range_m=hook_range_m)
        return (TrackResult(float(q[0]), float(q[1]), float(px), float(py), float(pz),
                            payload.radius_px, payload.area_px),
                TrackResult(float(q[2]), float(q[3]), float(hx), float(hy), float(hz),
                            hook.radius_px, hook.area_px))

    def _hook_centroid(self, img, near, behind, hook_level, range_m):
        """
        Return the hook's coverage-weighted centroid over the pixels `near` it, a TrackResult.

        The coverage of a pixel is ``(behind - I) / (behind - hook level)``.
        """
        vs, us = np.nonzero(near)
        back = behind[vs, us].astype(np.float64)
        cover = (back - img[vs, us]) / np.maximum(back - hook_level, 1.0)
        m00 = cover.sum()
        u, v = float(cover @ us / m00), float(cover @ vs / m00)
        xyz = self.point(u, v, range_m=1.0 if range_m is None else range_m)
        return TrackResult(u, v, float(xyz[0]), float(xyz[1]), float(xyz[2]),
                           float(np.sqrt(max(m00, 0.0) / np.pi)), float(near.sum()))

    def point(self, u, v, range_m=None, depth_m=None):
        """
        Back-project frame pixel (u, v) through the lens, at `range_m` from the suspension point.

        Or at depth z = `depth_m`; the ray through the pixel is what the lens
        (if any) says. Returns the camera-frame point, shape (3,).
        """
        if self.lens is not None:
            u, v = self.lens.to_pinhole(u, v)
        if range_m is not None:
            return self.camera.pixel_to_range(u, v, float(range_m), about=self.suspension_point)
        return self.camera.pixel_to_camera(u, v, float(depth_m))

    def _checked(self, image):
        """`image` as an array, or ValueError if its shape is not the camera's."""
        img = np.asarray(image)
        if img.shape != (self.camera.height, self.camera.width):
            raise ValueError(f'image shape {img.shape} does not match the camera '
                             f'({self.camera.height}, {self.camera.width})')
        return img

    @staticmethod
    def _floor(img):
        """
        (grey level, noise sigma) of the floor from a sparse sample of `img`.

        The payload covers a few percent of the frame at most, so median and
        MAD ignore it.
        """
        sample = img[::3, ::3].astype(np.float32)
        bg = float(np.median(sample))
        return bg, 1.4826 * float(np.median(np.abs(sample - bg)))

    def _fail(self, reason):
        self.last_failure = reason
        return None
