"""Node parameters: declared from the schema, their defaults from the project's params files.

Every parameter of a node is declared with a descriptor built from its schema entry
(sus_plant.schema: description with the unit, range, read-only unless the schema lets it
change), its default taken from config/*.yaml, so ``ros2 param describe`` shows what it
means and ``--params-file`` or ``-p`` override it. Values are checked by building the core
object they configure: at start-up a bad value ends the node with one ConfigError line
naming the key and the file it came from; at run time the change is refused with the
core's reason. A run-time set, made or refused, is logged and said on /diagnostics.
"""

import reprlib
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException, ParameterNotDeclaredException
from rclpy.parameter import Parameter

from sus.config import (
    SECTIONS,
    ConfigError,
    config_dir,
    load_params,
    load_params_file,
    out_of_range,
    section,
)
from sus.node_parameters import NODES
from sus.topics import PARAMETERS, REFUSED_SETS, status_name
from sus_plant import ParameterError
from sus_plant.schema import schema

NODES_FILE = 'nodes.yaml'
#: The parameters every ROS node has (Jazzy).
ROS_PARAMETERS = {'use_sim_time', 'start_type_description_service'}
#: The ROS type of a parameter declared without a value, by its schema type.
UNSET_TYPES = {float: Parameter.Type.DOUBLE, int: Parameter.Type.INTEGER,
               bool: Parameter.Type.BOOL, str: Parameter.Type.STRING,
               tuple: Parameter.Type.DOUBLE_ARRAY}
#: The refused sets are said at most once in this time [s]: a caller may send them at any
#: rate, and they are answered by the executor that serves the node's loop.
REFUSED_SAID_EVERY_S = 1.0
#: The longest line said of a refused set: the caller chooses the length of its names.
REFUSED_LINE_CHARACTERS = 300


def _config_defaults(file_name, prefix):
    """{key: value} of section ``prefix`` of config/<file_name>.yaml."""
    params = section(load_params([config_dir() / file_name]), prefix)
    return {key: value for key, (value, _) in params.items()}


def descriptor(entry):
    """The ParameterDescriptor of schema entry ``entry`` (a sus_plant.schema.Parameter)."""
    result = ParameterDescriptor(description=entry.text, read_only=entry.read_only)
    if entry.range is not None and entry.type in (int, float):
        low, high = entry.range
        if entry.type is int:
            result.integer_range = [IntegerRange(from_value=low, to_value=high, step=1)]
        else:
            result.floating_point_range = [
                FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)]
    return result


def check_params_files(argv, node_name):
    """Refuse the ``--params-file`` files of ``argv`` that cannot be read, are not params
    files (an empty one included) or name a parameter no sus schema knows: one ConfigError
    naming the file and the key, before ROS reads them (rcl would raise a traceback, or
    ignore an unknown key).
    """
    for path in _ros_arguments(argv)[0]:
        for name in load_params_file(path, node_name):
            prefix, _, key = name.partition('.')
            known = key in SECTIONS[prefix][1] if prefix in SECTIONS \
                else any(name in schema(own) for own in NODES.values()) \
                or name in ROS_PARAMETERS
            if not known:
                raise ConfigError(f'{path}: {name}: unknown parameter')


