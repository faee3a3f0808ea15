"""Retuning mid-move keeps the travel: CommandStream's smooth corrections."""
from hypothesis import given, settings, strategies as st
import numpy as np

from input_shaper_ros.command_stream import CommandStream
from input_shaper_ros.shapers import design_shaper

DT = 1e-4
SHAPERS = ['zv', 'zvd', 'ei', 'um_zv', 'um_ei', 'sna_zv', 'um_2hump_ei']


def run(first, second, switch_at, stop_at, speed=0.3, end=8.0):
    """Velocity step at 0.1 s, retune at switch_at, stop at stop_at; sampled outputs."""
    stream = CommandStream(design_shaper(first, 0.74), 1)
    t = np.arange(0.0, end, DT)
    out = np.empty_like(t)
    switched = stopped = False
    stream.input(0.0, [0.0])
    jump = 0.0
    for k, tk in enumerate(t):
        if not switched and tk >= switch_at:
            before = stream._out(tk)[0]
            stream.set_shaper(design_shaper(second, 0.74))
            jump = abs(stream._out(tk)[0] - before)
            switched = True
        if tk >= 0.1 and stream.shaper.held[0] == 0.0 and not stopped:
            stream.input(tk, [speed])
        if not stopped and tk >= stop_at:
            stream.input(tk, [0.0])
            stopped = True
        out[k] = stream._out(tk)[0]
    unshaped = speed * (stop_at - 0.1)
    return out, unshaped, jump, stream


@settings(max_examples=20, deadline=None, derandomize=True)
@given(first=st.sampled_from(SHAPERS), second=st.sampled_from(SHAPERS),
       switch=st.floats(0.1, 2.5), stop=st.floats(2.6, 4.0))
def test_retune_mid_move_keeps_travel_final_value_and_continuity(first, second, switch, stop):
    out, unshaped, jump, stream = run(first, second, switch, stop)
    travel = out.sum() * DT
    assert abs(travel - unshaped) < 2e-3 * unshaped + 1e-4   # sampling error of the rule
    assert abs(out[-1]) < 1e-12                                # the final setpoint
    assert jump < 1e-12                                        # no jump at the switch
    assert stream.travel.settled()


def test_the_correction_restores_a_travel_the_delays_would_change():
    out, unshaped, _, stream = run('zv', 'um_zv', 1.0, 3.0)
    zv, um = design_shaper('zv', 0.74), design_shaper('um_zv', 0.74)
    lag = 0.3 * (zv.amplitudes @ zv.times - um.amplitudes @ um.times)
    assert abs(lag) > 0.01                   # the case is a real test of the correction
    assert abs(out.sum() * DT - unshaped) < 2e-3 * unshaped
