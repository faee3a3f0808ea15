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
Stamps (``builtin_interfaces/Time``: ``sec``, ``nanosec``) to and from seconds and nanoseconds.

Work on anything with ``sec`` and ``nanosec`` attributes; nothing here
imports ROS (a stamp's type is passed in where one is made).
"""

__all__ = ['NS_PER_S', 'stamp_ns', 'stamp_seconds', 'seconds_ns', 'split_ns', 'make_stamp',
           'set_stamp']

#: Nanoseconds in a second.
NS_PER_S = 1_000_000_000


def stamp_ns(stamp):
    """Return `stamp` in integer nanoseconds (exact)."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def stamp_seconds(stamp):
    """Return `stamp` in seconds, ``sec + nanosec * 1e-9``."""
    return stamp.sec + stamp.nanosec * 1e-9


def seconds_ns(t):
    """Return `t` seconds as the nearest integer nanoseconds."""
    return int(round(t * 1e9))


def split_ns(ns):
    """Return integer nanoseconds `ns` as (sec, nanosec), ``0 <= nanosec < 1e9``."""
    return divmod(ns, NS_PER_S)


def make_stamp(stamp_type, ns):
    """Return a `stamp_type` (e.g. ``builtin_interfaces.msg.Time``) of `ns` nanoseconds."""
    sec, nanosec = split_ns(ns)
    return stamp_type(sec=sec, nanosec=nanosec)


def set_stamp(stamp, ns):
    """Set `stamp` (a message's ``header.stamp``, say) to `ns` nanoseconds; return it."""
    stamp.sec, stamp.nanosec = split_ns(ns)
    return stamp
