"""crane_sim node surface: free-running sim clock, topics, clean exit on SIGINT/SIGTERM."""
import os
import signal
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, JointState

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_free_running_clock_topics_and_clean_exit(sig):
    ns = f'/crane_node_test_{os.getpid()}_{int(sig)}'
    proc = subprocess.Popen(
        [sys.executable, '-m', 'crane_sim.crane_node', '--ros-args', '-r', f'__ns:={ns}',
         '-r', f'/clock:={ns}/clock', '-p', 'publish_clock:=true', '-p', 'real_time_factor:=0.0'],
        cwd=ROOT, stderr=subprocess.PIPE, text=True)
    rclpy.init()
    try:
        node = Node('probe', namespace=ns)
        got = {'clock': [], 'js': [], 'img': 0}
        node.create_subscription(Clock, 'clock', lambda m: got['clock'].append(
            m.clock.sec + m.clock.nanosec * 1e-9), 10)
        node.create_subscription(JointState, 'joint_states', lambda m: got['js'].append(m), 10)
        node.create_subscription(Image, 'camera/image_raw',
                                 lambda m: got.__setitem__('img', got['img'] + 1),
                                 QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
        deadline = time.monotonic() + 30.0
        while (len(got['clock']) < 50 or got['img'] < 5) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=15)
    assert proc.returncode == 0, err
    assert 'Traceback' not in err
    clock = got['clock']
    assert len(clock) >= 50 and all(b > a for a, b in zip(clock, clock[1:]))
    js = got['js'][-1]
    assert list(js.name) == ['bridge', 'trolley', 'hoist', 'payload_swing_x', 'payload_swing_y']
    assert js.position[2] == pytest.approx(0.4536, abs=1e-3)      # the 0.74 Hz cable
    assert got['img'] >= 5


def test_crane_demo_prints_the_table_and_writes_the_figure(tmp_path):
    out = tmp_path / 'demo.png'
    res = subprocess.run([sys.executable, '-m', 'crane_sim.demo', '--quiet', '--plot', str(out),
                          '--shaper', 'zv'], cwd=ROOT, capture_output=True, text=True,
                         timeout=180)
    assert res.returncode == 0, res.stderr[-2000:]
    lines = {ln.split()[0]: ln.split() for ln in res.stdout.splitlines() if ln.strip()}
    assert float(lines['unshaped'][1]) > 20.0          # mm of residual swing
    assert float(lines['zv'][2]) < 5.0                  # percent of unshaped
    assert out.stat().st_size > 10_000
