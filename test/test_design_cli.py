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

"""`shaper-design` as a user runs it: a real process, its JSON and its errors."""
import json
import subprocess
import sys

import numpy as np
import pytest


def run(*args):
    return subprocess.run([sys.executable, '-m', 'input_shaper_ros.design_cli', *args],
                          capture_output=True, text=True, timeout=120)


def test_json_contract():
    out = run('sna_si', '--insensitivity', '0.5', '--negative-amplitude', '0.25', '--json')
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout)
    for key in ('method', 'frequency_hz', 'damping_ratio', 'vtol', 'amplitudes', 'times',
                'duration_s', 'duration_periods', 'insensitivity', 'efficiency',
                'high_mode_excitation'):
        assert key in info
    assert info['method'] == 'sna_si' and info['frequency_hz'] == 0.74
    assert info['times'][0] == 0.0
    assert abs(sum(info['amplitudes']) - 1) < 1e-9
    assert info['insensitivity'] >= 0.5 - 1e-6
    assert info['duration_periods'] == pytest.approx(info['duration_s'] * 0.74)
    assert info['efficiency'] == pytest.approx(info['insensitivity'] / info['duration_periods'])


def test_readable_table_by_default():
    out = run('um-zv', '--frequency-hz', '1.0')
    assert out.returncode == 0
    assert 'um_zv shaper for 1 Hz' in out.stdout and '0.333333' in out.stdout


@pytest.mark.parametrize('args,fragment', [
    (['nope'], "unknown method 'nope'"),
    (['zv', '--frequency-hz', '-2'], 'frequency_hz must be > 0'),
    (['zv', '--damping-ratio', '1'], 'damping_ratio must be in [0, 1)'),
    (['ei', '--damping-ratio', '0.9'], 'no solution at damping ratio 0.9 (vtol 0.05)'),
    (['ei', '--vtol', '0'], 'vtol must be in (0, 1)'),
    (['sna_si', '--negative-amplitude', '-0.5'], 'negative_amplitude must be in [0, 1]'),
    (['um_si', '--band', '1.2', '1.3'], 'band must be'),
    (['um_si', '--band', '0.05', '1.95'], 'no unity-magnitude shaper'),
    (['zv', '--frequency-hz', 'fast'], "invalid float value: 'fast'"),
])
def test_bad_requests_exit_nonzero_with_one_line(args, fragment):
    out = run(*args)
    assert out.returncode != 0
    assert out.stdout == ''
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], out.stderr
    assert 'Traceback' not in out.stderr


def test_plot_writes_a_png(tmp_path):
    path = tmp_path / 'zvd.png'
    out = run('zvd', '--plot', str(path))
    assert out.returncode == 0, out.stderr
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_a_spec_product_prints_the_convolution_and_its_metrics_at_the_first_mode():
    from input_shaper_ros.shapers import design_shaper
    res = run('sna_si:negative_amplitude=0.25,insensitivity=0.5*zv:frequency_hz=2.1', '--json')
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    product = design_shaper('sna_si', 0.74, negative_amplitude=0.25, insensitivity=0.5) \
        .convolve(design_shaper('zv', 2.1))
    np.testing.assert_allclose(out['amplitudes'], product.amplitudes, atol=1e-12)
    np.testing.assert_allclose(out['times'], product.times, atol=1e-12)
    assert out['method'] == 'sna_si*zv' and out['frequency_hz'] == 0.74
    # The second factor costs duration, and the metrics are the first mode's.
    assert out['duration_periods'] > 1.134 and out['insensitivity'] >= 0.5 - 1e-6


@pytest.mark.parametrize('spec, words', [('zv*', 'empty factor'), ('zv*zv*zv', 'two'),
                                         ('zv*nope', 'unknown method'),
                                         ('zv:frequency_hz=-1*zv', 'frequency')])
def test_a_bad_spec_is_one_line_and_exit_2(spec, words):
    res = run(spec)
    assert res.returncode == 2 and res.stdout == ''
    assert res.stderr.count('\n') == 1 and words in res.stderr, res.stderr
