"""Reading the project's ROS 2 params files (config/*.yaml) without ROS.

A params file maps node names (or wildcards: ``/**`` for every node, ``applies_to``) to
``ros__parameters``; nested mappings become dotted parameter names, as ROS 2 does. The
nodes read the same files through ``--ros-args --params-file``, and the numbers here are
theirs (sus.params_yaml: ``44e3`` is a number). Every value is checked by the core object it
builds, against the range of its schema entry (SECTIONS), and for the ROS 2 type the nodes
declare it with (type_problem: ``25000`` is no double).
"""

import functools
import math
import os
import re
from pathlib import Path

import yaml

from sus import params_yaml
from sus.text_file import NotAText, read_text
from sus_controller.estimator import EstimatorParameters, VelocityEstimator
from sus_controller.laws import LAWS, make_law
from sus_plant import ParameterError, VehicleModel, VehicleParams, make_damper
from sus_plant.damper import DAMPER_SCHEMA
from sus_plant.plant import Stepping, step_ns
from sus_plant.schema import schema
from sus_plant.sensors import make_sensors, sensors_schema
from sus_road import ROAD_SCHEMAS, make_road

#: The sections of the ``/**`` entries of config/*.yaml: {section: (the file holding its
#: defaults, without .yaml; its schema {key: sus_plant.schema.Parameter})}. The nodes' own
#: parameters are in sus.node_parameters.
SECTIONS = {
    'vehicle': ('vehicle', schema(VehicleParams)),
    'damper': ('vehicle', DAMPER_SCHEMA),
    'plant': ('vehicle', schema(Stepping)),
    **{name: ('controllers', schema(law.Parameters)) for name, law in LAWS.items()},
    **{name: ('roads', entries) for name, entries in ROAD_SCHEMAS.items()},
    'sensors': ('sensors', sensors_schema()),
    'estimator': ('sensors', schema(EstimatorParameters)),
}


#: What a params file given to the offline tools may hold under ``/**``: the sections, and
#: the parameter every ROS node has.
KNOWN_SECTIONS = {*SECTIONS, 'use_sim_time'}

#: The ROS 2 type of a parameter of each schema type (sus_plant.schema), as the nodes
#: declare it (sus.nodes.parameters) and sus.params_yaml.ros_type names a value's.
ROS_TYPES = {float: 'double', int: 'integer', bool: 'bool', str: 'string',
             tuple: 'double array'}

#: Where a section of each family (a config/*.yaml file's name) goes, said of one found in
#: another family's file.
FAMILY_HINTS = {'vehicle': "the vehicle's go in --vehicle",
                'controllers': "a law's gains go in --controllers",
                'roads': "a road's come from config/roads.yaml (sus simulate --set changes one)",
                'sensors': "the sensors' and the estimator's come from config/sensors.yaml"}


class ConfigError(ValueError):
    """A params file is missing, malformed, or holds a bad value; the message names both."""


@functools.cache
def config_dir():
    """Folder of the default params files: a source checkout's config/ (the files its user
    edits; a colcon --symlink-install links to them too), else the installed package's
    share/sus/config, found through ament_index (AMENT_PREFIX_PATH) as ROS finds packages.
    """
    source = Path(__file__).resolve().parents[1] / 'config'
    if (source / 'vehicle.yaml').is_file():
        return source
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return Path(get_package_share_directory('sus')) / 'config'
    except PackageNotFoundError:
        raise ConfigError(f'no config/ of sus: none in a source tree ({source}), and no '
                          f'package sus on AMENT_PREFIX_PATH '
                          f'({os.environ.get("AMENT_PREFIX_PATH", "unset")}); source the '
                          f"workspace's install/setup.bash") from None


