"""Recorder node: subscribes to topics as serialized messages and writes a rosbag2 MCAP bag.

``ros2 run sus recorder --ros-args -p output:=BAG -p topics:="['/a', '/b']"`` or
``sus record``. With no topics it records every topic it discovers, checking the graph
every ``discovery_period_s``. A topic given as ``NAME:TYPE`` (``/a:std_msgs/msg/String``)
is subscribed to at once, reliably, before any publisher appears, so nothing of a run
that starts later is lost. The loop takes the messages (``take``) with their receive and
send times, the bag's log and publish times, as rosbag2 records them; it only queues
them, and a writer thread stamps, counts and writes, so chunk compression (which releases
the GIL) never stalls the loop. Per-topic counts, rates and stamp gaps go to /diagnostics
at 1 Hz.

On SIGINT, SIGTERM or SIGHUP it first takes what DDS still holds for it (the messages its readers
have acknowledged but the executor has not yet served), until nothing has come for
``DRAIN_IDLE_S`` (or for ``DRAIN_MAX_S`` at most), then closes the bag; a second signal
stops it at once. Of a topic still published at the stop it takes only what was sent
before it (see ``spin``).

The /diagnostics messages holding a node's end-of-run report (``<node>: published``) are
taken with their writer's GID and checked against the graph: a report that another node
wrote is logged and listed in the recorder's status ``recorder: reports``, which it writes
into the bag as it closes (sus.bag.published.check takes such a report as none). The
others' writers, by their fully qualified names, go into the bag as it closes too, in its
status ``recorder: report writers``: a report names its node without its namespace, and a
node of the same name in another namespace is another node.
"""

if __name__ == '__main__':
    # Before the imports below: a Ctrl-C during them ends the node quietly.
    from sus.nodes.entry import recorder

    recorder()

import collections
import importlib
import os
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from sus import params_yaml
from sus.bag import qos, schema
from sus.bag.errors import BagError
from sus.bag.published import REPORT_WRITERS, REPORTS, forged_values
from sus.bag.stats import TopicStats, table
from sus.bag.writer import BagWriter
from sus.cdr import header_stamp_ns
from sus.nodes.interface import UNKNOWN_NODE_NAME
from sus.nodes.main import run_node
from sus.nodes.readers import OwnReaders, TakeWithWriter, writer_gid
from sus.nodes.realtime import place_threads
from sus.nodes.stopping import parent_gone, running, signals_received
from sus.topics import (
    DIAGNOSTICS_DEPTH,
    DIAGNOSTICS_TOPIC,
    PUBLISHED,
    RecorderStatus,
    status_name,
)

#: Subscription depth: what DDS buffers while the executor falls behind (a lockstep plant
#: keeps what the recorder has not acknowledged, so the recorder can lag a whole run).
DEPTH = 100_000
#: At the end, the recorder is drained once nothing has arrived for this long [s].
DRAIN_IDLE_S = 0.5
#: ... or, while a recorded topic still has a publisher (a stray one, another run's, which
#: would keep the drain going for ever), at the latest this long after the stop [s]. With
#: its publishers gone a backlog is drained whole, however long it takes.
DRAIN_MAX_S = 30.0
#: A send time no message has: no cut (Recorder.stop_at).
NEVER_NS = 2**63 - 1
#: What the CDR bytes of a DiagnosticArray hold where a status name ends in ': published'
#: (a string ends with its NUL): the only /diagnostics messages deserialised as they come.
PUBLISHED_MARK = f': {PUBLISHED}'.encode() + b'\0'
#: The loop wakes at least this often to publish diagnostics and discover topics [s].
SPIN_TIMEOUT_S = 0.05
DIAGNOSTICS_PERIOD_S = 1.0


