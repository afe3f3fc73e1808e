"""Record topics (all discovered ones by default) to a rosbag2 bag with MCAP storage."""

import time
from pathlib import Path

from sus.cli.arguments import key_value, positive_float, realtime_priority


def positive_int(text):
    import argparse

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f'{text!r} is not in the valid range (> 0)')
    return value


def add_arguments(parser):
    parser.add_argument('topics', nargs='*', metavar='TOPIC',
                        help='topics to record (default: every topic, rediscovered each second)')
    parser.add_argument('-o', '--output', type=Path,
                        help='bag folder to create (default: rosbag2_<date-time>)')
    parser.add_argument('--max-duration', type=positive_float, metavar='S',
                        help='start a new file after S seconds of recording')
    parser.add_argument('--max-size', type=positive_int, metavar='BYTES',
                        help='start a new file once a file reaches BYTES')
    parser.add_argument('--metadata', type=key_value, action='append', default=[],
                        metavar='NAME=VALUE', help='add to the run description stored in the bag')
    parser.add_argument('--metadata-file', type=Path, metavar='YAML',
                        help='YAML mapping describing the run (e.g. from sus.bag.describe)')
    parser.add_argument('--realtime-priority', type=realtime_priority, default=0,
                        metavar='N',
                        help='SCHED_FIFO priority (1-99) of the recorder and its DDS threads, '
                             'so that other processes do not starve it; 0 (default) leaves '
                             'the scheduler alone')


def main(args):
    import sys

    from sus.nodes.recorder import checked_topics

    # The check the recorder node makes of its topics, before anything starts.
    topics, refused = checked_topics(args.topics)
    for why in refused:   # before anything starts, each in one line
        print(f'sus record: error: {why}', file=sys.stderr)
    if refused:
        return 2
    output = args.output or Path(f'rosbag2_{time.strftime("%Y_%m_%d-%H_%M_%S")}')
    custom = _custom(args)
    return record(output, topics, custom, args.max_duration, args.max_size,
                  args.realtime_priority)


def record(output, topics=(), custom=None, max_duration_s=None, max_size_bytes=None,
           priority=0):
    """Record until SIGINT / SIGTERM, then take what was sent before the stop (see
    sus.nodes.recorder.spin), close the bag and print the statistics.

    Callable by other verbs (``sus up --record``) with their run description as ``custom``.
    ``priority``: SCHED_FIFO priority, set before rclpy starts so that its threads (DDS
    reception among them) inherit it; 0 leaves the scheduler alone.
    """
    from sus.nodes.realtime import tune_process

    tune_process(priority)
    from sus.bag.errors import BagError
    from sus.bag.writer import BagWriter
    from sus.nodes.main import run_node
    from sus.nodes.recorder import Recorder, finish, spin

    def make(argv):
        recorder = Recorder(BagWriter(output, custom, max_duration_s, max_size_bytes), topics)
        print(f'recording to {output} (Ctrl-C to stop)', flush=True)
        return recorder

    def end(recorder):
        status = finish(recorder)
        print(f'wrote {output}')
        return status

    return run_node('sus record', make, spin, end=end, errors=(BagError,))


def _custom(args):
    from sus import __version__
    from sus.config import ConfigError, read_yaml

    custom = {'sus_version': __version__, 'mode': 'record'}
    if args.metadata_file:
        loaded = read_yaml(args.metadata_file, 'metadata')
        if not isinstance(loaded, dict):
            raise ConfigError(f"{args.metadata_file}: expected a YAML mapping")
        custom.update(loaded)
    custom.update(dict(args.metadata))
    return custom
