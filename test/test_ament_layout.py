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
The package builds the way colcon builds it, and runs the way `ros2 run` runs it.

colcon (from PyPI) builds a copy of the package into an install prefix; the
executable is then started from ``<prefix>/lib/input_shaper_ros/`` with the
environment ``install/setup.bash`` gives, away from the source tree.
"""
import os
import pathlib
import shutil
import subprocess
import sys

from node_harness import DOMAINS, ROOT
import pytest

pytestmark = pytest.mark.ros

PACKAGE_FILES = ['package.xml', 'setup.py', 'setup.cfg', 'resource', 'input_shaper_ros',
                 'crane_sim', 'config']


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    ws = tmp_path_factory.mktemp('ws')
    src = ws / 'src' / 'input_shaper_ros'
    src.mkdir(parents=True)
    for name in PACKAGE_FILES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name,
                            ignore=shutil.ignore_patterns('__pycache__', '*.pyc'))
        else:
            shutil.copy2(ROOT / name, src / name)
    colcon = pathlib.Path(sys.executable).with_name('colcon')
    env = dict(os.environ, PATH=f'{colcon.parent}{os.pathsep}{os.environ["PATH"]}')
    done = subprocess.run([str(colcon), '--log-base', str(ws / 'log'), 'build',
                           '--base-paths', str(ws / 'src'), '--build-base', str(ws / 'build'),
                           '--install-base', str(ws / 'install')],
                          cwd=ws, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    return ws / 'install'


def setup_env(install):
    """Return what `source install/setup.bash` sets, read from a real bash."""
    out = subprocess.run(['bash', '-c', f'source {install}/setup.bash && env -0'],
                         capture_output=True, timeout=60, check=True).stdout
    env = dict(kv.split('=', 1) for kv in out.decode().split('\0') if '=' in kv)
    # Nothing from the source tree: only the install prefix.
    keep = [p for p in env.get('PYTHONPATH', '').split(os.pathsep)
            if p and pathlib.Path(p).resolve() != ROOT]
    env['PYTHONPATH'] = os.pathsep.join(keep)
    return env


def test_install_tree_is_the_ament_layout(install):
    prefix = install / 'input_shaper_ros'
    assert (prefix / 'share/ament_index/resource_index/packages/input_shaper_ros').is_file()
    assert (prefix / 'share/input_shaper_ros/package.xml').is_file()
    configs = {p.name for p in (prefix / 'share/input_shaper_ros/config').glob('*.yaml')}
    assert configs == {p.name for p in (ROOT / 'config').glob('*.yaml')} and configs
    for name in ('shaper_node', 'managed_shaper_node', 'shaper_tuner'):
        exe = prefix / 'lib/input_shaper_ros' / name
        assert exe.is_file() and os.access(exe, os.X_OK)


def test_installed_executable_runs_like_ros2_run(install, shaper_nodes, tmp_path):
    env = setup_env(install)
    assert str(ROOT) not in env.get('PYTHONPATH', '')
    where = subprocess.run([sys.executable, '-c', 'import input_shaper_ros; '
                            'print(input_shaper_ros.__file__)'], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=60)
    assert where.stdout.startswith(str(install)), where.stdout + where.stderr
    prefix = install / 'input_shaper_ros'
    exe = prefix / 'lib/input_shaper_ros/shaper_node'
    config = prefix / 'share/input_shaper_ros/config/zvd.yaml'
    # The params file names the node: a ROS domain of its own.
    node = shaper_nodes.start('--params-file', str(config), domain=DOMAINS - 1, cmd=[str(exe)],
                              cwd=tmp_path, env=env)
    msg = node.client.active[-1]
    n = msg.layout.dim[1].size
    assert list(msg.data[n:]) == pytest.approx([0.25, 0.5, 0.25])   # zvd from the config
