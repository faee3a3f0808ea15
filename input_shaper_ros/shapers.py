"""Input shaper design: one short function per method, one entry point.

Each method is a function of the design request returning amplitudes and
times (seconds, first 0), in the spirit of Klipper's ``shaper_defs.py``.
Closed forms are used where they exist (ZV, ZVD, ZVDD, undamped EI family);
the rest are minimum-duration designs from :mod:`input_shaper_ros.robust`.

``design_shaper`` is the entry point: it validates the request, dispatches
on the method name, and returns a :class:`Shaper`. A bad request raises
:class:`ShaperDesignError` with a one-line reason.
"""
from dataclasses import dataclass, field
import math
import numbers

import numpy as np

from . import vibration

__all__ = ['Shaper', 'ShaperDesignError', 'DesignRequest', 'design_shaper',
           'canonical_method', 'METHODS', 'DEFAULT_INSENSITIVITY', 'FREQUENCY_RANGE_HZ',
           'DAMPING_RATIO_MAX', 'VTOL_RANGE']


class ShaperDesignError(ValueError):
    """A design request that cannot be met; the message is one line."""


@dataclass(frozen=True)
class Shaper:
    """An impulse sequence: amplitudes sum to 1, times start at 0 (seconds)."""

    amplitudes: np.ndarray
    times: np.ndarray
    method: str = 'custom'
    frequency_hz: float = float('nan')
    damping_ratio: float = 0.0

    def __post_init__(self):
        amplitudes = np.asarray(self.amplitudes, dtype=float).ravel()
        times = np.asarray(self.times, dtype=float).ravel()
        if amplitudes.size == 0 or amplitudes.shape != times.shape:
            raise ShaperDesignError('a shaper needs as many amplitudes as times, at least one')
        if not (np.all(np.isfinite(amplitudes)) and np.all(np.isfinite(times))):
            raise ShaperDesignError('shaper amplitudes and times must be finite')
        if times[0] != 0.0 or np.any(np.diff(times) < 0.0):
            raise ShaperDesignError('shaper times must start at 0 and not decrease')
        amplitudes.flags.writeable = False
        times.flags.writeable = False
        object.__setattr__(self, 'amplitudes', amplitudes)
        object.__setattr__(self, 'times', times)

    @property
    def duration(self):
        """Time of the last impulse, seconds."""
        return float(self.times[-1])

    def vibration(self, omega, damping_ratio=None):
        """Residual vibration V at natural frequencies `omega` (rad/s)."""
        zeta = self.damping_ratio if damping_ratio is None else damping_ratio
        return vibration.residual_vibration(self.amplitudes, self.times, omega, zeta)

    def convolve(self, other):
        """The shaper for both modes: every impulse pair, times added (multi-mode)."""
        amplitudes = np.multiply.outer(self.amplitudes, other.amplitudes).ravel()
        times = np.add.outer(self.times, other.times).ravel()
        order = np.argsort(times, kind='stable')
        return merge_impulses(amplitudes[order], times[order],
                              method=f'{self.method}*{other.method}',
                              frequency_hz=self.frequency_hz,
                              damping_ratio=self.damping_ratio)


def merge_impulses(amplitudes, times, method='custom', frequency_hz=float('nan'),
                   damping_ratio=0.0, time_tol=1e-9, amplitude_tol=1e-12):
    """A Shaper with coincident impulses summed and vanishing ones dropped."""
    merged_a, merged_t = [], []
    for a, t in zip(amplitudes, times):
        if merged_t and t - merged_t[-1] <= time_tol:
            merged_a[-1] += a
        else:
            merged_a.append(float(a))
            merged_t.append(float(t))
    keep = [i for i, a in enumerate(merged_a) if abs(a) > amplitude_tol]
    times = np.array([merged_t[i] for i in keep])
    return Shaper(np.array([merged_a[i] for i in keep]), times - times[0],
                  method, frequency_hz, damping_ratio)


# --------------------------------------------------------------------------
# Method names
# --------------------------------------------------------------------------
POSITIVE_METHODS = ('zv', 'zvd', 'zvdd', 'ei', '2hump_ei', '3hump_ei', 'si')
UM_METHODS = ('um_zv', 'um_zvd', 'um_ei', 'um_2hump_ei', 'um_3hump_ei', 'um_si')
SNA_METHODS = ('sna_zv', 'sna_zvd', 'sna_si')
METHODS = POSITIVE_METHODS + UM_METHODS + SNA_METHODS

#: I(vtol) used by the specified-insensitivity methods when none is given.
DEFAULT_INSENSITIVITY = 0.5

