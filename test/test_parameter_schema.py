"""Every parameter has one schema entry (type, unit, range, description) and one default.

The defaults are in config/*.yaml, the entries beside what they configure
(sus.config.SECTIONS, sus.node_parameters.NODES); the docs name only parameters that
exist, with their units and values.
"""

import math
import re
from pathlib import Path

import pytest
import yaml

from sus.config import SECTIONS, config_dir, load_params_file
from sus.node_parameters import NODES
from sus_plant.schema import schema

DOCS = Path(__file__).resolve().parents[1] / 'docs'
PARAMS_FILES = sorted(config_dir().glob('*.yaml'))
NODE_SCHEMAS = {name: schema(parameters) for name, parameters in NODES.items()}
#: {full name: Parameter} of every parameter of config/*.yaml's /** sections.
SECTION_ENTRIES = {f'{prefix}.{key}': entry for prefix, (_, entries) in SECTIONS.items()
                   for key, entry in entries.items()}


def file_entries(path):
    """{(node, full name): value} of params file ``path``."""
    document = yaml.safe_load(path.read_text())
    return {(node, name): value for node in document
            for name, value in load_params_file(path, node).items()
            if node == '/**' or name not in load_params_file(path)}


def test_every_key_of_every_params_file_has_a_schema_entry():
    for path in PARAMS_FILES:
        for node, name in file_entries(path):
            if node == '/**':
                assert name in SECTION_ENTRIES, f'{path.name}: {name} has no schema entry'
            else:
                assert name in NODE_SCHEMAS.get(node, {}), \
                    f'{path.name}: {node}: {name} has no schema entry'


def test_every_schema_entry_has_a_default_of_its_type_in_range():
    defaults = {}
    for path in PARAMS_FILES:
        for (node, name), value in file_entries(path).items():
            defaults[(node, name)] = value
    entries = {('/**', name): entry for name, entry in SECTION_ENTRIES.items()}
    entries.update({(node, name): entry for node, node_entries in NODE_SCHEMAS.items()
                    for name, entry in node_entries.items()})
    for (node, name), entry in entries.items():
        if entry.unset:
            assert (node, name) not in defaults, f'{name}: marked unset but has a default'
            continue
        assert (node, name) in defaults, f'{node}: {name} has no default in config/*.yaml'
        value = defaults[(node, name)]
        # A float written 1 would make the ROS parameter an integer.
        expected = list if entry.type is tuple else entry.type
        assert type(value) is expected, f'{name}: default {value!r} is not a {entry.type}'
        assert entry.problem(value) is None, f'{name}: default {value!r}: {entry.problem(value)}'


@pytest.mark.parametrize('name, entry', [*SECTION_ENTRIES.items(),
                                         *((f'{node}: {key}', entry)
                                           for node, entries in NODE_SCHEMAS.items()
                                           for key, entry in entries.items())])
def test_entry_has_description_unit_and_range(name, entry):
    assert entry.description.strip(), name
    if entry.type in (int, float, tuple):
        assert entry.unit, f'{name}: no unit'
        low, high = entry.range
        assert low < high, name
    else:
        assert entry.unit is None and entry.range is None, name
    if entry.choices:
        assert entry.type is str, name


def test_run_time_changeable_parameters_have_finite_physical_ranges():
    changeable = {name: entry for name, entry in SECTION_ENTRIES.items()
                  if not entry.read_only and entry.range is not None}
    assert 'pitch_mode.amplitude_m' in changeable
    for name, entry in changeable.items():
        assert all(math.isfinite(bound) for bound in entry.range), name
    assert SECTION_ENTRIES['pitch_mode.amplitude_m'].problem(1000.0)
    assert SECTION_ENTRIES['continuous_skyhook.skyhook_gain_N_s_per_m'].problem(-1.0)


def test_lead_steps_fit_the_road_topic():
    from sus.nodes.interface import ROAD_READER_QOS
    assert NODE_SCHEMAS['road']['lead_steps'].range == (1, ROAD_READER_QOS.depth)


#: Parameters every ROS node has.
ROS_PARAMETERS = {'use_sim_time'}


def known(name):
    """Whether ``name`` (``section.key``, a node's own, or ROS's) is a parameter."""
    return name in SECTION_ENTRIES or name in ROS_PARAMETERS \
        or any(name in entries for entries in NODE_SCHEMAS.values())


@pytest.mark.parametrize('doc', sorted(DOCS.glob('*.md')), ids=lambda path: path.name)
def test_docs_name_only_parameters_that_exist(doc):
    text = doc.read_text()
    # `section.key` of a params file's section, and `name:=value` of a node.
    for prefix, key in re.findall(r'`([a-z0-9_]+)\.([a-z0-9_.]+)`', text):
        if prefix in SECTIONS:
            assert known(f'{prefix}.{key}'), f'{doc.name}: {prefix}.{key}'
    for name in re.findall(r'`([a-z0-9_.]+):=', text):
        assert known(name), f'{doc.name}: {name}'


PREFIXES = {'': 1.0, 'k': 1e3, 'm': 1e-3}


def table_rows(text):
    """The rows of each Markdown table with ``key`` and ``value`` columns, as {header: cell}."""
    rows, header = [], None
    for line in text.splitlines():
        if not line.startswith('|'):
            header = None
            continue
        cells = [cell.strip() for cell in re.split(r'(?<!\\)\|', line.strip('|'))]
        if header is None:
            header = cells
        elif not set(line) <= set('|- :'):
            rows.append(dict(zip(header, cells, strict=True)))
    return [row for row in rows if 'key' in row and 'value' in row]


@pytest.mark.parametrize('doc', sorted(DOCS.glob('*.md')), ids=lambda path: path.name)
def test_docs_parameter_tables_give_the_config_value_and_unit(doc):
    defaults = {name: value for path in PARAMS_FILES
                for (node, name), value in file_entries(path).items() if node == '/**'}
    for row in table_rows(doc.read_text()):
        names = re.findall(r'`([^`]+)`', row['key'])
        # "29 / 1.5 kN s/m": one value per key, one unit for all.
        match = re.fullmatch(r'([-0-9., /]+?) ([a-zA-Z].*?)( per \w+)?', row['value'])
        assert match, row
        values, unit = match.group(1), match.group(2)
        entries = [SECTION_ENTRIES[name] for name in names]
        prefix = next(p for p in ('', 'k', 'm') if f'{p}{entries[0].unit}' == unit)
        if entries[0].type is tuple:
            numbers = [[float(x) for x in values.split(', ')]]
        else:
            numbers = [float(x.replace(' ', '')) for x in values.split(' / ')]
        assert len(numbers) == len(names), row
        for name, entry, number in zip(names, entries, numbers, strict=True):
            assert unit == f'{prefix}{entry.unit}', f'{doc.name}: {name}: {unit}'
            expected = defaults[name]
            if entry.type is tuple:
                assert number == expected, name
            else:
                assert number * PREFIXES[prefix] == pytest.approx(expected), name
