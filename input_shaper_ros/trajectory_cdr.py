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
A trajectory_msgs/JointTrajectory serialized in one go with numpy (no ROS).

Building a shaped trajectory as rosidl Python messages costs about 10 µs a
point (an object per point, each field checked), ~12 ms for a 10 s
trajectory at 0.01 s; rclpy publishes a serialized message as it is
(``Publisher.publish(bytes)``). This writes the ROS 2 serialization (CDR,
little endian, as ``rclpy.serialization.serialize_message``; the tests read
it back with ``deserialize_message``) with the points' values placed by
numpy.

Layout: encapsulation ``00 01 00 00``, then each field aligned to its size
from the start of the data: header (stamp sec int32, nanosec uint32,
frame_id), joint_names (uint32 count, strings), points (uint32 count, each:
positions, velocities, accelerations, effort as uint32 count then, if any,
doubles aligned to 8; time_from_start sec int32, nanosec uint32). A
string is a uint32 length counting its NUL, its bytes and the NUL.
"""
import struct

import numpy as np

__all__ = ['encode_trajectory']

_ENCAPSULATION = b'\x00\x01\x00\x00'


class _Writer:
    def __init__(self):
        self.buf = bytearray(_ENCAPSULATION)

    @property
    def offset(self):
        return len(self.buf) - len(_ENCAPSULATION)

    def align(self, n):
        self.buf.extend(bytes(-self.offset % n))

    def u32(self, value, fmt='<I'):
        self.align(4)
        self.buf.extend(struct.pack(fmt, value))

    def string(self, text):
        data = text.encode()
        self.u32(len(data) + 1)
        self.buf.extend(data + b'\x00')


def _point_layout(start, counts):
    """
    Return (size, [(count offset, doubles offset or None) per field], time_from_start offset).

    Offsets are from the point's start; `start` is its offset in the data
    (the alignment of doubles depends on it modulo 8).
    """
    off, places = start, []
    for n in counts:
        off += -off % 4
        count_at = off
        off += 4
        data_at = None
        if n:
            off += -off % 8
            data_at = off - start
            off += 8 * n
        places.append((count_at - start, data_at))
    off += -off % 4
    return off + 8 - start, places, off - start


def encode_trajectory(stamp, frame_id, names, times_ns, fields):
    """
    Return a JointTrajectory serialized, ready for ``Publisher.publish``.

    Parameters
    ----------
    stamp : (int, int)
        ``header.stamp`` as (sec, nanosec).
    frame_id : str
        ``header.frame_id``.
    names : sequence of str
        ``joint_names``.
    times_ns : ndarray of int, shape (K,)
        Each point's ``time_from_start``, ns (>= 0).
    fields : sequence of 4 ndarrays of shape (K, J) or None
        positions, velocities, accelerations, effort; None: empty in every point.

    """
    w = _Writer()
    w.u32(stamp[0], '<i')
    w.u32(stamp[1])
    w.string(frame_id)
    w.u32(len(names))
    for name in names:
        w.string(name)
    k = len(times_ns)
    w.u32(k)
    base = w.offset
    counts = [0 if f is None else f.shape[1] for f in fields]
    # A point's layout depends only on its start modulo 8 (it starts aligned to 4).
    layouts = {m: _point_layout(m, counts) for m in (0, 4)}
    size = {m: layouts[m][0] for m in (0, 4)}
    # After the first point, the starts modulo 8 repeat with period 1 or 2
    # (the next one is a function of the last, on two values).
    kinds = np.empty(k, dtype=np.int64)
    if k:
        first = base % 8
        second = (first + size[first]) % 8
        kinds[0], kinds[1::2], kinds[2::2] = first, second, (second + size[second]) % 8
    sizes = np.where(kinds == 0, size[0], size[4])
    starts = base + np.concatenate([[0], np.cumsum(sizes[:-1])]).astype(np.int64)
    end = base + int(sizes.sum())
    # The data from offset 0, padded to 8: doubles and uint32s placed through typed views.
    data = np.zeros(-(-end // 8) * 8, dtype=np.uint8)
    data[:base] = np.frombuffer(w.buf, np.uint8, offset=len(_ENCAPSULATION))
    doubles, words = data.view('<f8'), data.view('<u4')
    sec, nanosec = np.divmod(np.asarray(times_ns, dtype=np.int64), 1_000_000_000)
    for m, (_, places, time_at) in layouts.items():
        rows = np.flatnonzero(kinds == m)
        if not rows.size:
            continue
        at = starts[rows]
        for f, n, (count_at, data_at) in zip(fields, counts, places):
            words[(at + count_at) // 4] = n
            if n:
                doubles[((at + data_at) // 8)[:, None] + np.arange(n)] = f[rows]
        words[(at + time_at) // 4] = sec[rows].astype('<i4').view('<u4')
        words[(at + time_at) // 4 + 1] = nanosec[rows]
    return _ENCAPSULATION + data[:end].tobytes()
