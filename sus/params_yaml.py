"""YAML read as ROS 2 reads a params file: its numbers are those of ROS 2's parser.

PyYAML follows YAML 1.1: a float needs a dot and a signed exponent (``1.0e+4``), and
``1_000`` and ``1:30`` are numbers. ROS 2's params-file parser (rcl) takes ``10e3`` and
``1e-3`` for doubles, and the other two for strings. The offline tools read the params files
the nodes read, so they take the same numbers.
"""

import math
import re
import sys
from collections.abc import Hashable

import yaml

INT = 'tag:yaml.org,2002:int'
FLOAT = 'tag:yaml.org,2002:float'
MERGE = 'tag:yaml.org,2002:merge'


#: How deep a params file may nest its mappings and sequences: its own need five levels
#: (node, ros__parameters, section, sensor, key); PyYAML's composer recurses a few Python
#: frames a level and ran out of stack (RecursionError, no line) near 300.
MAX_DEPTH = 100


class ParamsLoader(yaml.SafeLoader):
    """PyYAML's safe loader with rcl's integers (decimal, octal, hex) and doubles, refusing a
    key given twice in a mapping, and an alias, as rcl does ("Will not support aliasing"):
    a file of aliases of aliases of 742 bytes took PyYAML 69 s and 4.3 GB. Each of its
    errors says the line it is on."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None, None, f'an alias (*{event.anchor}): ROS 2 reads no aliases in a params '
                f'file; write the values out', event.start_mark)
        self.depth = getattr(self, 'depth', 0) + 1
        try:
            if self.depth > MAX_DEPTH:
                raise yaml.composer.ComposerError(
                    None, None, f'nested more than {MAX_DEPTH} levels deep',
                    self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1

    def construct_object(self, node, deep=False):
        # A tag PyYAML cannot build (!!int 1e3, !!timestamp x) raises a ValueError or a
        # TypeError without the line.
        try:
            return super().construct_object(node, deep)
        except (ValueError, TypeError, AttributeError) as error:
            raise yaml.constructor.ConstructorError(
                None, None, f'{node.tag}: {error}', node.start_mark) from error

    yaml_implicit_resolvers = {
        first: [(tag, regexp) for tag, regexp in resolvers if tag not in (INT, FLOAT)]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}

    def construct_mapping(self, node, deep=False):
        # rcl keeps the last of a parameter given twice but merges a section given twice;
        # PyYAML keeps the last section whole. Neither is what its writer meant, and the
        # offline tools would differ from the nodes: refused.
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == MERGE:
                    # rcl has no merge keys: its nodes would read other parameters.
                    raise yaml.constructor.ConstructorError(
                        None, None, 'a merge key (<<): ROS 2 merges no mappings in a params '
                        'file; write the values out', key_node.start_mark)
                key = self.construct_object(key_node, deep=True)
                if not isinstance(key, Hashable):
                    continue    # PyYAML's own error names it
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        problem=f'duplicate key {key!r} on line {key_node.start_mark.line + 1}')
                seen.add(key)
        return super().construct_mapping(node, deep)


# Integers first: 10 is an integer, 10.0 and 10e0 are doubles.
ParamsLoader.add_implicit_resolver(
    INT, re.compile(r'^[-+]?(?:0|[1-9][0-9]*|0[0-7]+|0x[0-9a-fA-F]+)$'), list('-+0123456789'))
ParamsLoader.add_implicit_resolver(
    FLOAT, re.compile(r'^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?'
                      r'|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$'),
    list('-+.0123456789'))


def _double(loader, node):
    """A double as rcl's strtod reads it: one outside a double's range (``1e400``, and
    ``1e-400`` or ``1e-310``, which would underflow to zero or a subnormal) is no number
    there, so it stays a string here, which a schema refuses in one line."""
    value = loader.construct_yaml_float(node)
    text = node.value.lower()
    if 'inf' in text or 'nan' in text:
        return value
    underflow = value == 0.0 and text.split('e')[0].strip('+-.0') != ''
    if not math.isfinite(value) or 0.0 < abs(value) < sys.float_info.min or underflow:
        return node.value
    return value


ParamsLoader.add_constructor(FLOAT, _double)


def ros_type(value):
    """The type of the ROS 2 parameter rcl makes of ``value`` (a value of a params file, as
    ``load`` reads it): 'bool', 'integer', 'double', 'string', or an array of one of them
    ('double array'); 'array' for an empty one, None for what rcl makes no parameter of (no
    value, an array of mixed types or of arrays)."""
    if isinstance(value, list):
        kinds = {ros_type(item) for item in value}
        if not kinds:
            return 'array'
        kind = kinds.pop()
        return f'{kind} array' if not kinds and kind in SCALAR_TYPES.values() else None
    return next((name for kind, name in SCALAR_TYPES.items() if isinstance(value, kind)), None)


#: The ROS 2 type of each scalar a params file holds; bool first, as it is an int.
SCALAR_TYPES = {bool: 'bool', int: 'integer', float: 'double', str: 'string'}


def load(text):
    """The YAML document ``text`` (a str), numbers read as ROS 2 reads them; yaml.YAMLError
    for a text PyYAML cannot build too (a tag it cannot construct, ``!!int 1e3`` or
    ``!!timestamp x``, or a document nested too deep), which its constructors raise as
    other errors."""
    try:
        return yaml.load(text, Loader=ParamsLoader)
    except (ValueError, TypeError, AttributeError, RecursionError) as error:
        raise yaml.YAMLError(f'{type(error).__name__}: {error}') from error
