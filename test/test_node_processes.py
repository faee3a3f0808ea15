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

"""Node processes: environment, start, stop, liveness, /proc facts (plain Python children)."""
import os
import signal
import subprocess
import sys
import time

from input_shaper_ros.node_processes import (check_alive, child_env, child_processes,
                                             cpu_seconds, is_running, node_command,
                                             NodeExited, parent_pid, proc_stat, REPO_ROOT,
                                             start_node, stop_node, stop_nodes)
import pytest

PY = [sys.executable, '-c']
#: A child that says 'ready' once its SIGINT handler is in, then waits for it.
CLEAN_ON_SIGINT = ('import signal, sys, time\n'
                   'signal.signal(signal.SIGINT, lambda *a: sys.exit(0))\n'
                   'print("ready", flush=True)\n'
                   'time.sleep(60)\n')
DEAF_TO_SIGINT = CLEAN_ON_SIGINT.replace('lambda *a: sys.exit(0)', 'signal.SIG_IGN')


def wait_for(cond, what, timeout=30.0):
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f'timed out waiting for {what}'
        time.sleep(0.01)


def started(script, tmp_path, name='child'):
    log = tmp_path / f'{name}.log'
    proc = start_node('unused', command=PY + [script], name=name, log=log)
    wait_for(lambda: 'ready' in log.read_text() or proc.poll() is not None, f'{name} to start')
    return proc


def test_child_env_puts_the_repository_first_and_keeps_ours(monkeypatch):
    monkeypatch.setenv('PYTHONPATH', '/somewhere')
    monkeypatch.setenv('INPUT_SHAPER_PROBE', 'kept')
    env = child_env(EXTRA='1', INPUT_SHAPER_GONE=None)
    assert env['PYTHONPATH'] == REPO_ROOT + os.pathsep + '/somewhere'
    assert env['PYTHONUNBUFFERED'] == '1' and env['INPUT_SHAPER_PROBE'] == 'kept'
    assert env['EXTRA'] == '1' and 'INPUT_SHAPER_GONE' not in env
    monkeypatch.delenv('PYTHONPATH')
    assert child_env()['PYTHONPATH'] == REPO_ROOT        # no empty entry (the cwd)
    assert child_env(root='/elsewhere')['PYTHONPATH'] == '/elsewhere'
    assert os.path.isdir(os.path.join(REPO_ROOT, 'input_shaper_ros'))


def test_child_env_drops_the_bootstrap_mark_without_the_library_path(monkeypatch):
    monkeypatch.setenv('_ROS_WHEELS_BOOTSTRAP_COMPLETE', '1')
    monkeypatch.setenv('LD_LIBRARY_PATH', '/lib/ros')
    assert child_env()['_ROS_WHEELS_BOOTSTRAP_COMPLETE'] == '1'
    assert '_ROS_WHEELS_BOOTSTRAP_COMPLETE' not in child_env(LD_LIBRARY_PATH=None)


@pytest.mark.ros
def test_a_child_that_lost_the_library_path_still_imports_rclpy():
    env = child_env(LD_LIBRARY_PATH=None)
    done = subprocess.run(PY + ['import rclpy; print("ok")'], env=env, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == 'ok', done.stderr


def test_node_command_runs_the_module_with_ros_args():
    assert node_command('pkg.node', '-p', 'a:=1') == [sys.executable, '-m', 'pkg.node',
                                                      '--ros-args', '-p', 'a:=1']
    assert node_command('pkg.node', python='py')[:3] == ['py', '-m', 'pkg.node']


def test_a_started_node_gets_its_args_environment_and_log(tmp_path):
    script = ('import os, sys; print(sys.argv[1:], os.environ["PYTHONPATH"].split(os.pathsep)[0],'
              ' os.getcwd()); print("err", file=sys.stderr)')
    log = tmp_path / 'n.log'
    proc = start_node('unused', '-p', 'x:=1', command=PY + [script], log=log)
    assert proc.wait(30) == 0 and proc.log == log and proc.name == 'unused'
    out = log.read_text().split('\n')
    assert out[0] == f"['--ros-args', '-p', 'x:=1'] {REPO_ROOT} {REPO_ROOT}" and out[1] == 'err'
    quiet = start_node('pkg.quiet_node', command=PY + ['print("nothing seen")'])
    assert quiet.wait(30) == 0 and quiet.name == 'quiet_node' and quiet.log is None


def test_stop_node_interrupts_and_returns_the_exit_code(tmp_path):
    proc = started(CLEAN_ON_SIGINT, tmp_path)
    assert stop_node(proc) == 0
    assert stop_node(proc) == 0                      # already stopped: its code


def test_stop_node_kills_a_node_that_does_not_stop(tmp_path):
    proc = started(DEAF_TO_SIGINT, tmp_path)
    assert stop_node(proc, timeout=0.5) is None
    assert proc.returncode == -signal.SIGKILL


def test_stop_nodes_signals_all_and_reaps_all(tmp_path):
    procs = [started(CLEAN_ON_SIGINT, tmp_path, 'a'), started(DEAF_TO_SIGINT, tmp_path, 'b'),
             started('print("ready")', tmp_path, 'c')]
    wait_for(lambda: procs[2].poll() is not None, 'c to exit')
    assert stop_nodes(procs, timeout=0.5) == [0, None, 0]
    assert all(p.poll() is not None for p in procs)
    term = started(CLEAN_ON_SIGINT, tmp_path, 'd')
    assert stop_nodes([term], sig=signal.SIGTERM) == [-signal.SIGTERM]


def test_check_alive_names_a_dead_node_and_quotes_its_log(tmp_path):
    alive = started(CLEAN_ON_SIGINT, tmp_path, 'alive')
    dead = started('import sys; print("ready"); print("it broke"); sys.exit(3)', tmp_path,
                   'crane_sim')
    try:
        check_alive([alive])
        dead.wait(30)
        with pytest.raises(NodeExited) as exc:
            check_alive([alive, dead])
        assert str(exc.value) == (f'the crane_sim node (pid {dead.pid}) exited with status 3; '
                                  'its log ends:\nready\nit broke')
        silent = start_node('pkg.silent', command=PY + ['raise SystemExit(4)'])
        silent.wait(30)
        with pytest.raises(NodeExited, match=r'^the silent node \(pid \d+\) exited with '
                                             r'status 4$'):
            check_alive([silent])
    finally:
        stop_node(alive)


def test_proc_stat_reads_state_parent_and_cpu_time(tmp_path):
    t0 = cpu_seconds(os.getpid())
    end = time.process_time() + 0.1
    while time.process_time() < end:
        pass
    assert cpu_seconds(os.getpid()) > t0
    st = proc_stat(os.getpid())
    assert st.ppid == os.getppid() and st.state in 'RS'
    proc = started(CLEAN_ON_SIGINT, tmp_path)
    try:
        assert parent_pid(proc.pid) == os.getpid() and is_running(proc.pid)
        assert 'time.sleep(60)' in child_processes(os.getpid())[proc.pid]
        assert cpu_seconds(proc.pid) >= 0.0
    finally:
        stop_node(proc)
    assert not is_running(proc.pid) and parent_pid(proc.pid) is None
    with pytest.raises(OSError):
        proc_stat(proc.pid)


def test_a_zombie_is_not_running_and_has_no_parent(tmp_path):
    proc = subprocess.Popen(PY + ['pass'])
    wait_for(lambda: proc_stat(proc.pid).state == 'Z', 'the child to exit')   # not reaped
    assert not is_running(proc.pid) and parent_pid(proc.pid) is None
    proc.wait()
