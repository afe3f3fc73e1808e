"""A node back from a stop past the transport's lease makes itself known again.

A process stopped (SIGSTOP, Ctrl-Z, starved of CPU) for longer than the lease
(config/fastdds.xml: 5 s) is forgotten by the others. Back, it is discovered again, and its
messages flow, but the graph no longer names its writers: each process learns which node
an endpoint is of from the node's entity list, which rmw_fastrtps sends only when the
node's entities change, and which Fast DDS does not send again to readers it still counts
as matched (a stopped process notices no lease run out). The plant then took the owner's
commands from 'a node not yet named' for the rest of the run, which no impersonation check
can tell from another node's.

So a node that finds it has not run for longer than STOPPED_NS (a steady timer's gap)
makes and ends a hidden subscription: its entity list is sent again, and every process
names its writers again. And it says so, once a stop: Fast DDS 2.14 does not always take a
forgotten process back (in 4 of 8 tries a controller stopped 6 s was not discovered again
within 30 s by a node that had dropped it, while a node started afresh found it at once),
and then only a restart of the node is heard.
"""

import time

from rclpy.clock import Clock, ClockType
from std_msgs.msg import Empty

#: A gap between two ticks longer than this [ns] is taken as a stop the others may have
#: taken for an end: below the lease (5 s), which they count from the last announcement
#: heard (one every 0.5 s).
STOPPED_NS = 3_000_000_000
#: How often a node looks [s]; on the steady clock, a node on simulated time included.
LOOK_S = 1.0
#: Hidden (a leading underscore): ros2 topic list does not show it.
TOPIC = '~/_announce'


class Announcer:
    """Sends ``node``'s entity list again each time it finds itself back from a stop."""

    def __init__(self, node):
        self.node = node
        self._ticked_ns = time.monotonic_ns()
        self.timer = node.create_timer(LOOK_S, self.tick,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))

    def tick(self):
        now = time.monotonic_ns()
        stopped_ns = now - self._ticked_ns
        self._ticked_ns = now
        if stopped_ns > STOPPED_NS:
            self.announce()
            self.node.get_logger().warning(
                f'back after {stopped_ns / 1e9:.1f} s not running, longer than the others '
                'may wait (the transport\'s lease): made itself known again; restart this '
                'node should they still not hear it')

    def announce(self):
        """Send the node's entity list again: made and ended, a subscription changes it."""
        node = self.node
        node.destroy_subscription(node.create_subscription(Empty, TOPIC, _ignore, 1))


def _ignore(message):
    pass
