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
Shaper specs as users type them: ``method[:key=value,...]`` and ``SPEC*SPEC``.

One grammar for every command that names a shaper (``shaper-design``,
``crane-experiment``, ``crane-demo``) and the shaper node's parameters that a
spec stands for. A convolution ``SPEC*SPEC`` is a two-mode shaper: the
product of its factors (:meth:`Shaper.convolve`), which the shaper node
takes as ``shaper.*`` and ``shaper.mode2.*``.
"""
from dataclasses import dataclass

from .design_worker import design_product
from .shaper_params import MODE2, shaper_request
from .shapers import (DEFAULT_DAMPING_RATIO, DEFAULT_FREQUENCY_HZ, DEFAULT_NEGATIVE_AMPLITUDE,
                      DEFAULT_VTOL, design_shaper, ShaperDesignError)

__all__ = ['SpecError', 'ShaperSpec', 'is_spec', 'parse_spec', 'planned_shaper', 'MODE2_PREFIX']

#: Prefix of the shaper node's parameters for the second factor of a two-mode shaper.
MODE2_PREFIX = MODE2

_SPEC_KEYS = {'frequency_hz': float, 'damping_ratio': float, 'vtol': float,
              'insensitivity': float, 'negative_amplitude': float, 'band': None}


class SpecError(ShaperDesignError):
    """A spec that cannot be read or designed (one line)."""


def is_spec(text):
    """Return True if `text` is more than a method name: ``method:...`` or ``SPEC*SPEC``."""
    return isinstance(text, str) and (':' in text or '*' in text)


@dataclass(frozen=True)
class ShaperSpec:
    """
    A shaper as given on the command line, and its design.

    A convolution ``SPEC*SPEC`` (a two-mode shaper) has its two single
    specs in `factors`; `method` is then ``'first*second'``, `params` the
    first factor's and `shaper` the product (:meth:`Shaper.convolve`).
    """

    text: str
    method: str
    params: dict
    shaper: object
    factors: tuple = ()

    def node_parameters(self):
        """
        ``shaper.*`` parameters for the shaper node (defaults for the rest).

        A two-mode shaper's second factor goes in the same names under
        :data:`MODE2_PREFIX` (``shaper.mode2.method``, ``shaper.mode2.frequency_hz``, ...).
        """
        if self.factors:
            first, second = self.factors
            p = first.node_parameters()
            p.update({MODE2_PREFIX + k[len('shaper.'):]: v
                      for k, v in second.node_parameters().items()})
            return p
        # Every design parameter is sent, so nothing is left over from the last spec
        # (insensitivity 0 = the method's own, as in the node).
        p = {'shaper.method': self.method,
             'shaper.frequency_hz': float(self.params.get('frequency_hz', DEFAULT_FREQUENCY_HZ)),
             'shaper.damping_ratio': float(self.params.get('damping_ratio',
                                                           DEFAULT_DAMPING_RATIO)),
             'shaper.vtol': float(self.params.get('vtol', DEFAULT_VTOL)),
             'shaper.negative_amplitude': float(self.params.get('negative_amplitude',
                                                                DEFAULT_NEGATIVE_AMPLITUDE))}
        p['shaper.insensitivity'] = float(self.params.get('insensitivity', 0.0))
        # An empty band means none (insensitivity applies).
        p['shaper.band'] = [float(b) for b in self.params.get('band', ())]
        return p


def parse_spec(text):
    """
    Parse ``method[:key=value,...]`` or ``SPEC*SPEC`` and design it.

    Each factor is designed at 0.74 Hz with zero damping unless it says
    otherwise; ``band`` takes two values separated by ``/``:
    ``si:band=0.7/1.4``. ``SPEC*SPEC`` is the two factors' convolution, a
    shaper for two modes: ``sna_si:negative_amplitude=0.25*zv:frequency_hz=2.1``.
    Raises :class:`SpecError` with a one-line reason.
    """
    if not isinstance(text, str) or not text.strip():
        raise SpecError('empty shaper spec')
    parts = text.strip().split('*')
    if len(parts) == 1:
        return _parse_single(parts[0], text)
    if len(parts) > 2:
        raise SpecError(f"shaper spec '{text}' has {len(parts)} factors; "
                        f'a convolution takes two (SPEC*SPEC)')
    factors = tuple(_parse_single(part, text) for part in parts)
    return ShaperSpec(text.strip(), f'{factors[0].method}*{factors[1].method}',
                      factors[0].params, factors[0].shaper.convolve(factors[1].shaper),
                      factors)


def planned_shaper(node_parameters):
    """
    Return the shaper the node designs from `node_parameters` (both factors if two-mode).

    Raises :class:`ShaperDesignError` as the node's design would.
    """
    return design_product(shaper_request(node_parameters))


def _parse_single(part, text):
    """One factor ``method[:key=value,...]`` of the spec `text`, designed."""
    if not part.strip():
        raise SpecError(f"empty factor in shaper spec '{text}'")
    method, _, rest = part.strip().partition(':')
    params = {}
    for item in filter(None, (s.strip() for s in rest.split(','))):
        key, eq, value = item.partition('=')
        key = key.strip().replace('-', '_')
        if not eq or key not in _SPEC_KEYS:
            raise SpecError(f"bad item '{item}' in shaper spec '{text}'; use key=value "
                            f"with key one of {', '.join(_SPEC_KEYS)}")
        try:
            if key == 'band':
                params[key] = tuple(float(v) for v in value.split('/'))
            else:
                params[key] = float(value)
        except ValueError:
            raise SpecError(f"bad value '{value}' for {key} in shaper spec '{text}'") \
                from None
    design = dict(params)
    design.setdefault('frequency_hz', DEFAULT_FREQUENCY_HZ)
    try:
        shaper = design_shaper(method, **design)
    except ShaperDesignError as exc:
        raise SpecError(f"shaper spec '{text}': {exc}") from None
    except TypeError as exc:
        raise SpecError(f"shaper spec '{text}': {exc}") from None
    return ShaperSpec(part.strip(), shaper.method, params, shaper)
