"""What the nodes published against what a bag holds: the check that a recording is complete.

Each node of sus, as it ends, reports on /diagnostics how many messages it published per
topic (a status named ``<node>: published``, one value per topic, /diagnostics itself
included) and waits until its reliable readers have them; a recorder that records
/diagnostics keeps these reports in the bag. ``check`` decides what a bag lacks of them,
for ``sus up --record``'s end and ``sus bag info`` alike.

A report names its node by its name alone (``controller``); the recorder takes each report
with its writer, and lists in its status ``<recorder>: report writers`` the fully qualified
name (``/other/controller``) of each writer that is the node the report names, so that a
node of the same name in another namespace (a controller started by hand beside the run's)
is a node of its own. A bag that does not name the writer of every report under a name
(recorded before the recorder listed them, or by another recorder) takes them all as of one
node, as before.

Anyone on the domain can publish a report under a node's name; without DDS security names
cannot be authenticated (docs/deployment.md, SROS2), but two things can be checked: two
different reports of one node mean a second publisher under its name, and the recorder
lists, in its status ``<recorder>: reports``, the reports that a writer of another node
sent. Such reports are taken as none, and ``check`` raises DistrustedReports.

A bag holding more messages of a topic than the nodes reported publishing on it is no more
to be believed: a publisher that sent no report wrote there too (a bystander republishing
the run's samples under their stamps, changed), and the bag keeps no writer per message to
tell its messages from the nodes'. ``check`` raises DistrustedReports for it too, but on the
topics others may share with the nodes (SHARED_TOPICS: a controller started by hand
commands, and reports only as it ends).
"""

import re
from collections import Counter
from dataclasses import dataclass, field

from sus.bag.errors import BagError
from sus.diagnostics import StatusWatcher
from sus.topics import (
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    PARAMETERS,
    PUBLISHED,
    parse,
    resolved,
    says_a_refused_set,
)

#: The kind of the recorder's status ``<recorder>: reports``: the end-of-run reports it took
#: from a writer of another node than the one they name (sus.nodes.recorder), one value
#: each: ``<node>: published, sent at <send time> ns`` -> the writer.
REPORTS = 'reports'
#: The kind of the recorder's status ``<recorder>: report writers``, written into the bag as
#: it closes: the end-of-run reports it took from a writer of the node they name, with that
#: writer's node's fully qualified name, one value each, keyed as REPORTS:
#: ``<node>: published, sent at <send time> ns`` -> ``/namespace/node``.
REPORT_WRITERS = 'report writers'
#: Where a publisher that sends no report may write beside a run's nodes: a controller
#: started by hand to be swapped in (it reports only as it ends, killed never), and any
#: tool's statuses. More of them than reported is no defect; of any other topic it is.
SHARED_TOPICS = frozenset({resolved(COMMAND_TOPIC), DIAGNOSTICS_TOPIC})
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
        wrote, as the recorder saw it; a node's two different reports (a node by its fully
        qualified name where the recorder named the writers, see the module).
    set_at_run_time : list of str
        The parameters set while the run ran, as their nodes said them (``<node>:
        parameters``): ``road: pitch_mode.amplitude_m set at run time: 0.05 -> 0.06``. The
        run's description gives the values the nodes started with.
    refused_at_run_time : list of str
        The sets the nodes refused while the run ran, as they said them (``plant: refused a
        set of fail_safe_current_A to 5.0: ...``): nothing changed, but someone tried.
    """

    counts: list
    unreported: dict
    run: bool
    distrusted: list = field(default_factory=list)
    set_at_run_time: list = field(default_factory=list)
    refused_at_run_time: list = field(default_factory=list)

    @property
    def lost(self):
        """The reported topics of which the bag holds fewer messages than were published."""
        return [count for count in self.counts if count.lost > 0]

    @property
    def extra(self):
        """The reported topics of which the bag holds more messages than were published: a
        publisher that sent no report wrote on them too (a bystander republishing a run's
        samples, changed, under its stamps), and which messages are the nodes' the bag
        does not say (it keeps no writer per message). A defect like a loss, but on the
        SHARED_TOPICS."""
        return [count for count in self.counts
                if count.lost < 0 and count.topic not in SHARED_TOPICS]

    @property
    def unknown(self):
        """The topics of a run's bag that no node reported (a node killed, or its report
        lost), of which what the bag lacks is not known; none in another bag, whose
        topics anyone may have published."""
        return list(self.unreported) if self.run else []

    @property
    def complete(self):
        """Nothing lost, nothing more than reported, nothing unknown, no report distrusted,
        and a run's bag holds a report."""
        return not (self.lost or self.extra or self.unknown or self.distrusted
                    or (self.run and not self.counts))


def extra_clause(check):
    """What ``check`` holds more than was reported ('' if nothing), one clause."""
    extra = check.extra
    if not extra:
        return ''
    more = sum(-c.lost for c in extra)
    return (f'it holds {more} message{"s" if more > 1 else ""} more than the nodes reported '
            f'publishing (' + ', '.join(f'{c.topic} {c.recorded} of {c.published}'
                                        for c in extra)
            + '), from a publisher that sent no report')


