"""Payload tracker: find the payload in a mono8 frame and measure residual swing.

`PayloadTracker.locate` segments the bright payload (robust background and
noise estimate, threshold, largest 8-connected component), takes a
background-subtracted intensity-weighted centroid for sub-pixel accuracy and
back-projects it with the pinhole model. `residual_amplitude` fits a
sinusoid to a tracked time series, which is how the experiment measures
residual vibration from camera data alone. Nothing here imports rclpy.
"""
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import minimize, minimize_scalar

__all__ = ['TrackResult', 'PayloadTracker', 'ResidualFit', 'residual_amplitude']

#: Reasons `PayloadTracker.last_failure` can hold after `locate` returns None.
FAILURE_REASONS = ('not_found', 'too_small', 'border')


@dataclass
class TrackResult:
    """One located payload.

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
    """Locates a bright spherical payload in frames of a `PinholeCamera`.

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
    """

    def __init__(self, camera, payload_radius_m=0.03, min_contrast=25.0,
                 noise_sigmas=6.0, min_area_px=3, pad_px=3, psf_sigma_px=0.5):
        self.camera = camera
        self.payload_radius_m = float(payload_radius_m)
        self.min_contrast = float(min_contrast)
        self.noise_sigmas = float(noise_sigmas)
        self.min_area_px = int(min_area_px)
        self.pad_px = int(pad_px)
        self.psf_sigma_px = float(psf_sigma_px)
        self.last_failure = None
        self._kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))

    def locate(self, image, depth_m=None, range_m=None):
        """Find the payload in one frame.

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

        Returns
        -------
        TrackResult or None
            None when no payload is found; `last_failure` then says why
            (one of `FAILURE_REASONS`).
        """
        img = np.asarray(image)
        if img.shape != (self.camera.height, self.camera.width):
            raise ValueError(f'image shape {img.shape} does not match the camera '
                             f'({self.camera.height}, {self.camera.width})')
        self.last_failure = None
        # Background and noise from a sparse sample: the payload covers a few
        # percent of the frame at most, so median and MAD ignore it.
        sample = img[::3, ::3].astype(np.float32)
        bg = float(np.median(sample))
        sigma = 1.4826 * float(np.median(np.abs(sample - bg)))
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
        if range_m is not None:
            xyz = self.camera.pixel_to_range(u, v, float(range_m))
        elif depth_m is not None:
            xyz = self.camera.pixel_to_camera(u, v, float(depth_m))
        else:
            # Silhouette cone: r_px = f R / sqrt(d^2 - R^2).
            d = self.payload_radius_m * np.sqrt(1.0 + (self.camera.fx / radius) ** 2)
            xyz = self.camera.pixel_to_range(u, v, d)
        return TrackResult(u, v, float(xyz[0]), float(xyz[1]), float(xyz[2]),
                           radius, float(area))

    def _fail(self, reason):
        self.last_failure = reason
        return None


@dataclass
class ResidualFit:
    """Sinusoid fitted to a swing time series (see `residual_amplitude`).

    Attributes
    ----------
    amplitude : float
        Semi-major axis of the fitted swing ellipse, at `start_time`, in the
        units of the input (metres): the peak swing displacement.
    amplitude_x, amplitude_y : float
        Per-axis amplitudes at `start_time`.
    frequency_hz : float
        Fitted (or given) swing frequency.
    decay_rate : float
        Fitted exponential decay rate, 1/s (0 unless ``damped=True``).
    offset_x, offset_y : float
        Fitted constant offsets.
    rms_residual : float
        RMS of the fit residual over both axes (noise plus unmodelled motion).
    n_samples : int
        Samples used.
    """

    amplitude: float
    amplitude_x: float
    amplitude_y: float
    frequency_hz: float
    decay_rate: float
    offset_x: float
    offset_y: float
    rms_residual: float
    n_samples: int


def _linear_fit(t, ys, omega, decay):
    """Least squares of ys (k, N) on [e cos, e sin, 1]; returns coef (k, 3), SSE."""
    e = np.exp(-decay * t)
    a = np.stack([e * np.cos(omega * t), e * np.sin(omega * t), np.ones_like(t)], axis=1)
    coef, *_ = np.linalg.lstsq(a, ys.T, rcond=None)
    res = ys.T - a @ coef
    return coef.T, float(np.sum(res * res))


def _initial_frequency(t, ys, f_lo, f_hi, step):
    """Grid search of the projected sinusoid fit (works on uneven sampling)."""
    freqs = np.arange(f_lo, f_hi, step)
    w = 2.0 * np.pi * freqs[:, None] * t[None, :]
    c, s = np.cos(w), np.sin(w)
    one = np.ones_like(t)
    # Normal equations of [cos, sin, 1] for every grid frequency at once.
    g = np.empty((len(freqs), 3, 3))
    g[:, 0, 0] = np.sum(c * c, 1)
    g[:, 1, 1] = np.sum(s * s, 1)
    g[:, 0, 1] = g[:, 1, 0] = np.sum(c * s, 1)
    g[:, 0, 2] = g[:, 2, 0] = c.sum(1)
    g[:, 1, 2] = g[:, 2, 1] = s.sum(1)
    g[:, 2, 2] = len(t)
    explained = np.zeros(len(freqs))
    for y in ys:
        rhs = np.stack([c @ y, s @ y, np.full(len(freqs), one @ y)], axis=1)
        sol = np.linalg.solve(g, rhs[..., None])[..., 0]
        explained += np.sum(sol * rhs, axis=1)
    return float(freqs[int(np.argmax(explained))])


def residual_amplitude(times, x, y=None, start_time=None, end_time=None,
                       frequency_hz=None, damped=False, f_range_hz=(0.1, 5.0)):
    """Fit a sinusoid to tracked positions and return the residual swing amplitude.

    Model, per axis, with t measured from `start_time`::

        p(t) = exp(-k t) (a cos(w t) + b sin(w t)) + c

    with w (and k) shared by both axes, by separable least squares: the
    linear coefficients are solved exactly for each w, and w is found by a
    grid search refined by Brent's method. Samples with non-finite values
    (frames where the payload was not found) are dropped.

    Parameters
    ----------
    times : array_like, shape (N,)
        Sample times, s (uneven spacing is fine).
    x, y : array_like, shape (N,)
        Payload positions (e.g. camera-frame x, y in metres); `y` optional.
    start_time, end_time : float, optional
        Window to fit; default all samples. The amplitude is given at
        `start_time` (which matters only when ``damped=True``).
    frequency_hz : float, optional
        Known swing frequency; estimated when None (the window should then
        hold at least about 1.5 periods).
    damped : bool
        Also fit the decay rate k (otherwise k = 0).
    f_range_hz : (float, float)
        Range searched for the frequency.

    Returns
    -------
    ResidualFit
    """
    t = np.asarray(times, dtype=float)
    series = [np.asarray(x, dtype=float)] + ([] if y is None else [np.asarray(y, dtype=float)])
    sel = np.isfinite(t)
    for s in series:
        sel &= np.isfinite(s)
    t0 = float(np.min(t[sel])) if start_time is None else float(start_time)
    sel &= t >= t0
    if end_time is not None:
        sel &= t <= float(end_time)
    n = int(sel.sum())
    if n < 8:
        raise ValueError(f'need at least 8 finite samples in the window, got {n}')
    tt = t[sel] - t0
    ys = np.stack([s[sel] for s in series])
    span = float(tt.max() - tt.min())
    if span <= 0:
        raise ValueError('the window has no time span')

    def sse(omega, decay=0.0):
        return _linear_fit(tt, ys, omega, decay)[1]

    if frequency_hz is not None:
        omega = 2.0 * np.pi * float(frequency_hz)
        decay = 0.0
        if damped:
            decay = float(minimize_scalar(lambda k: sse(omega, k),
                                          bounds=(-2.0 / span, 10.0 / span),
                                          method='bounded').x)
    else:
        dt = np.median(np.diff(np.sort(tt)))
        f_hi = min(f_range_hz[1], 0.45 / dt) if dt > 0 else f_range_hz[1]
        step = 1.0 / (8.0 * span)
        f0 = _initial_frequency(tt, ys, f_range_hz[0], f_hi, step)
        res = minimize_scalar(lambda f: sse(2.0 * np.pi * f),
                              bounds=(max(f0 - step, 1e-6), f0 + step), method='bounded',
                              options={'xatol': 1e-9})
        omega, decay = 2.0 * np.pi * float(res.x), 0.0
        if damped:
            opt = minimize(lambda q: sse(q[0], q[1]), x0=[omega, 0.0], method='Nelder-Mead',
                           options={'xatol': 1e-10, 'fatol': 1e-16, 'maxiter': 2000})
            omega, decay = float(opt.x[0]), float(opt.x[1])
    coef, err = _linear_fit(tt, ys, omega, decay)
    m = coef[:, :2]  # rows: axes; columns: cos, sin amplitudes at t0
    semi_major = float(np.linalg.svd(m, compute_uv=False)[0])
    amps = np.hypot(m[:, 0], m[:, 1])
    return ResidualFit(
        amplitude=semi_major,
        amplitude_x=float(amps[0]),
        amplitude_y=float(amps[1]) if len(amps) > 1 else 0.0,
        frequency_hz=omega / (2.0 * np.pi),
        decay_rate=decay,
        offset_x=float(coef[0, 2]),
        offset_y=float(coef[1, 2]) if len(coef) > 1 else 0.0,
        rms_residual=float(np.sqrt(err / ys.size)),
        n_samples=n,
    )