class Recorder(Node):
    """Records ``topics`` (all discovered if empty) into ``writer`` (a BagWriter).

    Without ``writer`` the node makes one from its parameters: ``output`` (bag folder),
    ``topics`` (string array), ``max_duration_s``, ``max_size_bytes`` (0: no split) and
    ``metadata`` (a YAML mapping describing the run).
    """

    def __init__(self, writer=None, topics=(), discovery_period_s=1.0, node_name='recorder',
                 context=None):
        super().__init__(node_name, context=context)
        place_threads()   # its DDS threads, which inherited the recorder's priority
        if writer is None:
            writer, topics = self._from_parameters()
        self.writer = writer
        typed = dict(topic.split(':', 1) for topic in topics if ':' in topic)
        self.requested = [topic.split(':', 1)[0] for topic in topics]
        self.stats = {}
        self.types = {}
        self.skipped = set()
        self._queue = collections.deque()
        self._readers = OwnReaders(self)   # taken by take(), never by the executor
        self._topics = {}   # {subscription: its topic}
        self._handles = {}
        self._stamped = {}
        self._offers = {}   # {topic: publishers whose offered QoS the bag has}
        self.received = 0   # the messages taken to be written
        self.written = 0
        self._cuts = {}   # {topic: send time [ns] after which its messages are left out}
        self.after_stop = set()   # the topics that delivered a message sent after their cut
        self.left_out = 0
        self._diagnostics_reader = None   # taken with each message's writer
        self._take_with_writer = None
        self._writers = {}   # {GID of a /diagnostics writer: (its node's name, full name)}
        self.forged = []   # [(report's status name, send time [ns], writer)], see _vet
        self.reported = []   # the same of the reports the node they name wrote, see _vet
        self.write_error = None   # what stopped the writer thread, if anything did
        self._running = True
        self._thread = threading.Thread(target=self._write_loop, name='bag-writer', daemon=True)
        self._thread.start()
        self._diagnostics = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                                  DIAGNOSTICS_DEPTH)
        # Served by the loop (housekeeping), not by timers: under a steady stream of
        # messages rclpy's EventsExecutor starves its timers.
        self.discovery_period_ns = int(discovery_period_s * 1e9)
        self._next_discovery_ns = time.monotonic_ns() + self.discovery_period_ns
        self._next_diagnostics_ns = time.monotonic_ns()
        for name, type_name in typed.items():
            self._subscribe(name, type_name, offers=())
        self.discover()

    def _from_parameters(self):
        from rclpy.parameter import Parameter

        output = self.declare_parameter(
            'output', f'rosbag2_{time.strftime("%Y_%m_%d-%H_%M_%S")}').value
        topics = self.declare_parameter('topics', Parameter.Type.STRING_ARRAY).value or []
        _, refused = checked_topics(topics, self.get_name(), self.get_namespace())
        if refused:   # as sus record refuses them: else a warning, or nothing, and no bag
            raise BagError(f'topics: {"; ".join(refused)}')
        duration = self.declare_parameter('max_duration_s', 0.0).value
        size = self.declare_parameter('max_size_bytes', 0).value
        custom = params_yaml.load(self.declare_parameter('metadata', '{}').value) or {}
        return BagWriter(output, custom, duration or None, size or None), topics

    # -- subscribing ---------------------------------------------------------------------

    def discover(self):
        """Subscribe to the wanted topics that have appeared in the graph since last time;
        keep the offered QoS of each topic's publishers, more of whom may come."""
        for name, known in self._offers.items():
            offers = self.get_publishers_info_by_topic(name)
            if name == DIAGNOSTICS_TOPIC:
                self._learn_writers(offers)
            if len(offers) > known:
                self.writer.offered(self._handles[name], [_profile(o.qos_profile) for o in offers])
                self._offers[name] = len(offers)
        for name, types in self.get_topic_names_and_types():
            if name in self.types or name in self.skipped:
                continue
            if self.requested and name not in self.requested:
                continue
            self._subscribe(name, types[0])

    def _subscribe(self, name, type_name, offers=None):
        """Subscribe to ``name``: adapting to the publishers' ``offers`` (looked up when
        None), or reliably when ``offers`` is empty (no publisher yet)."""
        if offers is None:
            offers = self.get_publishers_info_by_topic(name)
        request = _request(offers) if offers else RELIABLE_REQUEST
        try:
            message_class = _message_class(type_name)
            offered = [_profile(o.qos_profile) for o in offers] or [_profile(request)]
            handle = self.writer.add_topic(name, type_name, offered)
        except (BagError, ImportError, AttributeError) as error:
            self.get_logger().warning(f'not recording {name} ({type_name}): {error}')
            self.skipped.add(name)
            return
        self.types[name] = type_name
        self.stats[name] = TopicStats()
        self._handles[name] = handle
        self._offers[name] = len(offers)   # none: what it requested stands in for them
        self._stamped[name] = schema.starts_with_stamp(type_name)
        # rclpy's EventsExecutor cannot hand a callback the message's info, which holds its
        # send time.
        subscription = self._readers.add(message_class, name, request)
        self._topics[subscription] = name
        if name == DIAGNOSTICS_TOPIC:
            self._diagnostics_reader = subscription
            self._take_with_writer = TakeWithWriter()
            self._learn_writers(offers)
        self.get_logger().info(f'recording {name} ({type_name})')

    def take(self, timeout_s):
        """Wait up to ``timeout_s`` [s] for messages, then queue every message DDS holds for
        the recorder, with the time it was received and the time it was sent [ns]."""
        if not self._readers.subscriptions:
            time.sleep(timeout_s)
            return
        cuts = self._cuts
        for subscription in self._readers.wait(timeout_s * 1e9):
            name = self._topics[subscription]
            take = (self._take_diagnostics if subscription is self._diagnostics_reader
                    else self._readers.take)
            cut_ns = cuts.get(name, NEVER_NS)
            while (taken := take(subscription)) is not None:
                data, info = taken
                sent_ns = info['source_timestamp']
                if sent_ns > cut_ns:
                    self.after_stop.add(name)
                    self.left_out += 1
                    continue
                self._queue.append((name, info['received_timestamp'], data, sent_ns))
                self.received += 1

    def stop_at(self, sent_ns, topics):
        """From now on leave out the messages of ``topics`` sent after ``sent_ns`` (the
        system clock's ns, as DDS stamps a message's send time)."""
        self._cuts = dict.fromkeys(topics, sent_ns)

    @property
    def caught_up(self):
        """Whether every recorded topic has delivered a message sent after its cut
        (stop_at): what was sent before it, and is still to come, is then taken."""
        return len(self.after_stop) == len(self.types)

    def published_topics(self):
        """The recorded topics someone else still publishes (/diagnostics: this node too)."""
        return [name for name in self.types
                if self.count_publishers(name) > (name == DIAGNOSTICS_TOPIC)]

    def housekeeping(self):
        """Discover topics every discovery period and publish /diagnostics at 1 Hz; call it
        from the loop that spins the recorder."""
        now = time.monotonic_ns()
        if now >= self._next_discovery_ns:
            self.discover()
            self._next_discovery_ns = now + self.discovery_period_ns
        if now >= self._next_diagnostics_ns:
            self._publish_diagnostics()
            self._next_diagnostics_ns = now + int(DIAGNOSTICS_PERIOD_S * 1e9)

    # -- the end-of-run reports' writers ---------------------------------------------------

    def _take_diagnostics(self, subscription):
        """(bytes, info) of the oldest /diagnostics message, or None; one holding an
        end-of-run report is vetted against its writer (_vet)."""
        taken = self._take_with_writer(subscription)
        if taken is None:
            return None
        data, info, gid = taken
        if PUBLISHED_MARK in data:
            self._vet(data, info['source_timestamp'], gid)
        return data, info

    def _learn_writers(self, offers):
        """Keep the node of each /diagnostics writer among ``offers`` (the graph's
        TopicEndpointInfo): a node's report may be taken after it has gone."""
        for offer in offers:
            # A node the graph has not learnt the name of (a node stopped past its lease,
            # forgotten, then back) is no name: the one it was known by is kept.
            if offer.node_name == UNKNOWN_NODE_NAME:
                continue
            namespace = offer.node_namespace.rstrip('/')
            self._writers[writer_gid(offer.endpoint_gid)] = (
                offer.node_name, f'{namespace}/{offer.node_name}')

    def _writer(self, gid):
        """(node name, full name) of the /diagnostics writer ``gid``, None if the graph has
        not named it."""
        if gid not in self._writers:
            self._learn_writers(self.get_publishers_info_by_topic(DIAGNOSTICS_TOPIC))
        return self._writers.get(gid)

    def _vet(self, data, sent_ns, gid):
        """Note each ``<node>: published`` report of the DiagnosticArray ``data`` that a
        writer of another node than ``<node>`` sent (names cannot be authenticated without
        DDS security, but a writer the graph gives another name is not the node). A writer
        the graph does not name (not yet, or not any more: a node stopped past its lease is
        forgotten, and named unknown when it comes back) is no proof of a report not its
        own: its report is taken. The writer of every other report is noted too, by its full
        name, which tells the node apart from one of the same name in another namespace."""
        try:
            statuses = deserialize_message(data, DiagnosticArray).status
        except Exception as error:   # bytes out of shape, sent by anyone: the bag says so
            self.get_logger().warning(f'a /diagnostics message cannot be read: {error}')
            return
        for status in statuses:
            node, _, kind = status.name.partition(': ')
            if kind != PUBLISHED:
                continue
            writer = self._writer(gid)
            if writer is None:
                continue
            if writer[0] == node:
                self.reported.append((status.name, sent_ns, writer[1]))
                continue
            writer = writer[1]
            self.forged.append((status.name, sent_ns, writer))
            self.get_logger().error(f'{status.name!r} sent by {writer}, not by {node}: '
                                    f'a report under its name that is not its own')

    def _reports_status(self):
        """``recorder: reports``: the end-of-run reports another node wrote (ERROR)."""
        return DiagnosticStatus(
            name=status_name(self.get_name(), REPORTS), hardware_id=str(self.writer.folder),
            level=DiagnosticStatus.ERROR if self.forged else DiagnosticStatus.OK,
            message=f'{len(self.forged)} end-of-run reports written by another node than '
                    f'the one they name',
            values=[KeyValue(key=k, value=v) for k, v in forged_values(self.forged)])

    def _report_writers_status(self):
        """``recorder: report writers``: the end-of-run reports the node they name wrote,
        each with that node's full name (OK)."""
        return DiagnosticStatus(
            name=status_name(self.get_name(), REPORT_WRITERS),
            hardware_id=str(self.writer.folder), level=DiagnosticStatus.OK,
            message=f'{len(self.reported)} end-of-run reports written by the node they name',
            values=[KeyValue(key=k, value=v) for k, v in forged_values(self.reported)])

    def _record_reports(self):
        """Queue the recorder's ``recorder: reports`` and ``recorder: report writers`` into
        the bag's /diagnostics, those it has any to say: written as it closes, after every
        report it vetted."""
        statuses = ([self._reports_status()] if self.forged else []) + (
            [self._report_writers_status()] if self.reported else [])
        if not statuses or DIAGNOSTICS_TOPIC not in self._handles:
            return
        now_ns = time.time_ns()
        array = DiagnosticArray(status=statuses)
        array.header.stamp = self.get_clock().now().to_msg()
        self._queue.append((DIAGNOSTICS_TOPIC, now_ns, serialize_message(array), now_ns))

    # -- writing -------------------------------------------------------------------------

    def _write_loop(self):
        try:
            while self._running or self._queue:
                if not self._drain():
                    time.sleep(0.002)
        except Exception as error:   # a full disk, a folder taken away: the loop says so
            self.write_error = error

    def check_writing(self):
        """Raise BagError, naming the bag and what it holds, once writing has failed."""
        if self.write_error is not None:
            raise BagError(f'cannot write to {self.writer.folder}: {self.write_error}; it '
                           f'holds at most the {self.written} messages written before '
                           f'(sus bag info, sus bag repair)')

    def _drain(self):
        queue, written = self._queue, 0
        while queue:
            name, receive_ns, data, send_ns = queue.popleft()
            stamp = header_stamp_ns(data) if self._stamped[name] else None
            self.writer.write(self._handles[name], receive_ns, data, send_ns)
            self.stats[name].add(receive_ns, len(data), stamp)
            written += 1
            self.written += 1
        return written

    def close(self):
        """Write what is queued, close the bag (metadata.yaml) and stop the writer thread."""
        self._record_reports()
        self._running = False
        self._thread.join()
        self.check_writing()
        try:
            self.writer.close()
        except OSError as error:   # its summary and metadata.yaml did not fit
            self.write_error = error
            self.check_writing()
        self._readers.destroy()
        if self._take_with_writer is not None:
            self._take_with_writer.destroy()

    def summary(self):
        """Text table of the per-topic statistics."""
        return table(self.stats, self.types)

    def _publish_diagnostics(self):
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        for name, s in sorted(self.stats.items()):
            status = DiagnosticStatus(name=status_name(self.get_name(), name),
                                      hardware_id=str(self.writer.folder))
            # Gaps mean lost messages only on a topic whose stamps form one sequence.
            gaps, missing = (s.gaps, s.missing) if s.sequential else ('', '')
            status.level = DiagnosticStatus.WARN if missing else DiagnosticStatus.OK
            status.message = f'{s.rate_hz:.1f} Hz, ' + (
                f'{missing} missing' if s.sequential else 'stamps not one sequence')
            status.values = [KeyValue(key=RecorderStatus.KEYS[k], value=str(v)) for k, v in (
                ('count', s.count), ('rate_hz', f'{s.rate_hz:.3f}'), ('bytes', s.bytes),
                ('gaps', gaps), ('missing', missing), ('period_ns', s.period_ns))]
            array.status.append(status)
        if self.forged:
            array.status.append(self._reports_status())
        self._diagnostics.publish(array)


