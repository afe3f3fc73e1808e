"""Recording over ROS: own publishers on an isolated localhost domain, read back twice."""

import os
import re
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from sus.bag import metadata, schema  # noqa: E402
from sus.bag.writer import BagWriter  # noqa: E402
from sus.nodes.recorder import Recorder  # noqa: E402
from sus.topics import (  # noqa: E402
    DIAGNOSTICS_DEPTH,
    DIAGNOSTICS_TOPIC,
    RecorderStatus,
    parse,
)

N_MESSAGES = 500
#: Bounded spinning instead of timing: enough spins for discovery on a loaded machine.
MAX_SPINS = 3000


@pytest.fixture
def context(monkeypatch):
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=150 + os.getpid() % 25)
    yield ctx
    rclpy.shutdown(context=ctx)


def _spin_until(executor, condition, recorder=None):
    for _ in range(MAX_SPINS):
        if condition():
            return
        executor.spin_once(timeout_sec=0 if recorder else 0.01)
        if recorder:
            recorder.take(0.01)
    raise AssertionError('condition not reached')


def _source(context, name, message_type, topic):
    """A node to publish ``message_type`` on ``topic``, once a recorder subscribes to it:
    (node, publisher, executor)."""
    source = rclpy.create_node(name, context=context)
    publisher = source.create_publisher(message_type, topic, QoSProfile(depth=1000))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(source)
    _spin_until(executor, publisher.get_subscription_count)
    return source, publisher, executor


def _headers():
    messages = []
    for i in range(N_MESSAGES):
        message = Header(frame_id=f'frame {i}')
        message.stamp.sec, message.stamp.nanosec = 100 + i // 1000, i % 1000 * 1_000_000
        messages.append(message)
    return messages


def test_round_trip_with_rosbags_and_mcap(context, tmp_path):
    path = tmp_path / 'round_trip'
    writer = BagWriter(path, custom={'mode': 'test', 'vehicle': {'mass_kg': 1.0}})
    recorder = Recorder(writer, ['/rt/header', '/rt/diagnostic'], discovery_period_s=0.1,
                        context=context)
    source = rclpy.create_node('source', context=context)
    header_pub = source.create_publisher(Header, '/rt/header', QoSProfile(depth=1000))
    diag_pub = source.create_publisher(DiagnosticArray, '/rt/diagnostic', 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(recorder)
    executor.add_node(source)
    _spin_until(executor, lambda: recorder.housekeeping() or (
        header_pub.get_subscription_count() and diag_pub.get_subscription_count()), recorder)
    sent = _headers()
    diagnostic = DiagnosticArray(status=[DiagnosticStatus(name='a', message='b', level=b'\x01')])
    sent_from_ns = time.time_ns()
    for message in sent:
        header_pub.publish(message)
        recorder.take(0)
    sent_until_ns = time.time_ns()
    diag_pub.publish(diagnostic)
    _spin_until(executor, lambda: recorder.stats['/rt/header'].count == N_MESSAGES
                and recorder.stats['/rt/diagnostic'].count == 1, recorder)
    recorder.close()
    executor.shutdown()
    stats = recorder.stats['/rt/header']
    assert (stats.gaps, stats.missing, stats.period_ns) == (0, 0, 1_000_000)

    information = metadata.read(path)
    assert information['version'] == 9 and information['message_count'] == N_MESSAGES + 1
    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([path], default_typestore=store) as reader:
        by_topic = {}
        for connection, _, data in reader.messages():
            by_topic.setdefault(connection.topic, []).append(
                reader.deserialize(data, connection.msgtype))
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in reader.connections}
    assert [(m.stamp.sec, m.stamp.nanosec, m.frame_id) for m in by_topic['/rt/header']] == [
        (m.stamp.sec, m.stamp.nanosec, m.frame_id) for m in sent]
    assert by_topic['/rt/diagnostic'][0].status[0].name == 'a'
    # The graph reports what the publisher offers (history and depth as 'unknown', 0).
    assert qos['/rt/header'].reliability.name == 'RELIABLE'

    from mcap_ros2.decoder import DecoderFactory

    with open(path / 'round_trip_0.mcap', 'rb') as stream:
        mcap = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert mcap.get_header().profile == 'ros2'
        summary = mcap.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert schemas['std_msgs/msg/Header'].encoding == 'ros2msg'
        assert schemas['diagnostic_msgs/msg/DiagnosticArray'].data.decode() == \
            schema.message_definition('diagnostic_msgs/msg/DiagnosticArray')
        for channel in summary.channels.values():
            assert channel.message_encoding == 'cdr'
            assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
        decoded = [(c.topic, m, d) for _, c, m, d in mcap.iter_decoded_messages()]
        records = {r.name: r.metadata for r in mcap.iter_metadata()}
    headers = [(m, d) for t, m, d in decoded if t == '/rt/header']
    assert [d.frame_id for _, d in headers] == [m.frame_id for m in sent]
    # As rosbag2 records them: publish_time when it was sent, log_time when it was received.
    publish_times = [m.publish_time for m, _ in headers]
    log_times = [m.log_time for m, _ in headers]
    assert publish_times == sorted(publish_times) and log_times == sorted(log_times)
    assert sent_from_ns <= publish_times[0] and publish_times[-1] <= sent_until_ns
    assert all(0 <= log - sent < 10**9 for sent, log in zip(publish_times, log_times,
                                                            strict=True))
    assert metadata.decode_custom(records['sus']) == {'mode': 'test', 'vehicle': {'mass_kg': 1.0}}
    assert 'serialized_metadata' in records['rosbag2']


