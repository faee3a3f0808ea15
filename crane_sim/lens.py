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
A camera_info's lens model, as image_pipeline defines it (no ROS).

:meth:`Lens.from_camera_info` reads K, D, R and P with the ``plumb_bob``,
``rational_polynomial`` and ``equidistant`` models, or, for a frame that
image_proc has already rectified, P (and R) alone; binning and a region
of interest shrink and shift the frame's camera as image_geometry does.
:meth:`Lens.to_pinhole`
maps pixels of the frame to the pixels of an ideal, distortion-free
:class:`crane_sim.camera.PinholeCamera` (``Lens.pinhole``) looking along
the camera's optical axis, so the tracker's pinhole geometry holds for
any lens. A model that cannot be used (K all zeros, as usb_cam sends
without a calibration; an unknown model; NaN) raises
:class:`UnusableCameraModel` with a one-line reason.
:func:`camera_info_from_yaml` reads the calibration file that ROS
camera_calibration writes (camera_info_manager's ``file://`` URL).
"""
from dataclasses import dataclass

import numpy as np

from .camera import PinholeCamera

__all__ = ['Lens', 'UnusableCameraModel', 'DISTORTION_MODELS', 'camera_info_from_yaml']


class UnusableCameraModel(ValueError):
    """A camera_info the tracker cannot use; the message is the one-line reason."""


#: Number of D coefficients each model takes (plumb_bob: k1 k2 p1 p2 [k3];
#: rational_polynomial: k1 k2 p1 p2 k3 k4 k5 k6; equidistant: k1 k2 k3 k4).
DISTORTION_MODELS = {'plumb_bob': (4, 5), 'rational_polynomial': (8,), 'equidistant': (4,)}


def _matrix(name, values, shape):
    """`values` as a float array of `shape`, or UnusableCameraModel."""
    a = np.asarray(values, dtype=float).ravel()
    if a.size != shape[0] * shape[1]:
        raise UnusableCameraModel(f'camera_info {name} has {a.size} values, not '
                                  f'{shape[0] * shape[1]}')
    if not np.all(np.isfinite(a)):
        raise UnusableCameraModel(f'camera_info {name} is not finite: {a.tolist()}')
    return a.reshape(shape)


def _intrinsics(name, m):
    """(fx, fy, cx, cy) of a K or the left 3x3 of a P; UnusableCameraModel if it is no camera."""
    if not np.any(m):
        raise UnusableCameraModel(f'camera_info {name} is all zeros: the camera is not '
                                  f'calibrated')
    fx, fy, cx, cy = m[0, 0], m[1, 1], m[0, 2], m[1, 2]
    if not (fx > 0 and fy > 0 and m[0, 1] == 0 and m[1, 0] == 0
            and np.array_equal(m[2, :3], [0.0, 0.0, 1.0])):
        raise UnusableCameraModel(f'camera_info {name} is not a camera matrix: '
                                  f'{m.ravel().tolist()}')
    return float(fx), float(fy), float(cx), float(cy)


def _frame_window(width, height, binning_x, binning_y, roi):
    """
    Return (x_offset, y_offset, roi_width, roi_height, binning_x, binning_y) of the frames.

    camera_info's meaning: binning 0 is 1; a ROI of all zeros is the whole
    calibrated frame, else a window inside it, in its (unbinned) pixels.
    UnusableCameraModel if there is no such window or it has no pixels.
    """
    try:
        values = [int(v) for v in (binning_x, binning_y, *roi)]
        whole = len(values) == 6 and values == [binning_x, binning_y, *roi] and min(values) >= 0
    except (TypeError, ValueError, OverflowError):
        whole = False
    if not whole:
        raise UnusableCameraModel(f'camera_info binning ({binning_x!r}, {binning_y!r}) and roi '
                                  f'{roi!r} (x_offset, y_offset, width, height) must be '
                                  f'whole numbers >= 0')
    bx, by, x0, y0, w, h = values
    bx, by = max(bx, 1), max(by, 1)
    if (x0, y0, w, h) == (0, 0, 0, 0):
        w, h = width, height
    elif w == 0 or h == 0 or x0 + w > width or y0 + h > height:
        raise UnusableCameraModel(f'camera_info roi {w}x{h} at ({x0}, {y0}) is not a window '
                                  f'of the {width}x{height} calibrated frame')
    if w // bx == 0 or h // by == 0:
        raise UnusableCameraModel(f'camera_info binning {bx}x{by} leaves no pixels of the '
                                  f'{w}x{h} frame')
    return x0, y0, w, h, bx, by


def _in_window(m, x0, y0, bx, by):
    """K or P of the full frame -> of its window (x0, y0) binned bx x by, as image_geometry."""
    m = m.copy()
    m[0] -= x0 * m[2]       # the principal point moves by the offset (full pixels) ...
    m[1] -= y0 * m[2]
    m[0] /= bx              # ... then every pixel of the row shrinks by the binning
    m[1] /= by
    return m


@dataclass
class Lens:
    """
    Pixels of a real frame -> pixels of an ideal pinhole camera.

    Attributes
    ----------
    pinhole : PinholeCamera
        The ideal camera: K of an unrectified frame, P's of a rectified one.
    model : str
        ``'none'`` when ``to_pinhole`` is the identity, else the
        distortion model (or ``'rectified'`` for a rectified frame with R).
    k, d : ndarray
        K (3x3) and D of the distorted frame (unused otherwise).
    rotation : ndarray
        Rotation from the rectified frame to the camera's (R transposed).
    window : tuple or None
        (full width, full height, x_offset, y_offset, roi width, roi
        height, binning_x, binning_y) when the frames are a binned or
        cropped window of the calibrated frame; None when they are it.

    """

    pinhole: PinholeCamera
    model: str = 'none'
    k: np.ndarray = None
    d: np.ndarray = None
    rotation: np.ndarray = None
    window: tuple = None

    @classmethod
    def from_camera_info(cls, width, height, distortion_model, d, k, r, p,
                         image_is_rectified=False, binning_x=0, binning_y=0, roi=(0, 0, 0, 0)):
        """
        Read a sensor_msgs/CameraInfo's fields.

        `image_is_rectified`: the frames come from image_proc (``image_rect``):
        P is their camera, and R (a monocular camera's identity; all zeros
        is read as the identity) turns its rays into the camera's frame.

        `binning_x`, `binning_y` (0 = 1) and `roi` (x_offset, y_offset,
        width, height; all 0 = the whole frame) say the frames are a window
        of the calibrated `width` x `height` frame, downsampled: as
        image_geometry reads them, the principal point moves by the offset,
        then fx, cx scale by 1 / binning_x and fy, cy by 1 / binning_y (full
        pixel u is binned pixel u / binning_x). ``pinhole`` then has the
        frames' size, ``roi width // binning_x`` x ``roi height // binning_y``.
        D is unchanged: it acts on normalised coordinates. The ROI's
        ``do_rectify`` (derive a rectified ROI) does not change the frame's
        rays and is not read.

        Raises
        ------
        UnusableCameraModel
            With the one-line reason.

        """
        width, height = int(width), int(height)
        if width <= 0 or height <= 0:
            raise UnusableCameraModel(f'camera_info size {width}x{height} has no pixels')
        x0, y0, roi_w, roi_h, bx, by = _frame_window(width, height, binning_x, binning_y, roi)
        window = None if (x0, y0, roi_w, roi_h, bx, by) == (0, 0, width, height, 1, 1) \
            else (width, height, x0, y0, roi_w, roi_h, bx, by)
        size = (roi_w // bx, roi_h // by)
        if image_is_rectified:
            pm = _matrix('P', p, (3, 4))
            _intrinsics('P', pm[:, :3])     # refused as sent, before it is moved
            pinhole = PinholeCamera(*size, *_intrinsics('P', _in_window(pm, x0, y0, bx, by)))
            rot = _matrix('R', r, (3, 3))
            if not np.any(rot) or np.allclose(rot, np.eye(3), atol=1e-12):
                return cls(pinhole, window=window)
            if not (np.allclose(rot @ rot.T, np.eye(3), atol=1e-6)
                    and np.linalg.det(rot) > 0):
                raise UnusableCameraModel(f'camera_info R is not a rotation: '
                                          f'{rot.ravel().tolist()}')
            return cls(pinhole, 'rectified', rotation=rot.T, window=window)
        full = _matrix('K', k, (3, 3))
        _intrinsics('K', full)      # refused as sent, before it is moved
        km = _in_window(full, x0, y0, bx, by)
        pinhole = PinholeCamera(*size, *_intrinsics('K', km))
        model = str(distortion_model)
        if model not in DISTORTION_MODELS:
            raise UnusableCameraModel(f'camera_info distortion_model {model!r} is not one of '
                                      f'{", ".join(DISTORTION_MODELS)}')
        coeffs = np.asarray(d, dtype=float).ravel()
        if coeffs.size not in DISTORTION_MODELS[model] + (0,):
            raise UnusableCameraModel(
                f'camera_info D has {coeffs.size} coefficients; {model} takes '
                f'{" or ".join(map(str, DISTORTION_MODELS[model]))}')
        if not np.all(np.isfinite(coeffs)):
            raise UnusableCameraModel(f'camera_info D is not finite: {coeffs.tolist()}')
        if not np.any(coeffs):
            return cls(pinhole, window=window)      # no distortion: the fast path
        return cls(pinhole, model, k=km, d=coeffs, window=window)

    def frame_refusal(self, width, height):
        """Return why a `width` x `height` frame is not one this lens describes ('' if it is)."""
        cam = self.pinhole
        if (int(width), int(height)) == (cam.width, cam.height):
            return ''
        how = ''
        if self.window is not None:
            full_w, full_h, x0, y0, w, h, bx, by = self.window
            how = (f' (the {w}x{h} window at ({x0}, {y0}) of {full_w}x{full_h}, binned '
                   f'{bx}x{by})')
        return f'a {width}x{height} frame under a {cam.width}x{cam.height} camera_info{how}'

    def to_pinhole(self, u, v):
        """
        Map frame pixels (u, v) to the ideal pinhole camera's pixels.

        Parameters
        ----------
        u, v : float or array_like
            Pixel coordinates in the frame (centres at integers).

        Returns
        -------
        (ndarray, ndarray)
            The pixels in ``pinhole`` whose rays are those of (u, v); NaN
            for a ray that points behind the camera.

        """
        u, v = np.broadcast_arrays(np.asarray(u, dtype=float), np.asarray(v, dtype=float))
        if self.model == 'none':
            return u, v
        cam = self.pinhole
        if self.model == 'rectified':
            ray = cam.ray(u, v) @ self.rotation.T
            with np.errstate(divide='ignore', invalid='ignore'):
                x = np.where(ray[..., 2] > 0, ray[..., 0] / ray[..., 2], np.nan)
                y = np.where(ray[..., 2] > 0, ray[..., 1] / ray[..., 2], np.nan)
        else:
            import cv2      # only a distorted lens needs OpenCV here
            pts = np.stack([u.ravel(), v.ravel()], axis=-1).reshape(-1, 1, 2)
            # Iterated to convergence: the default 5 steps leave ~0.1 px at the
            # corners of a k1 = -0.25 webcam.
            criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)
            if self.model == 'equidistant':
                xy = cv2.fisheye.undistortPoints(pts, self.k, self.d, criteria=criteria)
            else:
                xy = cv2.undistortPoints(pts, self.k, self.d, criteria=criteria)
            x, y = xy[:, 0, 0].reshape(u.shape), xy[:, 0, 1].reshape(u.shape)
        return cam.fx * x + cam.cx, cam.fy * y + cam.cy

    def from_pinhole(self, u, v):
        """
        Map ideal pinhole pixels to frame pixels: the inverse of :meth:`to_pinhole`.

        What a renderer needs to draw a scene through this lens (OpenCV's
        projectPoints and fisheye.distortPoints).
        """
        u, v = np.broadcast_arrays(np.asarray(u, dtype=float), np.asarray(v, dtype=float))
        if self.model == 'none':
            return u, v
        cam = self.pinhole
        ray = cam.ray(u, v)
        if self.model == 'rectified':
            ray = ray @ self.rotation     # camera frame -> rectified frame
            return cam.fx * ray[..., 0] / ray[..., 2] + cam.cx, \
                cam.fy * ray[..., 1] / ray[..., 2] + cam.cy
        import cv2
        if self.model == 'equidistant':
            pts = np.ascontiguousarray(ray[..., :2]).reshape(-1, 1, 2)   # cv2 misreads a view
            uv = cv2.fisheye.distortPoints(pts, self.k, self.d)[:, 0]
        else:
            uv, _ = cv2.projectPoints(ray.reshape(-1, 3), np.zeros(3), np.zeros(3),
                                      self.k, self.d)
            uv = uv[:, 0]
        return uv[:, 0].reshape(u.shape), uv[:, 1].reshape(u.shape)


def camera_info_from_yaml(url):
    """
    Return sensor_msgs/CameraInfo fields from a camera_calibration YAML file.

    Parameters
    ----------
    url : str
        ``file:///path/to/camera.yaml`` (camera_info_manager's form) or a plain path.

    Raises
    ------
    ValueError
        With a one-line reason: an unreadable file, a missing or malformed field.

    """
    import yaml     # rclpy's own dependency
    url = str(url)
    if '://' in url and not url.startswith('file://'):
        raise ValueError(f'camera_info_url {url!r}: only file:// URLs are read')
    path = url[len('file://'):] if url.startswith('file://') else url
    try:
        with open(path) as f:
            doc = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ValueError(f'camera_info_url {url!r}: {first}') from None

    def data(key, size):
        try:
            values = [float(v) for v in doc[key]['data']]
        except (KeyError, TypeError, ValueError):
            raise ValueError(f'camera_info_url {url!r}: no {key}.data of numbers') from None
        if size is not None and len(values) != size:
            raise ValueError(f'camera_info_url {url!r}: {key} has {len(values)} values, '
                             f'not {size}')
        return values
    try:
        width, height = int(doc['image_width']), int(doc['image_height'])
    except (KeyError, TypeError, ValueError):
        raise ValueError(f'camera_info_url {url!r}: no image_width and image_height') from None
    return {'width': width, 'height': height,
            'distortion_model': str(doc.get('distortion_model', 'plumb_bob')),
            'd': data('distortion_coefficients', None), 'k': data('camera_matrix', 9),
            'r': data('rectification_matrix', 9), 'p': data('projection_matrix', 12)}