def checked_topics(topics, node='recorder', namespace='/'):
    """([TOPIC or TOPIC:TYPE, the name expanded as the node ``node`` in ``namespace``
    would, ~/x to /recorder/x], [why each refused one is refused]) of the TOPIC arguments
    (of sus record, or the recorder's ``topics``): a name that breaks the ROS 2 name rules,
    or a type not installed, would otherwise be a warning (or nothing) and an empty bag."""
    from rclpy.expand_topic_name import expand_topic_name
    from rclpy.validate_full_topic_name import validate_full_topic_name

    kept, refused = [], []
    for topic in topics:
        name, typed, type_name = topic.partition(':')
        try:
            full = expand_topic_name(name, node, namespace)
            validate_full_topic_name(full)
        except Exception as error:   # rclpy raises ValueError, or its own exceptions
            refused.append(f'{name!r} is not a topic name: {_name_rule(error)}')
            continue
        if typed:
            why = _not_installed(type_name)
            if why:
                refused.append(f'{full}: {type_name!r} is not an installed message type '
                               f'({why})')
                continue
        kept.append(f'{full}{typed}{type_name}')
    return kept, refused


def _name_rule(error):
    """The rule of ROS 2 names ``error`` (of rclpy's name checks) says was broken."""
    import re

    text = str(error).splitlines()[0]
    text = re.sub(r', at \S+:\d+$', '', text)   # rcl's source file
    text = re.sub(r"^topic name '.*' is invalid: ", '', text)
    return re.sub(r'^Invalid topic name: (.*?):?$', r'\1', text)