def read_yaml(path, what=''):
    """The YAML document of the file ``path``; ConfigError naming the file (as holding
    ``what``, e.g. 'suite') if it cannot be read or is not YAML."""
    try:
        return params_yaml.load(read_text(path))
    except NotAText as error:
        raise ConfigError(f'{path}: {error}') from None
    except UnicodeDecodeError as error:
        raise ConfigError(f'{path}: not a text file (byte {error.start} is not UTF-8)') from None
    except OSError as error:
        raise ConfigError(f'{path}: cannot read{" " + what if what else ""}: '
                          f'{error.strerror}') from error
    except yaml.YAMLError as error:
        raise ConfigError(f'{path}: not valid YAML: {yaml_problem(error)}') from error


def yaml_problem(error):
    """A yaml.YAMLError in one line, with the line and column of what is wrong: PyYAML's
    own text takes several and calls the file "<unicode string>"."""
    if not isinstance(error, yaml.MarkedYAMLError):
        return ' '.join(str(error).split())

    def where(mark):
        return f'line {mark.line + 1}, column {mark.column + 1}'

    problem, mark = error.problem or error.context, error.problem_mark or error.context_mark
    text = f'{problem} ({where(mark)})' if mark else problem
    context_mark = error.context_mark
    if error.problem and error.context:
        text += f', {error.context}'
        if context_mark and (context_mark.line, context_mark.column) != \
                (mark.line, mark.column):
            text += f' from {where(context_mark)}'
    return ' '.join(text.split())


def load_params_file(path, node_name=None):
    """Flat {dotted name: value} of the parameters ``path`` gives a node.

    Entries under ``/**`` apply to every node. With ``node_name`` (a node's name in the root
    namespace, ``plant``, or its fully qualified name, ``/vehicle2/plant``), so do those of
    every section rcl gives that node (``applies_to``: ``/*``, ``/**/plant``, ...), each
    overriding those above it in the file, as rclpy merges them. Every entry must be a node
    name's ``ros__parameters``, as rcl requires. Without ``node_name`` (the offline tools), a
    model section (SECTIONS) under a node name is refused: a node of that name alone would
    read it.
    """
    path = Path(path)
    entries = _node_entries(path)
    if node_name is None:
        _check_model_sections_are_shared(path, entries)
    params = {}
    for key, parameters in entries.items():
        if key == '/**' or node_name is not None and applies_to(key, node_name):
            params.update(_flatten(path, parameters))
    return params


#: A node name of a params file as rcl reads it: names (a letter or _ first) and the
#: wildcards ``*`` (one name) and ``**`` (any number of names) between slashes.
_NODE_KEY = re.compile(r'/?(?:\*\*?|[A-Za-z_]\w*)(?:/(?:\*\*?|[A-Za-z_]\w*))*', re.ASCII)


def applies_to(key, node_name):
    """Whether rcl gives the section ``key`` of a params file to the node ``node_name`` (as
    in load_params_file).

    rclpy (and rclcpp) match the key, made absolute, against the whole fully qualified name,
    each ``/*`` of it standing for one ``/name`` and ``/**`` for any number of them:
    ``/*`` is every node of the root namespace, ``/ns/*`` every node of /ns, ``/*/plant`` a
    plant one namespace down, ``/**/plant`` every plant, ``/ns/**/plant`` every plant under
    /ns, ``plant`` and ``/plant`` the root's.
    """
    key = key if key.startswith('/') else f'/{key}'
    name = node_name if node_name.startswith('/') else f'/{node_name}'
    return re.fullmatch(key.replace('/*', r'(/\w+)'), name, re.ASCII) is not None


def _node_entries(path):
    """{node name: its ros__parameters} of the params file ``path``."""
    document = read_yaml(path)
    if not isinstance(document, dict):
        raise ConfigError(f'{path}: expected a mapping of node names to ros__parameters')
    for key, entry in document.items():
        if not isinstance(entry, dict) or not isinstance(entry.get('ros__parameters'), dict):
            raise ConfigError(f'{path}: {key}: expected a ros__parameters mapping')
        # rcl would end every node reading it with a traceback.
        if not _NODE_KEY.fullmatch(str(key)):
            raise ConfigError(f'{path}: {key}: not a node name (names of letters, digits and '
                              f'_, not a digit first, or the wildcards * and **, between '
                              f'slashes)')
    return {str(key): entry['ros__parameters'] for key, entry in document.items()}


