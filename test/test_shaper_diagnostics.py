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

"""The shaper node's report, design queue and settings, without ROS."""
import asyncio
import concurrent.futures
import math

from input_shaper_ros.command_stream import CommandStream, JointCommandStream
from input_shaper_ros.design_queue import DesignQueue
from input_shaper_ros.shaper_diagnostics import (describe, diagnostics, Snapshot, stream_state,
                                                 travel_debt)
from input_shaper_ros.shaper_params import node_settings, PARAMETERS, shaper_request
from input_shaper_ros.shapers import design_shaper, ShaperDesignError
import pytest

ZV, ZVD = design_shaper('zv', 0.74), design_shaper('zvd', 0.74)
STATS = {'cmd_vel_rejected': 1, 'joint_command_rejected': 2, 'clamped': 3,
         'designs_accepted': 4, 'designs_refused': 5}
SHAPER_KEYS = ['method', 'frequency_hz', 'damping_ratio', 'vtol', 'insensitivity', 'band',
               'negative_amplitude', 'mode2_method', 'impulses', 'duration_s', 'amplitudes',
               'times', 'designs_accepted', 'active_since', 'designs_refused',
               'last_design_error', 'designing', 'design_worker_pid', 'design_worker_restarts',
               'enabled']
INPUT_KEYS = ['cmd_vel', 'joint_command', 'cmd_vel_rejected', 'joint_command_rejected',
              'velocity_clamped', 'last_fault', 'input_timeout_s', 'publish_rate_hz',
              'travel_debt_cmd_vel', 'travel_debt_joint_command', 'joint_trajectory_rejected',
              'commands_rejected']


def snapshot(**changes):
    fields = {'shaper': ZV, 'request': shaper_request({}), 'active_since_ns': 12 * 10 ** 9 + 5,
              'stats': STATS, 'states': ('idle', 'idle'), 'debts': ([0.0] * 6, []),
              'fault': '', 'design_error': '', 'designing': '', 'worker_pid': 42,
              'worker_restarts': 0, 'input_timeout_s': 0.5, 'publish_rate_hz': 100.0}
    fields.update(changes)
    return Snapshot(**fields)


def test_the_report_has_the_keys_and_texts_of_the_node():
    shaper, inputs = diagnostics(snapshot())
    assert (shaper.name, shaper.warn, shaper.message) == ('shaper', False, describe(ZV))
    assert [k for k, _ in shaper.values] == SHAPER_KEYS
    values = dict(shaper.values)
    assert values['method'] == 'zv' and values['frequency_hz'] == '0.74'
    assert values['insensitivity'] == 'None' and values['mode2_method'] == 'none'
    assert values['active_since'] == '12.000000005' and values['designs_accepted'] == '4'
    assert values['amplitudes'] == '[0.5, 0.5]' and values['design_worker_pid'] == '42'
    assert (inputs.name, inputs.warn, inputs.message) == ('inputs', False, 'ok')
    assert [k for k, _ in inputs.values] == INPUT_KEYS
    values = dict(inputs.values)
    assert values['velocity_clamped'] == '3' and values['publish_rate_hz'] == '100.0'
    assert values['travel_debt_cmd_vel'] == '[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]'
    assert values['travel_debt_joint_command'] == '[]'


def test_the_bypass_and_the_trajectory_report_are_shown():
    shaper, _ = diagnostics(snapshot(enabled=False))
    assert shaper.message == 'bypass: the identity shaper (enabled false)' and not shaper.warn
    assert dict(shaper.values)['enabled'] == 'False'
    statuses = diagnostics(snapshot(trajectory=[('trajectory_max_deviation', [0.25, 0.5])]))
    assert [s.name for s in statuses] == ['shaper', 'inputs', 'trajectory']
    assert statuses[2].values == [('trajectory_max_deviation', '[0.25, 0.5]')]


