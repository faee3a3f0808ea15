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
Behaviour unchanged: designs, refusals, figures and CLI output against an older checkout.

    PYTHONPATH=test .venv/bin/python -m benchmarks.compare_outputs OLD_CHECKOUT [--new PATH]
        [--no-figures] [--no-nodes] [--domain N] [--save FILE.json]

OLD_CHECKOUT is a checkout to compare with (``git worktree add /tmp/old
<commit>``); ``--new`` defaults to this script's checkout. Each side runs,
with its own code first on PYTHONPATH:

* ``shaper-design --json`` for every method name, damped and undamped, a set
  of representative requests (SI bands, SNA amplitudes, two-mode SPECs, the
  table output) and a dozen refusals (the one line on stderr, the exit
  status);
* the argument refusals of ``crane-experiment`` and ``crane-demo`` (never a
  run: the rig is replaced by a stub that fails the case if reached);
* ``shaper-figures`` and ``shaper-design --plot``: the PNG bytes
  (``--no-figures`` skips them, ~20 s a side);
* the nodes (``--no-nodes`` skips them): ``set_parameters`` requests to a
  running ``shaper_node``, ``shaper_tuner`` and ``crane_sim`` (each answer's
  success and reason, and the shaper's ``shaper.times`` / ``amplitudes``
  after it), and start-up refusals (exit status, stderr).