def _check_model_sections_are_shared(path, entries):
    """Refuse a model section (SECTIONS) of ``path`` under a node name rather than ``/**``."""
    for key, parameters in entries.items():
        # A section may be spelt as a mapping or in dotted names (``vehicle.sprung_mass_kg``).
        misplaced = [name for name in parameters if str(name).split('.')[0] in SECTIONS]
        if misplaced and key != '/**':
            raise ConfigError(f'{path}: {key}: {misplaced[0]}: a model section goes under /** '
                              f'(every node and the offline tools read it there)')


def load_params(paths, node_name=None):
    """Parameters from several files, later files overriding earlier ones.

    Returns {dotted name: (value, file)} so that errors can name the file a value came from.
    """
    params = {}
    for path in paths:
        for name, value in load_params_file(path, node_name).items():
            if node_name is None:
                _check_offline_name(path, name, value)
                _check_type(path, name, value)
            params[name] = (value, Path(path))
    return params


def _check_type(path, name, value):
    """Refuse a value of ``path`` for the parameter ``name`` of a section that is not of the
    ROS 2 type the nodes declare it with: rclpy refuses it (25000 for a double)."""
    prefix, _, key = name.partition('.')
    entry = SECTIONS[prefix][1].get(key) if prefix in SECTIONS else None
    problem = entry is not None and type_problem(entry, value)
    if problem:
        raise ConfigError(f'{path}: {name}: {problem}')


def type_problem(entry, value):
    """Why ``value``, read from a params file, is not of the ROS 2 type of schema entry
    ``entry``, '' if it is: the one rule by which the offline tools refuse what rclpy
    refuses as a node starts (an integer for a double, a double for an integer, a string
    for a number, ...)."""
    expected = ROS_TYPES[entry.type]
    found = params_yaml.ros_type(value)
    if found == expected or found == 'array' and expected.endswith(' array'):
        return ''
    if found is None:
        got = 'no value' if value is None else \
            f'{value!r}, which ROS 2 takes for no parameter (an array holds one type)'
    else:
        got = f'the {found} {value!r}'
    hint = ''
    if found == 'integer' and expected == 'double':
        hint = f': the nodes refuse an integer for a double, write {float(value)!r}'
    elif found == 'integer array' and expected == 'double array':
        hint = ': the nodes refuse integers for doubles, write each with a dot'
    return f'expected {_a(expected)}, got {got}{hint}'


def _a(noun):
    return f'an {noun}' if noun[0] in 'aeiou' else f'a {noun}'


def check_family(paths, family, option):
    """Refuse a section of the files ``paths``, given with ``option`` (--vehicle) as the
    files of ``family`` (a config/*.yaml name, vehicle), that is another family's (a law's):
    the offline tools read it from that family's files only, and would ignore it here."""
    for name, (_, path) in load_params(paths or ()).items():
        found = SECTIONS.get(name.partition('.')[0], (family,))[0]
        if found != family:
            raise ConfigError(f'{path}: {name}: a parameter of config/{found}.yaml, not of '
                              f'a {option} file: {FAMILY_HINTS[found]}')


def check_node_sections(paths, nodes, ros_parameters):
    """Refuse a section of the files ``paths`` under a node name none of ``nodes`` has
    ({name: the dataclass of its parameters}: sus.node_parameters.NODES), and in one of
    theirs, a key that node does not have (besides ``ros_parameters``, which every ROS node
    has: sus.nodes.parameters.ROS_PARAMETERS) or a value of another ROS type (type_problem).

    The offline tools read no node's section, but their files are the nodes' too (sus paper
    --nodes passes them on): what a node would refuse, or never read, is refused. The nodes
    are given: sus.config stays clear of them (and of rclpy).
    """
    for path in paths or ():
        for key, parameters in _node_entries(Path(path)).items():
            if key != '/**':
                _check_node_section(path, key, parameters, nodes, ros_parameters)


