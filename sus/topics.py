"""The topic contract of docs/topics.md as plain values, and the parser of its statuses.

Topic names, message types, QoS depths, the corners, the frames, and the /diagnostics
statuses the nodes publish: their names, their keys, and ``parse``, which turns a
DiagnosticStatus into a typed value. No rclpy here: sus.nodes.interface builds the QoS
profiles from these values, and what only reads names or statuses (the CLI, the bag tools,
the bench, tests) imports them without starting ROS.
"""

from dataclasses import dataclass, field, fields

from sus_plant import CORNERS

# -- topics ------------------------------------------------------------------------------

# Relative names, so that a namespace (-r __ns:=/vehicle2) moves the whole set.
ROAD_TOPIC = 'road/heights'
SUSPENSION_TOPIC = 'suspension/state'
BODY_TOPIC = 'body/corner_state'
WHEEL_TOPIC = 'wheel/state'
#: The per-corner states in the order the plant publishes them, back to back, each step.
STATE_TOPICS = (SUSPENSION_TOPIC, BODY_TOPIC, WHEEL_TOPIC)
IMU_TOPIC = 'body/imu'
ODOMETRY_TOPIC = 'body/odometry'
COMMAND_TOPIC = 'damper/command'
APPLIED_TOPIC = 'damper/applied'
CLOCK_TOPIC = '/clock'
DIAGNOSTICS_TOPIC = '/diagnostics'
# What each sensor of sus_plant.sensors.SENSORS holds, published by the plant on request.
SENSOR_TOPICS = {
    'corner_accelerometer': 'sensors/corner_acceleration',
    'wheel_accelerometer': 'sensors/wheel_acceleration',
    'deflection_sensor': 'sensors/deflection',
}

JOINT_STATE = 'sensor_msgs/msg/JointState'
#: {topic: message type} of every topic of the contract but the sensors', in the order of
#: docs/topics.md.
TYPES = {
    ROAD_TOPIC: JOINT_STATE,
    SUSPENSION_TOPIC: JOINT_STATE,
    BODY_TOPIC: JOINT_STATE,
    WHEEL_TOPIC: JOINT_STATE,
    IMU_TOPIC: 'sensor_msgs/msg/Imu',
    ODOMETRY_TOPIC: 'nav_msgs/msg/Odometry',
    COMMAND_TOPIC: JOINT_STATE,
    APPLIED_TOPIC: JOINT_STATE,
    CLOCK_TOPIC: 'rosgraph_msgs/msg/Clock',
    DIAGNOSTICS_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
}
SENSOR_TYPES = dict.fromkeys(SENSOR_TOPICS.values(), JOINT_STATE)


def resolved(topic, namespace='/'):
    """``topic`` as a node in ``namespace`` resolves it: ``/damper/command`` in the root."""
    if topic.startswith('/'):
        return topic
    return f'{namespace.rstrip("/")}/{topic}'


# -- time (docs/topics.md, "Conventions") -----------------------------------------------

NS_PER_S = 1_000_000_000