Prints every case whose output differs, with both outputs, and the count;
exit status 1 if any differs (``--save`` writes both sides' outputs). About
45 s of CPU a side, 15 s of it the figures.
"""
import argparse
import json
import math
import os
from pathlib import Path
import re
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parents[2]

DESIGN_OPTIONS = [[], ['--damping-ratio', '0.1']]
DESIGNS = [
    ['si', '--band', '0.8', '1.4'], ['um_si', '--band', '0.8', '1.4'],
    ['sna_si', '--negative-amplitude', '0.25', '--insensitivity', '0.65'],
    ['sna_si', '--negative-amplitude', '0.75', '--vtol', '0.1'],
    ['sna_si', '--negative-amplitude', '0.4', '--insensitivity', '0.6'],
    ['sna_si', '--negative-amplitude', '0'], ['sna_si', '--negative-amplitude', '1'],
    ['sna_zvd', '--negative-amplitude', '0.25'], ['ei', '--vtol', '0.2', '--frequency-hz', '2'],
    ['um_ei', '--damping-ratio', '0.3'],
    ['zvd', '--frequency-hz', '0.4', '--damping-ratio', '0.5'],
    ['um_zv', '--frequency-hz', '1e-6'], ['zv', '--frequency-hz', '1e6'],
    ['si', '--band', '0.7', '1.5'], ['um_si', '--vtol', '0.1', '--insensitivity', '0.8'],
    ['sna_si:negative_amplitude=0.25*zv:frequency_hz=2.1'],
    ['zvd*zv:frequency_hz=2.1'], ['um_si:insensitivity=0.3,vtol=0.1'],
]
TABLES = [['sna_si', '--insensitivity', '0.5', '--negative-amplitude', '0.25'],
          ['um_zvd', '--frequency-hz', '0.74'], ['zvd*zv:frequency_hz=2.1']]
REFUSALS = [
    ['bogus'], ['zv', '--frequency-hz', '0'], ['zv', '--frequency-hz', 'nan'],
    ['zv', '--frequency-hz', 'abc'], ['zv', '--damping-ratio', '0.995'],
    ['ei', '--vtol', '1'], ['ei', '--vtol', '0'], ['si', '--band', '1.2', '1.5'],
    ['si', '--band', '1.5', '0.5'], ['sna_si', '--negative-amplitude', '1.5'],
    ['si', '--insensitivity', '2.5'], ['um_si', '--band', '0.44', '2.3'],
    ['si', '--band', '0.05', '1.95'], ['ei', '--damping-ratio', '0.9'],
    ['um_2hump_ei', '--damping-ratio', '0.9', '--vtol', '0.2'],
    ['sna_si:bogus=1'], ['sna_si:negative_amplitude=x'], ['zv*'],
    ['zv', '--plot', '/nonexistent/dir/x.png'],
]
CRANE_REFUSALS = [
    ('crane_sim.experiment', ['--shaper', 'bogus', '--lengths', '0.5']),
    ('crane_sim.experiment', ['--shaper', 'zv', '--lengths', '5']),
    ('crane_sim.experiment', ['--shaper', 'zv', '--lengths', '0.5', '--trials', '0']),
    ('crane_sim.experiment', ['--shaper', 'zv', '--lengths', '0.5', '--plot', 'x.jpg']),
    ('crane_sim.experiment', ['--shaper', 'zv', '--lengths', '0.5', '--rigging-length', '0.2',
                              '--moves', '2']),
    ('crane_sim.experiment', ['--shaper', 'zv', '--lengths', '0.5', '--hoist', '9']),
    ('crane_sim.experiment', ['--lengths', '0.5']),
    ('crane_sim.demo', ['--length', '9']),
    ('crane_sim.demo', ['--shaper', 'um_si:band=3']),
    ('crane_sim.demo', ['--record', 'x.bag']),
]

#: Runs in each checkout: the cases (JSON on stdin) -> their outputs (JSON on stdout).
SIDE = r"""
import contextlib, hashlib, importlib, io, json, sys
from pathlib import Path

cases = json.load(sys.stdin)


class ReachedTheRig(Exception):
    pass


def stub(*args, **kwargs):
    raise ReachedTheRig('the arguments were accepted: the rig would start')


def run(module, argv):
    mod = importlib.import_module(module)
    for name in ('Rig', 'run_demo', 'run_experiment', 'run_session'):
        if hasattr(mod, name):
            setattr(mod, name, stub)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = mod.main(argv)
        except SystemExit as exc:
            rc = exc.code
        except ReachedTheRig as exc:
            rc, err = 'rig', io.StringIO(str(exc))
    return {'rc': rc, 'stdout': out.getvalue(), 'stderr': err.getvalue()}


def digests(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(Path(folder).glob('*.png'))}


results = {}
for key, (kind, module, argv, folder) in cases.items():
    results[key] = run(module, argv)
    if kind == 'figures':
        results[key]['png'] = digests(folder)
import input_shaper_ros
print(json.dumps({'package': input_shaper_ros.__file__, 'results': results}))
"""


def cli_cases(folder, figures):
    """Return {key: (kind, module, argv, folder)} of the command-line cases."""
    cases = {}

    def add(kind, module, argv, out=None):
        key = ' '.join([module.rsplit('.', 1)[-1]] + argv).replace(folder, 'TMP')
        cases[key] = (kind, module, argv, out)

    for method in methods():
        for options in DESIGN_OPTIONS:
            add('cli', 'input_shaper_ros.design_cli', [method, '--json'] + options)
    for argv in DESIGNS:
        add('cli', 'input_shaper_ros.design_cli', argv + ['--json'])
    for argv in TABLES + REFUSALS:
        add('cli', 'input_shaper_ros.design_cli', argv)
    for module, argv in CRANE_REFUSALS:
        add('cli', module, argv)
    if figures:
        plot = os.path.join(folder, 'plot')
        os.makedirs(plot, exist_ok=True)
        add('figures', 'input_shaper_ros.design_cli',
            ['um_si', '--plot', os.path.join(plot, 'um_si.png')], plot)
        add('figures', 'input_shaper_ros.figures', ['--out', os.path.join(folder, 'figs')],
            os.path.join(folder, 'figs'))
    return cases


def methods():
    """Every method name (the current checkout's list; an old one lacking one refuses it)."""
    from input_shaper_ros.design_types import METHODS
    return METHODS


def run_cli(checkout, figures):
    """Run every command-line case in `checkout`; return {key: output}."""
    with tempfile.TemporaryDirectory(prefix='compare_outputs_') as folder:
        cases = cli_cases(folder, figures)
        env = dict(os.environ, PYTHONPATH=os.path.abspath(checkout), MPLBACKEND='Agg',
                   PYTHONDONTWRITEBYTECODE='1')
        done = subprocess.run([sys.executable, '-c', SIDE], input=json.dumps(cases), env=env,
                              cwd=folder, capture_output=True, text=True, timeout=600)
        if done.returncode:
            raise RuntimeError(f'{checkout}: the command-line cases failed:\n{done.stderr}')
        side = json.loads(done.stdout)
        if not Path(side['package']).resolve().is_relative_to(Path(checkout).resolve()):
            raise RuntimeError(f"{checkout}: imported {side['package']}, not its own code")
        out = side['results']
        for result in out.values():     # the temporary folder's name is not the output
            for stream in ('stdout', 'stderr'):
                result[stream] = result[stream].replace(folder, 'TMP')
        return out


# ------------------------------------------------------------------ the nodes
SHAPER_REQUESTS = [
    [('shaper.frequency_hz', 0.0)], [('shaper.frequency_hz', 'abc')],
    [('shaper.frequency_hz', math.nan)], [('shaper.damping_ratio', 1.0)],
    [('shaper.vtol', 1.0)], [('shaper.method', 'bogus')], [('shaper.band', [1.2, 1.5])],
    [('shaper.band', [0.5])], [('shaper.amplitudes', [1.0])], [('shaper.frequncy_hz', 1.0)],
    [('~/shaper.method', 'zv')], [('input_queue_depth', 5)], [('enable_stamped_cmd_vel', True)],
    [('use_sim_time', True)], [('max_velocity', [1.0, 2.0])], [('max_velocity', [-1.0])],
    [('publish_rate_hz', 0.5)], [('keep_travel', 1)], [('design_timeout_s', 0.0)],
    [('input_timeout_s', -1.0)], [('shaper.insensitivity', 2.0)],
    [('shaper.negative_amplitude', 1.5)], [('shaper.mode2.method', 'bogus')],
    [('shaper.method', 'um_si'), ('shaper.band', [0.44, 2.3])],
    [('shaper.method', 'ei'), ('shaper.damping_ratio', 0.9)],
    [('shaper.method', 'zvd'), ('shaper.frequency_hz', 1)],
    [('shaper.mode2.method', 'zv'), ('shaper.mode2.frequency_hz', 2.1)],
    [('shaper.mode2.method', 'um_si'), ('shaper.mode2.band', [0.44, 2.3])],
    [('shaper.frequency_hz', 0.5), ('shaper.vtol', 2.0)],
    [('shaper.method', 'sna_si'), ('shaper.negative_amplitude', 0.25),
     ('shaper.insensitivity', 0.5)],
    [('max_velocity', [0.5]), ('keep_travel', False), ('publish_rate_hz', 200.0)],
]
SHAPER_ATOMIC = [[('shaper.frequency_hz', 0.6), ('shaper.vtol', 2.0)],
                 [('shaper.method', 'um_zv'), ('shaper.frequency_hz', 0.6)]]
TUNER_REQUESTS = [
    [('mode', 'bogus')], [('mode', False)], [('retune_threshold', 2.0)],
    [('frequency_range_hz', [2.0, 1.0])], [('frequency_range_hz', [0.1])],
    [('target_node', '/x')], [('max_frequency_std', 0.0)], [('length_offset_m', 'a')],
    [('accel_threshold', math.inf)], [('bridge_joint', 'b')], [('max_retune_rate_hz', 5)],
    [('mode', 'identify'), ('settle_s', 0.5)],
]
CRANE_REQUESTS = [
    [('cable_length_m', 5.0)], [('camera_seed', -2)], [('camera_seed', 1.5)],
    [('real_time_factor', math.nan)], [('rigging_length_m', 0.1)], [('bogus', 1.0)],
    [('camera_rate_hz', 'x')], [('cable_length_m', 1)], [('event_timeout_s', 2.0)],
]
NODES = [  # (module, node name, requests, atomic requests, parameters read after each)
    ('input_shaper_ros.shaper_node', 'input_shaper', SHAPER_REQUESTS, SHAPER_ATOMIC,
     ['shaper.times', 'shaper.amplitudes']),
    ('input_shaper_ros.tuner_node', 'shaper_tuner', TUNER_REQUESTS, [], ['mode']),
    ('crane_sim.crane_node', 'crane_sim', CRANE_REQUESTS, [], ['cable_length_m']),
]
BAD_STARTS = [
    ('input_shaper_ros.shaper_node', ['-p', 'shaper.frequency_hz:=-1.0']),
    ('input_shaper_ros.shaper_node', ['-p', 'shaper.method:=bogus']),
    ('input_shaper_ros.shaper_node', ['-p', 'shaper.band:=[1.2,1.5]']),
    ('input_shaper_ros.shaper_node', ['-p', 'input_queue_depth:=0']),
    ('input_shaper_ros.tuner_node', ['-p', 'mode:=bogus']),
    ('crane_sim.crane_node', ['-p', 'cable_length_m:=9.0']),
    ('crane_sim.camera_node', ['-p', 'image_qos:=bogus']),
]
#: rclpy log lines carry a wall-clock stamp.
_STAMP = re.compile(r'\[\d{9,}\.\d+\]')


def _node_env(checkout):
    return dict(os.environ, PYTHONPATH=os.path.abspath(checkout), PYTHONUNBUFFERED='1',
                ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONDONTWRITEBYTECODE='1')


def _stop(proc):
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def run_nodes(checkout, domain):
    """Send every node request to nodes started from `checkout`; return {key: output}."""
    from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    where = subprocess.run([sys.executable, '-c', 'import crane_sim, input_shaper_ros as p; '
                            'print(p.__file__); print(crane_sim.__file__)'],
                           env=_node_env(checkout), cwd=os.path.abspath(checkout),
                           capture_output=True, text=True, check=True).stdout.split()
    if not all(Path(w).resolve().is_relative_to(Path(checkout).resolve()) for w in where):
        raise RuntimeError(f'{checkout}: the nodes would import {where}, not its own code')
    out = {}
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    client_node = rclpy.create_node('compare_outputs', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(client_node)
    try:
        for module, name, requests, atomic, read in NODES:
            env = _node_env(checkout)
            env['ROS_DOMAIN_ID'] = str(domain)
            # -m puts the working directory first on the path: the checkout's own.
            proc = subprocess.Popen([sys.executable, '-m', module], env=env,
                                    cwd=os.path.abspath(checkout),
                                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
            try:
                clients = {kind: client_node.create_client(srv, f'/{name}/{kind}')
                           for kind, srv in (('set_parameters', SetParameters),
                                             ('set_parameters_atomically',
                                              SetParametersAtomically),
                                             ('get_parameters', GetParameters))}
                for client in clients.values():
                    if not client.wait_for_service(timeout_sec=60.0):
                        raise RuntimeError(f'{checkout}: {name} did not start')

                def call(kind, request):
                    # A request sent just as the service is discovered can be lost
                    # (its reply has no reader yet): asked again, as the same request.
                    for _ in range(3):
                        future = clients[kind].call_async(request)
                        executor.spin_until_future_complete(future, timeout_sec=30.0)
                        if future.done():
                            return future.result()
                        clients[kind].remove_pending_request(future)
                    raise RuntimeError(f'{checkout}: {name} {kind} did not answer')

                def read_back():
                    answer = call('get_parameters', GetParameters.Request(names=read))
                    return [_value(v) for v in answer.values]

                for kind, batch in ([('set_parameters', r) for r in requests]
                                    + [('set_parameters_atomically', r) for r in atomic]):
                    msgs = [Parameter(k, value=v).to_parameter_msg() for k, v in batch]
                    if kind == 'set_parameters':
                        answer = call(kind, SetParameters.Request(parameters=msgs))
                        results = [(r.successful, r.reason) for r in answer.results]
                    else:
                        answer = call(kind, SetParametersAtomically.Request(parameters=msgs))
                        results = [(answer.result.successful, answer.result.reason)]
                    key = f'{name} {kind} ' + ', '.join(f'{k}={v!r}' for k, v in batch)
                    out[key] = {'results': results, 'after': read_back()}
            finally:
                for client in clients.values():
                    client_node.destroy_client(client)
                _stop(proc)
                stderr = proc.stderr.read().decode(errors='replace')
                out[f'{name} stderr at stop'] = _STAMP.sub('[T]', stderr)
    finally:
        executor.shutdown()
        client_node.destroy_node()
        rclpy.shutdown(context=context)
    for module, args in BAD_STARTS:
        env = _node_env(checkout)
        env['ROS_DOMAIN_ID'] = str(domain)
        done = subprocess.run([sys.executable, '-m', module, '--ros-args', *args], env=env,
                              cwd=os.path.abspath(checkout), capture_output=True, text=True,
                              timeout=120)
        out[f'start {module} ' + ' '.join(args)] = {
            'rc': done.returncode, 'stderr': _STAMP.sub('[T]', done.stderr)}
    return out


def _value(msg):
    """Return the Python value of an rcl_interfaces/ParameterValue."""
    from rclpy.parameter import parameter_value_to_python
    value = parameter_value_to_python(msg)
    return list(value) if not isinstance(value, (str, bool, int, float, type(None))) else value


def compare(old, new):
    """Return [(key, old output, new output)] of the cases that differ."""
    keys = list(dict.fromkeys(list(old) + list(new)))
    return [(k, old.get(k), new.get(k)) for k in keys if old.get(k) != new.get(k)]


def show(value):
    """Return `value` as indented JSON."""
    return json.dumps(value, indent=1, sort_keys=True)


def main(argv=None):
    """Compare both checkouts' outputs; return 1 if any differs."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('old_checkout', help='the checkout to compare with')
    parser.add_argument('--new', default=str(ROOT), help='the checkout compared (default: this)')
    parser.add_argument('--no-figures', action='store_true', help='skip the PNG figures')
    parser.add_argument('--no-nodes', action='store_true', help='skip the node requests')
    parser.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', 0)),
                        help='ROS domain of the node cases (default $ROS_DOMAIN_ID)')
    parser.add_argument('--save', metavar='FILE.json', help="write both sides' outputs")
    args = parser.parse_args(argv)
    start = time.monotonic()
    outputs = {}
    for side, checkout in (('old', args.old_checkout), ('new', args.new)):
        outputs[side] = run_cli(checkout, not args.no_figures)
        print(f'{side}: command line done at {time.monotonic() - start:.0f} s', file=sys.stderr)
        if not args.no_nodes:
            outputs[side].update(run_nodes(checkout, args.domain))
            print(f'{side}: nodes done at {time.monotonic() - start:.0f} s', file=sys.stderr)
    if args.save:
        Path(args.save).write_text(show(outputs))
    differ = compare(outputs['old'], outputs['new'])
    for key, old, new in differ:
        print(f'--- {key}\nold: {show(old)}\nnew: {show(new)}\n')
    print(f'{len(differ)} of {len(outputs["new"])} cases differ '
          f'({args.old_checkout} against {args.new}; {time.monotonic() - start:.0f} s)')
    return 1 if differ else 0


if __name__ == '__main__':
    sys.exit(main())
