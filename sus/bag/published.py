"""What the nodes published against what a bag holds: the check that a recording is complete.

Each node of sus, as it ends, reports on /diagnostics how many messages it published per
topic (a status named ``<node>: published``, one value per topic, /diagnostics itself
included) and waits until its reliable readers have them; a recorder that records
/diagnostics keeps these reports in the bag. ``check`` decides what a bag lacks of them,
for ``sus up --record``'s end and ``sus bag info`` alike.

Anyone on the domain can publish a report under a node's name; without DDS security names
cannot be authenticated (docs/deployment.md, SROS2), but two things can be checked: two
different reports of one node mean a second publisher under its name, and the recorder
takes each report with its writer and lists, in its status ``<recorder>: reports``, those
that a writer of another node sent. Such reports are taken as none, and ``check`` raises
DistrustedReports.
"""

import re
from collections import Counter
from dataclasses import dataclass, field

from sus.bag.errors import BagError
from sus.diagnostics import StatusWatcher
from sus.topics import DIAGNOSTICS_TOPIC, PUBLISHED, parse

#: The kind of the recorder's status ``<recorder>: reports``: the end-of-run reports it took
#: from a writer of another node than the one they name (sus.nodes.recorder), one value
#: each: ``<node>: published, sent at <send time> ns`` -> the writer.
REPORTS = 'reports'
_FORGED_KEY = re.compile(rf'(?P<node>.+): {PUBLISHED}, sent at (?P<sent_ns>\d+) ns')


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
    distrusted : list of str
        Why reports of the bag are taken as none, one clause each: a report another node
        wrote, as the recorder saw it; a node's two different reports.
    """

    counts: list
    unreported: dict
    run: bool
    distrusted: list = field(default_factory=list)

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
        """Nothing lost, nothing unknown, no report distrusted, and a run's bag holds a
        report."""
        return not (self.lost or self.unknown or self.distrusted
                    or (self.run and not self.counts))


class DistrustedReports(BagError):
    """A bag some of whose reports cannot be believed (Check.distrusted): said as an error,
    by sus up's check as by sus bag info; ``check`` is the Check with them taken as none."""

    def __init__(self, path, check):
        super().__init__(f'{path}: {"; ".join(check.distrusted)}; taken as no report: '
                         f'sus bag info')
        self.check = check


@dataclass
class _Report:
    """A ``<node>: published`` status of the bag, sent at ``sent_ns``; ``first`` if it was
    its message's first status."""

    report: object   # a PublishedReport
    sent_ns: int
    first: bool


def check(bag, each=None):
    """Check of ``bag`` (a Bag), read once, its damage tolerated (added to ``bag.damage``);
    ``each(message)``, if given, is called with every BagMessage read, so that a caller
    takes what else it needs in the same pass.

    The recorded counts are those of the files (metadata.yaml's may be stale, or not say
    what a damaged file lost). On /diagnostics only the messages of the reporting nodes
    count (a message is a node's when its first status is named ``<node>: ...``), as
    others, the recorder's own included, send no report.

    Raises DistrustedReports if a report is not to be believed (see the module).
    """
    watcher, recorded, store = StatusWatcher(), Counter(), None
    reports, forged = [], {}
    for message in bag.messages(tolerate_damage=True):
        recorded[message.topic] += 1
        if each is not None:
            each(message)
        if message.topic == DIAGNOSTICS_TOPIC:
            if store is None or message.type not in store.fielddefs:
                store = bag.typestore()
            decoded = _decoded(bag, store, message)
            watcher.feed(decoded)
            for i, status in enumerate(decoded.status):
                kind = status.name.partition(': ')[2]
                if kind == PUBLISHED:
                    reports.append(_Report(parse(status), message.publish_time_ns, i == 0))
                elif kind == REPORTS:
                    forged.update(_forged(status))
    published, distrusted, uncounted = _believed(reports, forged)
    totals = Counter()
    for counts in published.values():
        totals.update(counts)
    run = bool(bag.custom.get('run_id'))
    # Topics whose channel holds no message are the bag's too.
    unreported = {topic: recorded[topic] for topic in sorted(set(recorded) | set(bag.topics))
                  if topic not in totals} if totals or run else {}
    recorded[DIAGNOSTICS_TOPIC] = sum(watcher.messages[node] - uncounted[node]
                                      for node in published)
    result = Check([TopicCount(topic, totals[topic], recorded[topic])
                    for topic in sorted(totals)], unreported, run, distrusted)
    if distrusted:
        raise DistrustedReports(bag.path, result)
    return result


def forged_values(forged):
    """The values [(key, value)] of ``<recorder>: reports`` for ``forged``, [(a report's
    status name, its send time [ns], its writer)]."""
    return [(f'{name}, sent at {sent_ns} ns', writer) for name, sent_ns, writer in forged]


def _forged(status):
    """{(node, send time [ns]): writer} of the reports a ``<recorder>: reports`` lists."""
    found = {}
    for pair in status.values:
        match = _FORGED_KEY.fullmatch(pair.key)
        if match:
            found[match['node'], int(match['sent_ns'])] = pair.value
    return found


def _believed(reports, forged):
    """({node: its counts}, [why a report is not believed], Counter {node: messages of it
    not its}) of ``reports`` (_Report, in the bag's order), ``forged`` as _forged gives it:
    a report another node wrote is none, and a node with two different reports has none."""
    distrusted, versions, uncounted = [], {}, Counter()
    for report in reports:
        node, counts = report.report.node, report.report.counts
        writer = forged.get((node, report.sent_ns))
        if writer is not None:
            distrusted.append(f'a report of what {node} published was written by {writer}, '
                              f'not by {node}')
            uncounted[node] += report.first
        elif counts not in versions.setdefault(node, []):
            versions[node].append(counts)
    published = {}
    for node, different in versions.items():
        if len(different) == 1:
            published[node] = different[0]
        else:
            distrusted.append(f'{len(different)} different reports of what {node} published '
                              f'({_differences(different)}): a second publisher under its '
                              f'name')
    return published, distrusted, uncounted


def _differences(versions):
    """'/a 10 and 999999, /b none and 3': each topic whose count differs between
    ``versions`` ({topic: count}), with every version's count."""
    topics = sorted(set().union(*versions))
    return ', '.join(f'{topic} ' + ' and '.join(str(v.get(topic, 'none')) for v in versions)
                     for topic in topics if len({v.get(topic) for v in versions}) > 1)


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
