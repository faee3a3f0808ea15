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

"""Stamp helpers: exact nanoseconds, seconds, and stamps of any type with sec/nanosec."""
from types import SimpleNamespace

from input_shaper_ros.stamps import (make_stamp, NS_PER_S, seconds_ns, set_stamp, split_ns,
                                     stamp_ns, stamp_seconds)
import pytest


def stamp(sec, nanosec):
    return SimpleNamespace(sec=sec, nanosec=nanosec)


def test_nanoseconds_round_trip_exactly():
    for ns in (0, 1, NS_PER_S - 1, NS_PER_S, 100 * NS_PER_S + 123_456_789, 2**62 + 7):
        sec, nanosec = split_ns(ns)
        assert 0 <= nanosec < NS_PER_S and sec * NS_PER_S + nanosec == ns
        assert stamp_ns(make_stamp(SimpleNamespace, ns)) == ns
        assert stamp_ns(set_stamp(stamp(9, 9), ns)) == ns


def test_seconds_are_sec_plus_nanosec_times_1e_9():
    s = stamp(1734, 999_999_999)
    assert stamp_seconds(s) == 1734 + 999_999_999 * 1e-9
    assert stamp_seconds(stamp(2, 500_000_000)) == 2.5
    assert seconds_ns(2.5) == 2_500_000_000 and seconds_ns(1e-9 * 0.4) == 0
    assert seconds_ns(0.1) == 100_000_000 and isinstance(seconds_ns(0.1), int)


@pytest.mark.ros
def test_a_builtin_interfaces_time_is_made_and_read():
    from builtin_interfaces.msg import Time
    t = make_stamp(Time, 3 * NS_PER_S + 5)
    assert isinstance(t, Time) and (t.sec, t.nanosec) == (3, 5)
    assert stamp_ns(t) == 3 * NS_PER_S + 5 and stamp_seconds(t) == 3 + 5 * 1e-9