_ALIASES = {'two_hump_ei': '2hump_ei', 'three_hump_ei': '3hump_ei',
            'um_two_hump_ei': 'um_2hump_ei', 'um_three_hump_ei': 'um_3hump_ei'}


def canonical_method(name):
    """Canonical method name: case-insensitive, '-' and '_' equal."""
    if not isinstance(name, str):
        raise ShaperDesignError(f'method must be a string, not {type(name).__name__}')
    key = name.strip().lower().replace('-', '_')
    key = _ALIASES.get(key, key)
    if key not in METHODS:
        raise ShaperDesignError(f"unknown method {shown(name)}; choose one of: {', '.join(METHODS)}")
    return key


#: Modeled frequencies a design accepts, Hz: impulse times stay finite and resolvable.
FREQUENCY_RANGE_HZ = (1e-6, 1e6)
#: Largest modeled damping ratio: there the closed forms' decay K = exp(-z pi /
#: sqrt(1 - z^2)) is 3e-10 already; beyond, later impulses vanish beside the first
#: (and underflow to 0 near z = 0.99999): the designs degenerate.
DAMPING_RATIO_MAX = 0.99
#: vtol range [low, high): below 1e-4 the solvers' 1e-7 tolerance on V is no longer small.
VTOL_RANGE = (1e-4, 1.0)


@dataclass(frozen=True)
class DesignRequest:
    """A validated design request: the design parameters of the CLI, the node and the YAML.

    Every field is checked here, so a design function only ever sees finite
    numbers in range; anything else raises :class:`ShaperDesignError` with a
    one-line reason.
    """

    method: str = 'zv'
    frequency_hz: float = 0.74
    damping_ratio: float = 0.0
    vtol: float = 0.05
    insensitivity: float = None
    band: tuple = None
    negative_amplitude: float = 0.5
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        object.__setattr__(self, 'method', canonical_method(self.method))
        for name in ('frequency_hz', 'damping_ratio', 'vtol', 'negative_amplitude'):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        low, high = FREQUENCY_RANGE_HZ
        if self.frequency_hz <= 0.0:
            raise ShaperDesignError(f'frequency_hz must be > 0, got {self.frequency_hz:g}')
        if not low <= self.frequency_hz <= high:
            raise ShaperDesignError(
                f'frequency_hz must be in [{low:g}, {high:g}] Hz, got {self.frequency_hz:g}')
        if not 0.0 <= self.damping_ratio < 1.0:
            raise ShaperDesignError(f'damping_ratio must be in [0, 1), got {self.damping_ratio:g}')
        if self.damping_ratio > DAMPING_RATIO_MAX:
            raise ShaperDesignError(f'damping_ratio must be at most {DAMPING_RATIO_MAX:g} '
                                    f'(the designs degenerate towards 1), got '
                                    f'{self.damping_ratio:g}')
        low, high = VTOL_RANGE
        if not 0.0 < self.vtol < 1.0:
            raise ShaperDesignError(f'vtol must be in (0, 1), got {self.vtol:g}')
        if self.vtol < low:
            raise ShaperDesignError(f'vtol must be at least {low:g} (below it the solvers\' '
                                    f'tolerance is not small beside it), got {self.vtol:g}')
        if not 0.0 <= self.negative_amplitude <= 1.0:
            raise ShaperDesignError(
                f'negative_amplitude must be in [0, 1], got {self.negative_amplitude:g}')
        if self.insensitivity is not None:
            value = _finite('insensitivity', self.insensitivity)
            if not 0.0 < value < 2.0:
                raise ShaperDesignError(f'insensitivity must be in (0, 2), got {value:g}')
            object.__setattr__(self, 'insensitivity', value)
        if self.band is not None:
            object.__setattr__(self, 'band', _band(self.band))
        if not isinstance(self.extra, dict):
            raise ShaperDesignError(f'extra must be a dict, not {type(self.extra).__name__}')

    @property
    def design_band(self):
        """Normalized [low, high] the SI methods must hold V <= vtol over."""
        if self.band is not None:
            return self.band
        width = DEFAULT_INSENSITIVITY if self.insensitivity is None else self.insensitivity
        return (1.0 - width / 2.0, 1.0 + width / 2.0)


def shown(value, limit=60):
    """A value as it reads in a one-line reason: repr, one line, at most `limit` chars."""
    try:
        text = repr(value)
    except Exception:  # a foreign object's broken __repr__ must not hide the reason
        text = f'<{type(value).__name__}>'
    text = ' '.join(text.split())
    return text if len(text) <= limit else text[:limit - 3] + '...'


