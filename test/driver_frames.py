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
Frames as camera drivers send them, made from rendered mono8 frames with OpenCV.

For the tests of `crane_sim.image_formats` and of the tracker node. `mosaic`
is the test's own reading of the ROS Bayer names, to check the decoder's.
"""
from crane_sim.camera import PayloadRenderer
from crane_sim.image_formats import encode_image
import numpy as np

BAYER_PATTERNS = {'bayer_rggb8': 'RGGB', 'bayer_bggr8': 'BGGR', 'bayer_gbrg8': 'GBRG',
                  'bayer_grbg8': 'GRBG'}


def mosaic(bgr, pattern):
    """Return a Bayer sensor's raw frame of `bgr`: each pixel keeps its filter's channel."""
    channel = {'B': 0, 'G': 1, 'R': 2}
    raw = np.empty(bgr.shape[:2], np.uint8)
    for k, colour in enumerate(pattern):        # 2x2 cell, row-major
        dv, du = divmod(k, 2)
        raw[dv::2, du::2] = bgr[dv::2, du::2, channel[colour]]
    return raw


def image_fields(grey, encoding, pad=0, bigendian=False):
    """sensor_msgs/Image fields (no header) of a mono8 frame sent in `encoding`."""
    step, data = encode_image(grey, encoding, pad, bigendian)
    return {'height': grey.shape[0], 'width': grey.shape[1], 'encoding': encoding,
            'is_bigendian': int(bigendian), 'step': step, 'data': data}


def compressed_bytes(grey, ext='.jpg', quality=90):
    """Return a mono8 frame's file as image_transport's compressed plugin sends a bgr8 one."""
    import cv2
    ok, data = cv2.imencode(ext, cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR),
                            [cv2.IMWRITE_JPEG_QUALITY, quality] if ext == '.jpg' else [])
    assert ok
    return data.tobytes()


def distorted_frame(model, d, cam, frame):
    """Return `frame` (a pinhole camera's) as the lens would image it: OpenCV's remap."""
    import cv2
    u, v = np.meshgrid(np.arange(cam.width, dtype=np.float64),
                       np.arange(cam.height, dtype=np.float64))
    pts = np.stack([u.ravel(), v.ravel()], -1).reshape(-1, 1, 2)
    undistort = cv2.fisheye.undistortPoints if model == 'equidistant' else cv2.undistortPoints
    converged = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)
    ideal = undistort(pts, cam.k, np.array(d), P=cam.k, criteria=converged)
    ideal = ideal.reshape(cam.height, cam.width, 2).astype(np.float32)
    # Pixels the pinhole frame does not cover are its floor, not black.
    return cv2.remap(frame, ideal[..., 0], ideal[..., 1], cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE)


def coloured_frame(cam, truth, payload_bgr, floor_bgr=(70, 90, 60), seed=3):
    """Return a colour frame: the payload's coverage painted in `payload_bgr` on a floor."""
    renderer = PayloadRenderer(cam, noise_std=0.0, background=0.0, payload_intensity=1.0)
    cover = renderer.scene(truth)[..., None]
    img = np.asarray(floor_bgr, float) * (1.0 - cover) + np.asarray(payload_bgr, float) * cover
    img += np.random.default_rng(seed).normal(0.0, 2.0, img.shape)
    return np.clip(img + 0.5, 0, 255).astype(np.uint8)