def _check_node_section(path, key, parameters, nodes, ros_parameters):
    name = key.rpartition('/')[2]
    wildcard = name in ('*', '**')
    if not wildcard and name not in nodes:
        raise ConfigError(f'{path}: {key}: no sus node is named {name} (known: '
                          f'{", ".join(nodes)}, or a wildcard: * or **)')
    known = {}
    for node in nodes if wildcard else [name]:
        known = {**schema(nodes[node]), **known}
    for parameter, value in _flatten(path, parameters).items():
        if parameter in ros_parameters:
            continue
        if parameter not in known:
            raise ConfigError(f'{path}: {key}: {parameter}: unknown parameter of '
                              f'{"every sus node" if wildcard else f"the {name} node"}')
        problem = type_problem(known[parameter], value)
        if problem:
            raise ConfigError(f'{path}: {key}: {parameter}: {problem}')


def _check_offline_name(path, name, value):
    """Refuse a parameter ``name`` of ``path`` that no section holds, and a section that is
    a value rather than a mapping of its parameters."""
    prefix, dot, _ = name.partition('.')
    if prefix not in KNOWN_SECTIONS:
        raise ConfigError(f'{path}: {name}: unknown section or parameter (known '
                          f'sections: {", ".join(sorted(SECTIONS))})')
    if prefix in SECTIONS and not dot:
        raise ConfigError(f'{path}: {name}: expected a mapping of its parameters, '
                          f'got {value!r}')


def section(params, prefix):
    """The entries of ``load_params`` output under ``prefix.``, prefix removed."""
    start = prefix + '.'
    return {name[len(start):]: value for name, value in params.items() if name.startswith(start)}


def build(section_params, prefix, factory, *args, read=()):
    """Call ``factory(*args, **values)``; a ParameterError, or a value out of the range of
    its schema entry, is raised as a ConfigError naming key and file (for a section none of
    whose values are in a file, the files ``read``)."""
    values = {name: value for name, (value, _) in section_params.items()}
    found = out_of_range(prefix, values)
    if found:
        key, problem = found
        raise ConfigError(f'{section_params[key][1]}: {prefix}: {key} {problem}')
    try:
        return factory(*args, **values)
    except (ParameterError, TypeError, ValueError) as error:
        # The files of the keys the error names, where it names some; else each file of
        # the section. In the order of the section's keys (not sorted by path): the line is
        # the same wherever the files are.
        named = [path for key, (_, path) in section_params.items()
                 if re.search(rf'(?<![\w.]){re.escape(key)}(?![\w.])', str(error))]
        files = list(dict.fromkeys(str(path) for path in named or
                                   [path for _, path in section_params.values()]))
        files = files or [str(path) for path in read] or ['(defaults)']
        raise ConfigError(f'{", ".join(files)}: {prefix}: {error}') from error


def out_of_range(prefix, values):
    """(key, why) of the first of ``values`` ({key: value} of section ``prefix``) outside its
    schema entry's range or choices, None if none is.

    Checked before the section is built: it names the key, where a check across keys
    cannot. What is unknown (a section, a key) the factory names.
    """
    entries = SECTIONS.get(prefix, ('', {}))[1]
    for key, value in values.items():
        problem = key in entries and _range_problem(entries[key], value)
        if problem:
            return key, problem
    return None


def _range_problem(entry, value):
    """Parameter.problem, but for an entry with an infinite bound (a mass, [0, inf]) one
    message for every number it refuses, NaN and inf included: the range alone would pass
    inf to the core, which says it in other words than the range says NaN's."""
    problem = entry.problem(value)
    if entry.choices or entry.range is None or all(map(math.isfinite, entry.range)):
        return problem
    numbers = value if isinstance(value, (list, tuple)) else [value]
    numbers = [x for x in numbers if isinstance(x, (int, float)) and not isinstance(x, bool)]
    if problem or not all(map(math.isfinite, numbers)):
        low, high = entry.range
        return f'must be a finite number in [{low:g}, {high:g}], got {value!r}'
    return None


def default_files(*names):
    return [config_dir() / f'{name}.yaml' for name in names]


