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
Frames in every encoding a driver sends, through the tracker (no ROS).

A rendered mono8 frame is encoded with OpenCV (cvtColor, imencode), read
back by `crane_sim.image_formats` and tracked: the payload must come out
where the mono8 frame puts it.
"""
import functools

from crane_sim.camera import payload_in_camera, PayloadRenderer, PinholeCamera
from crane_sim.image_formats import (compressed_array, encode_image, ENCODINGS, image_array,
                                     UnreadableImage)
from crane_sim.tracker import PayloadTracker
from driver_frames import BAYER_PATTERNS, coloured_frame, compressed_bytes, mosaic
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest
from suite_size import size

pytestmark = pytest.mark.opencv

CAM = PinholeCamera()
TRUTH = payload_in_camera(0.9, 0.12, -0.08)
FRAME = PayloadRenderer(CAM, seed=21).render(TRUTH)


def tracked(img):
    res = PayloadTracker(CAM).locate(img, range_m=0.9)
    assert res is not None
    return np.array([res.x, res.y, res.z])


@functools.lru_cache(maxsize=1)
def reference():
    """Where the tracker puts the payload in the mono8 frame."""
    return tracked(FRAME)


# Lossless encodings give the mono8 frame's pixels, so the very same result.
# YUV keeps luma in the video range (16 + 219 v / 255: a new rounding):
# measured 0.06 mm; a Bayer frame is demosaiced (interpolated over this
# 1.7 px disc): 0.05-0.19 mm. Bounds 0.1 and 0.3 mm (1 px is 12 mm here).
@pytest.mark.parametrize('encoding', list(ENCODINGS))
@pytest.mark.parametrize('pad', [0, 7])
def test_every_encoding_tracks_as_the_mono8_frame(encoding, pad):
    step, data = encode_image(FRAME, encoding, pad)
    img = image_array(encoding, CAM.width, CAM.height, step, data)
    assert img.dtype == np.uint8 and img.shape == (CAM.height, CAM.width)
    err = np.abs(tracked(img) - reference()).max()
    if encoding in ('yuv422_yuy2', 'yuv422'):
        assert err < 0.1e-3
    elif encoding in BAYER_PATTERNS:
        assert err < 0.3e-3
    else:
        np.testing.assert_array_equal(img, FRAME)
        assert err == 0.0
    colour = image_array(encoding, CAM.width, CAM.height, step, data, colour=True)
    assert colour.dtype == np.uint8
    if encoding.startswith('mono'):
        assert colour.shape == FRAME.shape     # grey stays grey
    else:
        assert colour.shape == FRAME.shape + (3,)


def test_mono16_reads_either_byte_order():
    # 257 v - 100: the two bytes differ, and the 8-bit reading is v again.
    wide = np.where(FRAME > 0, FRAME.astype(np.int32) * 257 - 100, 0)
    for order in ('<u2', '>u2'):
        data = wide.astype(order).tobytes()
        img = image_array('mono16', CAM.width, CAM.height, 2 * CAM.width, data,
                          is_bigendian=order == '>u2')
        np.testing.assert_array_equal(img, FRAME)
        # Read the other way round, it is another image.
        other = image_array('mono16', CAM.width, CAM.height, 2 * CAM.width, data,
                            is_bigendian=order != '>u2')
        assert np.any(other != FRAME)


@pytest.mark.parametrize('encoding', list(BAYER_PATTERNS))
def test_bayer_patterns_give_the_right_colours(encoding):
    """ROS names the pattern by its first row: bayer_rggb8 has red at (0, 0)."""
    import cv2
    bgr = np.zeros((40, 60, 3), np.uint8)
    bgr[:] = (30, 110, 220)             # orange: B, G, R all different
    raw = mosaic(bgr, BAYER_PATTERNS[encoding])
    back = image_array(encoding, 60, 40, 60, raw.tobytes(), colour=True)
    # Away from the border, demosaicing a flat colour gives that colour.
    np.testing.assert_allclose(back[4:-4, 4:-4].reshape(-1, 3).mean(axis=0),
                               (30, 110, 220), atol=1.0)
    grey = image_array(encoding, 60, 40, 60, raw.tobytes())
    expected = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)[0, 0]
    assert abs(float(grey[4:-4, 4:-4].mean()) - expected) <= 1.0


def test_yuv_colour_matches_the_encoded_colour():
    import cv2
    bgr = np.zeros((8, 16, 3), np.uint8)
    bgr[:, :8] = (200, 40, 90)
    bgr[:, 8:] = (20, 180, 60)
    for encoding, code in (('yuv422_yuy2', cv2.COLOR_BGR2YUV_YUY2),
                           ('yuv422', cv2.COLOR_BGR2YUV_UYVY)):
        packed = cv2.cvtColor(bgr, code)
        back = image_array(encoding, 16, 8, 32, packed.tobytes(), colour=True)
        assert np.abs(back.astype(int) - bgr).max() <= 3, encoding


@pytest.mark.parametrize('fmt, ext, lossless', [
    ('jpeg', '.jpg', False), ('bgr8; jpeg compressed bgr8', '.jpg', False),
    ('rgb8; jpeg compressed bgr8', '.jpg', False), ('', '.jpg', False),
    ('png', '.png', True), ('mono8; png compressed mono8', '.png', True), ('', '.png', True),
])
def test_compressed_frames_track_as_the_raw_frame(fmt, ext, lossless):
    data = compressed_bytes(FRAME, ext)
    img = compressed_array(fmt, data)
    assert img.shape == FRAME.shape and img.dtype == np.uint8
    err = np.abs(tracked(img) - reference()).max()
    if lossless:
        np.testing.assert_array_equal(img, FRAME)
        assert err == 0.0
    else:
        # JPEG at quality 90 on this 1.7 px disc: measured 0.17 mm (0.014 px).
        assert err < 0.3e-3
    assert compressed_array(fmt, data, colour=True).shape == FRAME.shape + (3,)


def _jpeg():
    return compressed_bytes(FRAME, '.jpg')


def _png():
    return compressed_bytes(FRAME, '.png')


@pytest.mark.parametrize('args, reason', [
    (('32FC1', 160, 120, 640, bytes(640 * 120)), "encoding '32FC1' is not one of"),
    (('16UC1', 160, 120, 320, bytes(320 * 120)), "encoding '16UC1' is not one of"),
    (('rgb8', 160, 120, 400, bytes(400 * 120)), 'step 400 is shorter than a row of 160 rgb8'),
    (('mono8', 160, 120, 160, bytes(160 * 119)), '19040 bytes of data for 120 rows of step 160'),
    (('mono8', 160, 120, 160, bytes(160 * 121)), 'bytes of data for 120 rows'),
    (('mono8', 0, 120, 0, b''), 'a 0x120 mono8 image has no usable size'),
    (('yuv422_yuy2', 161, 120, 322, bytes(322 * 120)), 'yuv422_yuy2 needs an even width'),
    (('bayer_rggb8', 1, 1, 1, bytes(1)), 'smaller than its 2x2 pattern'),
    (('mono8', 1 << 13, 1 << 13, 1 << 13, b''), 'has no usable size'),
])
def test_unreadable_images_are_refused_with_the_reason(args, reason):
    with pytest.raises(UnreadableImage, match=reason.replace('(', r'\(')):
        image_array(*args)


@pytest.mark.parametrize('fmt, data, reason', [
    ('16UC1; compressedDepth png', lambda: _png(), 'is a depth image'),
    ('theora', lambda: _jpeg(), "format 'theora' is not jpeg or png"),
    ('jpeg', lambda: _png(), "format 'jpeg' says jpeg, but"),
    ('png', lambda: b'\x89PNG', "format 'png' says png, but the 4 bytes"),
    ('jpeg', lambda: _jpeg()[:300], 'is truncated (no end marker)'),
    ('png', lambda: _png()[:60], 'could not be decoded'),
    ('', lambda: b'GIF89a....', 'neither JPEG nor PNG'),
    ('png', lambda: _png()[:16] + (1 << 20).to_bytes(4, 'big') * 2 + _png()[24:],
     'declares no usable size (1048576x1048576)'),
])
def test_unreadable_compressed_frames_are_refused_with_the_reason(fmt, data, reason):
    with pytest.raises(UnreadableImage, match=reason.replace('(', r'\(').replace(')', r'\)')):
        compressed_array(fmt, data())


@settings(max_examples=size(400, 60), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(encoding=st.sampled_from(list(ENCODINGS) + ['8UC3', 'bgr16', '', 'MONO8']),
       width=st.integers(-2, 40), height=st.integers(-2, 40), extra=st.integers(-3, 9),
       short=st.integers(-2, 2), bigendian=st.booleans(), colour=st.booleans())
def test_fuzz_any_image_gives_an_array_or_a_reason(encoding, width, height, extra, short,
                                                   bigendian, colour):
    step = max(width, 0) * ENCODINGS.get(encoding, 1) + extra
    data = bytes(max(max(height, 0) * step + short, 0))
    try:
        img = image_array(encoding, width, height, step, data, bigendian, colour)
    except UnreadableImage as exc:
        assert str(exc) and '\n' not in str(exc)
        return
    assert img.dtype == np.uint8 and img.shape[:2] == (height, width)


@settings(max_examples=size(300, 50), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(kind=st.sampled_from(['jpeg', 'png']), cut=st.integers(0, 4000),
       flips=st.lists(st.tuples(st.integers(0, 4000), st.integers(1, 255)), max_size=6))
def test_fuzz_corrupt_files_give_an_array_or_a_reason(kind, cut, flips):
    data = bytearray(_jpeg() if kind == 'jpeg' else _png())
    for at, xor in flips:
        data[at % len(data)] ^= xor
    if cut % len(data):
        del data[len(data) - cut % len(data):]
    try:
        img = compressed_array(kind, bytes(data))
    except UnreadableImage as exc:
        assert str(exc) and '\n' not in str(exc)
        return
    # JPEG has no checksum: a flipped bit may still decode, to some image.
    assert img.dtype == np.uint8 and img.ndim == 2


def test_a_coloured_payload_among_brighter_things():
    """blob_color picks the red payload; by brightness alone the white box is taken."""
    from crane_sim.image_formats import colour_mask_image
    red = payload_in_camera(0.9, 0.1, 0.05)
    frame = coloured_frame(CAM, red, (40, 40, 210))
    frame[10:22, 130:150] = 250                 # a white box on the floor, bigger and brighter
    tracker = PayloadTracker(CAM)
    red_only = colour_mask_image(frame, (170, 80, 60, 10, 255, 255))     # wraps through 0
    res = tracker.locate(red_only, range_m=0.9)
    assert np.hypot(res.x - red[0], res.y - red[1]) * CAM.fx / red[2] < 0.1   # px
    grey = tracker.locate(image_array('bgr8', 160, 120, 480, frame.tobytes()), range_m=0.9)
    assert grey.u > 125                         # the white box
    with pytest.raises(UnreadableImage, match='needs a colour frame'):
        colour_mask_image(FRAME, (0, 0, 0, 180, 255, 255))
