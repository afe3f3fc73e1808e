"""Play a bag back: republish its messages with their recorded timing, optionally /clock."""

import os
import sys
from pathlib import Path

from sus.cli.arguments import (
    domain_id,
    environment_domain_id,
    non_negative_float,
    positive_float,
    run_domains,
)


def add_arguments(parser):
    parser.add_argument('bag', type=Path, help='bag folder or .mcap file')
    parser.add_argument('--rate', type=positive_float, default=1.0,
                        help='speed factor (default: %(default)s)')
    parser.add_argument('--loop', action='store_true', help='play again and again')
    parser.add_argument('--clock', type=positive_float, nargs='?', const=40.0, metavar='HZ',
                        help='publish /clock with the bag time at HZ (default 40 if given)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    parser.add_argument('--start-offset', type=non_negative_float, default=0.0, metavar='S',
                        help='start S seconds into the bag (default: %(default)s)')
    parser.add_argument('--delay', type=non_negative_float, default=0.0, metavar='S',
                        help='advertise the topics, then wait S seconds before playing, so '
                             'that subscribers are discovered (default: %(default)s)')
    parser.add_argument('--domain-id', type=domain_id, metavar='N',
                        help="ROS_DOMAIN_ID to play on, claimed as a run's (default: the "
                             "environment's, 0 if unset)")


def main(args):
    from sus.bag.errors import BagError
    from sus.domain import DomainUnavailable
    from sus.nodes.player import open_bag, play_bag

    # Where its user's viewers listen: the domain named, never another one free.
    domain = args.domain_id if args.domain_id is not None else environment_domain_id()
    named = os.environ.get('ROS_DOMAIN_ID')
    try:
        bag = open_bag(args.bag)
        with run_domains(domain, 1, 'sus play'):
            os.environ['ROS_DOMAIN_ID'] = str(domain)
            return play_bag('sus play', bag, args.rate, args.topics, args.start_offset,
                            args.clock, args.delay, args.loop)
    except (BagError, DomainUnavailable) as error:   # as `ros2 run sus player` is too
        print(f'sus play: error: {error}', file=sys.stderr)
        return 2
    finally:
        if named is None:
            os.environ.pop('ROS_DOMAIN_ID', None)
        else:
            os.environ['ROS_DOMAIN_ID'] = named


def player(argv=None):
    """``ros2 run sus player BAG [options]``: the options of ``sus play``."""
    import argparse

    from rclpy.utilities import remove_ros_args

    argv = sys.argv if argv is None else argv
    parser = argparse.ArgumentParser(prog='player', description=__doc__)
    add_arguments(parser)
    return main(parser.parse_args(remove_ros_args(argv)[1:]))
