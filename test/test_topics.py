"""sus.topics: the one place of the topic contract's names and keys, its status parser, and
sus.diagnostics' watcher of the statuses."""

import ast
import fnmatch
import re
import subprocess
import sys
from collections import namedtuple
from pathlib import Path

import pytest

from sus import topics
from sus.diagnostics import StatusWatcher
from sus.topics import (
    CONTROLLER_STATUS,
    LOOP_STATUS,
    OK,
    WARN,
    ControllerStatus,
    LoopStatus,
    PublishedReport,
    RecorderStatus,
    Status,
    parse,
    resolved,
)

ROOT = Path(__file__).resolve().parents[1]
# Written against docs/topics.md alone, as a third party would: it imports nothing of sus.
THIRD_PARTY = ('test/acme_ride/*',)

KeyValue = namedtuple('KeyValue', 'key value')
FakeStatus = namedtuple('FakeStatus', 'name level message values')
FakeArray = namedtuple('FakeArray', 'status')
Stray = namedtuple('Stray', 'path line text why')


def status(name, values=(), level=b'\x00', message='ok'):
    """A DiagnosticStatus look-alike; ``values`` by attribute of the kind, or raw keys."""
    return FakeStatus(name, level, message, [KeyValue(k, v) for k, v in dict(values).items()])


def loop_values(**values):
    return {LoopStatus.KEYS[name]: value for name, value in values.items()}


def controller_values(**values):
    return {ControllerStatus.KEYS[name]: value for name, value in values.items()}


# -- no name or key written anywhere else --------------------------------------------------

TOPIC_NAMES = [*topics.TYPES, *topics.SENSOR_TOPICS.values()]
STATUS_SUFFIXES = tuple(f': {kind}' for kind in (topics.LOOP, topics.CONTROLLER,
                                                 topics.PUBLISHED))
FRAMES = {topics.BODY_FRAME, topics.ODOMETRY_FRAME, topics.FAIL_SAFE_FRAME}
# A key that is a plain word (mode, step, controller, count, ...) is also a parameter, a node
# or a config key: only the others are looked for, where a key is used as one.
KEYS = {key for key in topics.STATUS_KEYS if not key.isidentifier()}


def _is_topic(text):
    """``text`` names a topic of the contract: alone, resolved in a namespace, or as a part
    of ``NAME:TYPE`` or a remapping ``FROM:=TO``."""
    for part in re.split(r':=?', text):
        if part and not any(c.isspace() for c in part) and any(
                part == name or part.endswith('/' + name.lstrip('/')) for name in TOPIC_NAMES):
            return True
    return False


