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
Test-wide set-up: ROS isolation, the quick and the full suite.

ROS isolation is set before anything imports rclpy: discovery stays on this
machine, each xdist worker has its own domain, logs go to a temporary folder.

``pytest test`` is the quick suite: tests marked ``slow`` are deselected
(pytest reports how many) and sweeps sized with :func:`suite_size.size` run
their quick size. ``pytest test --full`` runs everything at full size; CI
runs it. Tests marked ``opencv`` need the camera tracker's OpenCV: the quick
suite skips them, saying so, where cv2 is not installed; the full suite
never does.
"""
import importlib.util
import os
import tempfile

import pytest
import suite_size

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
_worker = os.environ.get('PYTEST_XDIST_WORKER', 'gw0')
# INPUT_SHAPER_TEST_DOMAIN_BASE lets two suites run side by side on one machine.
_base = int(os.environ.get('INPUT_SHAPER_TEST_DOMAIN_BASE', '40'))
os.environ['ROS_DOMAIN_ID'] = str(_base + int(_worker.lstrip('gw') or 0))
os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='ros_log_'))


def pytest_addoption(parser):
    parser.addoption('--full', action='store_true',
                     help='the full suite: slow tests too, sweeps and fuzz at full size (CI)')


def pytest_configure(config):
    suite_size.FULL = config.getoption('full')


def pytest_report_header(config):
    if config.getoption('full'):
        return 'input_shaper_ros: the full suite (slow tests included, full-size sweeps)'
    return 'input_shaper_ros: the quick suite (slow tests deselected; --full runs them)'


def pytest_collection_modifyitems(config, items):
    if config.getoption('full'):
        return      # everything runs: without OpenCV its tests fail, as CI must
    if importlib.util.find_spec('cv2') is None:
        needs = pytest.mark.skip(reason='needs OpenCV (cv2): pip install opencv-python-headless')
        for item in items:
            if item.get_closest_marker('opencv'):
                item.add_marker(needs)
    slow = [item for item in items if item.get_closest_marker('slow')]
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = [item for item in items if not item.get_closest_marker('slow')]


class RunningNode:
    """A shaper node a test started: its process, log and client (the test's own node)."""

    def __init__(self, proc, log, client, sim_time):
        self.proc, self.log, self.client, self.sim_time = proc, log, client, sim_time
        self.clean_exit_expected = True

    def wait_ready(self):
        """Wait until the node is up and sees the client's topics; on sim time, take the clock."""
        from node_harness import T0_NS

        self.client.wait_ready(self.proc, sim_time=self.sim_time)
        if self.sim_time:
            self.client.sync_clock(T0_NS)

    def kill(self):
        """SIGKILL the node, as ``kill -9`` does; teardown then expects no clean exit."""
        self.clean_exit_expected = False
        self.proc.kill()
        self.proc.wait(10)

    def status(self, section='shaper'):
        """Return the newest values the node reported on /diagnostics for `section`."""
        from node_harness import node_status

        return node_status(self.client, section)


class ShaperNodes:
    """
    Start shaper nodes for one test; at teardown every one is stopped and checked.

    A node a test did not end itself must exit 0 on SIGINT with no traceback
    in its log; the log is printed, so a failure shows it.
    """

    def __init__(self, tmp_path):
        self.tmp_path = tmp_path
        self.nodes = []

    def start(self, *ros_args, sim_time=False, wait=True, ns=None, domain=None, log=None,
              **start_kw):
        """
        Start a shaper node (`ros_args` after ``--ros-args``); return its :class:`RunningNode`.

        The node runs in a namespace of its own (its remaps prepended), or
        with `ns` in a namespace the caller remapped in `ros_args`, or with
        `domain` (a ``domain_of`` number) alone on a ROS domain for a node a
        params file names. `sim_time`: on the test's /clock at 100 Hz,
        clock taken at ``T0_NS``. `wait`: wait until it is up (else call
        ``wait_ready`` after setting up subscriptions of the test's own).
        `log`: the log's file name in the test's tmp_path. `start_kw` go to
        ``start_node`` (cmd, cwd, env).
        """
        from input_shaper_ros.node_processes import child_env
        from node_harness import Client, domain_of, private_ns, start_node, stop_node

        args = ['-p', 'use_sim_time:=true', '-p', 'publish_rate_hz:=100.0'] if sim_time else []
        args += ros_args
        if domain is not None:
            domain_id = domain_of(domain)
            env = start_kw.pop('env', None) or child_env()
            start_kw['env'] = dict(env, ROS_DOMAIN_ID=str(domain_id))
            ns = ''
        else:
            domain_id = None
            if ns is None:
                ns, remaps = private_ns()
                args = remaps + args
        name = next((a.split(':=', 1)[1] for a in args if a.startswith('__node:=')),
                    'input_shaper')
        log = self.tmp_path / (log or ('node.log' if not self.nodes
                                       else f'node{len(self.nodes)}.log'))
        proc = start_node(*args, log=log, **start_kw)
        try:
            client = Client(ns, domain_id=domain_id, node_name=name,
                            stamped='enable_stamped_cmd_vel:=true' in args)
        except BaseException:
            stop_node(proc)
            raise
        node = RunningNode(proc, log, client, sim_time)
        self.nodes.append(node)
        if wait:
            node.wait_ready()
        return node

    def stop_all(self):
        from node_harness import stop_node

        failures = []
        for node in self.nodes:
            node.client.close()
        for node in self.nodes:
            rc = stop_node(node.proc)
            text = node.log.read_text() if node.log.exists() else ''
            print(f'--- {node.log.name} (exit code {rc})\n{text}')
            if node.clean_exit_expected and (rc != 0 or 'Traceback' in text):
                failures.append(f'{node.log.name}: exit code {rc}'
                                + (', a traceback in its log' if 'Traceback' in text else ''))
        assert not failures, '; '.join(failures)


@pytest.fixture
def shaper_nodes(tmp_path):
    """Start shaper nodes with ``shaper_nodes.start(...)``; all stopped and checked after."""
    nodes = ShaperNodes(tmp_path)
    try:
        yield nodes
    finally:
        nodes.stop_all()


@pytest.fixture
def sim_node(shaper_nodes, request):
    """
    Start a shaper node on the test's clock (use_sim_time, 100 Hz); return (client, process).

    Parametrize it indirectly with the node's ``--ros-args`` (a tuple).
    """
    node = shaper_nodes.start(*getattr(request, 'param', ()), sim_time=True)
    return node.client, node.proc


@pytest.fixture
def wall_node(shaper_nodes, request):
    """
    Start a shaper node on the wall clock (as a crane runs it); return (client, process, log).

    Parametrize it indirectly with the node's ``--ros-args`` (a tuple).
    """
    node = shaper_nodes.start(*getattr(request, 'param', ()))
    return node.client, node.proc, node.log
