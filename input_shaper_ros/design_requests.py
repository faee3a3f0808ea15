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
What the shaper node asks the designer for: one or two factors (no ROS).

A :class:`ShaperRequest` is the active shaper's design, the first factor's
:class:`~input_shaper_ros.shapers.DesignRequest` times an optional second
one; :func:`is_cheap` tells the design worker which requests it designs
inline (closed forms) and which it hands to its process.
"""
from dataclasses import dataclass

from .shaper_registry import is_closed_form
from .shapers import DesignRequest

__all__ = ['ShaperRequest', 'is_cheap', 'MODE2']

#: Parameter prefix of the second factor; it names that factor in reasons.
MODE2 = 'shaper.mode2.'


@dataclass(frozen=True)
class ShaperRequest:
    """
    The active shaper's design: ``shaper.*``, times ``shaper.mode2.*`` if set.

    The shaper is the first factor's design convolved with the second's
    (:meth:`~input_shaper_ros.shapers.Shaper.convolve`); each factor is
    designed and named on its own (:func:`~input_shaper_ros.design_worker.design_product`).
    """

    first: DesignRequest
    second: DesignRequest = None

    @property
    def factors(self):
        """``[(parameter names, DesignRequest)]``, e.g. ``('shaper.mode2.*', ...)``."""
        out = [('shaper.*', self.first)]
        return out + ([(MODE2 + '*', self.second)] if self.second is not None else [])

    @property
    def method(self):
        """Return the methods of the factors, ``'sna_si*zv'`` for two."""
        return '*'.join(r.method for _, r in self.factors)


def is_cheap(request):
    """
    Return True if `request` (a DesignRequest, or each factor of a ShaperRequest) is closed-form.

    Closed forms are designed in microseconds; the registry says which.
    """
    if isinstance(request, ShaperRequest):
        return all(is_cheap(r) for _, r in request.factors)
    return is_closed_form(request)