def _key_uses(tree):
    """The string constants of ``tree`` used as a status key: an index, ``.get``'s first
    argument, a ``key=`` argument, the first of a (key, value) pair."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Subscript):
            yield node.slice
        elif isinstance(node, ast.Call):
            if isinstance(node.func, ast.Attribute) and node.func.attr == 'get' and node.args:
                yield node.args[0]
            yield from (keyword.value for keyword in node.keywords if keyword.arg == 'key')
        elif isinstance(node, ast.Tuple) and len(node.elts) == 2:
            yield node.elts[0]


def _docstrings(tree):
    return {id(node.body[0].value) for node in ast.walk(tree)
            if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef,
                                 ast.AsyncFunctionDef))
            and node.body and isinstance(node.body[0], ast.Expr)
            and isinstance(node.body[0].value, ast.Constant)}


def strays():
    """[Stray] of every Python file of the repository (tracked or new) but sus/topics.py."""
    try:
        listed = subprocess.run(['git', 'ls-files', '--cached', '--others', '--exclude-standard',
                                 '*.py'], cwd=ROOT, capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        pytest.skip('not a git working tree')
    found = []
    for path in listed.stdout.split():
        if path == 'sus/topics.py' or any(fnmatch.fnmatch(path, p) for p in THIRD_PARTY) \
                or not (ROOT / path).is_file():
            continue
        tree = ast.parse((ROOT / path).read_text(), path)
        docstrings = _docstrings(tree)
        keys = {id(node) for node in _key_uses(tree)}
        indices = {id(node.slice) for node in ast.walk(tree) if isinstance(node, ast.Subscript)}
        for node in ast.walk(tree):
            if not isinstance(node, ast.Constant) or not isinstance(node.value, str) \
                    or id(node) in docstrings:
                continue
            text = node.value
            why = ('topic name' if _is_topic(text)
                   else 'status name' if text.endswith(STATUS_SUFFIXES)
                   else 'frame' if text in FRAMES and id(node) not in indices
                   else 'status key' if text in KEYS and id(node) in keys
                   else None)
            if why:
                found.append(Stray(path, node.lineno, text, why))
    return sorted(found)


def test_names_and_keys_are_written_in_sus_topics_only():
    found = strays()
    assert not found, '\n' + '\n'.join(
        f'{s.path}:{s.line}: {s.why} {s.text!r} (use sus.topics)' for s in found)


def test_the_stray_search_finds_each_kind():
    command, key = topics.COMMAND_TOPIC, LoopStatus.KEYS['missed_steps']
    assert _is_topic(resolved(topics.DIAGNOSTICS_TOPIC))
    assert _is_topic(f'{command}:=shadow/{command}')
    assert _is_topic(f'{resolved(command)}:{topics.JOINT_STATE}')
    assert not _is_topic(f'waiting for a controller on {resolved(command)}')
    assert f'{{node}}: {topics.PUBLISHED}'.endswith(STATUS_SUFFIXES)
    tree = ast.parse(f'values[{key!r}], values.get({key!r}), KeyValue(key={key!r}), '
                     f'({key!r}, value), print({key!r})')
    assert [node.value for node in _key_uses(tree)] == [key] * 4


def test_the_contract_imports_without_rclpy():
    code = "import sys; sys.modules['rclpy'] = None; import sus.topics, sus.diagnostics"
    assert subprocess.run([sys.executable, '-c', code], cwd=ROOT).returncode == 0


def test_names():
    command = topics.COMMAND_TOPIC
    assert not command.startswith('/')   # a namespace moves it
    assert resolved(command) == f'/{command}'
    assert resolved(command, '/vehicle2') == f'/vehicle2/{command}'
    assert resolved(topics.CLOCK_TOPIC, '/vehicle2') == topics.CLOCK_TOPIC
    assert set(topics.SENSOR_TYPES) == set(topics.SENSOR_TOPICS.values())
    assert topics.CORNER_NAMES[0] == 'axle1_left' and len(topics.CORNER_NAMES) == 8
    assert LOOP_STATUS == topics.status_name(topics.PLANT_NODE, topics.LOOP)


# -- the parser ---------------------------------------------------------------------------

def test_loop_status_numbers_and_percentiles():
    loop = parse(status(LOOP_STATUS, loop_values(
        window_steps='1000', sim_time_s='12.345', window_lateness_us='3/41/97',
        lateness_us='2/40/80/120', commands_in_time_percent='99.900', mode='realtime'),
        level=b'\x01', message='3 missed steps'))
    assert isinstance(loop, LoopStatus)
    assert (loop.node, loop.level, loop.message) == ('plant', WARN, '3 missed steps')
    assert loop.window_steps == 1000 and isinstance(loop.window_steps, int)
    assert loop.sim_time_s == 12.345
    assert loop.window_lateness_us == (3.0, 41.0, 97.0)
    assert loop.lateness_us == (2.0, 40.0, 80.0, 120.0)
    assert loop.commands_in_time_percent == 99.9 and loop.mode == 'realtime'
    assert loop.missed_steps is None   # absent
    assert loop.extra == {}


def test_percentiles_without_samples_are_nan():
    loop = parse(status(LOOP_STATUS, loop_values(window_latency_us='nan/nan/0')))
    assert [str(v) for v in loop.window_latency_us] == ['nan', 'nan', '0.0']


def test_controller_status_empty_values_are_none():
    controller = parse(status(CONTROLLER_STATUS, controller_values(
        controller='', step='0', fail_safe='engaged', fail_safe_since_step='',
        fail_safe_current_A='1', swaps='2', last_swap='/a -> /b at step 7, gap 1 steps',
        last_swap_gap_before_first_command_steps='0'), level=2))
    assert isinstance(controller, ControllerStatus) and controller.level == 2
    assert controller.controller is None and controller.fail_safe_since_step is None
    assert controller.step == 0 and controller.swaps == 2
    assert controller.fail_safe_current_A == 1.0 and controller.fail_safe == 'engaged'
    assert controller.last_swap == '/a -> /b at step 7, gap 1 steps'
    assert controller.last_swap_gap_before_first_command_steps == 0


def test_unknown_keys_and_values_that_do_not_convert_go_to_extra():
    loop = parse(status(LOOP_STATUS, {**loop_values(steps='many', overruns='2'),
                                      'new figure': '5'}))
    assert loop.overruns == 2 and loop.steps is None
    assert loop.extra == {LoopStatus.KEYS['steps']: 'many', 'new figure': '5'}


def test_other_kinds():
    road, diagnostics = resolved(topics.ROAD_TOPIC), topics.DIAGNOSTICS_TOPIC
    report = parse(status(topics.status_name('road', topics.PUBLISHED),
                          {road: '1001', diagnostics: '1'}))
    assert isinstance(report, PublishedReport) and report.node == 'road'
    assert report.counts == {road: 1001, diagnostics: 1}
    keys = RecorderStatus.KEYS
    recorder = parse(status(topics.status_name('recorder', topics.CLOCK_TOPIC), {
        keys['count']: '10', keys['rate_hz']: '1000.000', keys['gaps']: '',
        keys['missing']: ''}))
    assert isinstance(recorder, RecorderStatus)
    assert (recorder.node, recorder.topic, recorder.count, recorder.rate_hz) == \
        ('recorder', topics.CLOCK_TOPIC, 10, 1000.0)
    assert recorder.gaps is None and recorder.missing is None
    other = parse(status('motor: temperature', {'celsius': '40'}, level=OK))
    assert type(other) is Status and other.node == 'motor' and other.extra == {'celsius': '40'}


def test_every_key_is_of_one_field():
    for kind in (LoopStatus, ControllerStatus, RecorderStatus):
        assert len(set(kind.KEYS.values())) == len(kind.KEYS), kind


# -- the watcher ---------------------------------------------------------------------------

def test_the_watcher_keeps_the_newest_and_says_what_changed():
    watcher = StatusWatcher()
    assert watcher.loop is None and watcher.controller is None

    def controller(message, step):
        return status(CONTROLLER_STATUS, controller_values(step=str(step)), message=message)

    first = watcher.feed(FakeArray([status(LOOP_STATUS, loop_values(steps='1')),
                                    controller('following /a', 1)]))
    assert [type(s) for s in first] == [LoopStatus, ControllerStatus]
    # The 1 Hz repeat of an unchanged controller status is no news; it is still kept.
    repeat = watcher.feed(FakeArray([status(LOOP_STATUS, loop_values(steps='2')),
                                     controller('following /a', 2)]))
    assert [type(s) for s in repeat] == [LoopStatus]
    assert watcher.loop.steps == 2 and watcher.controller.step == 2
    swap = watcher.feed(FakeArray([controller('following /b', 3)]))
    assert [s.message for s in swap] == ['following /b']
    # Another node's statuses are its own.
    watcher.feed(FakeArray([status(topics.status_name('shadow_plant', topics.CONTROLLER),
                                   message='following /a')]))
    assert watcher.controller.message == 'following /b'
    assert set(watcher.controllers) == {'plant', 'shadow_plant'}
    assert watcher.messages == {'plant': 3, 'shadow_plant': 1}


def test_the_watcher_keeps_each_nodes_report():
    watcher = StatusWatcher()
    road, clock = resolved(topics.ROAD_TOPIC), topics.CLOCK_TOPIC
    watcher.feed(FakeArray([status(topics.status_name('road', topics.PUBLISHED), {road: '3'})]))
    watcher.feed(FakeArray([status(topics.status_name('plant', topics.PUBLISHED),
                                   {clock: '2'})]))
    watcher.feed(FakeArray([]))
    assert {node: r.counts for node, r in watcher.published.items()} == {
        'road': {road: 3}, 'plant': {clock: 2}}
    assert watcher.messages == {'road': 1, 'plant': 1}


def test_a_recording_that_stops_growing_while_the_plant_steps_is_stalled():
    from sus.diagnostics import STALL_REPORTS, STALL_STEPS, RecordingWatch

    applied, command = resolved(topics.APPLIED_TOPIC), resolved(topics.COMMAND_TOPIC)
    watch = RecordingWatch('recorder')

    def seconds(n, counts, steps_per_s=1000, recorder='recorder'):
        """n seconds of statuses, the plant's first; counts(steps) -> {topic: count}."""
        for _ in range(n):
            steps = (watch.steps or 0) + steps_per_s
            watch.feed(LoopStatus(topics.PLANT_NODE, OK, 'ok', steps=steps))
            for topic, count in counts(steps).items():
                watch.feed(RecorderStatus(recorder, OK, '', topic=topic, count=count))
        return watch.stalled

    # Nothing recorded yet (the plant waits, or never publishes it) is not watched.
    assert seconds(10, lambda steps: {applied: 0}, steps_per_s=0) == ''
    assert seconds(10, lambda steps: {applied: 0}) == ''
    # Growing, if behind; commands that stop (no controller) are not watched.
    assert seconds(5, lambda steps: {applied: steps // 2, command: 5}) == ''
    # A lockstep plant, thousands of steps between two statuses of a recorder keeping up.
    assert seconds(5, lambda steps: {applied: steps}, steps_per_s=5000) == ''
    last = watch.steps
    # A plant that stands still: nothing to record.
    assert seconds(2 * STALL_REPORTS, lambda steps: {applied: last}, steps_per_s=0) == ''
    # Stepping again with nothing more recorded: not until STALL_STEPS steps.
    assert seconds(STALL_STEPS // 1000 - 1, lambda steps: {applied: last}) == ''
    # Another node's statuses say nothing of this recorder.
    assert seconds(1, lambda steps: {applied: steps}, recorder='other') == (
        f'the recorder has recorded nothing more of {applied} over {STALL_REPORTS} s while '
        f'the plant stepped {STALL_STEPS} times')
    # Said once: it stays as it was first said.
    assert seconds(3, lambda steps: {applied: last}) == watch.stalled