class DistrustedReports(BagError):
    """A bag some of whose reports (Check.distrusted) or messages (Check.extra: more than
    reported) cannot be believed: said as an error, by sus up's check as by sus bag info,
    in one line; ``check`` is the Check, distrusted reports taken as none."""

    def __init__(self, path, check):
        clauses = [f'{"; ".join(check.distrusted)}; taken as no report'] \
            if check.distrusted else []
        if check.extra:
            clauses.append(extra_clause(check))
        super().__init__(f'{path}: {"; ".join(clauses)}: sus bag info')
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

    Raises DistrustedReports if a report is not to be believed (see the module), or the bag
    holds more messages of a reported topic than the nodes reported (Check.extra).
    """
    watcher, recorded, store = StatusWatcher(), Counter(), None
    reports, forged, writers, set_at_run_time, refused = [], {}, {}, [], []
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
                    forged.update(_listed(status))
                elif kind == REPORT_WRITERS:
                    writers.update(_listed(status))
                elif kind == PARAMETERS:
                    said = f'{status.hardware_id}: {status.message}'
                    (refused if says_a_refused_set(status) else set_at_run_time).append(said)
    published, distrusted, diagnostics = _believed(reports, forged, writers, watcher.messages)
    totals = Counter()
    for counts in published.values():
        totals.update(counts)
    run = bool(bag.custom.get('run_id'))
    # Topics whose channel holds no message are the bag's too.
    unreported = {topic: recorded[topic] for topic in sorted(set(recorded) | set(bag.topics))
                  if topic not in totals} if totals or run else {}
    recorded[DIAGNOSTICS_TOPIC] = diagnostics
    result = Check([TopicCount(topic, totals[topic], recorded[topic])
                    for topic in sorted(totals)], unreported, run, distrusted,
                   set_at_run_time, refused)
    if distrusted or result.extra:
        raise DistrustedReports(bag.path, result)
    return result


def forged_values(forged):
    """The values [(key, value)] of ``<recorder>: reports`` for ``forged``, [(a report's
    status name, its send time [ns], its writer)]; of ``<recorder>: report writers`` alike."""
    return [(f'{name}, sent at {sent_ns} ns', writer) for name, sent_ns, writer in forged]


def _listed(status):
    """{(node, send time [ns]): writer} of the reports a ``<recorder>: reports`` (or
    ``report writers``) lists."""
    found = {}
    for pair in status.values:
        match = _FORGED_KEY.fullmatch(pair.key)
        if match:
            found[match['node'], int(match['sent_ns'])] = pair.value
    return found


def _believed(reports, forged, writers, messages):
    """({node: its counts}, [why a report is not believed], the /diagnostics messages of the
    believed nodes) of ``reports`` (_Report, in the bag's order), ``forged`` and ``writers``
    as _listed gives them, ``messages`` as StatusWatcher counts them: a report another node
    wrote is none, and a node (see _unnamed) with two different reports has none."""
    written, versions, names, uncounted = Counter(), {}, {}, Counter()
    unnamed = _unnamed(reports, forged, writers)
    for report in reports:
        name, counts = report.report.node, report.report.counts
        writer = forged.get((name, report.sent_ns))
        if writer is not None:
            written[name, writer] += 1   # said once, however many it sent
            uncounted[name] += report.first
            continue
        node = name if name in unnamed else writers[name, report.sent_ns]
        names[node] = name
        if counts not in versions.setdefault(node, []):
            versions[node].append(counts)
        else:   # the same report again: one, its copies no messages more than it reported
            uncounted[name] += report.first
    distrusted = [f'a report of what {node} published was written by {writer}, not by {node}'
                  if n == 1 else f'{n} reports of what {node} published were written by '
                  f'{writer}, not by {node}' for (node, writer), n in written.items()]
    published = {}
    for node, different in versions.items():
        if len(different) == 1:
            published[node] = different[0]
        else:
            distrusted.append(f'{len(different)} different reports of what {node} published '
                              f'({_differences(different)}): a second publisher under its '
                              f'name')
    # StatusWatcher counts a message as of the name its first status gives, namespace unsaid.
    diagnostics = sum(messages[name] - uncounted[name]
                      for name in {names[node] for node in published})
    return published, distrusted, diagnostics


def _unnamed(reports, forged, writers):
    """The names of ``reports`` whose node is that name, not its writer's fully qualified
    name: those of which the recorder did not name the writer of every report that no other
    node wrote (``writers``: none in a bag recorded before it named them, or by another
    recorder). Their reports are all of one node, even in two namespaces, so that a report
    whose writer was not named cannot escape the check of a second publisher under its
    name."""
    return {report.report.node for report in reports
            if (report.report.node, report.sent_ns) not in forged
            and (report.report.node, report.sent_ns) not in writers}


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
