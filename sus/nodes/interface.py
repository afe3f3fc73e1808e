"""The topic contract of docs/topics.md in rclpy: the QoS profiles of sus.topics' depths,
the nodes' counted publications, and the JointStates the loops take, read from their
bytes."""

import time
from collections import Counter
from typing import NamedTuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from sus.cdr import JointStateReader
from sus.topics import (
    ACK_PATIENCE_S,
    CLOCK_DEPTH,
    COMMAND_READER_DEPTH,
    CORNER_NAMES,
    DIAGNOSTICS_TOPIC,
    DURABILITY,
    LOCKSTEP_DEPTH,
    LOOP_RELIABILITY,
    NS_PER_S,
    PUBLISHED,
    RELIABILITY,
    ROAD_READER_DEPTH,
    STATE_DEPTH,
    WRITER_DEPTH,
    stamp_to_ns,
    status_name,
)


def _keep_last(depth, reliability=RELIABILITY):
    """Keep-last ``depth`` with the durability of every topic here and ``reliability``: a
    writer's, or a loop's reader's (sus.topics, docs/topics.md "QoS")."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy[reliability.upper()],
                      durability=DurabilityPolicy[DURABILITY.upper()])


NOW = Duration()   # a wait_for_all_acked that only looks
# A node that has waited this long at its end for acknowledgements names who it waits for
# (a reader whose process is stopped holds it for the transport's lease, one alive that
# does not keep up for the whole patience).
NAME_WAITED_FOR_NS = 5 * NS_PER_S
UNKNOWN_NODE_NAME = '_NODE_NAME_UNKNOWN_'   # rmw_dds_common's name of a node not yet known

# The profiles of the depths sus.topics gives and explains.
WRITER_QOS = _keep_last(WRITER_DEPTH)
LOCKSTEP_QOS = _keep_last(LOCKSTEP_DEPTH)
# The road and the controller do not know the mode: their writers keep as much as the
# plant's in lockstep, a run that can outpace a recorder by seconds of samples.
ANY_MODE_WRITER_QOS = LOCKSTEP_QOS
DIAGNOSTICS_QOS = WRITER_QOS   # a status dropped on the way to a recorder is sent again
# The loops' readers.
STATE_READER_QOS = _keep_last(STATE_DEPTH, LOOP_RELIABILITY)
CLOCK_READER_QOS = _keep_last(CLOCK_DEPTH, LOOP_RELIABILITY)
ROAD_READER_QOS = _keep_last(ROAD_READER_DEPTH, LOOP_RELIABILITY)
COMMAND_READER_QOS = _keep_last(COMMAND_READER_DEPTH, LOOP_RELIABILITY)

def subscribed(node, publisher, subscriber_node):
    """True once ``subscriber_node`` subscribes to ``publisher``'s topic and every
    subscription the graph knows of is matched (so none misses what is published next)."""
    subscriptions = node.get_subscriptions_info_by_topic(publisher.topic_name)
    return (any(info.node_name == subscriber_node for info in subscriptions)
            and publisher.get_subscription_count() >= len(subscriptions))


class CountingPublisher:
    """A publisher that counts the messages it publishes; otherwise the rclpy publisher."""

    __slots__ = ('publisher', 'count')

    def __init__(self, publisher):
        self.publisher = publisher
        self.count = 0

    def publish(self, message):
        self.publisher.publish(message)
        self.count += 1

    def __getattr__(self, name):
        return getattr(self.publisher, name)


class Publications:
    """A node's publishers, counted: at its end the node reports on /diagnostics how many
    messages it published on each topic, so that a recording can be checked against it,
    and waits until every reliable reader has acknowledged them (``close``).

    ``diagnostics`` is the node's /diagnostics publisher (counted too); given,
    ``on_diagnostics_reader()`` is called (by the executor) each time a new reader of it
    matches.
    """

    def __init__(self, node, patience_s=ACK_PATIENCE_S, on_diagnostics_reader=None):
        self.node = node
        self.patience_ns = int(patience_s * NS_PER_S)
        self.publishers = []
        self.forgotten = Counter()   # {topic: count} of the publishers destroyed
        events = PublisherEventCallbacks()
        if on_diagnostics_reader is not None:
            def matched(status):
                if status.current_count_change > 0:
                    on_diagnostics_reader()
            events.matched = matched
        self.diagnostics = self.track(node.create_publisher(
            DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_QOS, event_callbacks=events))

    def track(self, publisher):
        """The CountingPublisher of ``publisher``, counted from now on."""
        counted = CountingPublisher(publisher)
        self.publishers.append(counted)
        return counted

    def forget(self, counted):
        """Stop tracking ``counted`` (before destroying it; its count is kept); returns the
        rclpy publisher."""
        self.publishers.remove(counted)
        self.forgotten[counted.topic_name] += counted.count
        return counted.publisher

    def counts(self):
        """{topic: messages published}, this report included."""
        counts = Counter(self.forgotten)
        for counted in self.publishers:
            counts[counted.topic_name] += counted.count
        counts[self.diagnostics.topic_name] += 1
        return dict(sorted(counts.items()))

    def status(self):
        """``<node>: published``: the counts as a DiagnosticStatus."""
        counts = self.counts()
        return DiagnosticStatus(
            name=status_name(self.node.get_name(), PUBLISHED), hardware_id=self.node.get_name(),
            message=f'{sum(counts.values())} messages on {len(counts)} topics',
            values=[KeyValue(key=topic, value=str(count)) for topic, count in counts.items()])

    def acknowledged(self):
        """Whether every reliable reader has acknowledged all that was published."""
        return all(counted.wait_for_all_acked(NOW) for counted in self.publishers)

    def close(self):
        """Publish the counts, then wait (up to the patience in all) for the
        acknowledgements."""
        status = self.status()
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.node.get_clock().now().to_msg()
        self.diagnostics.publish(array)
        self.node.get_logger().info(f'published {status.message}: ' + ', '.join(
            f'{pair.key} {pair.value}' for pair in status.values))
        start = time.monotonic_ns()
        late = self._wait_for_acknowledgements(start + min(self.patience_ns, NAME_WAITED_FOR_NS))
        if late and self.patience_ns > NAME_WAITED_FOR_NS:
            self.node.get_logger().warning(
                f'waiting up to {(self.patience_ns - NAME_WAITED_FOR_NS) / 1e9:g} s more for '
                f'the reliable readers to acknowledge: {self._readers_of(late)}')
            late = self._wait_for_acknowledgements(start + self.patience_ns)
        if late:
            self.node.get_logger().warning(
                f'not every reliable reader acknowledged within {self.patience_ns / 1e9:g} s '
                f'what was published on {", ".join(late)}')

    def _wait_for_acknowledgements(self, deadline_ns):
        """The topics of the publishers not acknowledged by ``deadline_ns`` (monotonic)."""
        late = []
        for counted in self.publishers:
            remaining = Duration(nanoseconds=max(deadline_ns - time.monotonic_ns(), 0))
            if not counted.wait_for_all_acked(remaining):
                late.append(counted.topic_name)
        return late

    def _readers_of(self, topics):
        """'topic (node, node), ...': who reads ``topics`` reliably."""
        return ', '.join(
            f'{topic} ({", ".join(sorted(_reliable_readers(self.node, topic))) or "none seen"})'
            for topic in topics)


def _reliable_readers(node, topic):
    # A node's name comes after its readers: one stopped before it was known has none.
    return {'a node not known by name' if info.node_name == UNKNOWN_NODE_NAME else
            f'{info.node_namespace.rstrip("/")}/{info.node_name}'
            for info in node.get_subscriptions_info_by_topic(topic)
            if info.qos_profile.reliability == ReliabilityPolicy.RELIABLE}


class JointStateFields(NamedTuple):
    """What a loop reads of a JointState."""

    stamp_ns: int
    frame_id: str
    names: list
    position: object   # a sequence of floats: a numpy view, or rclpy's array
    velocity: object
    effort: object


class JointStateInput:
    """Reads the JointStates of one topic from their CDR bytes: those with the corners in
    order through sus.cdr.JointStateReader (no message object made), any other as rclpy
    does, so that the checks downstream name what is wrong with it."""

    def __init__(self):
        self.reader = JointStateReader(CORNER_NAMES)

    def read(self, data):
        """The JointStateFields of ``data``, or None if the bytes are not a JointState's (a
        stray publisher of bytes)."""
        read = self.reader.read(data)
        if read is not None:
            stamp_ns, frame_id, position, velocity, effort = read
            return JointStateFields(stamp_ns, frame_id, CORNER_NAMES, position, velocity,
                                    effort)
        try:
            message = deserialize_message(data, JointState)
        except RuntimeError:   # rclpy's RMWError
            return None
        return JointStateFields(stamp_to_ns(message.header.stamp), message.header.frame_id,
                                message.name, message.position, message.velocity,
                                message.effort)
