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

"""The numpy JointTrajectory serialization: rclpy reads it back as the message."""
from builtin_interfaces.msg import Duration
from hypothesis import given, settings, strategies as st
from input_shaper_ros.stamps import split_ns
from input_shaper_ros.trajectory_cdr import encode_trajectory
import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from suite_size import size
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

FIELDS = ('positions', 'velocities', 'accelerations', 'effort')
TEXT = st.characters(blacklist_characters='\x00')      # ROS strings are C strings


def rosidl_message(stamp, frame_id, names, times_ns, fields):
    msg = JointTrajectory(joint_names=list(names))
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame_id
    for k, ns in enumerate(times_ns):
        sec, nanosec = split_ns(int(ns))
        point = JointTrajectoryPoint(time_from_start=Duration(sec=sec, nanosec=nanosec))
        for name, values in zip(FIELDS, fields):
            if values is not None:
                setattr(point, name, values[k].tolist())
        msg.points.append(point)
    return msg


@settings(max_examples=size(300, 60), deadline=None, derandomize=True)
@given(st.integers(0, 7), st.integers(0, 30), st.lists(st.booleans(), min_size=4, max_size=4),
       st.text(TEXT, max_size=9), st.lists(st.text(TEXT, max_size=7), max_size=7),
       st.integers(-2 ** 31, 2 ** 31 - 1), st.integers(0, 10 ** 9 - 1), st.integers(0, 2 ** 40))
def test_the_encoding_is_rclpys_serialization(joints, points, present, frame_id, names, sec,
                                              nanosec, scale):
    rng = np.random.default_rng(joints * 100 + points)
    times = np.sort(rng.integers(0, scale + 1, points))
    fields = [rng.normal(size=(points, joints)) if p and joints else None for p in present]
    names = (names + ['j'] * joints)[:joints]
    args = ((sec, nanosec), frame_id, names, times, fields)
    encoded = encode_trajectory(*args)
    # What a subscriber reads back is the message, every field (rclpy's own
    # serialization leaves padding and a tail uninitialised: not comparable).
    assert deserialize_message(encoded, JointTrajectory) == rosidl_message(*args)
    reference = serialize_message(rosidl_message(*args))
    assert len(encoded) <= len(reference) and encoded[:12] == reference[:12]