def stamp_to_ns(stamp):
    """A header stamp (``sec``, ``nanosec``) in ns."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def set_stamp(stamp, ns):
    """Set a header stamp (``sec``, ``nanosec``) to ``ns``."""
    stamp.sec, stamp.nanosec = divmod(ns, NS_PER_S)


# -- QoS (docs/topics.md, "QoS") -----------------------------------------------------------

# Every writer is reliable and volatile, keep-last; the depths below.
RELIABILITY = 'reliable'
DURABILITY = 'volatile'
# What a loop reads (the states: controllers; commands and road samples: the plant; /clock:
# the road) it takes best effort. A sample sent again comes too late for a loop, and a
# reliable reader costs both sides an exchange of heartbeats and acknowledgements, each a
# wake-up of a DDS thread (docs/deployment.md, "Where the CPU goes"). Shared memory drops
# nothing a reader keeps up with; over a network a lost sample is a step without it
# (counted: a late command, a late road sample), not a wait for it to be sent again.
# Observers (recorders, `ros2 topic echo`) read reliable, and the writers resend to them.
LOOP_RELIABILITY = 'best_effort'
# Writers keep their newest 5 s of samples (at 1 kHz) for the reliable readers that have
# not acknowledged them: a sample the transport dropped on the way to a recorder starved of
# CPU is sent again, not lost. A reader asks again after a writer's heartbeat, which Fast
# DDS sends every 3 s at the latest. Keep-last never blocks the writer.
WRITER_DEPTH = 5000
# In lockstep the plant's writers keep every state until each reliable reader has it: a
# slow recorder falls behind (and the plant waits for it at the end) but loses nothing.
LOCKSTEP_DEPTH = 100_000
# A controller's state readers: keep-last 1, so that a late reader gets the newest sample.
# The writers keep WRITER_DEPTH: with keep-last 1 a state the transport dropped on the way
# to a recorder was never sent again (36-465 of each state topic lost in 20 s runs while a
# second controller joined, none with 5000).
STATE_DEPTH = 1
# The plant's command reader: deep enough that another writer's commands (a second
# controller during a swap, a stray publisher) cannot push the owner's out before the plant
# takes them; the arbiter drops the stale ones.
COMMAND_READER_DEPTH = 10
# The road runs ahead of the plant; the reader keeps every sample until it is due.
ROAD_READER_DEPTH = 100
# The road's /clock reader: shallow, as the states'.
CLOCK_DEPTH = 10
# The readers of /diagnostics (sus up, sus switch, sus bench); the road's, plant's and
# controllers' writers of it keep WRITER_DEPTH.
DIAGNOSTICS_DEPTH = 10
# How long a node ending waits for reliable readers to acknowledge what it published [s].
ACK_PATIENCE_S = 10.0
# While waiting to start, the plant repeats /clock t_0 and state 0 this often [ns].
HANDSHAKE_RETRY_NS = 100_000_000

# -- corners and frames ------------------------------------------------------------------

CORNER_NAMES = list(CORNERS)
BODY_FRAME = 'base_link'
ODOMETRY_FRAME = 'odom'
FAIL_SAFE_FRAME = 'fail_safe'   # frame_id of damper/applied while the watchdog holds

# -- /diagnostics statuses ---------------------------------------------------------------

# DiagnosticStatus levels, as Status.level gives them.
OK, WARN, ERROR, STALE = range(4)

PLANT_NODE = 'plant'
LOOP = 'loop'
CONTROLLER = 'controller'
PUBLISHED = 'published'
PARAMETERS = 'parameters'   # ``<node>: parameters``: a parameter set at run time
# Its value in a ``<node>: parameters`` status saying a set the node refused: the total.
REFUSED_SETS = 'refused sets'


def says_a_refused_set(status):
    """Whether a ``<node>: parameters`` status (anything with ``values`` of ``key`` /
    ``value``) says a set the node refused, not one it made."""
    return any(pair.key == REFUSED_SETS for pair in status.values)


def status_name(node, kind):
    """The name of ``node``'s status ``kind``: ``plant: loop``, ``road: published``; a
    recorder's per topic is ``recorder: /topic``."""
    return f'{node}: {kind}'


LOOP_STATUS = status_name(PLANT_NODE, LOOP)
CONTROLLER_STATUS = status_name(PLANT_NODE, CONTROLLER)


def percentiles(text):
    """``'12/40/95'`` -> (12.0, 40.0, 95.0): percentiles and maximum [us]."""
    return tuple(float(value) for value in text.split('/'))


def _value(key, parse=str):
    """A status field read from the value of ``key``, converted by ``parse``; None when the
    status lacks the key or its value is empty."""
    return field(default=None, metadata={'key': key, 'parse': parse})


def _with_keys(cls):
    """Give a status class ``KEYS``: {attribute: status key} of its values."""
    cls.KEYS = {f.name: f.metadata['key'] for f in fields(cls) if 'key' in f.metadata}
    return cls


@dataclass(frozen=True)
class Status:
    """A status of a node: one that is none of the kinds below keeps its values in ``extra``.

    ``level`` is diagnostic_msgs' (OK, WARN, ERROR, STALE); ``extra`` holds, as the strings
    they came as, the values of the keys the kind does not know and those that did not
    convert.
    """

    node: str
    level: int
    message: str
    extra: dict = field(default_factory=dict)


@_with_keys
@dataclass(frozen=True)
class LoopStatus(Status):
    """``plant: loop``, at 1 Hz: the loop timing of the last second (``window_*``) and of
    the run, and the commands and road samples it received. Durations in us."""

    window_steps: int = _value('window steps', int)
    window_lateness_us: tuple = _value('window lateness p50/p99/max [us]', percentiles)
    window_latency_us: tuple = _value('window latency p50/p99/max [us]', percentiles)
    window_road_samples_late: int = _value('window road samples late', int)
    mode: str = _value('mode')
    sim_time_s: float = _value('sim time [s]', float)
    steps: int = _value('steps', int)
    wall_time_s: float = _value('wall time [s]', float)
    lateness_us: tuple = _value('lateness p50/p99/p99.9/max [us]', percentiles)
    overruns: int = _value('overruns', int)
    missed_steps: int = _value('missed steps', int)
    latency_us: tuple = _value('latency p50/p99/max [us]', percentiles)
    commands_in_time_percent: float = _value('commands in time [%]', float)
    commands_received: int = _value('commands received', int)
    commands_rejected: int = _value('commands rejected', int)
    last_rejection: str = _value('last rejection')
    commands_stale: int = _value('commands stale', int)
    command_timeouts: int = _value('command timeouts', int)
    road_samples_late: int = _value('road samples late', int)
    road_samples_rejected: int = _value('road samples rejected', int)
    road_samples_foreign: int = _value('road samples of another writer', int)
    fail_safe_steps_behind: int = _value('fail-safe steps while behind', int)
    steps_spinning: int = _value('steps spinning', int)   # lockstep: see sus.nodes.pacing
    other_runs: str = _value('other runs')   # '' unless another run shares the domain
    run_id: str = _value('run id')   # the plant's run_id parameter


