"""Inspect a bag (info) or repair one after a crash (repair).

``info`` prints topics, counts, what the nodes published and the run description, and
exits 1 if the bag is damaged, lacks messages the nodes reported publishing or holds more
of a topic than they did, or holds a report not to be believed (sus.bag.published);
``repair``
completes cut MCAP files and rewrites metadata.yaml.
"""

import os
import sys
from pathlib import Path


def add_arguments(parser):
    commands = parser.add_subparsers(dest='bag_command', metavar='COMMAND', required=True)
    info = commands.add_parser('info', help='print the topics, counts and run description')
    info.add_argument('bag', type=Path, help='bag folder or .mcap file')
    repair = commands.add_parser('repair', help='complete cut MCAP files, rewrite metadata.yaml')
    repair.add_argument('bag', type=Path, help='bag folder')


def main(args):
    from sus.bag.errors import BagError

    try:
        return _repair(args.bag) if args.bag_command == 'repair' else _info(args.bag)
    except BagError as error:
        print(f'sus bag {args.bag_command}: error: {error}', file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader went away (`| head`): nothing more to say, and no one to say it to.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141   # 128 + SIGPIPE, as a shell reports it


def _repair(path):
    from sus.bag.repair import repair

    done = repair(path)
    for report in done.reports:
        if report.damage:
            print(f'{report.path.name}: ' + '; '.join(map(_skipped, report.damage))
                  + f'; rewrote {report.message_count} complete messages'
                  + (f', dropped {report.dropped} messages' if report.dropped else '')
                  + f' (original kept as {report.path.name}.damaged)')
        else:
            print(f'{report.path.name}: complete, {report.message_count} messages')
    if done.untrue:
        print(f'{path / "metadata.yaml"} said more than the files hold: '
              + '; '.join(done.untrue) + f' (kept as {done.kept})')
    print(f'wrote {path / "metadata.yaml"}' if done.rewritten else
          f'{path / "metadata.yaml"} lists every file whole: left as it was')
    return 0


def _stamped(type_name):
    """Whether messages of ``type_name`` lead with a stamp; False for a type not installed
    here."""
    from sus.bag.errors import BagError
    from sus.bag.schema import starts_with_stamp

    try:
        return starts_with_stamp(type_name)
    except BagError:
        return False


def _skipped(damage):
    error, resumed = damage
    return f'{error.reason} at byte offset {error.offset}' + (
        f', skipped to byte offset {resumed}' if resumed is not None else '')


def _info(path):
    from sus.bag.published import DistrustedReports, check
    from sus.bag.reader import Bag
    from sus.bag.stats import TopicStats, table
    from sus.cdr import STAMPED_SIZE, header_stamp_ns

    bag = Bag(path)
    stats = {}
    stamped = {}   # {topic: whether its type leads with a stamp}, as its messages come

    def tally(message):
        # Gaps and missing messages are counted from the stamps, where a type has them.
        topic, data = message.topic, message.data
        if topic not in stamped:
            stamped[topic] = _stamped(bag.topics[topic])
        stamp = header_stamp_ns(data) if stamped[topic] and len(data) >= STAMPED_SIZE \
            else None
        stats.setdefault(topic, TopicStats()).add(message.log_time_ns, len(data), stamp)

    # One pass over the bag: the statistics are taken as the check reads it.
    try:
        result = check(bag, each=tally)
    except DistrustedReports as error:   # said below, with what the other reports say
        result = error.check
    for topic in bag.topics:   # a topic recorded without a message is listed too
        stats.setdefault(topic, TopicStats())
    print(f'bag: {bag.path} ({len(bag.files)} file(s), '
          f'{"with" if bag.information else "without"} metadata.yaml)')
    print(table(stats, bag.topics))
    if result.counts or result.unreported:
        print('published (as the nodes reported on /diagnostics) and recorded:')
        for count in result.counts:
            print(f'  {count.topic:<30} {count.published:>9} {count.recorded:>9}  '
                  + (f'lost {count.lost}' if count.lost > 0 else 'complete' if not count.lost
                     else f'{-count.lost} more than reported (a publisher that sent no '
                          f'report)'))
        # A node killed, or its report lost: what it published is not known.
        for topic, recorded in result.unreported.items():
            print(f'  {topic:<30} {"?":>9} {recorded:>9}  no node reported it')
    for why in result.distrusted:
        print(f'not believed, taken as no report: {why}')
    for key, value in bag.custom.items():
        print(f'{key}: {value}')
    for said in result.set_at_run_time:   # the description above gives the start values
        print(said)
    for said in result.refused_at_run_time:   # nothing changed: someone tried
        print(said)
    for error in bag.damage:
        print(f'damaged: {error}')
    return 1 if bag.damage or not result.complete else 0
