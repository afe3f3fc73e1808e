"""What the nodes published against what a bag holds: the check that a recording is complete.

Each node of sus, as it ends, reports on /diagnostics how many messages it published per
topic (a status named ``<node>: published``, one value per topic, /diagnostics itself
included) and waits until its reliable readers have them; a recorder that records
/diagnostics keeps these reports in the bag.
"""

from collections import Counter
from dataclasses import dataclass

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


def reports(bag):
    """{node: {topic: messages published}} of the nodes' reports in ``bag`` (a Bag)."""
    return _diagnostics(bag)[0]


def compare(bag):
    """[TopicCount] per topic the reporting nodes published on, by topic name.

    The recorded counts are those of the files (metadata.yaml's may be stale, or not
    say what a damaged file lost). On /diagnostics only the messages of the reporting
    nodes count (a message is a node's when its first status is named ``<node>: ...``), as
    others, the recorder's own included, send no report.
    """
    published, diagnostics = _diagnostics(bag)
    totals = Counter()
    for counts in published.values():
        totals.update(counts)
    recorded = Counter(message.topic for message in bag.messages(tolerate_damage=True))
    recorded[DIAGNOSTICS_TOPIC] = sum(diagnostics[node] for node in published)
    return [TopicCount(topic, totals[topic], recorded[topic]) for topic in sorted(totals)]


def _diagnostics(bag):
    """({node: {topic: count}} of the reports, {node: its /diagnostics messages})."""
    watcher = StatusWatcher()
    for _, message in bag.decoded([DIAGNOSTICS_TOPIC], tolerate_damage=True):
        watcher.feed(message)
    return ({node: report.counts for node, report in watcher.published.items()},
            watcher.messages)