@_with_keys
@dataclass(frozen=True)
class ControllerStatus(Status):
    """``plant: controller``, at 1 Hz and at once on a swap, a trip or a resumption: the
    controller the plant follows (None before the first), its swaps and the watchdog."""

    controller: str = _value('controller')
    owner: str = _value('owner')   # the dampers' owner; '' until one is named or commands
    step: int = _value('step', int)
    command_step: int = _value('newest command answers step', int)
    fail_safe: str = _value('fail-safe')   # 'engaged' or 'off'
    fail_safe_since_step: int = _value('fail-safe since step', int)
    fail_safe_current_A: float = _value('fail-safe current [A]', float)
    watchdog_timeout_steps: int = _value('watchdog timeout [steps]', int)
    fail_safe_events: int = _value('fail-safe events', int)
    fail_safe_steps: int = _value('fail-safe steps', int)
    last_fail_safe: str = _value('last fail-safe')
    swaps: int = _value('swaps', int)
    last_swap: str = _value('last swap')   # '/a -> /b at step k, gap g steps'
    last_swap_gap_steps: int = _value('last swap gap [steps]', int)
    last_swap_gap_before_first_command_steps: int = _value(
        'last swap gap before the first command [steps]', int)
    largest_swap_gap_steps: int = _value('largest swap gap [steps]', int)
    commands_late: int = _value('commands late', int)
    commands_ignored: int = _value('commands ignored', int)
    # Of them, those of a controller never given the dampers, and the latest one's name.
    commands_of_strangers_ignored: int = _value('commands of strangers ignored', int)
    last_stranger: str = _value('last stranger')
    commands_duplicated: int = _value('commands duplicated', int)
    last_duplicate: str = _value('last duplicate')
    # Under the owner's name by a writer of another node (docs/topics.md, "Controllers").
    commands_impersonated: int = _value('commands impersonated', int)
    last_impersonation: str = _value('last impersonation')
    commands_of_writers_not_yet_named: int = _value('commands of writers not yet named', int)


@_with_keys
@dataclass(frozen=True)
class RecorderStatus(Status):
    """``<recorder>: <topic>``, at 1 Hz: what the recorder received on ``topic``; ``gaps``
    and ``missing`` only on a topic whose stamps form one sequence."""

    topic: str = None
    count: int = _value('count', int)
    rate_hz: float = _value('rate_hz', float)
    bytes: int = _value('bytes', int)
    gaps: int = _value('gaps', int)
    missing: int = _value('missing', int)
    period_ns: int = _value('period_ns', int)


@dataclass(frozen=True)
class PublishedReport(Status):
    """``<node>: published``, once at a node's end: {resolved topic: messages published}
    (/diagnostics included, the report counted)."""

    counts: dict = field(default_factory=dict)


#: The status keys of every kind.
STATUS_KEYS = frozenset(key for kind in (LoopStatus, ControllerStatus, RecorderStatus)
                        for key in kind.KEYS.values())
_KINDS = {LOOP: LoopStatus, CONTROLLER: ControllerStatus}


def parse(status):
    """The typed value of a DiagnosticStatus (anything with ``name``, ``level``,
    ``message`` and ``values`` of ``key`` / ``value``).

    The kind comes from the name: ``<node>: loop``, ``<node>: controller``,
    ``<node>: published``, ``<node>: /topic`` (a recorder's); any other gives a Status.
    Values are converted as the kind's fields say, an empty one to None; a key the kind does
    not know, or a value that does not convert, goes to ``extra`` as it came (any node may
    publish on /diagnostics).
    """
    node, _, kind = status.name.partition(': ')
    level = status.level
    level = int.from_bytes(level, 'little') if isinstance(level, bytes) else int(level)
    extra = {pair.key: pair.value for pair in status.values}
    if kind == PUBLISHED:
        counts = {topic: int(count) for topic, count in extra.items() if count.isdigit()}
        return PublishedReport(node, level, status.message, counts=counts,
                               extra={k: v for k, v in extra.items() if k not in counts})
    cls, known = _KINDS.get(kind, Status), {}
    if kind.startswith('/'):
        cls, known['topic'] = RecorderStatus, kind
    for f in fields(cls):
        key = f.metadata.get('key')
        if key in extra:
            try:
                known[f.name] = f.metadata['parse'](extra[key]) if extra[key] else None
            except ValueError:
                continue
            del extra[key]
    return cls(node, level, status.message, extra=extra, **known)
