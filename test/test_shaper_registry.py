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

"""The method registry: one row per method, and each row tells the truth about its method."""
from input_shaper_ros.design_types import DesignRequest, METHODS
from input_shaper_ros.shaper_registry import is_closed_form, REGISTRY
from input_shaper_ros.shapers import design
import numpy as np
import pytest

#: A value for each request parameter other than the default's.
OTHER = {'frequency_hz': 1.3, 'damping_ratio': 0.05, 'vtol': 0.08, 'insensitivity': 0.6,
         'band': (0.8, 1.3), 'negative_amplitude': 0.3}


def test_every_method_has_exactly_one_row_in_methods_order():
    assert tuple(REGISTRY) == METHODS
    assert all(REGISTRY[name].name == name for name in METHODS)


@pytest.mark.parametrize('method', METHODS)
def test_a_parameter_a_method_does_not_read_leaves_its_design_alone(method):
    row = REGISTRY[method]
    base = design(DesignRequest(method))
    for name, value in OTHER.items():
        changed = design(DesignRequest(method, **{name: value}))
        same = (changed.amplitudes.shape == base.amplitudes.shape
                and np.array_equal(changed.amplitudes, base.amplitudes)
                and np.array_equal(changed.times, base.times))
        # a parameter the row lists changes the design; one it does not list cannot
        assert same != (name in row.parameters), (method, name)


@pytest.mark.parametrize('method', METHODS)
def test_the_family_column_matches_the_designs_amplitudes(method):
    a = design(DesignRequest(method, negative_amplitude=0.3)).amplitudes
    family = REGISTRY[method].family
    if family == 'positive':
        assert np.all(a > 0)
    elif family == 'um':
        np.testing.assert_array_equal(a, (-1.0) ** np.arange(len(a)))
    else:
        np.testing.assert_allclose(a[1::2], -0.3, atol=1e-12)


def test_closed_forms_as_the_registry_says():
    assert [m for m in METHODS if REGISTRY[m].closed_form == 'always'] == \
        [m for m in ('zv', 'mzv', 'zvd', 'zvdd') if m in METHODS]
    for method in METHODS:
        row = REGISTRY[method]
        undamped, damped = DesignRequest(method), DesignRequest(method, damping_ratio=0.1)
        assert is_closed_form(undamped) == (row.closed_form in ('always', 'undamped'))
        assert is_closed_form(damped) == (row.closed_form == 'always')