def _not_installed(type_name):
    """Why ``type_name`` cannot be recorded ('' if it can): it must be a message type whose
    Python class and interface files are installed."""
    try:
        _message_class(type_name)
        schema.message_definition(type_name)
    except (BagError, ImportError, AttributeError) as error:
        return str(error)
    return ''


def _message_class(type_name):
    package, namespace, name = schema.split_type(type_name)
    return getattr(importlib.import_module(f'{package}.{namespace}'), name)


def _profile(offered):
    """rclpy QoSProfile of a publisher -> rosbag2 profile dict."""
    return qos.profile(offered.history.name.lower(), offered.depth,
                       offered.reliability.name.lower(), offered.durability.name.lower(),
                       offered.deadline.nanoseconds, offered.lifespan.nanoseconds,
                       offered.liveliness.name.lower(),
                       offered.liveliness_lease_duration.nanoseconds)


def _request(offers):
    """Subscription QoS compatible with every offer, as rosbag2 adapts it, with a deep queue."""
    reliable = bool(offers) and all(
        o.qos_profile.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = bool(offers) and all(
        o.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


RELIABLE_REQUEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
                              reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE)


def spin(recorder, executor):
    """Record until SIGINT, SIGTERM or SIGHUP, then drain what DDS holds for the recorder
    (the ``run`` of run_node, which notes the signals instead of letting rclpy shut the
    context down before the drain): the first signal ends recording, saying so at once, a
    second the drain.

    The drain takes what was sent before the stop. Of a topic still published then (a live
    run recorded beside it), the messages sent after it are left out, by their send time
    (DDS's, on the sender's system clock: hosts' clocks must agree); the drain ends once
    every topic has delivered one of them, all sent before it having come, or once nothing
    sent before the stop has come for DRAIN_IDLE_S, and DRAIN_MAX_S after the stop at the
    latest. The backlog of a topic whose publishers had gone at the stop (a lockstep run's,
    the recorder stopped after its nodes) is taken whole, whatever the clocks say.

    A recorder whose parent ended (SIGHUP: a killed sus up, sus.with_parent) was stopped
    with the nodes, not after them: it takes everything until they have gone too, their
    end-of-run reports recorded, rather than until the first lull.
    """
    while running(recorder.context):
        recorder.take(SPIN_TIMEOUT_S)
        executor.spin_once(timeout_sec=0)   # the node's services
        recorder.housekeeping()
        recorder.check_writing()   # a recorder that cannot write ends at once
    stopped = idle_since = time.monotonic()
    whole = parent_gone()
    if not whole:
        recorder.stop_at(time.time_ns(), recorder.published_topics())
    _say(_stopping(whole))
    while signals_received() - parent_gone() < 2 and not recorder.caught_up and (
            time.monotonic() - idle_since < DRAIN_IDLE_S or whole and recorder.published_topics()):
        if time.monotonic() - stopped > DRAIN_MAX_S:
            live = recorder.published_topics()
            if live:
                recorder.get_logger().warning(
                    f'messages still arriving {DRAIN_MAX_S:g} s after the stop, and '
                    f'{", ".join(live)} still published: the bag ends here')
                break
        received = recorder.received
        recorder.take(SPIN_TIMEOUT_S)
        recorder.check_writing()
        if recorder.received != received:
            idle_since = time.monotonic()


def _stopping(whole):
    """The line said at the stop; ``whole``: the recorder takes everything until the
    publishers have gone."""
    if whole:
        return ('stopping: its parent has gone; taking everything until the publishers have '
                'gone (SIGINT or SIGTERM stops it now)')
    again = ('Ctrl-C again to stop now' if _in_terminal_foreground()
             else 'a second SIGINT or SIGTERM stops it now')
    return f'stopping: taking what was sent before the stop ({again})'


def _in_terminal_foreground():
    """Whether a Ctrl-C on this process's terminal reaches it: it has one, and is in its
    foreground process group (not so a recorder that sus up started, in a session of its
    own, which a Ctrl-C at sus up does not reach)."""
    try:
        terminal = os.open('/dev/tty', os.O_RDONLY | os.O_NOCTTY)
    except OSError:
        return False
    try:
        return os.tcgetpgrp(terminal) == os.getpgrp()
    except OSError:
        return False
    finally:
        os.close(terminal)


def _say(line):
    """Print ``line`` at once; a closed output (its reader gone) does not stop the drain."""
    try:
        print(line, flush=True)
    except OSError:
        pass


def finish(recorder):
    """Write what is queued, close the bag and print the statistics (the ``end`` of
    run_node); returns 0. Not watched (watch_end): the queue may hold as much of a run as
    the writer lagged behind, and cutting it short would lose the bag's metadata."""
    recorder.close()
    print(recorder.summary())
    return 0


def main(argv=None):
    """``ros2 run sus recorder``; see Recorder for the parameters."""
    return run_node('recorder', lambda argv: Recorder(), spin, argv, end=finish,
                    errors=(BagError,))
