"""What the nodes published against what a bag holds: the check that a recording is complete.

Each node of sus, as it ends, reports on /diagnostics how many messages it published per
topic (a status named ``<node>: published``, one value per topic, /diagnostics itself
included) and waits until its reliable readers have them; a recorder that records
/diagnostics keeps these reports in the bag. ``check`` decides what a bag lacks of them,
for ``sus up --record``'s end and ``sus bag info`` alike.
"""

from collections import Counter
from dataclasses import dataclass

from sus.bag.errors import BagError
from sus.diagnostics import StatusWatcher
from sus.topics import DIAGNOSTICS_TOPIC


@dataclass
class TopicCount:
    """Messages of ``topic`` the reporting nodes published, and how many the bag holds."""

    topic: str
    published: int
    recorded: int

    @property
    def lost(self):
        return self.published - self.recorded


@dataclass
class Check:
    """What a bag lacks of what the nodes published (``check``).

    Attributes
    ----------
    counts : list of TopicCount
        Per topic the reporting nodes published on, by topic name.
    unreported : dict
        {topic: messages recorded} of the bag's topics no node reported, by topic name;
        empty in a bag that is not a run's and holds no report (``sus record`` of
        publishers of its own): nothing is known of what anything published there.
    run : bool
        Whether the bag is a run's (``run_id`` in its description: sus up, sus bench),
        every node of which reports at its end.
    """

    counts: list
    unreported: dict
    run: bool

    @property
    def lost(self):
        """The reported topics of which the bag holds fewer messages than were published.
        More recorded than reported is no loss: a publisher that sent no report (a
        controller started by hand) published on the topic too."""
        return [count for count in self.counts if count.lost > 0]

    @property
    def unknown(self):
        """The topics of a run's bag that no node reported (a node killed, or its report
        lost), of which what the bag lacks is not known; none in another bag, whose
        topics anyone may have published."""
        return list(self.unreported) if self.run else []

    @property
    def complete(self):
        """Nothing lost, nothing unknown, and a run's bag holds a report."""
        return not (self.lost or self.unknown or (self.run and not self.counts))


def check(bag, each=None):
    """Check of ``bag`` (a Bag), read once, its damage tolerated (added to ``bag.damage``);
    ``each(message)``, if given, is called with every BagMessage read, so that a caller
    takes what else it needs in the same pass.

    The recorded counts are those of the files (metadata.yaml's may be stale, or not say
    what a damaged file lost). On /diagnostics only the messages of the reporting nodes
    count (a message is a node's when its first status is named ``<node>: ...``), as
    others, the recorder's own included, send no report.
    """
    watcher, recorded, store = StatusWatcher(), Counter(), None
    for message in bag.messages(tolerate_damage=True):
        recorded[message.topic] += 1
        if each is not None:
            each(message)
        if message.topic == DIAGNOSTICS_TOPIC:
            if store is None or message.type not in store.fielddefs:
                store = bag.typestore()
            watcher.feed(_decoded(bag, store, message))
    published = {node: report.counts for node, report in watcher.published.items()}
    totals = Counter()
    for counts in published.values():
        totals.update(counts)
    run = bool(bag.custom.get('run_id'))
    # Topics whose channel holds no message are the bag's too.
    unreported = {topic: recorded[topic] for topic in sorted(set(recorded) | set(bag.topics))
                  if topic not in totals} if totals or run else {}
    recorded[DIAGNOSTICS_TOPIC] = sum(watcher.messages[node] for node in published)
    return Check([TopicCount(topic, totals[topic], recorded[topic]) for topic in sorted(totals)],
                 unreported, run)


def compare(bag):
    """[TopicCount] per topic the reporting nodes published on, by topic name (check)."""
    return check(bag).counts


def _decoded(bag, store, message):
    try:
        return store.deserialize_cdr(message.data, message.type)
    except Exception as error:   # rosbags raises several kinds on bytes out of shape
        raise BagError(f'{bag.path}: {message.topic} message at log time '
                       f'{message.log_time_ns} ns cannot be deserialised as {message.type} '
                       f'({error})') from None