def _finite(name, value):
    """`value` as a finite float; a real number only (no bool, str, complex, None)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ShaperDesignError(f'{name} must be a number, got {shown(value)}')
    try:
        value = float(value)
    except (TypeError, ValueError, OverflowError):  # e.g. an int beyond float range
        raise ShaperDesignError(f'{name} must be a number, got {shown(value)}') from None
    if not math.isfinite(value):
        raise ShaperDesignError(f'{name} must be finite, got {value}')
    return value


def _band(band):
    """A band as (low, high) floats with 0 < low < 1 < high."""
    if isinstance(band, (str, bytes, dict, set)) or not hasattr(band, '__len__'):
        raise ShaperDesignError(f'band must be [low, high], got {shown(band)}')
    if len(band) != 2:
        raise ShaperDesignError(f'band must be [low, high], two numbers, got {shown(band)}')
    low, high = (_finite('band', b) for b in band)
    if not 0.0 < low < 1.0 < high:
        raise ShaperDesignError(
            f'band must be [low, high] normalized frequencies with 0 < low < 1 < high, '
            f'got {[low, high]}')
    return (low, high)


# --------------------------------------------------------------------------
# Closed forms. K = exp(-z pi / sqrt(1 - z^2)) is the decay over half a
# damped period; Td is the damped period.
# --------------------------------------------------------------------------
def _decay_and_period(frequency_hz, damping_ratio):
    root = math.sqrt(1.0 - damping_ratio ** 2)
    return math.exp(-damping_ratio * math.pi / root), 1.0 / (frequency_hz * root)


def _binomial_shaper(order, frequency_hz, damping_ratio):
    """ZV (order 1), ZVD (2), ZVDD (3): (1 + K z^-1)^order, normalized."""
    k, period = _decay_and_period(frequency_hz, damping_ratio)
    coefficients = np.array([math.comb(order, i) * k ** i for i in range(order + 1)])
    return coefficients / coefficients.sum(), 0.5 * period * np.arange(order + 1)


def zv(req):
    return _binomial_shaper(1, req.frequency_hz, req.damping_ratio)


def zvd(req):
    return _binomial_shaper(2, req.frequency_hz, req.damping_ratio)


def zvdd(req):
    return _binomial_shaper(3, req.frequency_hz, req.damping_ratio)


def _ei_family(humps, req):
    """Undamped EI closed forms (Singhose et al. 1997); damped ones solved."""
    if req.damping_ratio > 0.0:
        from . import robust
        return robust.ei_family(humps, positive=True, req=req)
    v = req.vtol
    period = 1.0 / req.frequency_hz
    if humps == 1:
        a = [(1 + v) / 4, (1 - v) / 2, (1 + v) / 4]
    elif humps == 2:
        x = (v * v * (math.sqrt(1 - v * v) + 1)) ** (1.0 / 3.0)
        a1 = (3 * x * x + 2 * x + 3 * v * v) / (16 * x)
        a = [a1, 0.5 - a1, 0.5 - a1, a1]
    else:
        a1 = (1 + 3 * v + 2 * math.sqrt(2 * (v * v + v))) / 16
        a2 = (1 - v) / 4
        a = [a1, a2, 1 - 2 * (a1 + a2), a2, a1]
    return np.array(a), 0.5 * period * np.arange(len(a))


def ei(req):
    return _ei_family(1, req)


def two_hump_ei(req):
    return _ei_family(2, req)


def three_hump_ei(req):
    return _ei_family(3, req)


def _robust(name):
    def design(req):
        from . import robust
        return getattr(robust, name)(req)
    design.__name__ = name
    return design


_DESIGNERS = {
    'zv': zv, 'zvd': zvd, 'zvdd': zvdd,
    'ei': ei, '2hump_ei': two_hump_ei, '3hump_ei': three_hump_ei,
    'si': _robust('si'),
    'um_zv': _robust('um_zv'), 'um_zvd': _robust('um_zvd'), 'um_ei': _robust('um_ei'),
    'um_2hump_ei': _robust('um_2hump_ei'), 'um_3hump_ei': _robust('um_3hump_ei'),
    'um_si': _robust('um_si'),
    'sna_zv': _robust('sna_zv'), 'sna_zvd': _robust('sna_zvd'), 'sna_si': _robust('sna_si'),
}


def design_shaper(method='zv', frequency_hz=0.74, damping_ratio=0.0, vtol=0.05,
                  insensitivity=None, band=None, negative_amplitude=0.5):
    """Design an input shaper.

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
    amplitudes, times = _DESIGNERS[req.method](req)
    return Shaper(np.asarray(amplitudes, dtype=float), np.asarray(times, dtype=float),
                  req.method, req.frequency_hz, req.damping_ratio)
