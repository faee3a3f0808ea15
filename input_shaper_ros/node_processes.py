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
ROS node processes: their environment, start, stop, liveness and CPU time.

A node runs as ``python -m <module> --ros-args ...`` with this interpreter,
the repository first on ``PYTHONPATH`` and the rest of our environment kept:
the ROS wheels re-execute the interpreter once with ``LD_LIBRARY_PATH`` set
and mark it done (``_ROS_WHEELS_BOOTSTRAP_COMPLETE``), so a child that kept
the mark but lost the library path could not import rclpy.

Process facts (state, parent, CPU time) come from ``/proc/<pid>/stat``
(Linux). Nothing here imports rclpy.
"""
from collections import namedtuple
import os
import signal
import subprocess
import sys

__all__ = ['REPO_ROOT', 'NodeExited', 'NodeProcess', 'ProcStat', 'child_env', 'node_command',
           'start_node', 'stop_node', 'stop_nodes', 'check_alive', 'log_tail', 'proc_stat',
           'cpu_seconds', 'is_running', 'parent_pid', 'child_processes']

#: The directory holding the ``input_shaper_ros`` and ``crane_sim`` packages.
REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

_BOOTSTRAP_MARK = '_ROS_WHEELS_BOOTSTRAP_COMPLETE'


def child_env(root=REPO_ROOT, **extra):
    """
    Return the environment of a node process: ours, `root` first on PYTHONPATH, unbuffered.

    `extra` sets variables (a value of None removes one). Discovery stays on
    this machine unless our environment says otherwise. If the library path
    is gone while the wheels' bootstrap mark is kept, the mark is dropped so
    that the child bootstraps again.
    """
    env = dict(os.environ)
    for key, value in extra.items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = str(value)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    root = str(root)
    env['PYTHONPATH'] = root + (os.pathsep + env['PYTHONPATH'] if env.get('PYTHONPATH') else '')
    env['PYTHONUNBUFFERED'] = '1'
    if _BOOTSTRAP_MARK in env and not env.get('LD_LIBRARY_PATH'):
        del env[_BOOTSTRAP_MARK]
    return env


def node_command(module, *ros_args, python=None):
    """Return ``[python, '-m', module, '--ros-args', *ros_args]`` (this interpreter by default)."""
    return [python or sys.executable, '-m', module, '--ros-args', *ros_args]


class NodeExited(RuntimeError):
    """A node process has exited while it was needed."""


class NodeProcess(subprocess.Popen):
    """
    A :class:`subprocess.Popen` with the node's `name` and its `log` path (or None).

    Made by :func:`start_node`.
    """

    def __init__(self, args, name, log=None, **popen):
        self.name = name
        self.log = log
        super().__init__(args, **popen)


def start_node(module, *ros_args, command=None, name=None, log=None, env=None,
               cwd=REPO_ROOT, **popen):
    """
    Start node `module` (``python -m``) with `ros_args` after ``--ros-args``; a NodeProcess.

    Parameters
    ----------
    module : str
        The node's module, e.g. ``'input_shaper_ros.shaper_node'``.
    command : list of str, optional
        Run this instead of ``python -m module`` (``--ros-args`` still follows).
    name : str, optional
        Name in errors (default: the module's last part).
    log : path-like, optional
        The node's stdout and stderr are written there (truncated first);
        :func:`check_alive` quotes its end. Without it both go to /dev/null
        unless `popen` says otherwise.
    env : dict, optional
        Default :func:`child_env`.
    cwd : path-like
        Working directory (default :data:`REPO_ROOT`).
    popen
        Passed on to :class:`subprocess.Popen` (``stdout``, ``stderr``, ``text``, ...);
        stdin is /dev/null unless given.

    """
    args = (list(command) + ['--ros-args', *ros_args]) if command else \
        node_command(module, *ros_args)
    popen.setdefault('stdin', subprocess.DEVNULL)
    popen.setdefault('stderr', subprocess.STDOUT)
    name = name or module.rsplit('.', 1)[-1]
    env = child_env() if env is None else env
    if log is None:
        popen.setdefault('stdout', subprocess.DEVNULL)
        return NodeProcess(args, name, env=env, cwd=cwd, **popen)
    with open(log, 'w') as out:         # the child holds its own copy
        return NodeProcess(args, name, log=log, env=env, cwd=cwd, stdout=out, **popen)


def stop_node(proc, timeout=15.0, sig=signal.SIGINT):
    """
    Stop `proc` with `sig` (SIGINT, as Ctrl-C does); return its exit code.

    Killed if it has not exited within `timeout` s: returns None then.
    """
    return stop_nodes([proc], timeout, sig)[0]


def stop_nodes(procs, timeout=15.0, sig=signal.SIGINT):
    """
    Signal every live process of `procs`, then reap each; return their exit codes.

    Each gets `timeout` s (after the one before it is reaped) and is killed
    past that (its code is None then). All are signalled before any wait, and
    all are reaped, so none outlives the call.
    """
    running = [p.poll() is None for p in procs]
    for p, live in zip(procs, running):
        if live:
            p.send_signal(sig)
    codes = []
    for p, live in zip(procs, running):
        try:
            codes.append(p.wait(timeout))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
            codes.append(None)
    return codes


def log_tail(path, lines=20):
    """Return the last `lines` lines of the file at `path` ('' if it cannot be read)."""
    try:
        with open(path, errors='replace') as f:
            return ''.join(f.readlines()[-lines:]).rstrip()
    except OSError:
        return ''


def check_alive(procs, lines=20):
    """
    Raise :class:`NodeExited` for the first process of `procs` that has exited.

    The message names it (``the <name> node (pid N) exited with status S``)
    and, if it has a log, ends with the log's last `lines` lines.
    """
    for p in procs:
        if p.poll() is not None:
            name = getattr(p, 'name', None) or os.path.basename(str(p.args[0]))
            msg = f'the {name} node (pid {p.pid}) exited with status {p.returncode}'
            tail = log_tail(p.log, lines) if getattr(p, 'log', None) else ''
            raise NodeExited(msg + (f'; its log ends:\n{tail}' if tail else ''))


#: What ``/proc/<pid>/stat`` says of a process: state letter ('R', 'S', 'Z', ...),
#: parent pid, CPU time used (user + system, s).
ProcStat = namedtuple('ProcStat', 'state ppid cpu_s')


def proc_stat(pid):
    """
    Return the :class:`ProcStat` of process `pid`.

    Raises
    ------
    OSError
        No such process (or no ``/proc``).

    """
    with open(f'/proc/{pid}/stat') as f:
        # The command name (field 2) is in parentheses and may hold spaces and ')'.
        fields = f.read().rsplit(')', 1)[1].split()
    tick = os.sysconf('SC_CLK_TCK')
    return ProcStat(fields[0], int(fields[1]), (int(fields[11]) + int(fields[12])) / tick)


def cpu_seconds(pid):
    """Return the CPU time (user + system, s) process `pid` has used; OSError if it is gone."""
    return proc_stat(pid).cpu_s


def is_running(pid):
    """Whether process `pid` exists and is not a zombie."""
    try:
        return proc_stat(pid).state != 'Z'
    except OSError:
        return False


def parent_pid(pid):
    """Return the parent pid of process `pid`, or None if it is gone or a zombie."""
    try:
        st = proc_stat(pid)
    except OSError:
        return None
    return None if st.state == 'Z' else st.ppid


def child_processes(pid):
    """Return {pid: command line} of the live child processes of process `pid`."""
    out = {}
    try:
        with open(f'/proc/{pid}/task/{pid}/children') as f:
            kids = [int(k) for k in f.read().split()]
    except OSError:
        return out
    for k in kids:
        try:
            with open(f'/proc/{k}/cmdline', 'rb') as f:
                out[k] = f.read().replace(b'\0', b' ').decode()
        except OSError:
            pass
    return out
