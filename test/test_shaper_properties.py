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

"""Property-based checks (hypothesis) over the design space."""
from hypothesis import given, HealthCheck, settings, strategies as st
from input_shaper_ros.shapers import design_shaper
import numpy as np
import pytest
from shaper_checks import violations
from suite_size import size

frequency = st.floats(0.2, 5.0)
damping = st.floats(0.0, 0.2)
vtol = st.floats(0.02, 0.1)
width = st.floats(0.1, 0.7)
negative = st.floats(0.0, 1.0)
PROFILE = settings(max_examples=size(25, 10), deadline=None, derandomize=True,
                   suppress_health_check=[HealthCheck.too_slow])


@PROFILE
@given(method=st.sampled_from(['zv', 'zvd', 'zvdd', 'ei', '2hump_ei', '3hump_ei', 'um_zv',
                               'um_zvd', 'um_ei', 'um_2hump_ei', 'um_3hump_ei']),
       f=frequency, z=damping, v=vtol)
def test_fixed_structure_families(method, f, z, v):
    s = design_shaper(method, f, damping_ratio=z, vtol=v)
    assert violations(s, method, f, z, v) == []


@PROFILE
@given(method=st.sampled_from(['sna_zv', 'sna_zvd']), f=frequency, z=damping, a=negative)
def test_sna_zero_vibration(method, f, z, a):
    s = design_shaper(method, f, damping_ratio=z, negative_amplitude=a)
    assert violations(s, method, f, z, a_max=a) == []


@pytest.mark.slow
@PROFILE
@given(f=frequency, z=damping, v=vtol, w=width, a=negative)
def test_sna_si_holds_its_band(f, z, v, w, a):
    s = design_shaper('sna_si', f, damping_ratio=z, vtol=v, insensitivity=w,
                      negative_amplitude=a)
    method = 'si' if a == 0 else 'um_si' if a == 1 else 'sna_si'
    assert violations(s, method, f, z, v, (1 - w / 2, 1 + w / 2), a) == []


@pytest.mark.slow
@PROFILE
@given(f=frequency, v=vtol, low=st.floats(0.6, 0.95), high=st.floats(1.05, 1.5),
       a=st.sampled_from([0.0, 0.5, 1.0]))
def test_unsymmetric_bands(f, v, low, high, a):
    s = design_shaper('sna_si', f, vtol=v, band=(low, high), negative_amplitude=a)
    method = 'si' if a == 0 else 'um_si' if a == 1 else 'sna_si'
    assert violations(s, method, f, 0.0, v, (low, high), a) == []


@PROFILE
@given(f=frequency, scale=st.floats(0.1, 10.0))
def test_frequency_only_scales_time(f, scale):
    a = design_shaper('um_si', f, insensitivity=0.4)
    b = design_shaper('um_si', f * scale, insensitivity=0.4)
    np.testing.assert_allclose(b.times * scale, a.times, rtol=1e-10, atol=1e-12)