def test_sigint_closes_the_bag(context, tmp_path):
    path = tmp_path / 'sigint'
    env = dict(os.environ, ROS_DOMAIN_ID=str(150 + os.getpid() % 25))
    recorder = subprocess.Popen([sys.executable, '-m', 'sus.cli.main', 'record', '-o', str(path),
                                 '/sig/header'], env=env, stdout=subprocess.PIPE, text=True)
    try:
        source, publisher, executor = _source(context, 'sig_source', Header, '/sig/header')
        for message in _headers():
            publisher.publish(message)
        # The diagnostics carry the recorder's count: wait for all to have arrived.
        counts = []
        source.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, lambda m: counts.extend(
            status.count for status in map(parse, m.status)
            if isinstance(status, RecorderStatus)), DIAGNOSTICS_DEPTH)
        _spin_until(executor, lambda: N_MESSAGES in counts)
        executor.shutdown()
    finally:
        recorder.send_signal(signal.SIGINT)
        out, _ = recorder.communicate(timeout=60)
    assert recorder.returncode == 0
    assert f'wrote {path}' in out
    # Not in a terminal's foreground (sus up's recorder): a Ctrl-C does not reach it.
    assert 'stopping: taking what was sent before the stop (a second SIGINT or SIGTERM ' \
           'stops it now)' in out.splitlines()
    assert metadata.read(path)['message_count'] == N_MESSAGES


@pytest.mark.parametrize('still_published', [True, False])
def test_the_drain_ends_while_a_publisher_outside_the_run_goes_on(monkeypatch,
                                                                    still_published):
    import time

    from rclpy import Context

    from sus.nodes import recorder as recorder_module

    class Stream:
        """What a recorder sees after the stop: 600 messages at 1 kHz, from a publisher
        still on the graph or from a backlog."""

        context = Context()   # never initialised: the recording loop is over at once
        received = 0
        warnings = []

        def take(self, timeout_s):
            time.sleep(0.001 if self.received < 600 else timeout_s)
            self.received += self.received < 600

        def housekeeping(self):
            pass

        def check_writing(self):
            pass

        def published_topics(self):
            return ['/a'] if still_published else []

        def stop_at(self, sent_ns, topics):
            pass   # every message of the stream was sent before the stop

        caught_up = False

        def get_logger(self):
            return self

        def warning(self, text):
            self.warnings.append(text)

    monkeypatch.setattr(recorder_module, 'DRAIN_MAX_S', 0.2)
    stream = Stream()
    recorder_module.spin(stream, None)
    if still_published:
        assert 0 < stream.received < 600   # it drained, then gave up on the live topic
        assert stream.warnings == ['messages still arriving 0.2 s after the stop, and '
                                   '/a still published: the bag ends here']
    else:
        assert stream.received == 600 and stream.warnings == []   # the backlog, whole


