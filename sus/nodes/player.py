"""Player node: republishes a bag's serialized messages with their recorded timing.

Messages are published in recording order at ``log_time`` spacing divided by ``rate``,
optionally with /clock (rosgraph_msgs/Clock) carrying the bag time at ``clock_hz``.
Publishers offer the reliability and durability the recorded publishers offered, and keep
their newest samples for readers that lag (as the nodes' writers do); ``sus play``
waits at the end until the reliable readers have acknowledged everything.
"""

import importlib
import sys
import time

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from sus.bag import schema
from sus.bag.errors import BagError
from sus.bag.reader import Bag
from sus.nodes.main import run_node, watch_end
from sus.nodes.stopping import running
from sus.topics import ACK_PATIENCE_S, CLOCK_DEPTH, CLOCK_TOPIC, WRITER_DEPTH


class Player(Node):
    """Plays ``bag`` (a sus.bag.reader.Bag).

    Parameters
    ----------
    rate : float
        Playback speed factor (2: twice as fast).
    topics : sequence of str, optional
        Only these topics.
    start_offset_s : float
        Skip this much bag time from the first message [s].
    clock_hz : float, optional
        Publish /clock at this rate [Hz] of wall time.
    """

    def __init__(self, bag, rate=1.0, topics=None, start_offset_s=0.0, clock_hz=None):
        super().__init__('player')
        self.bag = bag
        self.rate = rate
        self.topics = topics
        self.start_offset_ns = int(start_offset_s * 1e9)
        self.published = 0
        self._topic_publishers = {}
        self._offers = _recorded_offers(bag)
        self._clock = None
        if clock_hz:
            from rosgraph_msgs.msg import Clock

            self._clock = (self.create_publisher(Clock, CLOCK_TOPIC, CLOCK_DEPTH),
                           int(1e9 / clock_hz))

    def advertise(self):
        """Create the publishers of the bag's topics (from metadata.yaml) now, so that
        subscribers can be discovered before the first message goes out."""
        entries = (self.bag.information or {}).get('topics_with_message_count', [])
        for entry in entries:
            topic = entry['topic_metadata']['name']
            if self.topics is None or topic in self.topics:
                self._publisher(topic, entry['topic_metadata']['type'])

    def play(self):
        """Publish every message once, or until a signal (sus.nodes.stopping.running);
        returns the number published."""
        first_ns = start_wall = None
        next_clock = 0
        for message in self.bag.messages(self.topics, tolerate_damage=True):
            if first_ns is None:
                first_ns = message.log_time_ns + self.start_offset_ns
                start_wall = time.perf_counter_ns()
            if message.log_time_ns < first_ns:
                continue
            due = start_wall + int((message.log_time_ns - first_ns) / self.rate)
            while self._clock and next_clock <= due and running():
                self._sleep_until(max(next_clock, start_wall))
                self._publish_clock(first_ns + int((time.perf_counter_ns() - start_wall)
                                                   * self.rate))
                next_clock = time.perf_counter_ns() + self._clock[1]
            self._sleep_until(due)
            if not running():
                break
            self._publisher(message.topic, message.type).publish(message.data)
            self.published += 1
        return self.published

    def wait_for_readers(self):
        """Wait until every reliable reader has acknowledged what was played (for at most
        ACK_PATIENCE_S per topic)."""
        for publisher in self._topic_publishers.values():
            publisher.wait_for_all_acked(Duration(seconds=ACK_PATIENCE_S))

    def _publisher(self, topic, type_name):
        publisher = self._topic_publishers.get(topic)
        if publisher is None:
            package, namespace, name = schema.split_type(type_name)
            message_class = getattr(importlib.import_module(f'{package}.{namespace}'), name)
            publisher = self.create_publisher(message_class, topic, self._qos(topic))
            self._topic_publishers[topic] = publisher
        return publisher

    def _qos(self, topic):
        offered = self._offers.get(topic) or [{}]
        reliable = offered[0].get('reliability', 'reliable') != 'best_effort'
        latched = offered[0].get('durability') == 'transient_local'
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=WRITER_DEPTH,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)

    def _publish_clock(self, bag_ns):
        from rosgraph_msgs.msg import Clock

        message = Clock()
        message.clock.sec, message.clock.nanosec = divmod(bag_ns, 1_000_000_000)
        self._clock[0].publish(message)

    @staticmethod
    def _sleep_until(deadline_ns):
        # In slices of at most 0.1 s: a signal is only noted (sus.nodes.stopping), and a
        # sleep goes on after it.
        while running():
            remaining = deadline_ns - time.perf_counter_ns()
            if remaining <= 200_000:
                return
            time.sleep(min(remaining - 100_000, 100_000_000) * 1e-9)


def _recorded_offers(bag):
    """{topic: offered QoS profiles} from metadata.yaml, {} without one."""
    entries = (bag.information or {}).get('topics_with_message_count', [])
    return {e['topic_metadata']['name']: e['topic_metadata'].get('offered_qos_profiles') or []
            for e in entries}


def play_bag(program, path, rate=1.0, topics=None, start_offset_s=0.0, clock_hz=None,
             delay_s=0.0, loop=False):
    """Run the player on the bag at ``path`` (run_node) until it has played (again and
    again with ``loop``) or a signal, then wait for the readers; returns the exit status.

    ``delay_s``: wait this long [s] after advertising the topics, so that subscribers are
    discovered before the first message. The other arguments are Player's.
    """
    def make(argv):
        return Player(Bag(path), rate, topics, start_offset_s, clock_hz)

    def run(player, executor):
        player.advertise()
        player._sleep_until(time.perf_counter_ns() + int(delay_s * 1e9))
        while running():
            player.play()
            if not loop or not player.published:
                break

    def end(player):
        watch_end(ACK_PATIENCE_S * len(player._topic_publishers))
        player.wait_for_readers()
        for error in player.bag.damage:
            print(f'{program}: warning: {error}', file=sys.stderr)
        if not player.published:
            print(f'{program}: error: {path}: no message to play'
                  f'{" on " + ", ".join(topics) if topics else ""}', file=sys.stderr)
            return 1
        print(f'published {player.published} messages')
        return 0

    return run_node(program, make, run, end=end, errors=(BagError,))
