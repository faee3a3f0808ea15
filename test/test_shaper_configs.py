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
Every config/*.yaml loads into the real node and gives the shaper it names.

Also: the node stops cleanly (exit 0) on SIGINT and SIGTERM. The nodes start
at once, each on its own ROS domain with its own client, so the slow robust
designs overlap.
"""
import signal

from input_shaper_ros.shapers import design_shaper
from node_harness import node_status, ROOT, start_node
import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.ros

CONFIGS = sorted((ROOT / 'config').glob('*.yaml'))
PAPER = {'um_zv', 'um_zvd', 'um_ei', 'um_2hump_ei', 'um_si', 'sna_si_025', 'sna_si_050',
         'sna_si_075'}


SLOW = {'um_si', 'sna_si', 'si'}


def test_the_paper_shapers_have_config_files():
    assert PAPER <= {p.stem for p in CONFIGS}


@pytest.mark.slow          # every config file: 14 nodes at once, robust designs of seconds
def test_each_config_file_loads_into_the_node(shaper_nodes):
    runs = [(path, shaper_nodes.start('--params-file', str(path), domain=k, wait=False,
                                      log=f'{path.stem}.log'))
            for k, path in enumerate(CONFIGS)]
    for path, node in runs:
        client, proc = node.client, node.proc
        params = yaml.safe_load(path.read_text())['input_shaper']['ros__parameters']
        design = dict(params['shaper'])
        mode2 = design.pop('mode2', None)            # a second factor, convolved
        client.spin_until(lambda: (client.active and node_status(client))
                          or proc.poll() is not None, f'{path.name}: the active shaper',
                          120.0)
        assert proc.poll() is None, node.log.read_text()
        msg = client.active[-1]
        n = msg.layout.dim[1].size
        assert [d.label for d in msg.layout.dim] == ['row', 'impulse']
        assert msg.layout.dim[0].size == 2 and len(msg.data) == 2 * n
        times, amps = np.array(msg.data[:n]), np.array(msg.data[n:])
        # The node designed what the file asks for ...
        got = node_status(client)
        assert got['method'] == design['method'], path.name
        for key in ('frequency_hz', 'damping_ratio', 'vtol', 'insensitivity',
                    'negative_amplitude'):
            if key in design:
                assert float(got[key]) == design[key], (path.name, key)
        # ... and its active shaper is that design.
        if mode2 is not None:
            # Two modes: the product of the two designs (SNA-SI from its
            # warm-start table: fast enough to design here again).
            assert got['mode2_method'] == mode2['method'], path.name
            assert float(got['mode2_frequency_hz']) == mode2['frequency_hz'], path.name
            expected = design_shaper(**design).convolve(design_shaper(**mode2))
            assert n == len(expected.times) and expected.method.count('*') == 1
            np.testing.assert_allclose(times, expected.times, rtol=0, atol=1e-9)
            np.testing.assert_allclose(amps, expected.amplitudes, rtol=0, atol=1e-9)
        elif design['method'] in SLOW:
            # Optimisations of seconds: check what the method specifies
            # rather than design it a second time here.
            assert times[0] == 0.0 and abs(amps.sum() - 1.0) < 1e-9
            negative = -1.0 if design['method'] == 'um_si' else -design['negative_amplitude']
            np.testing.assert_allclose(amps[amps < 0], negative, atol=1e-6)
        else:
            expected = design_shaper(**design)
            assert n == len(expected.times), path.name
            np.testing.assert_allclose(times, expected.times, rtol=0, atol=1e-9)
            np.testing.assert_allclose(amps, expected.amplitudes, rtol=0, atol=1e-9)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_node_exits_zero_on_sigint_and_sigterm(wall_node, sig):
    _, proc, log = wall_node
    proc.send_signal(sig)
    assert proc.wait(20) == 0, log.read_text()
    assert 'Traceback' not in log.read_text(), log.read_text()


def test_a_config_that_cannot_be_designed_fails_fast_with_a_reason(tmp_path):
    proc = start_node('-p', 'shaper.method:=no_such_shaper', log=tmp_path / 'node.log')
    rc = proc.wait(60)
    log = (tmp_path / 'node.log').read_text()
    assert rc == 2 and 'unknown method' in log and 'Traceback' not in log, log


@pytest.mark.slow
def test_start_values_follow_the_rules_of_a_set(shaper_nodes, tmp_path):
    """An int for a float is taken; a value the design refuses stops the node with one line."""
    client = shaper_nodes.start('-p', 'shaper.frequency_hz:=1', '-p', 'shaper.method:=zvd',
                                log='ok.log').client
    assert client.get_parameter('shaper.frequency_hz') == 1.0
    n = client.active[-1].layout.dim[1].size
    np.testing.assert_allclose(client.active[-1].data[:n], design_shaper('zvd', 1.0).times,
                               atol=1e-12)
    for args, words in ((['-p', 'shaper.vtol:=1.0'], 'shaper.vtol must be in [0.0001, 1)'),
                        (['-p', 'shaper.band:=[1.2, 0.8]'], 'shaper.band'),
                        (['-p', 'publish_rate_hz:=fast'], 'publish_rate_hz')):
        proc = start_node(*args, log=tmp_path / 'bad.log')
        rc = proc.wait(60)
        log = (tmp_path / 'bad.log').read_text()
        assert rc == 2 and words in log and 'Traceback' not in log, log
        assert len(log.strip().splitlines()) == 1, log
