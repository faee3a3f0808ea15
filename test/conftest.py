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
Test-wide ROS isolation: localhost discovery, a domain per worker, temp logs.

Set before anything imports rclpy: discovery stays on this machine.
"""
import os
import tempfile

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
_worker = os.environ.get('PYTEST_XDIST_WORKER', 'gw0')
# INPUT_SHAPER_TEST_DOMAIN_BASE lets two suites run side by side on one machine.
_base = int(os.environ.get('INPUT_SHAPER_TEST_DOMAIN_BASE', '40'))
os.environ['ROS_DOMAIN_ID'] = str(_base + int(_worker.lstrip('gw') or 0))
os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='ros_log_'))