class NodeParameters:
    """The parameters of ``node``, knowing which file or argument each value came from.

    ``argv`` is the node's command line (its ``--ros-args`` part is read).
    """

    def __init__(self, node, argv):
        self.node = node
        self.files, self.assigned = _ros_arguments(argv)
        # Checked under the node's own name before rcl read the files (sus.nodes.main);
        # renamed (-r __node:=, __ns:=), the node has the sections of its new name.
        check_params_files(argv, node.get_fully_qualified_name())
        self._setting = None   # the section a parameter set being checked changes
        self._watched = {}          # {prefix: (build, apply)}
        self._watched_values = {}   # {name: (check, apply)}
        self._pending = []
        self._changes = []   # (name, value before, value after) of the set being made
        self._refused = 0    # run-time sets refused, in all
        self._unsaid = 0     # of them, those since the last said
        self._last_refused = None   # (parameters, reason) of the last
        # Running while refused sets come: one is said as it comes, the others at its ticks.
        self._refusal_timer = node.create_timer(
            REFUSED_SAID_EVERY_S, self._say_refused, autostart=False,
            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._note_refusals()

    def declare(self, name, default, entry):
        """Declare ``name`` with ``default`` (None: no value) and the descriptor of schema
        entry ``entry``; return its value, which must be one of the entry's choices."""
        if default is None:
            default = UNSET_TYPES[entry.type]
        elif isinstance(default, tuple):
            default = list(default)
        try:
            value = self.node.declare_parameter(name, default, descriptor(entry)).value
        except ParameterException as error:
            reason = str(error).removesuffix(f': {name}')
            raise ConfigError(f'{self.source(name)}: {name}: {reason}') from None
        if entry.choices and entry.problem(value):
            raise ConfigError(f'{self.source(name)}: {name}: {entry.problem(value)}')
        return value

    def declare_own(self, node_name):
        """Declare the node's own parameters, those of ``node_name`` in sus.node_parameters
        (defaults: that section of config/nodes.yaml); return them as that dataclass."""
        parameters = NODES[node_name]
        defaults = load_params_file(config_dir() / NODES_FILE, node_name)
        return parameters(**{name: self.declare(name, defaults.get(name), entry)
                             for name, entry in schema(parameters).items()})

    def declare_section(self, prefix, keys=None):
        """Declare ``prefix.key`` for each key of section ``prefix`` of sus.config.SECTIONS
        (or only ``keys``), defaults from its config file; return {key: value}."""
        file_name, entries = SECTIONS[prefix]
        defaults = _config_defaults(f'{file_name}.yaml', prefix)
        for key in keys or entries:
            self.declare(f'{prefix}.{key}', defaults.get(key), entries[key])
        return self.section(prefix)

    def section(self, prefix):
        """{key: value} of the declared parameters ``prefix.*`` that have a value."""
        return {key: parameter.value
                for key, parameter in self.node.get_parameters_by_prefix(prefix).items()
                if parameter.type_ != Parameter.Type.NOT_SET}

    def build(self, prefix, factory, *args, values=None):
        """``factory(*args, **values)`` (values default: the section), the values also
        checked against their schema entries (ranges of arrays and choices, which ROS does
        not check); errors name the file."""
        values = self.section(prefix) if values is None else values
        found = out_of_range(prefix, values)
        if found:
            key, problem = found
            raise ConfigError(f'{self.source(f"{prefix}.{key}")}: {prefix}.{key}: {problem}')
        try:
            return factory(*args, **values)
        except (ParameterError, TypeError, ValueError) as error:
            # The declared keys too: a required one left unset is named by the error.
            keys = set(values) | set(self.node.get_parameters_by_prefix(prefix))
            key = next((key for key in sorted(keys, key=len, reverse=True)
                        if key in str(error)), None)
            if key is None:
                raise ConfigError(f'{self.source(prefix)}: {prefix}: {error}') from None
            raise ConfigError(f'{self.source(f"{prefix}.{key}")}: {prefix}.{key}: '
                              f'{error}') from None

    def source(self, name):
        """Where the value of ``name`` comes from: a parameter set while it is checked, the
        command line, a file, or a default."""
        if self._setting is not None and (name + '.').startswith(self._setting + '.'):
            return '(parameter set)'
        if name in self.assigned or any(key.startswith(name + '.') for key in self.assigned):
            return '(command line)'
        node_name = self.node.get_fully_qualified_name()
        for path in reversed(self.files):
            try:
                keys = load_params_file(path, node_name)
            except ConfigError:
                continue
            if name in keys or any(key.startswith(name + '.') for key in keys):
                return str(path)
        prefix = name.split('.')[0]
        default_file = f'{SECTIONS[prefix][0]}.yaml' if prefix in SECTIONS else NODES_FILE
        return str(config_dir() / default_file)

    def watch(self, prefix, build, apply):
        """Check each run-time change under ``prefix.`` by ``build(values)`` before it is made,
        then hand the built object to ``apply``. Call after declaring everything.
        """
        self._listen()
        self._watched[prefix] = (build, apply)

    def watch_value(self, name, check, apply):
        """Check each run-time change of the parameter ``name`` by ``check(value)`` (why it
        is refused, '' if it is not) before it is made, then hand the value to ``apply``."""
        self._listen()
        self._watched_values[name] = (check, apply)

    def _listen(self):
        if not (self._watched or self._watched_values):
            self.node.add_on_set_parameters_callback(self._check)
            self.node.add_post_set_parameters_callback(self._apply)

    def _note_refusals(self):
        """Have the node's set_parameters_atomically, which its parameter services call, note
        what it refuses: rclpy refuses read-only, wrong types, out-of-range values and
        unknown names before any set callback, and tells only the caller."""
        set_parameters_atomically = self.node.set_parameters_atomically

        def noted(parameters):
            try:
                result = set_parameters_atomically(parameters)
            except ParameterNotDeclaredException as error:
                self._note_refused(parameters, str(error))
                raise
            if not result.successful:
                self._note_refused(parameters, result.reason)
            return result

        self.node.set_parameters_atomically = noted

    def _note_refused(self, parameters, reason):
        # Only counted here (the caller sets the rate); said now if none was in the last
        # REFUSED_SAID_EVERY_S, else by the timer.
        self._refused += 1
        self._unsaid += 1
        self._last_refused = parameters, reason
        if self._refusal_timer.is_canceled():
            self._say_refused()
            self._refusal_timer.reset()

    def _say_refused(self):
        if not self._unsaid:
            self._refusal_timer.cancel()   # a quiet period: the next refused is said at once
            return
        parameters, reason = self._last_refused
        values = ', '.join(f'{p.name} to {reprlib.repr(p.value)}' for p in parameters)
        said = f'refused a set of {values}: {reason}'
        if len(said) > REFUSED_LINE_CHARACTERS:
            said = said[:REFUSED_LINE_CHARACTERS - 3] + '...'
        if self._unsaid > 1:
            said += f' ({self._unsaid - 1} more not logged)'
        self._unsaid = 0
        # Not keyed by the parameter: in this status that key says the value it was set to.
        self._say(said, [KeyValue(key=REFUSED_SETS, value=str(self._refused))])

    def _check(self, parameters):
        self._pending, self._changes = [], []
        for parameter in parameters:
            if parameter.name == 'use_sim_time':
                # The node's clock, and so every stamp it gives, comes from it.
                return SetParametersResult(successful=False,
                                           reason='use_sim_time: fixed for the run, set as '
                                                  'the node starts')
            if parameter.name in self._watched_values:
                check, apply = self._watched_values[parameter.name]
                reason = check(parameter.value)
                if reason:
                    return SetParametersResult(successful=False,
                                               reason=f'{parameter.name}: {reason}')
                self._pending.append((apply, parameter.value))
        for prefix, (build, apply) in self._watched.items():
            start = prefix + '.'
            changes = {p.name[len(start):]: p.value for p in parameters
                       if p.name.startswith(start)}
            if not changes:
                continue
            before = self.section(prefix)
            values = {**before, **changes}
            self._setting = prefix   # what its values are checked with comes from the set
            try:
                built = build(values)
            except (ConfigError, ParameterError, TypeError, ValueError) as error:
                return SetParametersResult(successful=False, reason=str(error))
            finally:
                self._setting = None
            self._pending.append((apply, built))
            self._changes += [(f'{start}{key}', before.get(key), value)
                              for key, value in changes.items() if value != before.get(key)]
        return SetParametersResult(successful=True)

    def _apply(self, parameters):
        for apply, built in self._pending:
            apply(built)
        # Said where it is made, and on /diagnostics (so in a recorded run's bag), as
        # nothing else tells of it: the run's description holds the start values.
        for name, before, after in self._changes:
            self._say(f'{name} set at run time: {before!r} -> {after!r}',
                      [KeyValue(key=name, value=repr(after))])
        self._pending, self._changes = [], []

    def _say(self, said, values):
        """Log ``said`` at WARN and publish it in the node's ``<node>: parameters`` status,
        with ``values``."""
        self.node.get_logger().warning(said)
        self.node.publications.diagnostics.publish(DiagnosticArray(status=[
            DiagnosticStatus(level=DiagnosticStatus.WARN, message=said,
                             name=status_name(self.node.get_name(), PARAMETERS),
                             hardware_id=self.node.get_name(), values=values)]))


def _ros_arguments(argv):
    """Params files and ``-p`` names of the ``--ros-args`` parts of ``argv``."""
    files, assigned = [], set()
    in_ros_args = False
    words = iter(argv or [])
    for word in words:
        if word == '--ros-args':
            in_ros_args = True
        elif word == '--':
            in_ros_args = False
        elif in_ros_args and word == '--params-file':
            files.append(Path(next(words, '')))
        elif in_ros_args and word in ('-p', '--param'):
            assigned.add(next(words, '').partition(':=')[0].rpartition(':')[2])
    return files, assigned
