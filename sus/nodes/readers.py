"""Subscriptions a node takes from itself, never through its executor.

The node still owns them, so the graph lists them as its subscriptions, but its executor
neither wakes for them nor takes from them. Three nodes need that:
- a controller, woken by one of its state topics, takes the others when it needs them
  (sus.nodes.controller);
- the recorder keeps each message's info (its send time), which rclpy's EventsExecutor
  cannot hand to a callback (sus.nodes.recorder);
- the real-time plant takes its commands and road samples once a step, when it steps,
  instead of being woken by each (sus.nodes.plant, sus.nodes.pacing).
"""

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy


def _never_called(*_):
    raise AssertionError('an own reader is never served by the executor')


class OwnReaders:
    """The raw (CDR bytes) subscriptions of ``node`` that its owner takes from."""

    def __init__(self, node):
        self.node = node
        self.subscriptions = []
        self._wait_set = None

    def add(self, message_type, topic, qos, handler=_never_called):
        """A new subscription of ``node`` to ``topic``, taken here only; ``serve`` hands
        its messages to ``handler(data, info)``."""
        subscription = self.node.create_subscription(message_type, topic, handler, qos,
                                                     raw=True)
        # Out of the node's list before its executor next looks at it.
        self.node._subscriptions.remove(subscription)
        self.subscriptions.append(subscription)
        self._wait_set = None
        return subscription

    @staticmethod
    def take(subscription):
        """(bytes, info) of the oldest message ``subscription`` holds, or None."""
        return subscription.handle.take_message(subscription.msg_type, True)

    def newest(self, subscription):
        """The bytes of the newest message ``subscription`` holds (the older ones are
        dropped), or None."""
        newest = None
        while (taken := self.take(subscription)) is not None:
            newest = taken[0]
        return newest

    def serve(self, subscriptions=None):
        """Hand every message ``subscriptions`` (default: all) hold, oldest first, to each
        one's handler."""
        take = self.take
        for subscription in self.subscriptions if subscriptions is None else subscriptions:
            handler = subscription.callback
            while (taken := take(subscription)) is not None:
                handler(*taken)

    def wait(self, timeout_ns, subscriptions=None):
        """Block until one of ``subscriptions`` (default: all) holds a message, for
        ``timeout_ns`` at most; those that do."""
        subscriptions = self.subscriptions if subscriptions is None else subscriptions
        if self._wait_set is None:
            self._wait_set = _rclpy.WaitSet(len(self.subscriptions), 0, 0, 0, 0, 0,
                                            self.node.context.handle)
        wait_set = self._wait_set
        wait_set.clear_entities()
        for subscription in subscriptions:
            wait_set.add_subscription(subscription.handle)
        wait_set.wait(max(int(timeout_ns), 0))
        ready = wait_set.get_ready_entities('subscription')
        return [s for s in subscriptions if s.handle.pointer in ready]

    def destroy(self):
        """Destroy every subscription, as the node destroys its own."""
        for subscription in self.subscriptions:
            self.node._subscriptions.append(subscription)
            self.node.destroy_subscription(subscription)
        self.subscriptions = []
        self._wait_set = None