# Runs a command with the pseudo-terminal on its stdin as its controlling terminal, as a
# shell runs one in the foreground: a Ctrl-C typed there reaches it.
IN_A_TERMINAL = textwrap.dedent('''
    import fcntl, os, sys, termios
    fcntl.ioctl(0, termios.TIOCSCTTY, 0)
    os.execv(sys.executable, [sys.executable, *sys.argv[1:]])
''')


def test_ctrl_c_beside_a_live_run_takes_what_was_sent_before_it_and_ends(context, tmp_path):
    # It went on recording the live publisher for DRAIN_MAX_S (30 s) without a word, then
    # warned: 31 s of messages sent after the Ctrl-C were in the bag.
    from sus.bag.reader import Bag
    from sus.cdr import header_stamp_ns

    path = tmp_path / 'beside'
    env = dict(os.environ, ROS_DOMAIN_ID=str(150 + os.getpid() % 25))
    terminal, tty = os.openpty()
    recorder = subprocess.Popen([sys.executable, '-c', IN_A_TERMINAL, '-m', 'sus.cli.main',
                                 'record', '-o', str(path), '/live/header'], env=env,
                                stdin=tty, stdout=tty, stderr=tty, start_new_session=True)
    os.close(tty)
    said = []   # (monotonic time, line) of what the recorder writes on its terminal

    def read_terminal():
        text = b''
        while True:
            try:
                chunk = os.read(terminal, 4096)
            except OSError:   # EIO: the recorder has closed it
                return
            if not chunk:
                return
            text += chunk
            *lines, text = text.split(b'\n')
            said.extend((time.monotonic(), line.decode().strip()) for line in lines)

    reader = threading.Thread(target=read_terminal, daemon=True)
    reader.start()
    sent = []   # (index, system time [ns] once published)
    publishing = threading.Event()
    try:
        _, publisher, executor = _source(context, 'live_source', Header, '/live/header')
        executor.shutdown()

        def publish():   # a live run's 1 kHz, until the test is done
            i = 0
            while not publishing.is_set():
                message = Header()
                message.stamp.sec, message.stamp.nanosec = i // 1000, i % 1000 * 1_000_000
                publisher.publish(message)
                sent.append((i, time.time_ns()))
                i += 1
                time.sleep(0.001)

        thread = threading.Thread(target=publish, daemon=True)
        thread.start()
        time.sleep(1.0)
        before = len(sent)
        ctrl_c_ns, ctrl_c = time.time_ns(), time.monotonic()
        os.write(terminal, b'\x03')
        recorder.wait(timeout=10)   # the publisher goes on meanwhile
        ended, ended_ns = time.monotonic(), time.time_ns()
        time.sleep(0.3)
    finally:
        publishing.set()
        if recorder.poll() is None:
            recorder.kill()
            recorder.wait()
        reader.join(5)
        os.close(terminal)
    assert recorder.returncode == 0, said
    # The terminal echoes the Ctrl-C (^C) before the line.
    stopping = [(t, line.removeprefix('^C')) for t, line in said if 'stopping' in line]
    assert [line for _, line in stopping] == [
        'stopping: taking what was sent before the stop (Ctrl-C again to stop now)'], said
    assert stopping[0][0] - ctrl_c < 2.0 and ended - ctrl_c < 5.0
    assert sent[-1][1] > ended_ns   # it ended while the publisher went on
    stamps = [header_stamp_ns(m.data) // 1_000_000 for m in Bag(path).messages()]
    # Every message sent before the Ctrl-C, in order; none sent a second after it.
    assert stamps == list(range(len(stamps))) and len(stamps) >= before
    last_sent_ns = dict(sent)[stamps[-1]]
    assert last_sent_ns - ctrl_c_ns < 1_000_000_000, (last_sent_ns - ctrl_c_ns) / 1e9


def test_the_cut_leaves_out_only_what_a_topic_published_at_the_stop_sent_after_it(context,
                                                                                tmp_path):
    # A topic whose publishers had gone at the stop (a lockstep run's backlog) is taken whole.
    recorder = Recorder(BagWriter(tmp_path / 'cut'), ['/cut/live', '/cut/gone'],
                        context=context)
    source = rclpy.create_node('cut_source', context=context)
    publishers = {name: source.create_publisher(Header, name, QoSProfile(depth=1000))
                  for name in ('/cut/live', '/cut/gone')}
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(source)
    _spin_until(executor, lambda: recorder.housekeeping() or all(
        p.get_subscription_count() for p in publishers.values()), recorder)

    def send(count):
        for publisher in publishers.values():
            for _ in range(count):
                publisher.publish(Header())

    send(5)
    recorder.stop_at(time.time_ns(), ['/cut/live'])
    send(7)
    _spin_until(executor, lambda: recorder.received + recorder.left_out == 24, recorder)
    recorder.close()
    executor.shutdown()
    assert {name: s.count for name, s in recorder.stats.items()} == {'/cut/live': 5,
                                                                   '/cut/gone': 12}
    assert recorder.left_out == 7 and recorder.after_stop == {'/cut/live'}
    assert not recorder.caught_up   # /cut/gone may still have a backlog to come


def test_a_report_another_node_sent_under_a_nodes_name_is_named_and_believed_by_none(
        context, tmp_path, capsys):
    # A killed plant's missing report, made up by anyone on the domain: the bag was taken
    # as whole (exit 0) and the loss hidden.
    from diagnostic_msgs.msg import KeyValue

    from sus.bag.published import DistrustedReports, check
    from sus.bag.reader import Bag
    from sus.cli.main import main
    from sus.cli.up import losses
    from sus.topics import PUBLISHED, status_name

    path = tmp_path / 'forged'
    recorder = Recorder(BagWriter(path, custom={'run_id': '20261224T000000-0a1b2c'}),
                        [f'{DIAGNOSTICS_TOPIC}:diagnostic_msgs/msg/DiagnosticArray',
                         '/plant/h:std_msgs/msg/Header'], context=context)
    nodes = {name: rclpy.create_node(name, context=context)
             for name in ('plant', 'road', 'intruder')}
    headers = nodes['plant'].create_publisher(Header, '/plant/h', QoSProfile(depth=1000))
    diagnostics = {name: node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
                   for name, node in nodes.items() if name != 'plant'}
    executor = SingleThreadedExecutor(context=context)
    for node in nodes.values():
        executor.add_node(node)
    # Once the recorder has seen every writer, as it sees a run's nodes while they run.
    _spin_until(executor, lambda: recorder.housekeeping() or (
        headers.get_subscription_count() and len(recorder._writers) >= 3), recorder)

    def report(node, counts):
        return DiagnosticArray(status=[DiagnosticStatus(
            name=status_name(node, PUBLISHED), hardware_id=node,
            values=[KeyValue(key=topic, value=str(n)) for topic, n in counts.items()])])

    vetted, vet = [], recorder._vet   # the reports the recorder took
    recorder._vet = lambda *taken: vetted.append(taken) or vet(*taken)
    for _ in range(10):
        headers.publish(Header())
    nodes['plant'].destroy_node()   # killed: no report
    diagnostics['road'].publish(report('road', {DIAGNOSTICS_TOPIC: 1}))
    diagnostics['intruder'].publish(report('plant', {'/plant/h': 10, DIAGNOSTICS_TOPIC: 1}))
    _spin_until(executor, lambda: recorder.stats['/plant/h'].count == 10
                and len(vetted) == 2, recorder)
    recorder.close()
    executor.shutdown()
    # The road's own report is believed; the plant's is not, and its writer is named.
    assert [(name, writer) for name, _, writer in recorder.forged] == [
        (status_name('plant', PUBLISHED), '/intruder')]
    said = (f'{path}: a report of what plant published was written by /intruder, not by '
            f'plant; taken as no report: sus bag info')
    assert losses(path) == said
    assert main(['bag', 'info', str(path)]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert 'not believed, taken as no report: a report of what plant published was ' \
           'written by /intruder, not by plant' in lines
    assert '  /plant/h                               ?        10  no node reported it' in lines
    # The recorder wrote what it saw into the bag, as its status on /diagnostics.
    statuses = [status for _, array in Bag(path).decoded([DIAGNOSTICS_TOPIC])
                for status in array.status if status.name == 'recorder: reports']
    (sent_ns,) = [sent for _, sent, _ in recorder.forged]
    assert [(s.level, [(v.key, v.value) for v in s.values]) for s in statuses] == [
        (2, [(f'plant: published, sent at {sent_ns} ns', '/intruder')])]
    with pytest.raises(DistrustedReports, match='written by /intruder'):
        check(Bag(path))


def test_the_recorder_names_each_reports_writer_so_a_namespace_tells_nodes_apart(
        context, tmp_path):
    # A second controller started in another namespace, as the nodes' refusal advises, sent
    # its report under the name controller: two different reports of one node, the run's
    # bag taken as holding none.
    from diagnostic_msgs.msg import KeyValue

    from sus.bag.published import check
    from sus.bag.reader import Bag
    from sus.topics import COMMAND_TOPIC, PUBLISHED, resolved, status_name

    path = tmp_path / 'namespaces'
    recorder = Recorder(BagWriter(path, custom={'run_id': '20261224T000000-0a1b2c'}),
                        [f'{DIAGNOSTICS_TOPIC}:diagnostic_msgs/msg/DiagnosticArray'],
                        context=context)
    nodes = {namespace: rclpy.create_node('controller', namespace=namespace, context=context)
             for namespace in ('/', '/other')}
    diagnostics = {namespace: node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
                   for namespace, node in nodes.items()}
    executor = SingleThreadedExecutor(context=context)
    for node in nodes.values():
        executor.add_node(node)
    _spin_until(executor, lambda: recorder.housekeeping() or len(recorder._writers) >= 3,
                recorder)
    for namespace in ('/other', '/'):
        diagnostics[namespace].publish(DiagnosticArray(status=[DiagnosticStatus(
            name=status_name('controller', PUBLISHED), hardware_id='controller',
            values=[KeyValue(key=resolved(COMMAND_TOPIC, namespace), value='0'),
                    KeyValue(key=DIAGNOSTICS_TOPIC, value='1')])]))
    _spin_until(executor, lambda: len(recorder.reported) == 2, recorder)
    recorder.close()
    executor.shutdown()
    assert sorted(writer for _, _, writer in recorder.reported) == ['/controller',
                                                                   '/other/controller']
    assert recorder.forged == []
    result = check(Bag(path))
    assert result.complete and not result.distrusted
    assert [(c.topic, c.published, c.recorded) for c in result.counts] == [
        (resolved(COMMAND_TOPIC), 0, 0), (DIAGNOSTICS_TOPIC, 2, 2),
        (resolved(COMMAND_TOPIC, '/other'), 0, 0)]


def _reports_bag(path, reports, writers):
    """A run's bag of 10 headers on /h and, on /diagnostics, the ``reports`` [(node, counts
    of /h)] sent at 100 ns, 101 ns ..., each with ``/diagnostics`` 1; ``writers``: the
    recorder's status ``report writers`` names the writer of each report at that index
    ({index: full name}; none if empty, as a bag recorded before the recorder named them)."""
    from sus.bag.published import REPORT_WRITERS, forged_values
    from sus.topics import PUBLISHED, status_name

    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types
    header = types['std_msgs/msg/Header'](types['builtin_interfaces/msg/Time'](0, 0), '')

    def statuses(name, values):
        array = types['diagnostic_msgs/msg/DiagnosticArray'](header, [
            types['diagnostic_msgs/msg/DiagnosticStatus'](0, name, '', '', [
                types['diagnostic_msgs/msg/KeyValue'](*value) for value in values])])
        return bytes(store.serialize_cdr(array, 'diagnostic_msgs/msg/DiagnosticArray'))

    with BagWriter(path, custom={'run_id': '20261224T000000-0a1b2c'}) as writer:
        headers = writer.add_topic('/h', 'std_msgs/msg/Header')
        for i in range(10):
            writer.write(headers, i + 1, bytes(store.serialize_cdr(header,
                                                                   'std_msgs/msg/Header')))
        handle = writer.add_topic(DIAGNOSTICS_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray')
        for i, (node, count) in enumerate(reports):
            writer.write(handle, 100 + i, statuses(status_name(node, PUBLISHED), [
                ('/h', str(count)), (DIAGNOSTICS_TOPIC, '1')]))
        if writers:
            writer.write(handle, 200, statuses(status_name('recorder', REPORT_WRITERS),
                                               forged_values([
                (status_name(reports[i][0], PUBLISHED), 100 + i, full)
                for i, full in writers.items()])))
    return path


@pytest.mark.parametrize('name, reports, writers, distrusted', [
    # Two nodes named controller, in two namespaces: each its own report.
    ('two namespaces', [('controller', 4), ('controller', 6)],
     {0: '/controller', 1: '/other/controller'}, ''),
    # One node of one namespace with two different reports: still a second publisher.
    ('one node', [('controller', 4), ('controller', 6)],
     {0: '/controller', 1: '/controller'},
     '2 different reports of what /controller published (/h 4 and 6): a second publisher '
     'under its name'),
    # A bag recorded before the recorder named the writers reads as it did.
    ('writers not named', [('controller', 4), ('controller', 6)], {},
     '2 different reports of what controller published (/h 4 and 6): a second publisher '
     'under its name'),
    # A report whose writer was not named (the graph had forgotten it) may be anyone's:
    # every report of that name is then of one node.
    ('one writer not named', [('controller', 4), ('controller', 6)], {0: '/controller'},
     '2 different reports of what controller published (/h 4 and 6): a second publisher '
     'under its name'),
    ('the same report twice', [('controller', 10), ('controller', 10)],
     {0: '/controller', 1: '/controller'}, ''),
])
def test_reports_are_of_the_node_their_writer_is_by_its_full_name(tmp_path, name, reports,
                                                                   writers, distrusted):
    from sus.bag.published import DistrustedReports, check
    from sus.bag.reader import Bag

    bag = Bag(_reports_bag(tmp_path / name.replace(' ', '_'), reports, writers))
    if distrusted:
        with pytest.raises(DistrustedReports) as raised:
            check(bag)
        assert raised.value.check.distrusted == [distrusted]
        return
    result = check(bag)
    assert result.complete
    reported = len({writers[i] for i in range(len(reports))})
    assert [(c.topic, c.published, c.recorded) for c in result.counts] == [
        (DIAGNOSTICS_TOPIC, reported, reported), ('/h', 10, 10)]


@pytest.fixture
def small_disk(tmpfs):
    """A folder on a file system of 1 MiB of its own."""
    return tmpfs('small', 'size=1m')


def test_a_recorder_that_cannot_write_ends_at_once_saying_what_the_bag_holds(context,
                                                                             small_disk):
    from std_msgs.msg import String

    path = small_disk / 'bag'
    env = dict(os.environ, ROS_DOMAIN_ID=str(150 + os.getpid() % 25))
    recorder = subprocess.Popen([sys.executable, '-m', 'sus.cli.main', 'record', '-o', str(path),
                                 '/full/text'], env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    try:
        _, publisher, executor = _source(context, 'full_source', String, '/full/text')
        # Random text, which the chunks' compression cannot shrink, until the disk is full.
        text = os.urandom(32_768).hex()
        deadline = time.monotonic() + 60.0
        while recorder.poll() is None and time.monotonic() < deadline:
            publisher.publish(String(data=text))
            executor.spin_once(timeout_sec=0.01)
        executor.shutdown()
    finally:
        if recorder.poll() is None:
            recorder.send_signal(signal.SIGINT)
        out, err = recorder.communicate(timeout=60)
    assert recorder.returncode == 2, (out, err)
    # Its log lines, then one error line: no traceback.
    lines = [line for line in err.strip().splitlines() if not line.startswith('[INFO]')]
    assert len(lines) == 1, err
    assert re.fullmatch(rf'sus record: error: cannot write to {re.escape(str(path))}: \[Errno '
                        r'28\] No space left on device; it holds at most the \d+ messages '
                        r'written before \(sus bag info, sus bag repair\)', lines[0]), lines[0]


def test_a_stamp_sent_again_leaves_the_gaps_counted():
    # The plant repeats state 0 until a controller answers: that turned gap counting off,
    # so a recording that lost a third of its states showed no gap.
    from sus.bag.stats import TopicStats

    stats = TopicStats()
    stamps = [0, 0, 0, *range(1, 60), *range(65, 100)]   # steps of 1 ms; 5 lost
    for stamp in stamps:
        stats.add(0, 10, stamp * 1_000_000)
    assert stats.sequential and (stats.gaps, stats.missing) == (1, 5)
    stats.add(0, 10, 50 * 1_000_000)   # going back: another publisher, a restart
    assert not stats.sequential

