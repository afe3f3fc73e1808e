"""Message definitions and type hashes of installed interfaces, as rosbag2 records them.

rosbag2 (rosbag2_cpp's LocalMessageDefinitionSource) stores the ``.msg`` text of the type,
then each nested type once, depth first in sorted order, behind a separator line of 80 ``=``
and ``MSG: pkg/Type`` (the name as written in the referring file). The type hash (RIHS01)
comes from the ``.json`` type description that rosidl installs beside the ``.msg``.
"""

import functools
import json
import os
import re
import sys
from pathlib import Path

from sus.bag.errors import BagError

SEPARATOR = '=' * 80 + '\n'

# The same patterns as rosbag2: a field type at the start of a line, optional array suffix.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = frozenset({'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
                         'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string'})
_ROS_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_NAME = re.compile(rf'^({_ROS_NAME})/(?:({_ROS_NAME})/)?({_ROS_NAME})$')


def prefixes():
    """Install prefixes searched for ``share/<pkg>``: AMENT_PREFIX_PATH, then this Python's."""
    paths = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return [Path(p) for p in paths] + [Path(sys.prefix)]


def split_type(type_name):
    """``pkg/msg/Type`` or ``pkg/Type`` -> (pkg, 'msg', Type)."""
    match = _TYPE_NAME.match(type_name)
    if not match:
        raise BagError(f'{type_name!r} is not a message type name of the form pkg/msg/Type')
    package, namespace, name = match.groups()
    return package, namespace or 'msg', name


def interface_file(type_name, suffix):
    """Path of the installed ``share/<pkg>/<ns>/<Type><suffix>`` of ``type_name``."""
    package, namespace, name = split_type(type_name)
    for prefix in prefixes():
        path = prefix / 'share' / package / namespace / f'{name}{suffix}'
        if path.is_file():
            return path
    raise BagError(f'no {namespace}/{name}{suffix} of package {package!r} under any of '
                   f'AMENT_PREFIX_PATH or {sys.prefix}; is the package installed?')


@functools.lru_cache(maxsize=None)
def _msg_text(type_name):
    return interface_file(type_name, '.msg').read_text()


def dependencies(text, package):
    """Sorted nested type names that ``text`` (a .msg of ``package``) refers to."""
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in _PRIMITIVES:
            continue
        found.add(name if '/' in name else f'{package}/{name}')
    return sorted(found)


@functools.lru_cache(maxsize=None)
def message_definition(type_name):
    """Full ``ros2msg`` definition of ``type_name`` with its nested types, as rosbag2 writes it."""
    seen = set()

    def append(name, depth):
        if depth <= 0:
            raise BagError(f'nesting too deep resolving the definition of {type_name}')
        text = _msg_text(name)
        for dependency in dependencies(text, split_type(name)[0]):
            if dependency not in seen:
                seen.add(dependency)
                text += '\n' + SEPARATOR + f'MSG: {dependency}\n' + append(dependency, depth - 1)
        return text

    return append(type_name, 50)


@functools.lru_cache(maxsize=None)
def type_hash(type_name):
    """RIHS01 hash of ``type_name`` from its installed type description, '' if there is none."""
    package, namespace, name = split_type(type_name)
    full_name = f'{package}/{namespace}/{name}'
    try:
        description = json.loads(interface_file(full_name, '.json').read_text())
    except (BagError, ValueError):
        return ''
    for entry in description.get('type_hashes', ()):
        if entry.get('type_name') == full_name:
            return entry.get('hash_string', '')
    return ''


def starts_with_stamp(type_name):
    """Whether ``type_name`` leads with a stamp: a Header (or is one) or a Time first field.

    Its CDR then holds the stamp right after the encapsulation (sus.cdr).
    """
    if split_type(type_name) == ('std_msgs', 'msg', 'Header'):
        return True
    for line in _msg_text(type_name).splitlines():
        words = line.split('#', 1)[0].split()
        if words:
            return len(words) == 2 and words[0] in (
                'std_msgs/Header', 'Header', 'builtin_interfaces/Time')
    return False
