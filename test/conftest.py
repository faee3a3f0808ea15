"""Test-wide ROS isolation: localhost discovery, a domain per worker, temp logs.

Set before anything imports rclpy (../shared/ROS_NOTES.md).
"""
import os
import tempfile

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
_worker = os.environ.get('PYTEST_XDIST_WORKER', 'gw0')
# INPUT_SHAPER_TEST_DOMAIN_BASE lets two suites run side by side on one machine.
_base = int(os.environ.get('INPUT_SHAPER_TEST_DOMAIN_BASE', '40'))
os.environ['ROS_DOMAIN_ID'] = str(_base + int(_worker.lstrip('gw') or 0))
os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='ros_log_'))
