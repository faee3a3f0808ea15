"""The shaper node's parameters as data, and their mapping to a design request.

No ROS here: :mod:`input_shaper_ros.shaper_node` turns :data:`PARAMETERS`
into declared ROS parameters with descriptors, and calls
:func:`request_from_values` / :func:`check_setting` from its set-parameters
callback, so every rule lives in one place and is tested without ROS.
"""
from dataclasses import dataclass
import math

from .shapers import DesignRequest, METHODS, ShaperDesignError

__all__ = ['Param', 'PARAMETERS', 'DESIGN_KEYS', 'READ_ONLY', 'AXES',
           'request_from_values', 'check_setting', 'is_cheap', 'velocity_limits']

#: Twist axes, in the order the node shapes them.
AXES = ('linear.x', 'linear.y', 'linear.z', 'angular.x', 'angular.y', 'angular.z')


@dataclass(frozen=True)
class Param:
    """One node parameter: name, default, description, optional range."""

    name: str
    default: object
    description: str
    low: float = None
    high: float = None
    kind: str = 'double'        # double, string, bool, double_array, any (dynamically typed)
    read_only: bool = False


PARAMETERS = (
    Param('shaper.method', 'zv', 'Shaper method: ' + ', '.join(METHODS)
          + " (case-insensitive, '-' = '_')", kind='string'),
    Param('shaper.frequency_hz', 0.74, 'Modeled natural frequency, Hz', 1e-3, 1e3),
    Param('shaper.damping_ratio', 0.0, 'Modeled damping ratio, 0 <= z < 1', 0.0, 1.0),
    Param('shaper.vtol', 0.05, 'Tolerable vibration, fraction (0.05 = 5 %)', 0.0, 1.0),
    Param('shaper.insensitivity', 0.0,
          'I(vtol) for SI methods, band width / modeled frequency; 0 = method default',
          0.0, 2.0),
    Param('shaper.band', None,
          '[low, high] normalized band overriding insensitivity (unsymmetric SI); '
          '[] or unset = none', kind='any'),
    Param('shaper.negative_amplitude', 0.5, 'A_max of the SNA methods, 0..1', 0.0, 1.0),
    Param('shaper.amplitudes', [1.0], 'Read-only: amplitudes of the active shaper',
          kind='double_array', read_only=True),
    Param('shaper.times', [0.0], 'Read-only: impulse times of the active shaper, s',
          kind='double_array', read_only=True),
    Param('publish_rate_hz', 100.0, 'Rate of the shaped output stream, Hz', 1.0, 5000.0),
    Param('input_timeout_s', 0.5,
          'Silence after which a velocity input is taken as zero (shaped stop); 0 = never',
          0.0, 3600.0),
    Param('max_velocity', [0.0] * 6,
          'Limits |cmd_vel_shaped| per axis (linear xyz, angular xyz), or one value for all; '
          '0 = no limit', kind='double_array'),
    Param('max_joint_velocity', 0.0,
          'Limits |velocity| of joint_command_shaped, every joint; 0 = no limit', 0.0, math.inf),
    Param('keep_travel', True,
          'On a retune while moving, add back the travel the change of mean delay would '
          'cost, as a smooth shaped pulse; false: each change keeps its own shaper only',
          kind='bool'),
    Param('design_timeout_s', 30.0, 'A design taking longer than this is refused, s',
          0.1, 3600.0),
)

_BY_NAME = {p.name: p for p in PARAMETERS}
DESIGN_KEYS = tuple(p.name for p in PARAMETERS
                    if p.name.startswith('shaper.') and not p.read_only)
READ_ONLY = tuple(p.name for p in PARAMETERS if p.read_only)

# Closed forms: microseconds, safe to design in the caller's thread.
_CHEAP = {'zv', 'zvd', 'zvdd'}
_CHEAP_UNDAMPED = {'ei', '2hump_ei', '3hump_ei'}


def request_from_values(values):
    """A :class:`DesignRequest` from node parameter values.

    Parameters
    ----------
    values : dict
        ``{'shaper.method': ..., 'shaper.frequency_hz': ..., ...}``; missing
        keys take their defaults.

    Raises
    ------
    ShaperDesignError
        One-line reason for a malformed request.
    """
    def get(name):
        v = values.get(name, _BY_NAME[name].default)
        return _BY_NAME[name].default if v is None and name != 'shaper.band' else v

    insensitivity = get('shaper.insensitivity')
    band = get('shaper.band')
    if band is not None:
        band = list(band)
        if len(band) == 0:
            band = None
        elif not all(isinstance(b, (int, float)) and not isinstance(b, bool) for b in band):
            raise ShaperDesignError(f'shaper.band must be numbers [low, high], got {band}')
        elif len(band) != 2:
            raise ShaperDesignError(f'shaper.band must be [low, high] or [], got {band}')
    return DesignRequest(
        method=get('shaper.method'),
        frequency_hz=get('shaper.frequency_hz'),
        damping_ratio=get('shaper.damping_ratio'),
        vtol=get('shaper.vtol'),
        insensitivity=None if insensitivity in (0, 0.0) else insensitivity,
        band=None if band is None else tuple(float(b) for b in band),
        negative_amplitude=get('shaper.negative_amplitude'),
    )


def is_cheap(request):
    """True if `request` has a closed form (designed in microseconds)."""
    return request.method in _CHEAP or (
        request.method in _CHEAP_UNDAMPED and request.damping_ratio == 0.0)


def velocity_limits(value):
    """Per-axis limits (6 floats, inf = none) from the ``max_velocity`` value."""
    limits = [float(v) for v in value]
    if len(limits) == 1:
        limits = limits * 6
    if len(limits) != 6:
        raise ValueError(f'max_velocity needs 1 or 6 values ({", ".join(AXES)}), '
                         f'got {len(limits)}')
    if not all(v >= 0.0 and not math.isnan(v) for v in limits):
        raise ValueError(f'max_velocity values must be >= 0 (0 = no limit), got {limits}')
    return [math.inf if v == 0.0 else v for v in limits]


def check_setting(name, value):
    """Validate a non-design parameter; return a refusal reason or None."""
    if name in READ_ONLY:
        return (f'{name} is read-only: it shows the active shaper; '
                'set shaper.method and the design parameters instead')
    if name == 'max_velocity':
        try:
            velocity_limits(value)
        except ValueError as exc:
            return str(exc)
    return None
