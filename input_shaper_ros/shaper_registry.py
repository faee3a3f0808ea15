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
The registry of shaper methods: one row each, in the spirit of Klipper's ``INPUT_SHAPERS``.

Each :class:`ShaperMethod` row names the method, its designer (a function of
a validated :class:`~input_shaper_ros.design_types.DesignRequest` returning
``(amplitudes, times)`` in seconds), its amplitude family, when it has a
closed form, and which request parameters it reads. The façade
:mod:`input_shaper_ros.shapers` designs through :data:`REGISTRY`; the node
asks :func:`is_closed_form` whether a request can be designed in its own
thread. Every caller of a designer is in this file.
"""
from dataclasses import dataclass

from . import closed_forms, robust_designs
from .design_types import METHODS

__all__ = ['ShaperMethod', 'REGISTRY', 'is_closed_form']

#: Parameters every method reads.
_MODE = ('frequency_hz', 'damping_ratio')
_EI = _MODE + ('vtol',)
_SI = _MODE + ('vtol', 'insensitivity', 'band')
_SNA = ('negative_amplitude',)


@dataclass(frozen=True)
class ShaperMethod:
    """
    One method: name, designer, amplitude family, closed form, parameters read.

    ``closed_form`` is 'always', 'undamped' (closed form at zero damping,
    solved otherwise) or 'never' (a numerical design, up to seconds).
    """

    name: str
    design: object
    family: str
    closed_form: str
    parameters: tuple

    def is_closed_form(self, request):
        """Return True if `request` is designed by a closed form (microseconds)."""
        return self.closed_form == 'always' or (
            self.closed_form == 'undamped' and request.damping_ratio == 0.0)


def _ei(humps):
    """Return the positive EI designer: closed form undamped, hump equations damped."""
    def design(req):
        if req.damping_ratio == 0.0:
            return closed_forms.ei_undamped(humps, req.frequency_hz, req.vtol)
        return robust_designs.ei_family(humps, True, req)
    return design


def _um_ei(humps):
    def design(req):
        return robust_designs.ei_family(humps, False, req)
    return design


_ROWS = (
    ShaperMethod('zv', lambda req: closed_forms.zv(req.frequency_hz, req.damping_ratio),
                 'positive', 'always', _MODE),
    ShaperMethod('mzv', lambda req: closed_forms.mzv(req.frequency_hz, req.damping_ratio),
                 'positive', 'always', _MODE),
    ShaperMethod('zvd', lambda req: closed_forms.zvd(req.frequency_hz, req.damping_ratio),
                 'positive', 'always', _MODE),
    ShaperMethod('zvdd', lambda req: closed_forms.zvdd(req.frequency_hz, req.damping_ratio),
                 'positive', 'always', _MODE),
    ShaperMethod('ei', _ei(1), 'positive', 'undamped', _EI),
    ShaperMethod('2hump_ei', _ei(2), 'positive', 'undamped', _EI),
    ShaperMethod('3hump_ei', _ei(3), 'positive', 'undamped', _EI),
    ShaperMethod('si', robust_designs.si, 'positive', 'never', _SI),
    ShaperMethod('um_zv', robust_designs.um_zv, 'um', 'undamped', _MODE),
    ShaperMethod('um_zvd', robust_designs.um_zvd, 'um', 'never', _MODE),
    ShaperMethod('um_ei', _um_ei(1), 'um', 'never', _EI),
    ShaperMethod('um_2hump_ei', _um_ei(2), 'um', 'never', _EI),
    ShaperMethod('um_3hump_ei', _um_ei(3), 'um', 'never', _EI),
    ShaperMethod('um_si', robust_designs.um_si, 'um', 'never', _SI),
    # SNA-ZV's closed form needs A_max > 0; is_closed_form errs on 'never' for it
    ShaperMethod('sna_zv', robust_designs.sna_zv, 'sna', 'never', _MODE + _SNA),
    ShaperMethod('sna_zvd', robust_designs.sna_zvd, 'sna', 'never', _MODE + _SNA),
    ShaperMethod('sna_si', robust_designs.sna_si, 'sna', 'never', _SI + _SNA),
)

#: Method name -> :class:`ShaperMethod`, in :data:`~input_shaper_ros.design_types.METHODS` order.
REGISTRY = {row.name: row for row in sorted(_ROWS, key=lambda row: METHODS.index(row.name))}
if tuple(REGISTRY) != METHODS or len(_ROWS) != len(METHODS):
    raise ImportError('shaper registry and METHODS disagree: '
                      f'{sorted(set(METHODS) ^ {row.name for row in _ROWS})}')


def is_closed_form(request):
    """Return True if `request` (a validated DesignRequest) has a closed form: microseconds."""
    return REGISTRY[request.method].is_closed_form(request)
