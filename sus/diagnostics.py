"""What the nodes say on /diagnostics, followed: the one watcher of their statuses.

``sus up``, ``sus switch``, ``sus bench``, the bag tools and the benchmarks subscribe (or read
a bag) and feed each DiagnosticArray to a StatusWatcher; it keeps the newest typed status of
each node (sus.topics.parse) and says which are news. No rclpy here.
"""

from collections import Counter

from sus.topics import (
    PLANT_NODE,
    ControllerStatus,
    LoopStatus,
    PublishedReport,
    parse,
)


class StatusWatcher:
    """The newest statuses of each node, fed DiagnosticArray messages (anything with a
    ``status`` list of DiagnosticStatus-like objects).

    Attributes
    ----------
    loops, controllers : dict
        {node: its newest LoopStatus / ControllerStatus}.
    published : dict
        {node: its PublishedReport}, sent once at its end.
    messages : Counter
        {node: the messages fed whose first status is the node's}.
    """

    def __init__(self):
        self.loops = {}
        self.controllers = {}
        self.published = {}
        self.messages = Counter()

    @property
    def loop(self):
        """The plant's newest LoopStatus, None before the first."""
        return self.loops.get(PLANT_NODE)

    @property
    def controller(self):
        """The plant's newest ControllerStatus, None before the first."""
        return self.controllers.get(PLANT_NODE)

    def feed(self, message):
        """Take in a DiagnosticArray; returns its news, typed, in order: every status but a
        controller status with the same message as its node's one before (the 1 Hz repeat
        of a controller status that has not changed)."""
        news = []
        for i, status in enumerate(map(parse, message.status)):
            if i == 0:
                self.messages[status.node] += 1
            if isinstance(status, ControllerStatus):
                previous = self.controllers.get(status.node)
                self.controllers[status.node] = status
                if previous is not None and previous.message == status.message:
                    continue
            elif isinstance(status, LoopStatus):
                self.loops[status.node] = status
            elif isinstance(status, PublishedReport):
                self.published[status.node] = status
            news.append(status)
        return news
