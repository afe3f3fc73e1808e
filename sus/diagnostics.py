"""What the nodes say on /diagnostics, followed: the one watcher of their statuses.

``sus up``, ``sus switch``, ``sus bench``, the bag tools and the benchmarks subscribe (or read
a bag) and feed each DiagnosticArray to a StatusWatcher; it keeps the newest typed status of
each node (sus.topics.parse) and says which are news; ``sus up`` also feeds the news to a
RecordingWatch. No rclpy here.
"""

from collections import Counter

from sus.topics import (
    APPLIED_TOPIC,
    IMU_TOPIC,
    ODOMETRY_TOPIC,
    PLANT_NODE,
    STATE_TOPICS,
    ControllerStatus,
    LoopStatus,
    PublishedReport,
    RecorderStatus,
    parse,
    resolved,
)

#: What the plant publishes every step, in either mode.
STEP_TOPICS = tuple(resolved(topic) for topic in (*STATE_TOPICS, IMU_TOPIC, ODOMETRY_TOPIC,
                                                    APPLIED_TOPIC))
#: A topic of STEP_TOPICS that a recorder has recorded nothing more of over this many of its
#: statuses in a row (one a second), while the plant stepped STALL_STEPS times or more, is
#: no longer recorded: a recorder that lags, or was stopped for a while, still records more
#: each second, and a lockstep plant may step thousands of times a second.
STALL_REPORTS = 5
STALL_STEPS = 3000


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


class RecordingWatch:
    """Whether the recorder ``recorder`` (its node name) still records what the plant
    publishes every step; fed each status StatusWatcher.feed gives as news.

    ``stalled`` says which topics of STEP_TOPICS it has recorded nothing more of over
    STALL_REPORTS of its statuses while the plant stepped STALL_STEPS times or more ('' while
    there are none). A recorder that runs and reports may still have been given up on by
    the transport: after the recorder had been stopped (SIGSTOP) for 1.5 s, shared memory
    sent it nothing more in 2 of 4 runs. A topic it has recorded nothing of yet is not
    watched.
    """

    def __init__(self, recorder):
        self.recorder = recorder
        self.steps = None   # the plant's, in its newest loop status
        # {topic: [messages recorded, the plant's steps when that grew, statuses since]}
        self._grown = {}
        self.stalled = ''

    def feed(self, status):
        if isinstance(status, LoopStatus) and status.node == PLANT_NODE:
            self.steps = status.steps
        elif (isinstance(status, RecorderStatus) and status.node == self.recorder
              and status.topic in STEP_TOPICS and status.count and self.steps is not None):
            grown = self._grown.get(status.topic)
            if grown is None or status.count != grown[0]:
                self._grown[status.topic] = [status.count, self.steps, 0]
            else:
                grown[2] += 1
        if self.stalled or self.steps is None:
            return
        stalled = sorted(topic for topic, (_, since, reports) in self._grown.items()
                         if reports >= STALL_REPORTS and self.steps - since >= STALL_STEPS)
        if stalled:
            self.stalled = (f'the recorder has recorded nothing more of {", ".join(stalled)} '
                            f'over {STALL_REPORTS} s while the plant stepped '
                            f'{self.steps - min(self._grown[t][1] for t in stalled)} times')
