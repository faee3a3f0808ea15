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
Record topics of a running ROS graph into an MCAP bag (:mod:`crane_sim.bag`).

A thin rclpy adapter: one raw subscription per topic hands the CDR bytes the
publisher sent straight to the file, so nothing is decoded or re-encoded.
Each message is logged at the recording node's clock when it arrives
(simulated time under ``use_sim_time``, as ``ros2 bag record
--use-sim-time`` does) and keeps the publisher's source timestamp as its
publish time.
"""
import importlib
import threading

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from .bag import BagWriter

RELIABLE, SENSOR, LATCHED = 'reliable', 'sensor', 'latched'

# The loop the crane demo and experiment run: (topic, type, QoS kind). A
# best-effort reader matches reliable and best-effort writers alike, so the
# camera topics are read best effort whatever profile the camera offers.
LOOP_TOPICS = (
    ('cmd_vel', 'geometry_msgs/msg/Twist', RELIABLE),
    ('cmd_vel_shaped', 'geometry_msgs/msg/Twist', RELIABLE),
    ('joint_states', 'sensor_msgs/msg/JointState', RELIABLE),
    ('camera/image_raw', 'sensor_msgs/msg/Image', SENSOR),
    ('camera/camera_info', 'sensor_msgs/msg/CameraInfo', SENSOR),
    ('payload/position', 'geometry_msgs/msg/PointStamped', RELIABLE),
    ('payload/swing', 'geometry_msgs/msg/Vector3Stamped', RELIABLE),
    ('hook/position', 'geometry_msgs/msg/PointStamped', RELIABLE),
    ('input_shaper/active_shaper', 'std_msgs/msg/Float64MultiArray', LATCHED),
    ('/clock', 'rosgraph_msgs/msg/Clock', RELIABLE),
)


def message_class(type_name):
    """``'geometry_msgs/msg/Twist'`` -> the rclpy message class."""
    package, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


class TopicRecorder:
    """
    Subscribe ``node`` to ``topics`` and write every message to ``path``.

    Parameters
    ----------
    node : rclpy.node.Node
        The node whose executor delivers the messages (and whose clock logs them).
    path : str or path-like
        The ``.mcap`` file.
    topics : iterable of (str, str, str)
        ``(topic, type, kind)``, kind one of ``RELIABLE``, ``SENSOR`` (best
        effort) and ``LATCHED`` (reliable, transient local); relative names
        resolve in the node's namespace, the bag stores the resolved names.

    """

    def __init__(self, node, path, topics=LOOP_TOPICS):
        self._node = node
        self._bag = BagWriter(path)
        self._lock = threading.Lock()
        self._subscriptions = []
        for topic, type_name, kind in topics:
            resolved = node.resolve_topic_name(topic)
            reliable, latched = kind != SENSOR, kind == LATCHED
            self._bag.add_topic(resolved, type_name, reliable=reliable, transient_local=latched)
            qos = QoSProfile(
                depth=100,
                reliability=(ReliabilityPolicy.RELIABLE if reliable
                             else ReliabilityPolicy.BEST_EFFORT),
                durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                            else DurabilityPolicy.VOLATILE))
            self._subscriptions.append(node.create_subscription(
                message_class(type_name), topic, self._writer_for(resolved), qos, raw=True))

    @property
    def path(self):
        return self._bag.path

    @property
    def counts(self):
        """Messages written so far, per resolved topic name."""
        with self._lock:
            return dict(self._bag.counts)

    def _writer_for(self, topic):
        def on_message(cdr, info):
            now = self._node.get_clock().now().nanoseconds
            with self._lock:
                if self._subscriptions is not None:
                    self._bag.write(topic, cdr, now, info.get('source_timestamp') or now)
        return on_message

    def close(self):
        """Stop recording and finish the file (idempotent)."""
        with self._lock:
            subscriptions, self._subscriptions = self._subscriptions, None
            self._bag.close()
        for sub in subscriptions or ():
            self._node.destroy_subscription(sub)
