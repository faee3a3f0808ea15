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
ROS 2 bags in MCAP, written without rosbag2 (no rclpy import here).

MCAP is the default storage of ``ros2 bag`` since Iron. A file written here
follows the ``ros2`` MCAP profile: each channel carries CDR messages
(``message_encoding='cdr'``) with a ``ros2msg`` schema (the ``.msg`` text of
the type followed by every type it uses, each after a ``MSG: pkg/Type``
separator line, as rosbag2 writes them) and the ``offered_qos_profiles``
metadata that ``ros2 bag play`` reads. So ``ros2 bag info FILE.mcap``,
``ros2 bag play FILE.mcap`` and Foxglove open it, and
``mcap_ros2.reader.read_ros2_messages`` decodes it.

The messages arrive already serialized (a raw rclpy subscription hands over
the CDR bytes the publisher sent), so nothing is re-encoded.
"""
import os
import pathlib
import re
import sys

from mcap.writer import CompressionType, Writer

_SEPARATOR = '=' * 80
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
               'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
# rmw enum values as rosbag2 stores them (rmw/types.h).
_KEEP_LAST, _RELIABLE, _BEST_EFFORT, _TRANSIENT_LOCAL, _VOLATILE, _AUTOMATIC = 1, 1, 2, 1, 2, 1


class BagError(RuntimeError):
    """A bag cannot be written: an unknown type, or a file that cannot be made."""


def _share_dirs():
    """Install prefixes' ``share`` folders, where each package keeps its ``msg/``."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    return [pathlib.Path(p) / 'share' for p in prefixes]


def _msg_file(package, name):
    for share in _share_dirs():
        path = share / package / 'msg' / f'{name}.msg'
        if path.is_file():
            return path
    raise BagError(f'no definition of {package}/msg/{name} under any share/ of '
                   f'{os.pathsep.join(str(s) for s in _share_dirs())}')


def _field_types(text, package):
    """Return the non-primitive types a ``.msg`` text uses, as ``pkg/Type``, in order."""
    used = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        field_type, rest = line.split(None, 1) if ' ' in line else (line, '')
        if re.match(r'[A-Za-z_]\w*\s*=', rest):
            continue                                     # a constant: NAME=value
        base = re.sub(r'\[.*\]$', '', field_type)
        base = re.sub(r'<=\d+$', '', base)             # bounded strings: string<=10
        if base in _PRIMITIVES:
            continue
        if '/' not in base:
            base = 'std_msgs/Header' if base == 'Header' else f'{package}/{base}'
        used.append(base.replace('/msg/', '/'))
    return used


def message_definition(type_name):
    """
    Return the ``ros2msg`` schema text of a type, its dependencies appended.

    Parameters
    ----------
    type_name : str
        ``'geometry_msgs/msg/Twist'`` (or ``'geometry_msgs/Twist'``).

    Returns
    -------
    str
        The type's ``.msg`` text, then for every type it uses (depth first,
        each once) a line of 80 ``=``, ``MSG: pkg/Type`` and its text.

    """
    package, name = _split(type_name)
    root = _msg_file(package, name).read_text()
    parts, seen = [root], {f'{package}/{name}'}
    stack = list(reversed(_field_types(root, package)))
    while stack:
        dep = stack.pop()
        if dep in seen:
            continue
        seen.add(dep)
        dep_package, dep_name = dep.split('/')
        text = _msg_file(dep_package, dep_name).read_text()
        parts.append(f'{_SEPARATOR}\nMSG: {dep}\n{text}')
        stack.extend(reversed(_field_types(text, dep_package)))
    return '\n'.join(parts)


def _split(type_name):
    pieces = type_name.split('/')
    if len(pieces) == 3 and pieces[1] == 'msg':
        return pieces[0], pieces[2]
    if len(pieces) == 2:
        return pieces
    raise BagError(f'message type {type_name!r} is not pkg/msg/Type')


def qos_metadata(reliable=True, transient_local=False, depth=10):
    """``offered_qos_profiles`` as rosbag2 stores it (YAML, rmw enum values)."""
    never = '{sec: 0, nsec: 0}'                          # unspecified: the rmw default
    return ('- history: %d\n  depth: %d\n  reliability: %d\n  durability: %d\n'
            '  deadline: %s\n  lifespan: %s\n  liveliness: %d\n'
            '  liveliness_lease_duration: %s\n  avoid_ros_namespace_conventions: false\n'
            % (_KEEP_LAST, depth, _RELIABLE if reliable else _BEST_EFFORT,
               _TRANSIENT_LOCAL if transient_local else _VOLATILE,
               never, never, _AUTOMATIC, never))


class BagWriter:
    """
    One MCAP file in the ``ros2`` profile.

    Parameters
    ----------
    path : str or path-like
        The ``.mcap`` file to write (its folder is made).

    Examples
    --------
    >>> with BagWriter('run.mcap') as bag:               # doctest: +SKIP
    ...     bag.add_topic('/cmd_vel', 'geometry_msgs/msg/Twist')
    ...     bag.write('/cmd_vel', cdr_bytes, log_time_ns, publish_time_ns)

    """

    def __init__(self, path):
        self.path = pathlib.Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._stream = open(self.path, 'wb')
        except OSError as exc:
            raise BagError(f'cannot write {self.path}: {exc.strerror}') from None
        self._writer = Writer(self._stream, compression=CompressionType.ZSTD)
        self._writer.start(profile='ros2', library='input_shaper_ros')
        self._schemas, self._channels, self._sequence = {}, {}, {}
        self.counts = {}

    def add_topic(self, topic, type_name, reliable=True, transient_local=False):
        """Declare a topic; a second call for the same topic is ignored."""
        if topic in self._channels:
            return
        package, name = _split(type_name)
        full = f'{package}/msg/{name}'
        if full not in self._schemas:
            self._schemas[full] = self._writer.register_schema(
                name=full, encoding='ros2msg', data=message_definition(full).encode())
        self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=self._schemas[full],
            metadata={'offered_qos_profiles': qos_metadata(reliable, transient_local)})
        self._sequence[topic] = 0
        self.counts[topic] = 0

    def write(self, topic, cdr, log_time_ns, publish_time_ns=None):
        """Append one serialized message (``bytes``) of a declared topic."""
        self._writer.add_message(
            channel_id=self._channels[topic], log_time=int(log_time_ns), data=bytes(cdr),
            publish_time=int(log_time_ns if publish_time_ns is None else publish_time_ns),
            sequence=self._sequence[topic])
        self._sequence[topic] += 1
        self.counts[topic] += 1

    def close(self):
        """Write the summary and index, and close the file (idempotent)."""
        if self._stream.closed:
            return
        self._writer.finish()
        self._stream.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
