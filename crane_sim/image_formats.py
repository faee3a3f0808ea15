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
Camera frames as ROS drivers send them, turned into the arrays the tracker reads.

:func:`image_array` takes a sensor_msgs/Image's fields (encoding, width,
height, step, data, is_bigendian), :func:`compressed_array` a
sensor_msgs/CompressedImage's (format, data) as image_transport's
``compressed`` plugin writes them; :func:`encode_image` goes the other way
(a simulated camera sending any encoding). Each returns a grey ``uint8`` frame
(height, width), or with ``colour=True`` a BGR one (height, width, 3),
and raises :class:`UnreadableImage` with a one-line reason for anything
else: an unknown encoding, a size that does not add up, a corrupt file.
Nothing here imports rclpy; OpenCV is imported on first use.
"""
import numpy as np

__all__ = ['UnreadableImage', 'ENCODINGS', 'image_array', 'compressed_array', 'encode_image',
           'colour_mask_image']


class UnreadableImage(ValueError):
    """A frame the tracker cannot read; the message is the one-line reason."""


#: Bytes per pixel of each accepted sensor_msgs/Image encoding.
ENCODINGS = {
    'mono8': 1, 'mono16': 2, 'rgb8': 3, 'bgr8': 3, 'rgba8': 4, 'bgra8': 4,
    'yuv422_yuy2': 2, 'yuv422': 2,
    'bayer_rggb8': 1, 'bayer_bggr8': 1, 'bayer_gbrg8': 1, 'bayer_grbg8': 1,
}

#: Largest frame accepted, pixels (a 16 Mpx sensor), so a corrupt header
#: cannot make the decoder allocate gigabytes.
MAX_PIXELS = 1 << 24

# OpenCV 5 names Bayer codes after the pattern's first row as ROS does
# (COLOR_BayerRGGB2BGR is the older COLOR_BayerBG2BGR).
_BAYER = {'bayer_rggb8': 'RGGB', 'bayer_bggr8': 'BGGR', 'bayer_gbrg8': 'GBRG',
          'bayer_grbg8': 'GRBG'}


def _cv2():
    import cv2      # only frames that need it load OpenCV
    return cv2


def image_array(encoding, width, height, step, data, is_bigendian=False, colour=False):
    """
    Return a sensor_msgs/Image's pixels as a grey (or, `colour`, BGR) uint8 array.

    Parameters
    ----------
    encoding : str
        One of :data:`ENCODINGS`.
    width, height, step : int
        The message's fields; ``step`` (bytes per row) may include padding.
    data : bytes-like
        Exactly ``height * step`` bytes.
    is_bigendian : bool
        Byte order of ``mono16``.
    colour : bool
        BGR instead of grey. mono8 and mono16 come back grey either way.

    Returns
    -------
    ndarray, uint8, shape (height, width) or (height, width, 3)
        mono8 and the first ``width`` pixels of each row are a view of `data`;
        mono16 is scaled to 8 bits (value / 257, rounded).

    Raises
    ------
    UnreadableImage
        With the one-line reason.

    """
    bpp = ENCODINGS.get(encoding)
    if bpp is None:
        raise UnreadableImage(f'encoding {encoding!r} is not one of {", ".join(ENCODINGS)}')
    width, height, step = int(width), int(height), int(step)
    if width <= 0 or height <= 0 or width * height > MAX_PIXELS:
        raise UnreadableImage(f'a {width}x{height} {encoding} image has no usable size')
    if step < width * bpp:
        raise UnreadableImage(f'step {step} is shorter than a row of {width} {encoding} '
                              f'pixels ({width * bpp} bytes)')
    buf = np.frombuffer(data, np.uint8)
    if buf.size != height * step:
        raise UnreadableImage(f'{buf.size} bytes of data for {height} rows of step {step} '
                              f'({height * step} bytes)')
    if encoding in ('yuv422_yuy2', 'yuv422') and width % 2:
        raise UnreadableImage(f'{encoding} needs an even width, got {width}')
    rows = buf.reshape(height, step)[:, :width * bpp]
    if encoding == 'mono8':
        return rows
    if encoding == 'mono16':
        # A view only if the rows are 2-byte aligned; else a copy.
        wide = np.ascontiguousarray(rows).view('>u2' if is_bigendian else '<u2')
        return ((wide.astype(np.uint32) + 128) // 257).astype(np.uint8)
    cv2 = _cv2()
    if encoding in ('yuv422_yuy2', 'yuv422'):
        if not colour:      # the luma bytes: YUYV has them first, UYVY second
            return np.ascontiguousarray(rows[:, 0::2] if encoding == 'yuv422_yuy2'
                                        else rows[:, 1::2])
        code = cv2.COLOR_YUV2BGR_YUY2 if encoding == 'yuv422_yuy2' else cv2.COLOR_YUV2BGR_UYVY
        return cv2.cvtColor(rows.reshape(height, width, 2), code)
    if encoding in _BAYER:
        if width < 2 or height < 2:
            raise UnreadableImage(f'a {width}x{height} {encoding} image is smaller than '
                                  f'its 2x2 pattern')
        target = 'BGR' if colour else 'GRAY'
        return cv2.cvtColor(rows, getattr(cv2, f'COLOR_Bayer{_BAYER[encoding]}2{target}'))
    pixels = rows.reshape(height, width, bpp)
    if encoding == 'bgr8':
        return pixels if colour else cv2.cvtColor(pixels, cv2.COLOR_BGR2GRAY)
    code = {('rgb8', False): cv2.COLOR_RGB2GRAY, ('rgb8', True): cv2.COLOR_RGB2BGR,
            ('rgba8', False): cv2.COLOR_RGBA2GRAY, ('rgba8', True): cv2.COLOR_RGBA2BGR,
            ('bgra8', False): cv2.COLOR_BGRA2GRAY, ('bgra8', True): cv2.COLOR_BGRA2BGR}
    return cv2.cvtColor(pixels, code[encoding, bool(colour)])


#: image_transport's CompressedImage formats: '<encoding>; jpeg compressed <target>'
#: (and the older plain 'jpeg' / 'png').
_SIGNATURES = {'jpeg': b'\xff\xd8\xff', 'png': b'\x89PNG\r\n\x1a\n'}


def compressed_array(fmt, data, colour=False):
    """
    Return a sensor_msgs/CompressedImage's pixels as a grey (or, `colour`, BGR) uint8 array.

    Parameters
    ----------
    fmt : str
        The message's ``format``: image_transport's ``'bgr8; jpeg compressed
        bgr8'``, ``'mono8; png compressed mono8'``, ... or plain ``'jpeg'``,
        ``'png'``; empty: told by the data's signature.
    data : bytes-like
        The JPEG or PNG file.
    colour : bool
        BGR instead of grey.

    Raises
    ------
    UnreadableImage
        With the one-line reason (compressedDepth, theora and other formats,
        data that is not the format said, a corrupt file).

    """
    text = str(fmt).lower()
    buf = np.frombuffer(data, np.uint8)
    head = buf[:8].tobytes()
    if 'compresseddepth' in text:
        raise UnreadableImage(f'format {fmt!r} is a depth image, not a camera frame')
    kinds = [k for k in _SIGNATURES if k in text or (k == 'jpeg' and 'jpg' in text)]
    if not text.strip():
        kinds = [k for k, sig in _SIGNATURES.items() if head.startswith(sig)]
        if not kinds:
            raise UnreadableImage('a CompressedImage without a format, and its data is '
                                  'neither JPEG nor PNG')
    if len(kinds) != 1:
        raise UnreadableImage(f'format {fmt!r} is not jpeg or png')
    kind = kinds[0]
    if not head.startswith(_SIGNATURES[kind]):
        raise UnreadableImage(f'format {fmt!r} says {kind}, but the {buf.size} bytes '
                              f'of data are not a {kind} file')
    # libjpeg fills in a truncated file and says nothing; its end marker tells.
    if kind == 'jpeg' and buf[-2:].tobytes() != b'\xff\xd9':
        raise UnreadableImage(f'jpeg data of {buf.size} bytes is truncated (no end marker)')
    size = _declared_size(kind, buf)
    if size is None or size[0] * size[1] > MAX_PIXELS or min(size) <= 0:
        raise UnreadableImage(f'{kind} data of {buf.size} bytes declares no usable size'
                              + ('' if size is None else f' ({size[0]}x{size[1]})'))
    cv2 = _cv2()
    try:
        img = cv2.imdecode(buf, cv2.IMREAD_COLOR if colour else cv2.IMREAD_GRAYSCALE)
    except cv2.error as exc:
        raise UnreadableImage(f'{kind} data could not be decoded: '
                              f'{str(exc).strip().splitlines()[-1]}') from None
    if img is None:
        raise UnreadableImage(f'{kind} data of {buf.size} bytes could not be decoded '
                              f'(truncated or corrupt)')
    return img


def _declared_size(kind, buf):
    """(width, height) a PNG's IHDR or a JPEG's start-of-frame declares; None if not found."""
    b = buf.tobytes()
    if kind == 'png':
        if len(b) < 24 or b[12:16] != b'IHDR':
            return None
        return int.from_bytes(b[16:20], 'big'), int.from_bytes(b[20:24], 'big')
    i = 2
    while i + 9 <= len(b):          # marker segments: FF, type, 2-byte length
        if b[i] != 0xFF:
            return None
        marker = b[i + 1]
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            return int.from_bytes(b[i + 7:i + 9], 'big'), int.from_bytes(b[i + 5:i + 7], 'big')
        i += 2 + int.from_bytes(b[i + 2:i + 4], 'big')
    return None


def encode_image(img, encoding, pad=0, bigendian=False):
    """
    Return (step, bytes) of a grey or BGR uint8 frame sent in `encoding`, as a driver would.

    Each row is followed by `pad` bytes of padding; ``mono16`` is the grey
    level times 257 in the byte order `bigendian`; Bayer encodings keep
    each pixel's filter colour (ROS names the 2x2 pattern by its first row).
    """
    cv2 = _cv2()
    if encoding not in ENCODINGS:
        raise UnreadableImage(f'encoding {encoding!r} is not one of {", ".join(ENCODINGS)}')
    img = np.asarray(img, np.uint8)
    grey = img if img.ndim == 2 else None
    bgr = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR) if img.ndim == 2 else img
    if encoding == 'mono8':
        rows = grey if grey is not None else cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    elif encoding == 'mono16':
        g = grey if grey is not None else cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
        rows = (g.astype(np.uint16) * 257).astype('>u2' if bigendian else '<u2').view(np.uint8)
    elif encoding in _BAYER:
        rows = np.empty(bgr.shape[:2], np.uint8)
        for k, colour in enumerate(_BAYER[encoding]):       # the 2x2 cell, row-major
            dv, du = divmod(k, 2)
            rows[dv::2, du::2] = bgr[dv::2, du::2, 'BGR'.index(colour)]
    else:
        code = {'bgr8': None, 'rgb8': cv2.COLOR_BGR2RGB, 'rgba8': cv2.COLOR_BGR2RGBA,
                'bgra8': cv2.COLOR_BGR2BGRA, 'yuv422_yuy2': cv2.COLOR_BGR2YUV_YUY2,
                'yuv422': cv2.COLOR_BGR2YUV_UYVY}[encoding]
        rows = bgr if code is None else cv2.cvtColor(bgr, code)
    rows = rows.reshape(img.shape[0], -1)
    if pad:
        rows = np.hstack([rows, np.full((rows.shape[0], pad), 0xA5, np.uint8)])
    return rows.shape[1], rows.tobytes()


def colour_mask_image(bgr, hsv_range):
    """
    Return a grey frame of the pixels of a colour: their brightness (V), 0 elsewhere.

    Parameters
    ----------
    bgr : ndarray, uint8, (height, width, 3)
        The colour frame.
    hsv_range : sequence of 6 numbers
        ``h_low, s_low, v_low, h_high, s_high, v_high`` in OpenCV's HSV
        (H 0-180, S and V 0-255); ``h_low > h_high`` wraps through 0 (red).

    Raises
    ------
    UnreadableImage
        For a grey frame: it has no colour to select.

    """
    if bgr.ndim != 3:
        raise UnreadableImage('blob_color needs a colour frame; a grey one has no hue')
    cv2 = _cv2()
    hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
    h0, s0, v0, h1, s1, v1 = (float(x) for x in hsv_range)
    if h0 <= h1:
        mask = cv2.inRange(hsv, (h0, s0, v0), (h1, s1, v1))
    else:
        mask = cv2.inRange(hsv, (h0, s0, v0), (180.0, s1, v1)) | \
            cv2.inRange(hsv, (0.0, s0, v0), (h1, s1, v1))
    return np.where(mask > 0, hsv[..., 2], 0).astype(np.uint8)