def test_faults_and_design_errors_warn_and_two_modes_are_shown():
    two = shaper_request({'shaper.mode2.method': 'zvd', 'shaper.mode2.frequency_hz': 2.0})
    shaper, inputs = diagnostics(snapshot(request=two, design_error='refused: x',
                                          fault='cmd_vel: NaN', designing='um_zv'))
    assert shaper.warn and shaper.message == 'refused: x'
    values = dict(shaper.values)
    assert values['mode2_method'] == 'zvd' and values['mode2_frequency_hz'] == '2.0'
    assert values['designing'] == 'um_zv'
    assert inputs.warn and inputs.message == 'cmd_vel: NaN'


def test_the_debt_is_read_from_the_streams_travel_keeper_per_channel():
    twist, joints = CommandStream(ZV, 6), JointCommandStream(ZV)
    assert stream_state(twist) == stream_state(joints.stream) == 'idle'
    assert travel_debt(twist) == [0.0] * 6 and travel_debt(joints.stream) == []
    twist.input(0.0, [0.4, 0, 0, 0, 0, 0])
    twist.tick(0.3, 0.0)
    twist.set_shaper(ZVD, keep_travel=True)     # a longer shaper while moving
    twist.travel.debt[1] = -0.25                # whatever the keeper owes, channel by channel
    debt = travel_debt(twist)
    assert debt == [float(v) for v in twist.travel.debt] and debt[1] == -0.25
    assert all(type(v) is float for v in debt)
    text = dict(diagnostics(snapshot(debts=(debt, [])))[1].values)['travel_debt_cmd_vel']
    assert text == '[' + ', '.join(repr(v) for v in debt) + ']'
    joints.input(0.0, ['a', 'b'], [0.0, 0.0], [0.1, 0.2])
    assert travel_debt(joints.stream) == [0.0, 0.0, 0.0, 0.0]    # positions and velocities


def test_settings_come_from_parameter_values_in_one_path():
    start = node_settings(PARAMETERS.defaults())
    assert start.publish_rate_hz == 100.0 and start.input_timeout_s == 0.5
    assert start.velocity_limits == (math.inf,) * 6 and start.joint_velocity_limit == math.inf
    assert start.keep_travel and start.design_timeout_s == 30.0
    new = node_settings({'max_velocity': [2.0], 'max_joint_velocity': 0.5, 'keep_travel': False,
                         'shaper.method': 'zvd'}, start)
    assert new.velocity_limits == (2.0,) * 6 and new.joint_velocity_limit == 0.5
    assert not new.keep_travel and new.publish_rate_hz == start.publish_rate_hz
    assert node_settings({}, new) == new
    with pytest.raises(TypeError):
        node_settings({'publish_rate_hz': 50.0})     # a start needs every setting


class FakeWorker:
    """Designs at once, or fails with the reason."""

    def __init__(self):
        self.designed = []

    def submit(self, request, timeout):
        future = concurrent.futures.Future()
        self.designed.append(request.method)
        if request.method == 'bad':
            future.set_exception(ShaperDesignError('no solution'))
        else:
            future.set_result(ZVD)
        return future


def test_the_queue_designs_one_at_a_time_and_supersedes_the_older_waiting_sets():
    class Req:
        def __init__(self, method):
            self.method = method

    async def run():
        loop = asyncio.get_running_loop()
        seen = []
        queue = DesignQueue(FakeWorker(), loop.create_future, lambda: seen.append(queue.designing))
        assert await queue.turn()                   # free: at once
        waiting = [asyncio.ensure_future(queue.turn()) for _ in range(3)]
        await asyncio.sleep(0)
        assert not any(w.done() for w in waiting)
        assert await queue.design(Req('zvd'), 1.0) is ZVD
        assert seen == ['zvd', ''] and queue.designing == ''
        queue.release()
        assert [await w for w in waiting] == [False, False, True]   # the newest goes on
        with pytest.raises(ShaperDesignError, match='no solution'):
            await queue.design(Req('bad'), 1.0)
        queue.release()
        assert await queue.turn()                   # free again
        queue.release()

    asyncio.run(run())
