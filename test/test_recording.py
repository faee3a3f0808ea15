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

"""MCAP recordings: ros2msg schemas, CDR from a live graph, decoded back."""
import time
import uuid

from crane_sim import bag
from crane_sim.recorder import LOOP_TOPICS, message_class, TopicRecorder
from input_shaper_ros.stamps import stamp_ns
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest


def test_message_definitions_append_every_dependency_once():
    text = bag.message_definition('sensor_msgs/msg/CameraInfo')
    deps = [line[5:] for line in text.splitlines() if line.startswith('MSG: ')]
    assert deps == ['std_msgs/Header', 'builtin_interfaces/Time', 'sensor_msgs/RegionOfInterest']
    assert text.count('=' * 80) == len(deps)


def test_unknown_type_is_a_one_line_error(tmp_path):
    with pytest.raises(bag.BagError) as err:
        bag.message_definition('geometry_msgs/msg/NoSuchThing')
    assert '\n' not in str(err.value) and 'NoSuchThing' in str(err.value)
    with pytest.raises(bag.BagError):
        bag.message_definition('not a type')


def _fill(msg, k):
    """Return a message with a per-message value in it: decoding is checked, not just parsing."""
    if hasattr(msg, 'linear'):
        msg.linear.x = float(k)
    elif hasattr(msg, 'point'):
        msg.point.x = float(k)
    elif hasattr(msg, 'vector'):
        msg.vector.y = float(k)
    elif hasattr(msg, 'layout'):
        msg.data = [float(k), 2.0 * k]
    elif hasattr(msg, 'clock'):
        msg.clock.sec = k
    elif hasattr(msg, 'position') and hasattr(msg, 'name'):
        msg.name, msg.position = ['bridge'], [float(k)]
    elif hasattr(msg, 'encoding'):
        msg.height, msg.width, msg.step, msg.encoding = 2, 3, 3, 'mono8'
        msg.data = bytes([k % 256] * 6)
    elif hasattr(msg, 'distortion_model'):
        msg.width = k
    return msg


@pytest.mark.ros
def test_a_live_graph_records_and_decodes_every_message_of_the_loop(tmp_path):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    ns = f'/rec_{uuid.uuid4().hex[:8]}'
    try:
        talker = rclpy.create_node('talker', namespace=ns, context=ctx)
        listener = rclpy.create_node('recorder', namespace=ns, context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(talker)
        ex.add_node(listener)
        pubs = {}
        for topic, type_name, kind in LOOP_TOPICS:
            if kind == 'sensor':
                qos = qos_profile_sensor_data
            else:
                qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL
                                 if kind == 'latched' else DurabilityPolicy.VOLATILE)
            pubs[topic] = (talker.create_publisher(message_class(type_name), topic, qos),
                           message_class(type_name))
        path = tmp_path / 'loop.mcap'
        recorder = TopicRecorder(listener, path)
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and any(
                p.get_subscription_count() == 0 for p, _ in pubs.values()):
            ex.spin_once(timeout_sec=0.05)
        assert all(p.get_subscription_count() > 0 for p, _ in pubs.values())
        sent = 5
        for k in range(sent):
            for pub, cls in pubs.values():
                pub.publish(_fill(cls(), k))
            ex.spin_once(timeout_sec=0.01)
        resolved = {listener.resolve_topic_name(t): t for t, _, _ in LOOP_TOPICS}
        while time.monotonic() < deadline and min(recorder.counts.values()) < sent:
            ex.spin_once(timeout_sec=0.05)
        recorder.close()
    finally:
        rclpy.shutdown(context=ctx)

    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        decoded = {}
        for _, channel, message, ros_msg in reader.iter_decoded_messages():
            decoded.setdefault(channel.topic, []).append(ros_msg)
            assert message.publish_time > 0 and message.log_time > 0
    assert summary.statistics.message_count == sent * len(LOOP_TOPICS)
    schemas = {s.name: s.encoding for s in summary.schemas.values()}
    assert set(schemas.values()) == {'ros2msg'}
    assert {c.message_encoding for c in summary.channels.values()} == {'cdr'}
    assert all('offered_qos_profiles' in c.metadata for c in summary.channels.values())

    assert set(decoded) == set(resolved)
    for topic, msgs in decoded.items():
        assert len(msgs) == sent, topic
    assert [m.linear.x for m in decoded[f'{ns}/cmd_vel']] == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert [list(m.data) for m in decoded[f'{ns}/input_shaper/active_shaper']][-1] == [4.0, 8.0]
    assert [m.clock.sec for m in decoded['/clock']] == list(range(sent))
    assert decoded[f'{ns}/camera/image_raw'][3].data[0] == 3


@pytest.mark.ros
@pytest.mark.slow
def test_crane_demo_records_every_topic_of_the_loop(tmp_path):
    """``crane-demo --record``: a bag with every loop topic, counts as the rates say."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    bag_path = tmp_path / 'demo.mcap'
    res = subprocess.run([sys.executable, '-m', 'crane_sim.demo', '--quiet', '--shaper', 'zv',
                          '--plot', str(tmp_path / 'demo.png'), '--record', str(bag_path)],
                         cwd=root, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    by_topic, stamps = {}, {}
    with open(bag_path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            name = channel.topic.rsplit('/', 2)
            key = '/'.join(name[-2:]) if name[-2] in ('camera', 'payload', 'input_shaper',
                                                      'hook') else name[-1]
            by_topic[key] = by_topic.get(key, 0) + 1
            if key in ('camera/image_raw', 'payload/position', 'payload/swing'):
                stamps.setdefault(key, set()).add(stamp_ns(msg.header.stamp))
    expected = {'cmd_vel', 'cmd_vel_shaped', 'joint_states', 'camera/image_raw',
                'camera/camera_info', 'payload/position', 'payload/swing',
                'input_shaper/active_shaper', 'clock'}
    assert expected <= set(by_topic), by_topic
    images = by_topic['camera/image_raw']
    # The rig records its lossless camera path reliably: every frame comes with
    # its camera_info, every tracked position is a recorded frame's (same
    # stamp), and comes with its swing.
    # (Each topic's recording starts when its subscription has matched: the
    # rig's start-up probe frames may come before the first image.)
    assert by_topic['camera/camera_info'] == pytest.approx(images, abs=5)
    first_image = min(stamps['camera/image_raw'])
    positions = {t for t in stamps['payload/position'] if t >= first_image}
    assert len(positions) > 0.5 * images
    assert positions <= stamps['camera/image_raw']
    # Position and swing of a frame share its stamp (once both are recorded).
    start = max(min(stamps['payload/position']), min(stamps['payload/swing']))
    assert {t for t in stamps['payload/swing'] if t >= start} == \
        {t for t in stamps['payload/position'] if t >= start}
    # The rig runs joint_states at the camera rate, 30 Hz of simulated time.
    assert by_topic['joint_states'] == pytest.approx(images, rel=0.1)
    t = 1e-9 * np.sort(np.array(list(stamps['camera/image_raw'])))
    gaps = np.diff(t)
    steady = gaps[gaps < 0.1]                          # moves and resets leave gaps
    assert np.median(steady) == pytest.approx(1 / 30, rel=0.02)
    # An unshaped reference and the ZV move: at least two shapers latched.
    assert by_topic['input_shaper/active_shaper'] >= 2
    assert by_topic['cmd_vel'] >= 2 and by_topic['cmd_vel_shaped'] >= by_topic['cmd_vel']
