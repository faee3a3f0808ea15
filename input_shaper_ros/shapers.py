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
Input shaper design: the library's public façade and entry point.

    from input_shaper_ros.shapers import design_shaper
    shaper = design_shaper('zvd', frequency_hz=0.74)

``design_shaper`` (keyword arguments) and ``design`` (a
:class:`DesignRequest`) validate the request, look the method up in the
registry (:mod:`input_shaper_ros.shaper_registry`: closed forms from
:mod:`input_shaper_ros.closed_forms`, the rest from
:mod:`input_shaper_ros.robust_designs`) and return a :class:`Shaper`. A bad
request raises :class:`ShaperDesignError` with a one-line reason. The types,
defaults and ranges are defined in :mod:`input_shaper_ros.design_types`
and re-exported here.
"""
import numpy as np

from .design_types import (canonical_method, DAMPING_RATIO_MAX, DEFAULT_DAMPING_RATIO,
                           DEFAULT_FREQUENCY_HZ, DEFAULT_INSENSITIVITY, DEFAULT_METHOD,
                           DEFAULT_NEGATIVE_AMPLITUDE, DEFAULT_VTOL, DesignRequest,
                           FREQUENCY_RANGE_HZ, METHODS, Shaper, ShaperDesignError, VTOL_RANGE)
from .shaper_registry import REGISTRY

__all__ = ['Shaper', 'ShaperDesignError', 'DesignRequest', 'design_shaper', 'design',
           'canonical_method', 'METHODS', 'REGISTRY', 'DEFAULT_METHOD', 'DEFAULT_FREQUENCY_HZ',
           'DEFAULT_DAMPING_RATIO', 'DEFAULT_VTOL', 'DEFAULT_NEGATIVE_AMPLITUDE',
           'DEFAULT_INSENSITIVITY', 'FREQUENCY_RANGE_HZ', 'DAMPING_RATIO_MAX', 'VTOL_RANGE']


def design_shaper(method=DEFAULT_METHOD, frequency_hz=DEFAULT_FREQUENCY_HZ,
                  damping_ratio=DEFAULT_DAMPING_RATIO, vtol=DEFAULT_VTOL, insensitivity=None,
                  band=None, negative_amplitude=DEFAULT_NEGATIVE_AMPLITUDE):
    """
    Design an input shaper.

    Parameters
    ----------
    method : str
        One of :data:`METHODS` (case-insensitive, '-' and '_' equal).
    frequency_hz : float
        Modeled natural frequency, Hz, in :data:`FREQUENCY_RANGE_HZ`.
    damping_ratio : float
        Modeled damping ratio, 0 <= z <= :data:`DAMPING_RATIO_MAX`.
    vtol : float
        Tolerable vibration as a fraction (EI and SI methods), in :data:`VTOL_RANGE`.
    insensitivity : float, optional
        I(vtol) for the SI methods: V <= vtol over normalized frequencies
        [1 - I/2, 1 + I/2]. Default :data:`DEFAULT_INSENSITIVITY`.
    band : (float, float), optional
        Unsymmetric [low, high] normalized band; overrides `insensitivity`.
    negative_amplitude : float
        A_max of the SNA methods, eq. (5), in [0, 1]; below 1e-9 the SNA
        methods return the positive shaper (SNA-SI(0) is SI).

    Returns
    -------
    Shaper

    Raises
    ------
    ShaperDesignError
        The request is malformed or cannot be designed; one-line reason.

    """
    req = DesignRequest(method, frequency_hz, damping_ratio, vtol, insensitivity, band,
                        negative_amplitude)
    return design(req)


def design(req):
    """Design from a validated :class:`DesignRequest`."""
    amplitudes, times = REGISTRY[req.method].design(req)
    return Shaper(np.asarray(amplitudes, dtype=float), np.asarray(times, dtype=float),
                  req.method, req.frequency_hz, req.damping_ratio)