def load_model(paths=None):
    """VehicleModel and the plant's stepping options from the vehicle params files.

    Returns ``(model, options)`` with options ``{'step_s': ..., 'substeps': ...}``, the
    keyword arguments of sus_plant.Plant and sus.simulation.simulate.
    """
    paths = paths or default_files('vehicle')
    return build_model(load_params(paths), read=paths)


def build_model(params, read=()):
    """``load_model`` from parameters as ``load_params`` gives them ({name: (value, source)})
    (read from the files ``read``, which errors name for a section none of them holds)."""
    vehicle = build(section(params, 'vehicle'), 'vehicle', VehicleParams.from_params,
                    read=read)
    damper = build(section(params, 'damper'), 'damper', make_damper, read=read)
    options = build(section(params, 'plant'), 'plant', _plant_options, read=read)
    return VehicleModel(vehicle, damper), options


def load_law(name, damper, paths=None, vehicle=None):
    """The control law ``name`` with its parameters from the controllers params files.

    ``vehicle`` (VehicleParams) is needed by a law designed on the vehicle model (lqr).
    """
    if name not in LAWS:
        raise ConfigError(f'unknown law {name!r}; known: {", ".join(sorted(LAWS))}')
    paths = paths or default_files('controllers')
    return build(section(load_params(paths), name), name, make_law, name, damper, vehicle,
                 read=paths)


def load_sensors(plant_rate_hz, paths=None):
    """The vehicle's sensors (sus_plant.sensors.VehicleSensors) from the sensors params files,
    read at ``plant_rate_hz`` [Hz]."""
    paths = paths or default_files('sensors')
    return build(section(load_params(paths), 'sensors'), 'sensors', make_sensors, plant_rate_hz,
                 read=paths)


def load_estimator(sample_s, paths=None):
    """The estimator of sensor mode (sus_controller.estimator.VelocityEstimator) from the
    sensors params files, sampling every ``sample_s`` [s]."""
    paths = paths or default_files('sensors')
    return build(section(load_params(paths), 'estimator'), 'estimator', VelocityEstimator,
                 sample_s, read=paths)


def load_road(name, axle_positions_m, paths=None, overrides=None,
              overrides_from='(command line)'):
    """The road profile ``name`` with its parameters from the roads params files, then
    ``overrides`` ({key: value}), which errors say came from ``overrides_from``."""
    paths = paths or default_files('roads')
    params = section(load_params(paths), name)
    overrides = overrides or {}
    # The road's constructor would name an unknown key as a Python TypeError; an unknown
    # road, make_road names.
    known = ROAD_SCHEMAS.get(name)
    unknown = [key for key in overrides if known is not None and key not in known]
    if unknown:
        raise ConfigError(f'{overrides_from}: {name}: unknown parameter(s): '
                          f'{", ".join(unknown)} (known: {", ".join(known)})')
    params.update({key: (value, Path(overrides_from)) for key, value in overrides.items()})
    return build(params, name, make_road, name, axle_positions_m, read=paths)


def _plant_options(rate_hz, substeps, clock_period_steps):
    if isinstance(rate_hz, bool) or not isinstance(rate_hz, (int, float)) or not rate_hz > 0:
        raise ParameterError(f'rate_hz must be a number > 0, got {rate_hz!r}')
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise ParameterError(f'substeps must be an integer >= 1, got {substeps!r}')
    step_ns(rate_hz)   # the nodes' stamps step by whole nanoseconds: a rate they refuse
    return {'step_s': 1.0 / rate_hz, 'substeps': substeps}


def _flatten(path, mapping, prefix=''):
    """{dotted name: value} of a nested ``mapping`` of ``path``; a name spelt both nested
    and dotted (``vehicle: {m: 1}`` and ``vehicle.m: 2``) is a key given twice."""
    flat = {}
    for key, value in mapping.items():
        name = f'{prefix}{key}'
        found = _flatten(path, value, name + '.') if isinstance(value, dict) else {name: value}
        twice = sorted(set(flat) & set(found))
        if twice:
            raise ConfigError(f'{path}: {twice[0]}: given twice (nested and dotted)')
        flat.update(found)
    return flat
