"""Player node: republishes a bag's serialized messages with their recorded timing.

Messages are published in recording order at ``log_time`` spacing divided by ``rate``,
optionally with /clock (rosgraph_msgs/Clock) carrying the bag time at ``clock_hz``.
Publishers offer the reliability and durability the recorded publishers offered, and keep
their newest samples for readers that lag (as the nodes' writers do); ``sus play``
waits at the end until the reliable readers have acknowledged everything.

It plays onto a domain of its own: a plant, road or controller publishing on it refuses the
play, as their messages and the bag's would mix. A topic whose type is not installed is
skipped, as ``ros2 bag play`` does, and said at the end.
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
from sus.bag.records import MAGIC
from sus.nodes.graph import BEFORE_A_RUN, DISCOVERY_NS, AnotherRun, other_runs, writers
from sus.nodes.main import run_node, watch_end
from sus.nodes.stopping import running
from sus.topics import ACK_PATIENCE_S, CLOCK_DEPTH, CLOCK_TOPIC, NS_PER_S, WRITER_DEPTH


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
        #: {topic: why it is not played}: its type is not installed here.
        self.unplayable = {}
        self.created_ns = time.monotonic_ns()
        self._topic_publishers = {}
        self._offers = _recorded_offers(bag)
        self._clock = None
        if clock_hz:
            from rosgraph_msgs.msg import Clock

            self._clock = (self.create_publisher(Clock, CLOCK_TOPIC, CLOCK_DEPTH),
                           int(1e9 / clock_hz))

    def refuse_a_run(self):
        """AnotherRun, naming what the graph shows, if a plant, road or controller
        publishes on this node's ROS domain; looked at once DISCOVERY_NS have passed since
        the node was made, before it advertises the bag's topics."""
        time.sleep(max(self.created_ns + DISCOVERY_NS - time.monotonic_ns(), 0) / NS_PER_S)
        found = other_runs(writers(self), BEFORE_A_RUN)
        if found:
            raise AnotherRun(f'ROS domain {self.context.get_domain_id()} has a run on it '
                             f'already ({found}): give sus play a --domain-id of its own, '
                             f'or stop that run')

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
            publisher = self._publisher(message.topic, message.type)
            if message.log_time_ns < first_ns or publisher is None:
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
            publisher.publish(message.data)
            self.published += 1
        return self.published

    def wait_for_readers(self):
        """Wait until every reliable reader has acknowledged what was played (for at most
        ACK_PATIENCE_S per topic)."""
        for publisher in self._topic_publishers.values():
            publisher.wait_for_all_acked(Duration(seconds=ACK_PATIENCE_S))

    def _publisher(self, topic, type_name):
        """The publisher of ``topic``, made at its first use; None if ``type_name`` is not
        installed (noted in ``unplayable``)."""
        if topic not in self._topic_publishers and topic not in self.unplayable:
            try:
                message_class = _message_class(type_name)
            except ImportError as error:
                self.unplayable[topic] = f'message type {type_name} is not installed ({error})'
                return None
            self._topic_publishers[topic] = self.create_publisher(message_class, topic,
                                                                  self._qos(topic))
        return self._topic_publishers.get(topic)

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


def _message_class(type_name):
    """The installed message class of ``type_name``; ImportError if there is none."""
    package, namespace, name = schema.split_type(type_name)
    module = importlib.import_module(f'{package}.{namespace}')
    try:
        return getattr(module, name)
    except AttributeError:
        raise ImportError(f'{module.__name__} has no {name}') from None


def open_bag(path):
    """The Bag at ``path``; BagError if it is no bag or a file of it no MCAP file at all
    (nothing in it to repair)."""
    if path.exists() and not (path.is_file() or path.is_dir()):
        raise BagError(f'{path}: not a bag (a folder or an .mcap file)')
    bag = Bag(path)
    for file in bag.files:
        with open(file, 'rb') as stream:
            if stream.read(len(MAGIC)) != MAGIC:
                raise BagError(f'{file}: not an MCAP file')
    return bag


def _recorded_offers(bag):
    """{topic: offered QoS profiles} from metadata.yaml, {} without one."""
    entries = (bag.information or {}).get('topics_with_message_count', [])
    return {e['topic_metadata']['name']: e['topic_metadata'].get('offered_qos_profiles') or []
            for e in entries}


def play_bag(program, bag, rate=1.0, topics=None, start_offset_s=0.0, clock_hz=None,
             delay_s=0.0, loop=False):
    """Run the player on ``bag`` (run_node) until it has played (again and again with
    ``loop``) or a signal, then wait for the readers; returns the exit status: 1 for a
    damaged bag (played up to its damage), 2 and one line for a domain with a run on it or
    a bag of no type installed.

    ``delay_s``: wait this long [s] after advertising the topics, so that subscribers are
    discovered before the first message. The other arguments are Player's.
    """
    def make(argv):
        return Player(bag, rate, topics, start_offset_s, clock_hz)

    def run(player, executor):
        player.refuse_a_run()
        player.advertise()
        player._sleep_until(time.perf_counter_ns() + int(delay_s * 1e9))
        while running():
            player.play()
            if not loop or not player.published:
                break

    def end(player):
        watch_end(ACK_PATIENCE_S * len(player._topic_publishers))
        player.wait_for_readers()
        unplayable = [f'{topic}: {why}' for topic, why in player.unplayable.items()]
        if unplayable and not player.published:
            print(f'{program}: error: {bag.path}: no message to play: {"; ".join(unplayable)}',
                  file=sys.stderr)
            return 2
        for line in unplayable:
            print(f'{program}: warning: {line}; its messages were not played', file=sys.stderr)
        for error in bag.damage:
            print(f'{program}: error: {error}', file=sys.stderr)
        if not player.published:
            print(f'{program}: error: {bag.path}: no message to play'
                  f'{" on " + ", ".join(topics) if topics else ""}', file=sys.stderr)
            return 1
        print(f'published {player.published} messages'
              f'{", those before the damage" if bag.damage else ""}')
        return 1 if bag.damage else 0

    return run_node(program, make, run, end=end, errors=(BagError, AnotherRun))
